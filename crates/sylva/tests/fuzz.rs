//! Fuzzing on the stable toolchain: a byte-level mutator over the seed corpus
//! in `crates/sylva/fuzz/` drives the grammar parser (`.lsys` text), the
//! JSON grammar reader and the mesh readers of `sylva check` (GLB, OBJ);
//! grammars that parse are grown, meshed, written and read back under small
//! limits. An input that panics, breaks a property or runs longer than
//! [`SLOW`] fails the test; it is saved under `target/fuzz-failures/` (its
//! path is in the message) and belongs in `fuzz/regressions/TARGET/`, which
//! every run replays first.
//!
//! Bounded for CI: each target runs `SYLVA_FUZZ_SECONDS` seconds (default
//! 10) or `SYLVA_FUZZ_ITERATIONS` inputs (default 100,000), whichever ends
//! first; `SYLVA_FUZZ_SEED` picks another sequence of inputs. A longer run:
//! `SYLVA_FUZZ_SECONDS=3600 SYLVA_FUZZ_SEED=$RANDOM cargo test --release -p sylva-trees --test fuzz -- --nocapture`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use sylva::export::{glb_bytes, read_glb, read_obj, write_mtl, write_obj};
use sylva::mesh::check::check;
use sylva::{MeshOptions, Tree};

/// An input that runs longer than this is a failure (a hang, or work out of
/// proportion to the small limits the targets grow under).
const SLOW: Duration = Duration::from_secs(20);

/// The largest input a mutation makes, bytes.
const MAX_INPUT: usize = 1 << 16;

/// The fuzz folder of the crate.
fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// SplitMix64: the fuzzer's own random stream.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
}

/// A fuzz target: its name (the corpus folder), the tokens its format is
/// made of, and the function that must neither panic nor return an error.
struct Target {
    name: &'static str,
    tokens: &'static [&'static [u8]],
    run: fn(&[u8]) -> Result<(), String>,
    /// Also mutate the JSON chunk of GLB inputs and repair their lengths.
    glb_aware: bool,
}

const LSYS_TOKENS: &[&[u8]] = &[
    b"axiom:",
    b"theta:",
    b"alpha:",
    b"decay:",
    b"iterations:",
    b"name:",
    b" -> ",
    b"->",
    b"(0.5)",
    b"(1)",
    b"(0)",
    b"(1e-7)",
    b"(0.999999)",
    b"[",
    b"]",
    b"[[",
    b"]]",
    b"+",
    b"-",
    b"/",
    b"\\",
    b"^",
    b"_",
    b"A",
    b"B",
    b"Z",
    b"#",
    b"\n",
    b"\r\n",
    b"\t",
    b"18deg",
    b"90\xc2\xb0",
    b"1e309",
    b"-1",
    b"0",
    b"1e-320",
    b"3.4e38",
    b"NaN",
    b"inf",
    b"64",
    b"65",
    b"4294967296",
    b"\xef\xbb\xbf",
    b"\xff",
    b"\xc3",
    b"\0",
];

const JSON_TOKENS: &[&[u8]] = &[
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b":",
    b"\"",
    b"\"str\"",
    b"\"dict\"",
    b"\"default\"",
    b"\"prob\"",
    b"\"val\"",
    b"\"theta\"",
    b"\"alpha\"",
    b"\"decay\"",
    b"\"iters\"",
    b"null",
    b"true",
    b"0.5",
    b"1e999",
    b"-0",
    b"1e-320",
    b"64",
    b"65",
    b"-1",
    b"\"A\"",
    b"\"[\"",
    b"\"]\"",
    b"\"\\u0000\"",
    b"\"\\ud800\"",
    b"\"AB\"",
    b"\"\"",
    b"\xff",
];

