//! The command line's conventions, run as a user would: closed sets of
//! values listed by `--help` and refused as usage errors (exit 2), the exit
//! statuses of `sylva check` (1: defects, 2: any error), shell completions,
//! manual pages, and a closed output pipe that ends a command quietly.

use std::io::Read;
use std::process::{Command, Stdio};
mod common;
use common::{sylva, text};

/// Runs `sylva` and checks its exit status and that its stderr holds every needle.
fn exits(args: &[&str], code: i32, needles: &[&str]) {
    let o = sylva(args);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {out}{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{args:?}: {err}");
}

#[test]
fn help_lists_the_closed_sets_of_values() {
    for (args, values) in [
        (
            &["generate", "-h"][..],
            &["[possible values: hermite, rough]"][..],
        ),
        (
            &["render", "-h"],
            &[
                "[possible values: skeleton, simplification, segments, rough, hermite]",
                "[possible values: a1, a2, b1, b2, c1, c2, d1, d2, e1]",
            ],
        ),
        (&["presets", "-h"], &["small-tree", "willow", "weed"]),
        (
            &["completions", "-h"],
            &["bash", "zsh", "fish", "powershell"],
        ),
    ] {
        let o = sylva(args);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{args:?}: {err}");
        for v in values {
            assert!(out.contains(v), "{args:?}: `{v}` not in:\n{out}");
        }
    }
    // The long help describes each value.
    let o = sylva(&["render", "--help"]);
    let out = text(&o).0;
    // (clap aligns the descriptions: compare without the padding)
    let has = |name: &str, text: &str| {
        out.lines()
            .any(|l| l.trim_start().starts_with(&format!("- {name}:")) && l.contains(text))
    };
    assert!(has("segments", "Hermite sections"), "{out}");
    assert!(has("c2", "hermite"), "{out}");
}

#[test]
fn bad_values_and_flags_are_usage_errors() {
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("t.glb");
    let png = dir.path().join("t.png");
    let (glb, png) = (glb.to_str().unwrap(), png.to_str().unwrap());
    let g = |extra: &[&str]| {
        let mut a = vec!["generate", "small-tree", "-n", "2", "-o", glb];
        a.extend(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    for (args, needles) in [
        (
            g(&["--model", "smooth"]),
            &[
                "invalid value 'smooth' for '--model <MODEL>'",
                "[possible values: hermite, rough]",
            ][..],
        ),
        (
            g(&["--png-size", "0x10"]),
            &["'--png-size <WxH>'", "the width must be 1..=16384"],
        ),
        (g(&["--png-size", "big"]), &["expected WIDTHxHEIGHT"]),
        (
            g(&["--no-such-flag"]),
            &["unexpected argument '--no-such-flag'"],
        ),
    ] {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        exits(&refs, 2, needles);
    }
    exits(
        &["render", "--scene", "e2", "-o", png],
        2,
        &["invalid value 'e2' for '--scene <SCENE>'"],
    );
    exits(
        &["render", "small-tree", "--size", "10", "-o", png],
        2,
        &["'--size <WxH>'"],
    );
    exits(
        &["render", "small-tree", "--model", "wire", "-o", png],
        2,
        &["simplification"],
    );
    exits(
        &["render", "--scene", "c2", "--iterations", "3", "-o", png],
        2,
        &[
            "cannot be used with",
            "'--scene <SCENE>'",
            "'--iterations <ITERATIONS>'",
        ],
    );
    exits(
        &[
            "render",
            "--scene",
            "c2",
            "--leaves-density",
            "3",
            "-o",
            png,
        ],
        2,
        &["cannot be used with", "--leaves-density <N>"],
    );
    exits(
        &["presets", "--show", "oak"],
        2,
        &["invalid value 'oak'", "small-tree"],
    );
    exits(&["completions", "tcsh"], 2, &["invalid value 'tcsh'"]);
    // Errors found while running keep exit status 1.
    exits(&["grammar", "no-such-tree"], 1, &["neither a preset"]);
    exits(
        &[
            "generate",
            "small-tree",
            "--radial-divisions",
            "2",
            "-o",
            glb,
        ],
        1,
        &["--radial-divisions = 2"],
    );
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn check_exits_1_for_defects_and_2_for_any_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    // Clean: 0.
    let glb = path("tree.glb");
    assert!(sylva(&["generate", "small-tree", "-n", "3", "-o", &glb])
        .status
        .success());
    exits(&["check", &glb], 0, &[]);
    // Read, with defects: 1 (text and JSON reports alike).
    std::fs::write(
        path("open.obj"),
        "o bark\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    exits(
        &["check", &path("open.obj")],
        1,
        &["1 of 1 mesh(es) failed the checks"],
    );
    let o = sylva(&["check", "--json", &path("open.obj")]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v[0]["ok"], false);
    // Cannot read or parse: 2.
    exits(&["check", &path("none.glb")], 2, &["cannot read"]);
    std::fs::write(path("x.txt"), "hello").unwrap();
    exits(&["check", &path("x.txt")], 2, &["use .glb, .obj or .stl"]);
    std::fs::write(path("bad.glb"), b"glTF\x02\0\0\0\x10\0\0\0garbage!").unwrap();
    exits(&["check", &path("bad.glb")], 2, &["invalid GLB"]);
    std::fs::write(path("empty.obj"), "# nothing\n").unwrap();
    exits(&["check", &path("empty.obj")], 2, &["no triangle mesh"]);
    // Usage: 2, as everywhere.
    exits(&["check"], 2, &["required"]);
}

#[test]
fn completions_are_scripts_for_each_shell() {
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let o = sylva(&["completions", shell]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{shell}: {err}");
        for word in ["sylva", "generate", "render", "radial-divisions"] {
            assert!(out.contains(word), "{shell}: no `{word}`");
        }
    }
    // The bash script is valid bash and completes the subcommands.
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("sylva.bash");
    std::fs::write(&script, sylva(&["completions", "bash"]).stdout).unwrap();
    let line = format!(
        "source {}; COMP_WORDS=(sylva gen); COMP_CWORD=1; _sylva sylva gen sylva; echo \"${{COMPREPLY[@]}}\"",
        script.display()
    );
    let o = Command::new("bash").args(["-c", &line]).output().unwrap();
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert_eq!(out.trim(), "generate", "{err}");
}

#[test]
fn man_pages_print_or_fill_a_folder() {
    let o = sylva(&["man"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains(".TH sylva 1"), "{out}");
    for word in ["generate", "render", "completions", "L\\-system"] {
        assert!(out.contains(word), "`{word}` not in the page");
    }
    let dir = tempfile::tempdir().unwrap();
    let o = sylva(&["man", "--out", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o).1);
    let mut pages: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    pages.sort();
    let want = [
        "check",
        "completions",
        "generate",
        "grammar",
        "man",
        "presets",
        "render",
        "simulate",
        "skeleton",
        "view",
    ];
    let mut expected: Vec<String> = want.iter().map(|c| format!("sylva-{c}.1")).collect();
    expected.push("sylva.1".into());
    expected.sort();
    assert_eq!(pages, expected);
    let page = std::fs::read_to_string(dir.path().join("sylva-generate.1")).unwrap();
    assert!(
        page.contains(".TH sylva-generate 1") && page.contains("radial\\-divisions"),
        "{page}"
    );
    // A folder that is not there: an error, nothing written.
    let missing = dir.path().join("no/such");
    exits(
        &["man", "--out", missing.to_str().unwrap()],
        1,
        &["not a folder"],
    );
}

#[test]
fn a_closed_pipe_ends_quietly() {
    // `sylva grammar small-tree -n 20 --print | head -c 10`: 60 M symbols
    // for a reader that leaves after 10 bytes.
    let mut child = Command::new(env!("CARGO_BIN_EXE_sylva"))
        .args(["grammar", "small-tree", "-n", "20", "--print"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut head = [0u8; 10];
    child.stdout.take().unwrap().read_exact(&mut head).unwrap();
    assert_eq!(
        head, [b'\\'; 10],
        "B -> \\B: 20 iterations put 20 backslashes before each B"
    );
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let status = child.wait().unwrap();
    assert_eq!(err, "", "no message");
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        assert!(
            status.success() || status.signal() == Some(libc::SIGPIPE),
            "{status:?}"
        );
    }
    #[cfg(not(unix))]
    assert!(status.success(), "{status:?}");
}
