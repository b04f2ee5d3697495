//! Nothing lost, nothing crashed (issue 12): the reproducers of its items
//! 1, 2, 3 and 5, run as a user would. Trees that would not fit the memory
//! budget are refused (exit 1, the figure and the budget named) under an
//! address-space limit (`ulimit -v`, set in the child with setrlimit) and
//! never abort; outputs are checked before any work, devices are written
//! directly and never replaced (in a private mount namespace with a tmpfs
//! over /dev, as root; where that cannot run the test says why and fails
//! under `CI=true`), several outputs are all written or none, no temporary
//! file survives a signal, and `sylva check` reads devices with a bound.

mod common;
use common::{sylva, text};
use std::io::Write;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SYLVA: &str = env!("CARGO_BIN_EXE_sylva");

/// Runs `sylva` under an address-space limit of `kib` KiB (as `ulimit -v`).
fn sylva_limited(args: &[&str], kib: u64) -> Output {
    let mut c = Command::new(SYLVA);
    c.args(args);
    let bytes = kib * 1024;
    // SAFETY: setrlimit is async-signal-safe; nothing else runs in the child.
    unsafe {
        c.pre_exec(move || {
            let r = libc::rlimit {
                rlim_cur: bytes,
                rlim_max: bytes,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &r) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    c.output().expect("run sylva")
}

/// The files in `dir`, sorted by name.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Exit 0, or exit 1 with the budget named: never a signal (an abort).
fn refused_or_done(o: &Output, what: &str) -> bool {
    let (out, err) = text(o);
    assert!(
        o.status.signal().is_none(),
        "{what}: killed by signal {:?}\n{out}{err}",
        o.status.signal()
    );
    match o.status.code() {
        Some(0) => false,
        Some(1) => {
            assert!(err.contains("over the memory budget of"), "{what}: {err}");
            true
        }
        c => panic!("{what}: exit {c:?}\n{out}{err}"),
    }
}

/// The issue's grammar of item 1: 79.7 M vertices at 13 iterations.
const ITEM_1: &str = "axiom: A\niterations: 13\nA -> +A-A/A\n";

#[test]
fn the_reproducers_of_item_1_never_abort_under_an_address_space_limit() {
    let dir = tempfile::tempdir().unwrap();
    let lsys = dir.path().join("o.lsys");
    std::fs::write(&lsys, ITEM_1).unwrap();
    // A JSON grammar whose `]` rewrites to `AA`: 50.8 M vertices at 11 iterations.
    let json = dir.path().join("o.json");
    std::fs::write(
        &json,
        r#"{"theta":0.3142,"alpha":0.2,"decay":0.88,"iters":11,"str":"A",
            "dict":{"A":{"default":"+A[-A/A]"},"]":{"default":"AA"}}}"#,
    )
    .unwrap();
    let glb = dir.path().join("o.glb");
    for grammar in [&lsys, &json] {
        let name = grammar.display().to_string();
        // Under 8 GB (the issue's limit) it aborted in the .glb writer: now
        // the export streams, so the tree is written or refused, never aborts.
        let o = sylva_limited(&["generate", &name, "-o", "/dev/null"], 8_000_000);
        refused_or_done(&o, &format!("{name} under 8 GB"));
        // Under 2 GB the meshes cannot fit: refused before they are
        // allocated, with the figure, and nothing is left behind.
        let o = sylva_limited(&["generate", &name, "-o", glb.to_str().unwrap()], 4_000_000);
        assert!(
            refused_or_done(&o, &format!("{name} under 4 GB")),
            "{name}: expected a refusal under 4 GB, got success"
        );
        let err = text(&o).1;
        assert!(
            err.contains("vertices") && err.contains("address-space limit"),
            "{err}"
        );
        assert_eq!(
            entries(dir.path()),
            ["o.json", "o.lsys"],
            "nothing written, no temporary file"
        );
    }
}

#[test]
fn trees_that_fit_the_budget_are_built_under_the_limit_and_the_rest_refused() {
    // Under 1.5 GB of address space: the issue's tree at 11 iterations
    // (8.9 M vertices) fits the budget and is written (streaming, to
    // /dev/null); at 12 (26.6 M) it is refused before its meshes are
    // allocated. Neither aborts.
    let dir = tempfile::tempdir().unwrap();
    let lsys = dir.path().join("o.lsys");
    std::fs::write(&lsys, ITEM_1).unwrap();
    for (iterations, fits) in [("11", true), ("12", false)] {
        let o = sylva_limited(
            &[
                "generate",
                lsys.to_str().unwrap(),
                "-n",
                iterations,
                "-o",
                "/dev/null",
            ],
            1_500_000,
        );
        let refused = refused_or_done(&o, iterations);
        assert_eq!(refused, !fits, "{iterations} iterations: {}", text(&o).1);
    }
    // An explicit budget refuses with its own figure, at the stage that would exceed it.
    let o = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "9",
        "--max-memory",
        "2M",
        "-o",
        "/dev/null",
    ]);
    assert!(refused_or_done(&o, "--max-memory 2M"));
    let err = text(&o).1;
    assert!(
        err.contains("over the memory budget of 2.00 MiB (--max-memory)"),
        "{err}"
    );
    // 233 k symbols at 12 iterations, one byte each.
    let o = sylva(&["grammar", "small-tree", "-n", "12", "--max-memory", "128K"]);
    assert!(refused_or_done(&o, "grammar --max-memory 128K"));
    assert!(
        text(&o).1.contains("rewriting small-tree: iteration"),
        "{}",
        text(&o).1
    );
    let o = sylva(&["generate", "--help"]);
    let help = text(&o).0;
    assert!(
        help.contains("--max-memory") && help.contains("ulimit -v"),
        "{help}"
    );
}