const GLB_TOKENS: &[&[u8]] = &[
    b"glTF",
    b"JSON",
    b"BIN\0",
    b"\0\0\0\0",
    b"\xff\xff\xff\xff",
    b"\xff\xff\xff\x7f",
    b"\x01\0\0\0",
    b"\x02\0\0\0",
    b"\0\0\x80\x7f",
    b"\0\0\xc0\x7f",
    b"\"count\":",
    b"\"byteOffset\":",
    b"\"byteStride\":",
    b"\"byteLength\":",
    b"\"bufferView\":",
    b"\"componentType\":5121",
    b"\"componentType\":5123",
    b"\"type\":\"MAT4\"",
    b"\"sparse\":{}",
    b"\"mode\":0",
    b"4294967295",
    b"-1",
    b"1e30",
];

const OBJ_TOKENS: &[&[u8]] = &[
    b"v ",
    b"vn ",
    b"vt ",
    b"f ",
    b"o ",
    b"g ",
    b"usemtl ",
    b"mtllib ",
    b"\n",
    b"/",
    b"//",
    b"1",
    b"-1",
    b"0",
    b"4294967296",
    b"-9223372036854775808",
    b"nan",
    b"inf",
    b"1e39",
    b" ",
    b"#",
    b"\xff",
];

/// Grows a parsed grammar under small limits, meshes it and reads its exports back.
fn grow_and_export(tree: Tree) -> Result<(), String> {
    let iterations = tree.iteration_count().min(7);
    let grown = match tree
        .iterations(iterations)
        .max_symbols(50_000)
        .max_nodes(10_000)
        .max_memory(64 << 20)
        .simplify(1e-4)
        .grow()
    {
        Ok(g) => g,
        Err(_) => return Ok(()),
    };
    let opts = MeshOptions::new()
        .with_max_vertices(200_000)
        .with_leaves_density(3);
    let Ok(mesh) = grown.mesh(&opts) else {
        return Ok(());
    };
    let bytes = glb_bytes(&mesh).map_err(|e| format!("writing the GLB: {e}"))?;
    let back = read_glb(&bytes).map_err(|e| format!("reading the written GLB: {e}"))?;
    let written = [&mesh.bark, &mesh.leaves]
        .into_iter()
        .filter(|m| m.vertex_count() > 0 && m.triangle_count() > 0);
    for (m, orig) in back.iter().zip(written) {
        if m.mesh.positions != orig.positions || m.mesh.indices != orig.indices {
            return Err(format!("the GLB's {} reads back different", m.name));
        }
    }
    let mut obj = Vec::new();
    write_obj(&mesh, "t.mtl", &mut obj).map_err(|e| e.to_string())?;
    write_mtl(&mut Vec::new()).map_err(|e| e.to_string())?;
    let text = String::from_utf8(obj).map_err(|_| "the OBJ is not UTF-8".to_string())?;
    let back = read_obj(&text).map_err(|e| format!("reading the written OBJ: {e}"))?;
    let vertices: usize = back.iter().map(|m| m.mesh.vertex_count()).sum();
    let used = |m: &sylva::mesh::Mesh| {
        let mut seen = vec![false; m.vertex_count()];
        m.indices.iter().for_each(|&i| seen[i as usize] = true);
        seen.into_iter().filter(|&s| s).count()
    };
    if vertices != used(&mesh.bark) + used(&mesh.leaves) {
        return Err("the OBJ reads back a different vertex count".into());
    }
    Ok(())
}

fn run_lsys(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    match Tree::parse(&text, "fuzz.lsys") {
        Ok(tree) => {
            tree.grammar()
                .validate()
                .map_err(|e| format!("a parsed grammar does not validate: {e}"))?;
            grow_and_export(tree)
        }
        Err(e) => bounded_message(&e.to_string()),
    }
}

fn run_json(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    for name in [None, Some("SmallTree")] {
        match sylva::lsystem::json::parse_json(&text, "fuzz.json", name) {
            Ok(g) => {
                let tree = Tree::from_grammar(g)
                    .map_err(|e| format!("a parsed JSON grammar does not validate: {e}"))?;
                grow_and_export(tree)?;
            }
            Err(e) => bounded_message(&e.to_string())?,
        }
    }
    Ok(())
}

