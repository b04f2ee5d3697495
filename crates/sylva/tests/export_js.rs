//! The exports checked by other implementations, under Node: the Khronos
//! glTF-Validator (no error, no warning) and three.js's GLTFLoader (the tree
//! loads, both meshes are there, it stands up along +Y). Needs Node and the
//! packages of tests/js: `npm ci --prefix tests/js`.

use std::path::{Path, PathBuf};
use std::process::Command;
use sylva::export::glb_bytes;
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::mesh::{self, MeshOptions, Model};
use sylva::turtle::{interpret, TurtleParams};

fn js_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/js");
    assert!(
        dir.join("node_modules/gltf-validator").is_dir() && dir.join("node_modules/three").is_dir(),
        "tests/js/node_modules is missing: run `npm ci --prefix tests/js` (needs Node.js and npm)"
    );
    dir
}

fn node(script: &str, args: &[PathBuf]) -> (bool, String) {
    let dir = js_dir();
    let out = Command::new("node")
        .arg(dir.join(script))
        .args(args)
        .current_dir(&dir)
        .output()
        .unwrap_or_else(|e| {
            panic!("cannot run `node` ({e}): install Node.js, then `npm ci --prefix tests/js`")
        });
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}

fn out_dir() -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("export_js");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_preset_and_model_passes_the_khronos_validator() {
    let dir = out_dir();
    let mut files = Vec::new();
    for name in sylva::preset::names() {
        let g = sylva::preset::get(name).unwrap();
        let sk = sylva::Tree::from_preset(name)
            .unwrap()
            .iterations(g.iterations.min(5))
            .stochastic(true)
            .seed(1)
            .grow()
            .unwrap()
            .raw;
        for model in [Model::Rough, Model::Hermite] {
            let t =
                mesh::build(&sk, g.alpha as f32, &MeshOptions::new().with_model(model)).unwrap();
            let path = dir.join(format!("{name}-{}.glb", model.name()));
            std::fs::write(&path, glb_bytes(&t).unwrap()).unwrap();
            files.push(path);
        }
    }
    let (ok, text) = node("validate.mjs", &files);
    println!("{text}");
    assert!(ok, "the validator found errors or warnings:\n{text}");
    let reports: Vec<serde_json::Value> = text
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(reports.len(), files.len());
    for r in &reports {
        assert_eq!(
            (r["errors"].as_u64(), r["warnings"].as_u64()),
            (Some(0), Some(0)),
            "{r}"
        );
    }
}

#[test]
fn three_js_loads_the_tree_standing_up() {
    let g = sylva::preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(6, Mode::Deterministic)).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
    let t = mesh::build(&sk, g.alpha as f32, &MeshOptions::default()).unwrap();
    let path = out_dir().join("small-tree-three.glb");
    std::fs::write(&path, glb_bytes(&t).unwrap()).unwrap();
    let (ok, text) = node("bounds.mjs", &[path]);
    assert!(ok, "three.js could not load the file:\n{text}");
    let line = text
        .lines()
        .find(|l| l.starts_with('{'))
        .expect("a JSON line");
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    let meshes = v["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), 2, "{v}");
    assert_eq!(meshes[0]["name"], "bark");
    assert_eq!(
        meshes[0]["vertices"].as_u64().unwrap() as usize,
        t.bark.vertex_count()
    );
    assert_eq!(
        meshes[0]["triangles"].as_u64().unwrap() as usize,
        t.bark.triangle_count()
    );
    assert_eq!(
        meshes[0]["color"], "8b5a2b",
        "sRGB bark colour survives the linear round trip"
    );
    assert_eq!(meshes[1]["name"], "leaves");
    assert_eq!(meshes[1]["doubleSided"], true);
    assert_eq!(meshes[1]["color"], "3a5f0b");
    let f = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (lo, hi) = (f("min"), f("max"));
    let height = hi[1] - lo[1];
    let width = (hi[0] - lo[0]).max(hi[2] - lo[2]);
    assert!(lo[1] > -0.05 * height, "grows below the ground: {v}");
    assert!(height > width, "not standing up along +Y: {v}");
    assert!(height > 1.0, "{v}");
}