#[test]
fn a_failed_command_leaves_no_output_item_3() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("p.glb");
    let png = dir.path().join("nope/p.png");
    let start = Instant::now();
    let o = sylva(&[
        "generate",
        "small-tree",
        "-n",
        "4",
        "-o",
        glb.to_str().unwrap(),
        "--png",
        png.to_str().unwrap(),
    ]);
    let err = text(&o).1;
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("nope does not exist"), "{err}");
    assert!(
        !err.contains("rewriting") && start.elapsed() < Duration::from_secs(20),
        "checked before any work: {err}"
    );
    assert_eq!(entries(dir.path()), Vec::<String>::new());
    // An .obj whose .mtl would be a folder: refused before any work too.
    std::fs::create_dir(dir.path().join("t.mtl")).unwrap();
    let obj = dir.path().join("t.obj");
    let o = sylva(&["generate", "tiny-tree", "-o", obj.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("t.mtl is a folder"), "{}", text(&o).1);
    assert_eq!(entries(dir.path()), ["t.mtl"]);
    // Writing into a folder, or a folder as the output.
    let o = sylva(&[
        "skeleton",
        "tiny-tree",
        "--json",
        dir.path().to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("is a folder"), "{}", text(&o).1);
}

#[test]
fn standard_output_is_written_directly_and_the_report_moves_to_stderr() {
    for path in ["-", "/dev/stdout", "/dev/fd/1"] {
        let o = sylva(&["skeleton", "tiny-tree", "--json", path]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{path}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out)
            .unwrap_or_else(|e| panic!("{path}: stdout is not the JSON ({e}): {out}"));
        assert!(!v["nodes"].as_array().unwrap().is_empty());
        assert!(
            err.contains("nodes:"),
            "{path}: the report goes to stderr: {err}"
        );
    }
    let o = sylva(&["generate", "tiny-tree", "-o", "-"]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_eq!(&o.stdout[..4], b"glTF");
    let len = u32::from_le_bytes(o.stdout[8..12].try_into().unwrap()) as usize;
    assert_eq!(len, o.stdout.len(), "the whole GLB and nothing else");
    let o = sylva(&[
        "generate",
        "tiny-tree",
        "-o",
        "-",
        "--model",
        "rough",
        "--png",
        "x.jpg",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(o.stdout.is_empty(), "nothing written before the error");
    // An .obj written directly would lose its .mtl: refused.
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.obj");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let o = sylva(&["generate", "tiny-tree", "-o", fifo.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).1.contains("needs a file path"), "{}", text(&o).1);
}

/// Runs `script` with `sh` as root in a private mount namespace with a
/// fresh tmpfs over /dev holding only the nodes it makes; `None` (and why)
/// where that cannot run.
fn in_private_dev(script: &str) -> Result<Output, String> {
    let setup = "set -e; mount -t tmpfs sylva-test /dev; \
                 mknod -m 666 /dev/null c 1 3; mknod -m 666 /dev/full c 1 7; \
                 mknod -m 666 /dev/zero c 1 5; mknod -m 666 /dev/urandom c 1 9; \
                 ln -s /proc/self/fd /dev/fd; ln -s /proc/self/fd/1 /dev/stdout; \
                 ln -s /proc/self/fd/2 /dev/stderr; set +e; ";
    let o = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "sh", "-c"])
        .arg(format!("{setup}{script}"))
        .env("SYLVA", SYLVA)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run unshare: {e}"))?;
    let err = String::from_utf8_lossy(&o.stderr);
    if !o.status.success()
        && (err.contains("unshare:") || err.contains("mount:") || err.contains("mknod:"))
    {
        return Err(format!(
            "a private /dev cannot be made here: {}",
            err.trim()
        ));
    }
    Ok(o)
}

/// The namespace's output, or the reason it cannot run: a failure under
/// `CI=true`, a printed skip elsewhere.
fn namespace_or_skip(script: &str) -> Option<Output> {
    match in_private_dev(script) {
        Ok(o) => Some(o),
        Err(why) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("the device-node tests must run in CI: {why} (run the tests as root with mount namespaces allowed)");
            }
            eprintln!("SKIPPED: the device-node tests of issue 12 item 2: {why}");
            None
        }
    }
}