fn run_glb(bytes: &[u8]) -> Result<(), String> {
    if let Ok(meshes) = read_glb(bytes) {
        for m in &meshes {
            let r = check(&m.mesh);
            if r.vertices != m.mesh.vertex_count() {
                return Err("the check counts other vertices than the mesh has".into());
            }
        }
    }
    Ok(())
}

fn run_obj(bytes: &[u8]) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    if let Ok(meshes) = read_obj(&text) {
        for m in &meshes {
            if m.mesh
                .indices
                .iter()
                .any(|&i| i as usize >= m.mesh.vertex_count())
            {
                return Err(format!("{}: an index past the last vertex", m.name));
            }
            check(&m.mesh);
        }
    }
    Ok(())
}

/// Error messages stay short however long the input (a few hundred bytes
/// of context at most, whatever the input's size).
fn bounded_message(message: &str) -> Result<(), String> {
    if message.len() > 4096 {
        return Err(format!(
            "an error message of {} bytes: {}...",
            message.len(),
            &message[..message.floor_char_boundary_compat(200)]
        ));
    }
    Ok(())
}

/// `str::floor_char_boundary` for the toolchain this crate supports.
trait FloorBoundary {
    fn floor_char_boundary_compat(&self, at: usize) -> usize;
}
impl FloorBoundary for str {
    fn floor_char_boundary_compat(&self, mut at: usize) -> usize {
        at = at.min(self.len());
        while !self.is_char_boundary(at) {
            at -= 1;
        }
        at
    }
}

/// Mutates `input` in place: one to four of byte flips, random or token
/// bytes, insertions, deletions, duplications, splices with another seed.
fn mutate(input: &mut Vec<u8>, rng: &mut Rng, target: &Target, seeds: &[Vec<u8>]) {
    if target.glb_aware && rng.chance(2) && mutate_glb_json(input, rng, target) {
        return;
    }
    for _ in 0..1 + rng.below(4) {
        let len = input.len();
        match rng.below(9) {
            0 if len > 0 => {
                let i = rng.below(len);
                input[i] ^= 1 << rng.below(8);
            }
            1 if len > 0 => {
                let i = rng.below(len);
                input[i] = rng.next() as u8;
            }
            2 => {
                let t = target.tokens[rng.below(target.tokens.len())];
                let i = rng.below(len + 1);
                input.splice(i..i, t.iter().copied());
            }
            3 if len > 0 => {
                let t = target.tokens[rng.below(target.tokens.len())];
                let i = rng.below(len);
                let end = (i + t.len()).min(len);
                input.splice(i..end, t.iter().copied());
            }
            4 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(64));
                input.drain(i..i + n);
            }
            5 if len > 0 => {
                let i = rng.below(len);
                let n = 1 + rng.below((len - i).min(256));
                let copy: Vec<u8> = input[i..i + n].to_vec();
                let at = rng.below(len + 1);
                input.splice(at..at, copy);
            }
            6 if !seeds.is_empty() => {
                let other = &seeds[rng.below(seeds.len())];
                if !other.is_empty() {
                    let a = rng.below(other.len());
                    let b = a + rng.below(other.len() - a) + 1;
                    let at = rng.below(len + 1);
                    input.truncate(at.max(1).min(input.len()));
                    input.extend_from_slice(&other[a..b]);
                }
            }
            7 if len > 0 => {
                input.truncate(rng.below(len));
            }
            _ => {
                let i = rng.below(len + 1);
                let n = 1 + rng.below(8);
                let bytes: Vec<u8> = (0..n).map(|_| rng.next() as u8).collect();
                input.splice(i..i, bytes);
            }
        }
    }
    input.truncate(MAX_INPUT);
}

