//! 3D printing: `sylva generate -o tree.stl` on every preset gives a binary
//! STL that `sylva check` calls a closed 2-manifold, scaled to `--height`;
//! with `SYLVA_TEST_PYTHON` set (scripts/test.sh sets it to its venv), the
//! files also pass manifold3d and trimesh (tests/py/check_stl.py).

mod common;
use common::{sylva, text};

#[test]
fn every_preset_prints_as_a_valid_solid() {
    let dir = std::env::temp_dir().join(format!("sylva-stl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for name in sylva::preset::names() {
        let path = dir.join(format!("{name}.stl"));
        let p = path.to_str().unwrap();
        let o = sylva(&[
            "generate",
            name,
            "--iterations",
            "3",
            "--height",
            "80",
            "--min-radius",
            "0.8",
            "-o",
            p,
        ]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{name}: {err}");
        assert!(
            out.contains("welded junctions") && out.contains("print:"),
            "{out}"
        );
        // The print is 80 mm tall.
        let m = &sylva::export::read_stl(&std::fs::read(&path).unwrap()).unwrap()[0].mesh;
        let (lo, hi) = m.bounds();
        assert!(
            ((hi.y - lo.y) - 80.0).abs() < 0.01,
            "{name}: {}",
            hi.y - lo.y
        );
        let o = sylva(&["check", p]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{name}: {out} {err}");
        assert!(
            out.contains("a closed, consistently oriented 2-manifold"),
            "{name}: {out}"
        );
        files.push(path);
    }
    if let Ok(py) = std::env::var("SYLVA_TEST_PYTHON") {
        let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/py/check_stl.py");
        let o = std::process::Command::new(py)
            .arg(script)
            .args(&files)
            .output()
            .unwrap();
        let (out, err) = text(&o);
        assert!(o.status.success(), "{out}\n{err}");
        assert_eq!(
            out.matches("valid manifold, watertight").count(),
            files.len(),
            "{out}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn print_flags_are_checked() {
    let dir = std::env::temp_dir();
    let stl = dir.join(format!("sylva-flags-{}.stl", std::process::id()));
    let glb = stl.with_extension("glb");
    let (s, g) = (stl.to_str().unwrap(), glb.to_str().unwrap());
    for (args, want) in [
        (vec!["--height", "50", "-o", g], "--height: only for .stl"),
        (
            vec!["--min-radius", "1", "-o", g],
            "--min-radius: only for .stl",
        ),
        (vec!["--height=-3", "-o", s], "--height -3"),
        (vec!["--height", "nan", "-o", s], "--height NaN"),
        (vec!["--min-radius", "0", "-o", s], "--min-radius 0"),
        (vec!["--junctions", "shared", "-o", s], "--junctions shared"),
        (vec!["--model", "rough", "-o", s], "--model rough"),
        (vec!["--junctions", "glued", "-o", g], "glued"),
    ] {
        let mut a = vec!["generate", "tiny-tree", "--iterations", "2"];
        a.extend(args);
        let o = sylva(&a);
        let (_, err) = text(&o);
        assert!(!o.status.success() && err.contains(want), "{a:?}: {err}");
        assert!(!stl.exists() && !glb.exists());
    }
}