#[test]
fn devices_are_written_directly_never_replaced_item_2() {
    let script = r#"
for cmd in "skeleton small-tree -n 5" "simulate tiny-tree --seconds 1"; do
  $SYLVA $cmd --json /dev/null >/dev/null 2>&1; echo "null exit $?"
  echo "null is $(stat -c %F /dev/null)"
  $SYLVA $cmd --json /dev/full >/dev/null 2>/tmp/sylva-full-err; echo "full exit $?"
  echo "full says $(tail -n 1 /tmp/sylva-full-err)"
  echo "full is $(stat -c %F /dev/full)"
  $SYLVA $cmd --json /dev/stdout 2>/dev/null | head -c 1; echo " <- first byte on stdout"
  echo "stdout is $(stat -c %F /dev/stdout)"
done
$SYLVA generate tiny-tree -o /dev/null >/dev/null 2>&1; echo "glb null exit $?"
$SYLVA generate tiny-tree -o /dev/full >/dev/null 2>&1; echo "glb full exit $?"
echo "null is $(stat -c %F /dev/null)"
ls -a /dev | tr '\n' ' '; echo
rm -f /tmp/sylva-full-err
"#;
    let Some(o) = namespace_or_skip(script) else {
        return;
    };
    let (out, err) = text(&o);
    let lines: Vec<&str> = out.lines().collect();
    let expect = |want: &str, n: usize| {
        let found = lines.iter().filter(|l| l.trim() == want).count();
        assert_eq!(found, n, "`{want}` {found} times, not {n}:\n{out}{err}");
    };
    expect("null exit 0", 2);
    expect("null is character special file", 3);
    expect("full exit 1", 2);
    expect("full is character special file", 2);
    expect("{ <- first byte on stdout", 2);
    expect("stdout is symbolic link", 2);
    expect("glb null exit 0", 1);
    expect("glb full exit 1", 1);
    assert_eq!(
        lines
            .iter()
            .filter(|l| l.starts_with("full says") && l.contains("No space left on device"))
            .count(),
        2,
        "{out}"
    );
    let listing = lines.last().unwrap();
    assert_eq!(
        listing.split_whitespace().collect::<Vec<_>>(),
        [".", "..", "fd", "full", "null", "stderr", "stdout", "urandom", "zero"],
        "nothing new in /dev: {out}"
    );
}