/// Mutates the JSON chunk of a GLB (a number, a token, a deletion) and
/// repairs the chunk and file lengths, so the mutation reaches the
/// accessor and buffer-view checks instead of the header's. `false` when
/// `input` is no GLB with a JSON chunk.
fn mutate_glb_json(input: &mut Vec<u8>, rng: &mut Rng, target: &Target) -> bool {
    let u32_at = |b: &[u8], at: usize| {
        b.get(at..at + 4)
            .map(|s| u32::from_le_bytes(s.try_into().unwrap()) as usize)
    };
    if input.len() < 20 || &input[..4] != b"glTF" || &input[16..20] != b"JSON" {
        return false;
    }
    let Some(json_len) = u32_at(input, 12) else {
        return false;
    };
    if 20 + json_len > input.len() {
        return false;
    }
    let mut json = input[20..20 + json_len].to_vec();
    let rest = input[20 + json_len..].to_vec();
    // Numbers are where the reader's bounds checks are.
    let digits: Vec<usize> = (0..json.len())
        .filter(|&i| json[i].is_ascii_digit())
        .collect();
    if !digits.is_empty() && rng.chance(2) {
        let start = digits[rng.below(digits.len())];
        let mut end = start;
        while end < json.len() && json[end].is_ascii_digit() {
            end += 1;
        }
        let choices: [&[u8]; 10] = [
            b"0",
            b"1",
            b"3",
            b"4",
            b"12",
            b"65535",
            b"4294967295",
            b"18446744073709551615",
            b"99999999999",
            b"2147483648",
        ];
        json.splice(
            start..end,
            choices[rng.below(choices.len())].iter().copied(),
        );
    } else if !json.is_empty() {
        let t = target.tokens[rng.below(target.tokens.len())];
        let i = rng.below(json.len());
        if rng.chance(2) {
            json.splice(i..i, t.iter().copied());
        } else {
            let n = 1 + rng.below((json.len() - i).min(32));
            json.drain(i..i + n);
        }
    }
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut out = input[..20].to_vec();
    out[12..16].copy_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&rest);
    let total = out.len() as u32;
    out[8..12].copy_from_slice(&total.to_le_bytes());
    *input = out;
    true
}

/// The files of `dir`, sorted (none when it does not exist).
fn files_in(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect()
}

fn env_number(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v
            .parse()
            .unwrap_or_else(|_| panic!("{name}={v}: not a whole number")),
        Err(_) => default,
    }
}

/// Saves a failing input and returns the message naming it.
fn failure(target: &str, input: &[u8], what: &str) -> String {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap_or(Path::new("."))
        .join("fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    let hash = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    let path = dir.join(format!("{target}-{hash:016x}"));
    let _ = std::fs::write(&path, input);
    format!(
        "fuzz target {target}: {what}; the input ({} bytes) is saved as {} \
         (add it to crates/sylva/fuzz/regressions/{target}/)",
        input.len(),
        path.display()
    )
}

/// Runs `input` through the target: `Err` with the failure's description.
fn run_one(target: &Target, input: &[u8]) -> Result<(), String> {
    match catch_unwind(AssertUnwindSafe(|| (target.run)(input))) {
        Ok(Ok(())) => Ok(()),
        Ok(Err(property)) => Err(property),
        Err(panic) => {
            let text = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "a panic".into());
            Err(format!("panicked: {text}"))
        }
    }
}

