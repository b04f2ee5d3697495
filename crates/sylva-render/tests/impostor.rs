//! The impostor's atlas, drawn on the adapter: the unlit and normal outputs
//! on their transparent background, each face's cell covered where the
//! tree is and clear around it, and a straight trunk seen from the front
//! whose normals, in the face's frame, run from left to right across it
//! and face the viewer; the colour is the bark's own (unlit). Drawn lit,
//! the cards (which have tangents) read that normal map; cards without
//! tangents (leaf cards) do not.

use glam::Vec3;
use sylva::mesh::{self, lod, MeshOptions, Model};
use sylva::scene::{Color, Materials};
use sylva::Skeleton;
use sylva_render::impostor::{bake, Dressed};
use sylva_render::Gpu;

const CELL: u32 = 64;

#[test]
fn a_trunks_impostor_is_its_flat_colour_and_its_normals_in_each_cell() {
    let gpu = Gpu::new().expect("a wgpu adapter (install mesa-vulkan-drivers for llvmpipe)");
    let mut sk = Skeleton::default();
    sk.push(None, Vec3::ZERO, Vec3::new(0.0, 4.0, 0.0), 0.5, 0.5);
    let opts = MeshOptions::new()
        .with_model(Model::Hermite)
        .with_radial_divisions(16)
        .with_leaves_density(0);
    let tree = mesh::build(&sk, 0.1, &opts).unwrap();
    let imp = lod::impostor(&tree, Vec3::ZERO);
    let bark = Color::hex(0x806040);
    let materials = Materials {
        bark,
        ..Materials::default()
    };
    let dressed = Dressed {
        mesh: &tree,
        bark: None,
        leaves: None,
        materials,
    };
    let maps = bake(&gpu, &dressed, &imp, CELL).unwrap();
    assert_eq!((maps.color.width, maps.color.height), (4 * CELL, 2 * CELL));
    assert_eq!(
        (maps.normal.width, maps.normal.height),
        (4 * CELL, 2 * CELL)
    );
    for v in &imp.views {
        let (x0, y0) = (v.cell.0 * CELL, v.cell.1 * CELL);
        let covered = (0..CELL * CELL)
            .filter(|i| maps.color.get(x0 + i % CELL, y0 + i / CELL)[3] == 255)
            .count();
        assert!(covered > 0, "cell {:?} is empty", v.cell);
        // The margin keeps the cell's border clear.
        for i in 0..CELL {
            for (x, y) in [(i, 0), (i, CELL - 1), (0, i), (CELL - 1, i)] {
                assert_eq!(
                    maps.color.get(x0 + x, y0 + y)[3],
                    0,
                    "border of {:?}",
                    v.cell
                );
            }
        }
    }
    // The front face (cell 0): the trunk fills the middle columns.
    let mid = CELL / 2;
    let row: Vec<u32> = (0..CELL)
        .filter(|&x| maps.color.get(x, mid)[3] == 255)
        .collect();
    let (left, right) = (row[0], *row.last().unwrap());
    assert!(right - left > CELL / 4, "{row:?}");
    // Unlit: the bark's own colour, whatever the light would have done.
    let c = maps.color.get((left + right) / 2, mid);
    let want: [i32; 3] = [0x80, 0x60, 0x40];
    for k in 0..3 {
        assert!((c[k] as i32 - want[k]).abs() <= 2, "{c:?} vs {want:?}");
    }
    // Normals in the face's frame: x from negative to positive across the
    // trunk, y about 0 (a vertical cylinder), z toward the viewer.
    let n = |x: u32| maps.normal.get(x, mid).map(|b| b as f32 / 127.5 - 1.0);
    let (l, m, r) = (n(left + 1), n((left + right) / 2), n(right - 1));
    assert!(l[0] < -0.3 && r[0] > 0.3, "{l:?} {r:?}");
    assert!(m[0].abs() < 0.2 && m[2] > 0.9, "{m:?}");
    for p in [l, m, r] {
        assert!(p[1].abs() < 0.1 && p[2] > 0.0, "{p:?}");
    }
}

/// The impostor's cards drawn lit, with their normal map or a flat one.
fn drawn_cards(gpu: &Gpu, with_normals: bool, tangents: bool) -> image::RgbaImage {
    use sylva::scene::{Camera, SceneContent, World};
    use sylva::texture::{BarkMaps, Image, LeafAtlas, Textures};
    use sylva_render::{Frame, Offscreen, SceneGpu};
    let mut sk = Skeleton::default();
    sk.push(None, Vec3::ZERO, Vec3::new(0.0, 4.0, 0.0), 0.5, 0.5);
    let opts = MeshOptions::new()
        .with_radial_divisions(16)
        .with_leaves_density(0);
    let tree = mesh::build(&sk, 0.1, &opts).unwrap();
    let mut imp = lod::impostor(&tree, Vec3::ZERO);
    let maps = bake(
        gpu,
        &Dressed {
            mesh: &tree,
            bark: None,
            leaves: None,
            materials: Materials::default(),
        },
        &imp,
        CELL,
    )
    .unwrap();
    if !tangents {
        imp.mesh.tangents.clear();
    }
    let content = SceneContent {
        mesh: Some(mesh::TreeMesh {
            bark: Default::default(),
            leaves: imp.mesh.clone(),
        }),
        textures: Some(Textures {
            bark: BarkMaps {
                base_color: Image::new(4, 4, [255; 4]),
                normal: Image::new(4, 4, [128, 128, 255, 255]),
            },
            leaves: LeafAtlas {
                image: maps.color,
                cols: 1,
                rows: 1,
            },
        }),
        leaf_normals: with_normals.then_some(maps.normal),
        ..SceneContent::default()
    };
    let mut off = Offscreen::new(gpu, 96, 96).unwrap();
    let drawn = SceneGpu::new(&off.renderer, &gpu.device, &gpu.queue, &content, 1).unwrap();
    let world = World::assignment();
    let trees: Vec<_> = drawn.tree.iter().collect();
    let frame = Frame {
        camera: Camera::looking(Vec3::new(0.0, 2.0, 6.0), Vec3::new(0.0, 2.0, 0.0)),
        world: &world,
        materials: &Materials::default(),
        trees: &trees,
        lines: &[],
        points: &[],
    };
    off.render(gpu, &frame).unwrap()
}

#[test]
fn cards_with_tangents_are_lit_through_their_normal_map_and_others_are_not() {
    let gpu = Gpu::new().expect("a wgpu adapter (install mesa-vulkan-drivers for llvmpipe)");
    let differ = |a: &image::RgbaImage, b: &image::RgbaImage| {
        a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count()
    };
    // The trunk's normals make its sides shade apart on the impostor.
    let mapped = drawn_cards(&gpu, true, true);
    let flat = drawn_cards(&gpu, false, true);
    assert!(
        differ(&mapped, &flat) > 50,
        "the normal map changes the shading"
    );
    // Without tangents (leaf cards) the map is not read.
    let a = drawn_cards(&gpu, true, false);
    let b = drawn_cards(&gpu, false, false);
    assert_eq!(differ(&a, &b), 0);
}