#[test]
fn a_later_output_that_fails_takes_the_earlier_ones_with_it() {
    // The .glb is complete when the preview goes to a full device: both or
    // neither, so the .glb is not left.
    let dir = tempfile::tempdir().unwrap();
    let script = format!(
        "cd {}; $SYLVA generate tiny-tree -o p.glb --png /dev/full --png-size 64x36 >/dev/null 2>err; \
         echo \"exit $?\"; tail -n 1 err; rm err; ls",
        dir.path().display()
    );
    let Some(o) = namespace_or_skip(&script) else {
        return;
    };
    let (out, err) = text(&o);
    if out.contains("no GPU adapter") || out.contains("rendering the preview") {
        eprintln!("SKIPPED: no adapter to render the preview: {out}");
        return;
    }
    assert!(out.starts_with("exit 1\n"), "{out}{err}");
    assert!(out.contains("No space left on device"), "{out}{err}");
    assert_eq!(entries(dir.path()), Vec::<String>::new(), "{out}");
}

#[test]
fn no_temporary_file_survives_a_signal_during_the_export() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("big.glb");
    for sig in [libc::SIGINT, libc::SIGTERM] {
        let mut child = Command::new(SYLVA)
            .args([
                "generate",
                "small-tree",
                "-n",
                "12",
                "-o",
                glb.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Wait until the export has a file open in the folder (an unnamed
        // O_TMPFILE shows as `#inode (deleted)`, a named one by its name).
        let fd_dir = PathBuf::from(format!("/proc/{}/fd", child.id()));
        let start = Instant::now();
        let mut writing = false;
        while start.elapsed() < Duration::from_secs(300) {
            if let Ok(Some(_)) = child.try_wait() {
                break;
            }
            writing = std::fs::read_dir(&fd_dir).is_ok_and(|fds| {
                fds.flatten()
                    .any(|e| std::fs::read_link(e.path()).is_ok_and(|t| t.starts_with(dir.path())))
            });
            if writing {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        assert!(writing, "the export was never seen writing");
        // SAFETY: a signal to our own child.
        unsafe { libc::kill(child.id() as i32, sig) };
        let status = child.wait().unwrap();
        assert!(
            status.signal() == Some(sig) || status.code() == Some(0),
            "{status:?}"
        );
        if status.signal() == Some(sig) {
            assert_eq!(entries(dir.path()), Vec::<String>::new(), "signal {sig}");
        } else {
            // It finished first: the whole file, and nothing else.
            assert_eq!(entries(dir.path()), ["big.glb"]);
            std::fs::remove_file(&glb).unwrap();
        }
    }
}

/// `sylva check` exits 2 on any error (1 is for meshes with defects).
#[test]
fn check_reads_devices_with_a_bound_item_5() {
    for dev in ["/dev/zero", "/dev/urandom"] {
        let start = Instant::now();
        // Under 512 MB of address space: reading gigabytes would fail.
        let o = sylva_limited(&["check", dev], 512_000);
        let err = text(&o).1;
        assert_eq!(o.status.code(), Some(2), "{dev}: {err}");
        assert!(err.contains("not a GLB file"), "{dev}: {err}");
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "{dev}: fails fast"
        );
    }
    let dir = tempfile::tempdir().unwrap();
    for (name, dev, want) in [
        ("zero.obj", "/dev/zero", "NUL: binary data, not OBJ text"),
        ("random.obj", "/dev/urandom", "not OBJ text"),
        ("zero.glb", "/dev/zero", "no `glTF` magic"),
    ] {
        let link = dir.path().join(name);
        std::os::unix::fs::symlink(dev, &link).unwrap();
        let o = sylva_limited(&["check", link.to_str().unwrap()], 512_000);
        let err = text(&o).1;
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
    }
    // A GLB header declaring more than the budget lets check hold.
    let fifo = dir.path().join("stream.glb");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut f = std::fs::OpenOptions::new().write(true).open(&fifo).unwrap();
            let mut head = b"glTF\x02\0\0\0".to_vec();
            head.extend_from_slice(&(3u32 << 30).to_le_bytes());
            let _ = f.write_all(&head);
            let zeros = vec![0u8; 1 << 20];
            while f.write_all(&zeros).is_ok() {}
        })
    };
    let o = sylva(&["check", fifo.to_str().unwrap(), "--max-memory", "64M"]);
    let err = text(&o).1;
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("its header declares 3221225472 bytes"),
        "{err}"
    );
    writer.join().unwrap();
}