/// Replays the regressions and seeds, then mutates for the bounded time.
fn fuzz(target: Target) {
    let seconds = env_number("SYLVA_FUZZ_SECONDS", 10);
    let iterations = env_number("SYLVA_FUZZ_ITERATIONS", 100_000);
    let seed = env_number("SYLVA_FUZZ_SEED", 0x5EED);
    let regressions = files_in(&fuzz_dir().join("regressions").join(target.name));
    let mut seeds: Vec<Vec<u8>> = files_in(&fuzz_dir().join("corpus").join(target.name))
        .into_iter()
        .map(|(_, b)| b)
        .collect();
    if target.name == "lsys" {
        seeds.extend(
            files_in(&Path::new(env!("CARGO_MANIFEST_DIR")).join("presets"))
                .into_iter()
                .filter(|(p, _)| p.extension().is_some_and(|e| e == "lsys"))
                .map(|(_, b)| b),
        );
    }
    if target.name == "json" {
        seeds.push(include_bytes!("../presets/tp3-presets.json").to_vec());
    }
    assert!(
        !seeds.is_empty(),
        "fuzz target {}: no seed corpus",
        target.name
    );

    // A watchdog for inputs that never end: saves the input and aborts.
    let current: Arc<Mutex<(Instant, Vec<u8>)>> =
        Arc::new(Mutex::new((Instant::now(), Vec::new())));
    let done = Arc::new(AtomicBool::new(false));
    let watchdog = {
        let (current, done, name) = (current.clone(), done.clone(), target.name);
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(200));
                let c = current.lock().unwrap_or_else(|e| e.into_inner());
                if c.0.elapsed() > SLOW * 3 {
                    eprintln!(
                        "{}",
                        failure(name, &c.1, "an input did not finish (a hang)")
                    );
                    std::process::abort();
                }
            }
        })
    };
    let run = |input: &[u8]| -> Result<(), String> {
        *current.lock().unwrap() = (Instant::now(), input.to_vec());
        let t = Instant::now();
        run_one(&target, input)?;
        if t.elapsed() > SLOW {
            return Err(format!("took {:.1} s", t.elapsed().as_secs_f64()));
        }
        Ok(())
    };

    let mut failures = Vec::new();
    for (path, input) in &regressions {
        if let Err(e) = run(input) {
            failures.push(format!("regression {}: {e}", path.display()));
        }
    }
    for input in &seeds {
        if let Err(e) = run(input) {
            failures.push(failure(target.name, input, &format!("a seed fails: {e}")));
        }
    }
    let mut rng = Rng(seed
        ^ target
            .name
            .bytes()
            .fold(0u64, |h, b| h.wrapping_mul(31) ^ b as u64));
    let start = Instant::now();
    let mut count = 0u64;
    while count < iterations && start.elapsed().as_secs() < seconds && failures.len() < 5 {
        let mut input = seeds[rng.below(seeds.len())].clone();
        // Stack a few rounds of mutations now and then.
        for _ in 0..1 + rng.below(3) {
            mutate(&mut input, &mut rng, &target, &seeds);
        }
        if let Err(e) = run(&input) {
            failures.push(failure(target.name, &input, &e));
        }
        count += 1;
    }
    done.store(true, Ordering::Relaxed);
    watchdog.join().unwrap();
    eprintln!(
        "fuzz target {}: {} regressions, {} seeds, {count} mutated inputs in {:.1} s (seed {seed:#x})",
        target.name,
        regressions.len(),
        seeds.len(),
        start.elapsed().as_secs_f64()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn fuzz_lsys_grammars() {
    fuzz(Target {
        name: "lsys",
        tokens: LSYS_TOKENS,
        run: run_lsys,
        glb_aware: false,
    });
}

#[test]
fn fuzz_json_grammars() {
    fuzz(Target {
        name: "json",
        tokens: JSON_TOKENS,
        run: run_json,
        glb_aware: false,
    });
}

#[test]
fn fuzz_glb_reader() {
    fuzz(Target {
        name: "glb",
        tokens: GLB_TOKENS,
        run: run_glb,
        glb_aware: true,
    });
}

#[test]
fn fuzz_obj_reader() {
    fuzz(Target {
        name: "obj",
        tokens: OBJ_TOKENS,
        run: run_obj,
        glb_aware: false,
    });
}

#[test]
fn the_mutator_makes_new_inputs_within_bounds() {
    let target = Target {
        name: "glb",
        tokens: GLB_TOKENS,
        run: run_glb,
        glb_aware: true,
    };
    let seed = std::fs::read(fuzz_dir().join("corpus/glb/branch-rough.glb")).unwrap();
    let mut rng = Rng(1);
    let mut changed = 0;
    let mut repaired = 0;
    for _ in 0..500 {
        let mut input = seed.clone();
        mutate(&mut input, &mut rng, &target, std::slice::from_ref(&seed));
        assert!(input.len() <= MAX_INPUT);
        changed += (input != seed) as usize;
        let declared = input
            .get(8..12)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()) as usize);
        repaired += (declared == Some(input.len()) && input.len() != seed.len()) as usize;
    }
    assert!(changed > 450, "{changed} of 500 inputs changed");
    assert!(repaired > 50, "{repaired} length-repaired GLB mutations");
}
