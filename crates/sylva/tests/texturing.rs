//! Textured exports through the pipeline: the grammar keys that ask for
//! them (three formats, errors at their line and column), the textures made
//! or read ([`Grown::textures`]), the GLB's materials and embedded images
//! (static and animated), and the OBJ's PNG files beside its MTL, written
//! all or none.

use serde_json::Value;
use sylva::export::{read_glb, read_glb_materials, TexturePngs};
use sylva::lsystem::{self, Look};
use sylva::mesh::{LeafKind, MeshOptions};
use sylva::pipeline::{BarkSource, LeafSource, TextureChoice};
use sylva::texture::{BarkStyle, Image, LeafForm};
use sylva::{Grown, SimParams, Tree, TreeMesh};

/// The JSON chunk of a GLB file.
fn json_of(glb: &[u8]) -> Value {
    let len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    serde_json::from_slice(&glb[20..20 + len]).unwrap()
}

/// A fresh folder for one test, removed when dropped.
struct TempDir(std::path::PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("sylva-texturing-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        TempDir(p)
    }
    fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn grown(preset: &str, iterations: u32) -> Grown {
    Tree::from_preset(preset)
        .unwrap()
        .iterations(iterations)
        .grow()
        .unwrap()
}

/// Small generated textures (fast), seeded.
fn small_choice() -> TextureChoice {
    TextureChoice::new()
        .with_bark(BarkSource::Style(BarkStyle::Plated))
        .with_leaves(LeafSource::Form(LeafForm::Needles))
        .with_size(64)
        .with_seed(3)
}

/// A carded mesh of `g` following the atlas grid of `grid`.
fn carded(g: &Grown, grid: Option<(u32, u32)>) -> TreeMesh {
    let mut opts = MeshOptions::default().with_leaves(LeafKind::Cards);
    if let Some((c, r)) = grid {
        opts.cards = opts.cards.with_atlas(c, r).with_crossed(true);
    }
    g.mesh(&opts).unwrap()
}

#[test]
fn the_look_keys_parse_in_every_format_and_bad_values_say_where() {
    let keys = "leaves: cards\nbark: smooth\nleaf: lobed\nleaves_density: 7\nleaves_cutoff: 0.25\nleaf_size: 3\n";
    let want = Look {
        leaves: Some(LeafKind::Cards),
        bark: Some(BarkStyle::Smooth),
        leaf: Some(LeafForm::Lobed),
        leaves_density: Some(7),
        leaves_cutoff: Some(0.25),
        leaf_size: Some(3.0),
    };
    let tp3 = format!("axiom: F\n{keys}");
    assert_eq!(lsystem::parse(&tp3, "t.lsys").unwrap().look, want);
    let abop = format!("turtle: abop\naxiom: F(1)\n{keys}");
    assert_eq!(lsystem::parse(&abop, "a.lsys").unwrap().look, want);
    let json = r#"{"str": "F", "leaves": "cards", "bark": "smooth", "leaf": "lobed",
        "leaves_density": 7, "leaves_cutoff": "0.25", "leaf_size": 3}"#;
    assert_eq!(
        lsystem::json::parse_json(json, "j.json", None)
            .unwrap()
            .look,
        want
    );
    // Without the keys, a grammar asks for nothing.
    assert_eq!(
        lsystem::parse("axiom: F\n", "t.lsys").unwrap().look,
        Look::default()
    );

    let e = lsystem::parse("axiom: F\nbark:  rough\n", "t.lsys").unwrap_err();
    assert_eq!((e.line, e.column), (2, 8), "{e}");
    assert!(
        e.to_string()
            .contains("`bark`: `rough` is not one of smooth, furrowed, plated"),
        "{e}"
    );
    let e = lsystem::parse("turtle: abop\naxiom: F(1)\nleaves: cones\n", "a.lsys").unwrap_err();
    assert_eq!((e.line, e.column), (3, 9), "{e}");
    assert!(
        e.to_string()
            .contains("`leaves`: `cones` is not one of cards, triangles, squares"),
        "{e}"
    );
    let e = lsystem::parse("axiom: F\nleaves_density: 2.5\n", "t.lsys").unwrap_err();
    assert_eq!((e.line, e.column), (2, 17), "{e}");
    assert!(
        e.to_string().contains("not a whole number in 0..=1000"),
        "{e}"
    );
    let e =
        lsystem::json::parse_json(r#"{"str": "F", "leaf_size": -1}"#, "j.json", None).unwrap_err();
    assert!(
        e.to_string()
            .contains("`leaf_size`: `-1` is not a number above 0"),
        "{e}"
    );
    let e = lsystem::parse("axiom: F\nleaf: ovate\nleaf: lobed\n", "t.lsys").unwrap_err();
    assert!(e.to_string().contains("given twice"), "{e}");
    let e = lsystem::json::parse_json(r#"{"str": "F", "leaf": 3}"#, "j.json", None).unwrap_err();
    assert!(e.to_string().contains("`leaf` is not a string"), "{e}");
    let e = lsystem::json::parse_json(r#"{"str": "F", "leaf": "pinnate"}"#, "j.json", None)
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("`leaf`: `pinnate` is not one of ovate, lobed, needles"),
        "{e}"
    );
}

#[test]
fn species_presets_ask_for_cards_and_textures_and_the_assignments_do_not() {
    let look = |name: &str| sylva::preset::get(name).unwrap().look;
    assert_eq!(
        look("norway-spruce"),
        Look {
            leaves: Some(LeafKind::Cards),
            bark: Some(BarkStyle::Plated),
            leaf: Some(LeafForm::Needles),
            leaves_density: Some(12),
            leaves_cutoff: Some(1.0),
            leaf_size: Some(10.0),
        }
    );
    assert_eq!(
        look("silver-birch"),
        Look {
            leaves: Some(LeafKind::Cards),
            bark: Some(BarkStyle::Smooth),
            leaf: Some(LeafForm::Ovate),
            leaves_density: Some(16),
            leaves_cutoff: Some(0.5),
            leaf_size: Some(4.5),
        }
    );
    for name in ["small-tree", "fan-tree", "tiny-tree"] {
        assert_eq!(look(name), Look::default(), "{name}");
        assert!(!look(name).wants_textures());
    }
}

#[test]
fn a_textured_glb_embeds_its_pngs_and_names_them_in_its_materials() {
    let g = grown("norway-spruce", 4);
    let tex = g.textures(&small_choice()).unwrap();
    assert_eq!(tex.atlas_grid, Some((2, 2)));
    let mesh = carded(&g, tex.atlas_grid);
    let glb = sylva::export::glb_bytes_with(&mesh, Some(&tex.pngs)).unwrap();
    let doc = json_of(&glb);
    assert_eq!(doc["images"].as_array().unwrap().len(), 3);
    for image in doc["images"].as_array().unwrap() {
        assert_eq!(image["mimeType"], "image/png");
        let view = &doc["bufferViews"][image["bufferView"].as_u64().unwrap() as usize];
        assert!(view.get("target").is_none(), "{view}");
    }
    // Bark tiles; the atlas holds its edges.
    let sampler_of = |t: &Value| {
        &doc["samplers"][doc["textures"][t.as_u64().unwrap() as usize]["sampler"]
            .as_u64()
            .unwrap() as usize]
    };
    let bark = &doc["materials"][0];
    assert_eq!(bark["name"], "bark");
    assert_eq!(bark["pbrMetallicRoughness"]["roughnessFactor"], 0.9);
    assert_eq!(bark["pbrMetallicRoughness"]["metallicFactor"], 0.0);
    let s = sampler_of(&bark["pbrMetallicRoughness"]["baseColorTexture"]["index"]);
    assert_eq!(
        (&s["wrapS"], &s["wrapT"], &s["minFilter"]),
        (&10497.into(), &10497.into(), &9987.into())
    );
    assert!(bark["normalTexture"]["index"].is_u64());
    let leaves = &doc["materials"][1];
    assert_eq!(leaves["alphaMode"], "MASK");
    assert_eq!(leaves["alphaCutoff"], 0.5);
    assert_eq!(leaves["doubleSided"], true);
    let s = sampler_of(&leaves["pbrMetallicRoughness"]["baseColorTexture"]["index"]);
    assert_eq!((&s["wrapS"], &s["wrapT"]), (&33071.into(), &33071.into()));
    // Textured primitives carry uvs, and tangents under a normal map.
    let attrs = |k: usize| &doc["meshes"][k]["primitives"][0]["attributes"];
    assert!(
        attrs(0)["TEXCOORD_0"].is_u64() && attrs(0)["TANGENT"].is_u64(),
        "{}",
        attrs(0)
    );
    assert!(
        attrs(1)["TEXCOORD_0"].is_u64() && attrs(1).get("TANGENT").is_none(),
        "{}",
        attrs(1)
    );
    // Read back: the images are the PNGs made, of the asked size.
    let mats = read_glb_materials(&glb).unwrap();
    let base = mats[0].base_color.as_ref().unwrap();
    assert_eq!((base.width, base.height), (64, 64));
    let bark_pngs = tex.pngs.bark.as_ref().unwrap();
    assert_eq!(base.bytes, bark_pngs.base_color.len());
    assert!(mats[0].normal.is_some() && mats[1].normal.is_none());
    assert_eq!(mats[1].alpha_mode, "MASK");
    let atlas = Image::from_png(tex.pngs.leaves.as_ref().unwrap(), "atlas").unwrap();
    assert_eq!((atlas.width, atlas.height), (64, 64));
    // The meshes read back as written.
    let back = read_glb(&glb).unwrap();
    assert_eq!(back[0].mesh.positions, mesh.bark.positions);
    assert_eq!(back[1].mesh.indices, mesh.leaves.indices);
}

#[test]
fn untextured_exports_have_no_images_and_no_tangents() {
    let g = grown("small-tree", 4);
    let mesh = g.mesh(&MeshOptions::default()).unwrap();
    let flat = sylva::export::glb_bytes(&mesh).unwrap();
    assert_eq!(
        sylva::export::glb_bytes_with(&mesh, None).unwrap(),
        flat,
        "no textures: the same bytes"
    );
    assert_eq!(
        sylva::export::glb_bytes_with(&mesh, Some(&TexturePngs::default())).unwrap(),
        flat,
        "an empty set of images: flat colours"
    );
    let doc = json_of(&flat);
    assert!(doc.get("images").is_none() && doc.get("textures").is_none());
    let attrs = &doc["meshes"][0]["primitives"][0]["attributes"];
    assert!(attrs.get("TANGENT").is_none(), "{attrs}");
    assert_eq!(
        doc["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"],
        1.0
    );
}

#[test]
fn the_animated_glb_carries_the_same_materials() {
    let g = grown("norway-spruce", 3);
    let tex = g.textures(&small_choice()).unwrap();
    let mesh = carded(&g, tex.atlas_grid);
    let opts = sylva::export::animated::AnimationOptions::new(0.5, 10.0);
    let (_, clip) = g.record(&SimParams::default(), &opts).unwrap();
    let dir = TempDir::new("anim");
    let path = dir.path().join("a.glb");
    let out = sylva::pipeline::check_output(&path).unwrap();
    let mut outputs = sylva::output::Outputs::new();
    g.write_animated_glb_to(
        &mut outputs,
        &out,
        &mesh,
        &clip,
        Some(&tex.pngs),
        &sylva::export::GlbOptions::default(),
    )
    .unwrap();
    outputs.commit().unwrap();
    let glb = std::fs::read(&path).unwrap();
    let animated = read_glb_materials(&glb).unwrap();
    let fixed = read_glb_materials(&sylva::export::glb_bytes_with(&mesh, Some(&tex.pngs)).unwrap())
        .unwrap();
    assert_eq!(animated, fixed);
    let doc = json_of(&glb);
    for (k, m) in doc["meshes"].as_array().unwrap().iter().enumerate() {
        let attrs = &m["primitives"][0]["attributes"];
        for key in ["TEXCOORD_0", "JOINTS_0", "WEIGHTS_0"] {
            assert!(attrs[key].is_u64(), "{key}: {attrs}");
        }
        assert_eq!(attrs["TANGENT"].is_u64(), k == 0, "bark only: {attrs}");
    }
}

#[test]
fn a_textured_obj_writes_its_pngs_beside_the_mtl_all_or_none() {
    let g = grown("norway-spruce", 3);
    let tex = g.textures(&small_choice()).unwrap();
    let mesh = carded(&g, tex.atlas_grid);
    let dir = TempDir::new("obj");
    let obj = dir.path().join("tree.obj");
    mesh.write_obj_with(&obj, Some(&tex.pngs)).unwrap();
    let paths = TreeMesh::obj_texture_paths(&obj);
    let bark = tex.pngs.bark.as_ref().unwrap();
    assert_eq!(std::fs::read(&paths.bark).unwrap(), bark.base_color);
    assert_eq!(
        std::fs::read(&paths.bark_normal).unwrap(),
        *bark.normal.as_ref().unwrap()
    );
    assert_eq!(
        std::fs::read(&paths.leaves).unwrap(),
        *tex.pngs.leaves.as_ref().unwrap()
    );
    let mtl = std::fs::read_to_string(dir.path().join("tree.mtl")).unwrap();
    for line in [
        "map_Kd tree_bark.png\n",
        "norm tree_bark_normal.png\n",
        "map_Kd tree_leaves.png\n",
        "map_d tree_leaves.png\n",
        "Kd 1.000000 1.000000 1.000000\n",
    ] {
        assert!(mtl.contains(line), "{line}: {mtl}");
    }
    // OBJ's vt run bottom-up: v flipped from the mesh's top-down uvs.
    let text = std::fs::read_to_string(&obj).unwrap();
    let first_vt = text.lines().find(|l| l.starts_with("vt ")).unwrap();
    let uv = mesh.bark.uvs[0];
    assert_eq!(first_vt, format!("vt {} {}", uv.x, 1.0 - uv.y));

    // A leaf atlas that cannot be written (a folder in its place): no file at all.
    let dir = TempDir::new("objfail");
    let obj = dir.path().join("tree.obj");
    std::fs::create_dir(TreeMesh::obj_texture_paths(&obj).leaves).unwrap();
    let e = mesh.write_obj_with(&obj, Some(&tex.pngs)).unwrap_err();
    assert!(format!("{e:#}").contains("tree_leaves.png"), "{e:#}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["tree_leaves.png"], "only the folder that was there");
}

#[test]
fn the_users_pngs_are_embedded_as_they_are_and_checked() {
    let dir = TempDir::new("user");
    let g = grown("small-tree", 3);
    // A leaf atlas: transparent around an opaque centre.
    let mut atlas = Image {
        width: 32,
        height: 32,
        pixels: vec![[0, 0, 0, 0]; 32 * 32],
    };
    for y in 8..24 {
        for x in 8..24 {
            atlas.pixels[y * 32 + x] = [40, 120, 30, 255];
        }
    }
    let leaf = dir.path().join("leaf.png");
    std::fs::write(&leaf, atlas.to_png()).unwrap();
    let bark_img = Image {
        width: 16,
        height: 16,
        pixels: vec![[90, 60, 30, 255]; 256],
    };
    let bark = dir.path().join("bark.png");
    std::fs::write(&bark, bark_img.to_png()).unwrap();
    let choice = TextureChoice::new()
        .with_bark(BarkSource::File(bark.clone()))
        .with_leaves(LeafSource::File {
            path: leaf.clone(),
            cols: 2,
            rows: 1,
        });
    let tex = g.textures(&choice).unwrap();
    assert_eq!(tex.atlas_grid, Some((2, 1)));
    assert_eq!(
        tex.pngs.leaves.as_deref(),
        Some(&std::fs::read(&leaf).unwrap()[..])
    );
    let b = tex.pngs.bark.as_ref().unwrap();
    assert_eq!(b.base_color, std::fs::read(&bark).unwrap());
    assert!(b.normal.is_none(), "the user's bark has no normal map");

    // An opaque leaf atlas cuts nothing out; bytes that are not a PNG; a missing file.
    let opaque = dir.path().join("opaque.png");
    std::fs::write(&opaque, bark_img.to_png()).unwrap();
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"not a png at all").unwrap();
    for (choice, want) in [
        (
            TextureChoice::new().with_leaves(LeafSource::File {
                path: opaque.clone(),
                cols: 1,
                rows: 1,
            }),
            "every texel is opaque",
        ),
        (
            TextureChoice::new().with_bark(BarkSource::File(junk.clone())),
            "junk.png",
        ),
        (
            TextureChoice::new().with_bark(BarkSource::File(dir.path().join("none.png"))),
            "none.png",
        ),
        (small_choice().with_size(100), "power of two"),
    ] {
        let e = chain(&g.textures(&choice).unwrap_err());
        assert!(e.contains(want), "{want}: {e}");
    }
}

/// An error with its sources, one after another.
fn chain(e: &sylva::Error) -> String {
    let mut s = e.to_string();
    let mut cur: &dyn std::error::Error = e;
    while let Some(next) = cur.source() {
        s.push_str(": ");
        s.push_str(&next.to_string());
        cur = next;
    }
    s
}

#[test]
fn textures_keep_to_the_memory_budget() {
    let g = Tree::from_preset("small-tree")
        .unwrap()
        .iterations(3)
        .max_memory(4 << 20)
        .grow()
        .unwrap();
    let e = g.textures(&small_choice().with_size(1024)).unwrap_err();
    assert!(
        matches!(
            e,
            sylva::Error::Budget {
                stage: "texturing",
                ..
            }
        ),
        "{e}"
    );
}
