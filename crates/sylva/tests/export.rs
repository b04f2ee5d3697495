//! Exports read back: GLB and OBJ give the meshes that were written, and the
//! checks of a file agree with the checks of the mesh.

use sylva::export::{glb_bytes, read_glb, read_obj, write_mtl, write_obj};
use sylva::lsystem::{derive, Mode, RewriteOptions};
use sylva::mesh::{self, check::check, MeshOptions, Model, TreeMesh};
use sylva::turtle::{interpret, TurtleParams};

fn tree(model: Model) -> TreeMesh {
    let g = sylva::preset::get("small-tree").unwrap();
    let d = derive(&g, &RewriteOptions::new(5, Mode::Stochastic { seed: 4 })).unwrap();
    let sk = interpret(&d.symbols, &TurtleParams::of(&g)).unwrap();
    mesh::build(&sk, g.alpha as f32, &MeshOptions::new().with_model(model)).unwrap()
}

#[test]
fn glb_reads_back_as_written() {
    for model in [Model::Rough, Model::Hermite] {
        let t = tree(model);
        let bytes = glb_bytes(&t).unwrap();
        assert_eq!(bytes.len() % 4, 0);
        let back = read_glb(&bytes).unwrap();
        let names: Vec<_> = back.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["bark", "leaves"]);
        for (m, orig) in back.iter().zip([&t.bark, &t.leaves]) {
            assert_eq!(m.mesh.positions, orig.positions);
            assert_eq!(m.mesh.normals, orig.normals);
            assert_eq!(m.mesh.indices, orig.indices);
            let (a, b) = (check(&m.mesh), check(orig));
            assert_eq!(a, b);
        }
    }
}

#[test]
fn obj_reads_back_as_written() {
    let t = tree(Model::Hermite);
    let mut obj = Vec::new();
    write_obj(&t, "tree.mtl", &mut obj).unwrap();
    let text = String::from_utf8(obj).unwrap();
    assert!(text.contains("mtllib tree.mtl\n"));
    let back = read_obj(&text).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back[0].name, "bark");
    assert_eq!(back[1].name, "leaves");
    for (m, orig) in back.iter().zip([&t.bark, &t.leaves]) {
        assert_eq!(
            m.mesh.positions, orig.positions,
            "shortest floats round-trip"
        );
        assert_eq!(m.mesh.normals, orig.normals);
        assert_eq!(m.mesh.indices, orig.indices);
    }
    let mut mtl = Vec::new();
    write_mtl(&mut mtl).unwrap();
    let mtl = String::from_utf8(mtl).unwrap();
    assert!(mtl.contains("newmtl bark\n") && mtl.contains("newmtl leaves\n"));
    assert!(mtl.contains("Kd 0.545098 0.352941 0.168627"), "{mtl}");
}

#[test]
fn malformed_files_are_errors_not_panics() {
    let good = glb_bytes(&tree(Model::Rough)).unwrap();
    assert!(read_glb(b"not a glb at all").is_err());
    for cut in [12, 20, 100, good.len() / 2, good.len() - 1] {
        assert!(read_glb(&good[..cut]).is_err(), "cut at {cut}");
    }
    // Corrupt single bytes: an error or a mesh, never a panic.
    for k in (0..good.len()).step_by(good.len() / 300 + 1) {
        let mut b = good.clone();
        b[k] ^= 0x5A;
        let _ = read_glb(&b);
    }
    for (text, want) in [
        ("v 1 2\n", "line 1"),
        ("v 0 0 0\nf 1 2 3\n", "out of range"),
        ("v 0 0 0\nv 1 0 0\nf 1 2\n", "3 corners"),
        ("v a b c\n", "not a number"),
    ] {
        let e = read_obj(text).unwrap_err().to_string();
        assert!(e.contains(want), "{text:?}: {e}");
    }
    // Quads are fanned, negative indices resolve.
    let q = read_obj("o q\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n").unwrap();
    assert_eq!(q[0].mesh.indices, [0, 1, 2, 0, 2, 3]);
}
