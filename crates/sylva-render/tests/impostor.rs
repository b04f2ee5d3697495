//! The impostor's atlas, drawn on the adapter: the unlit and normal outputs
//! on their transparent background, each face's cell covered where the
//! tree is and clear around it, and a straight trunk seen from the front
//! whose normals, in the face's frame, run from left to right across it
//! and face the viewer; the colour is the bark's own (unlit).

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
