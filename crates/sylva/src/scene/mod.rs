//! The scenes: what a renderer draws and how it looks. The renderer's
//! vocabulary (camera, lights, world, materials: [`look`]), renderer-neutral
//! drawables ([`drawables`]), the assignment's eight scenes and Sylva's
//! textured `e1` as data ([`table`]), and a scene grown on top of the
//! pipeline ([`grow`], which also makes a scene's textures). No GPU code:
//! `sylva-render` draws these, and the CLI and the viewer compose them.

pub mod drawables;
pub mod grow;
pub mod look;
pub mod table;

pub use drawables::{
    end_points, segments_drawables, simplification_drawables, skeleton_lines, skeleton_segments,
    LineBatch, PointBatch, SceneContent,
};
pub use grow::{Animated, GrownTree};
pub use look::{
    face_on_azimuth, Camera, Color, DirectionalLight, Ground, HemisphereLight, Materials,
    ShadowMap, World,
};
pub use table::{SceneId, SceneSpec, UnknownScene, View};

/// The simplification threshold (radians) the scenes use.
pub const SIMPLIFY_THRESHOLD: f32 = crate::pipeline::DEFAULT_SIMPLIFY_THRESHOLD;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::SimParams;
    use crate::Skeleton;
    use glam::Vec3;

    #[test]
    fn names_round_trip_and_unknown_is_an_error() {
        for id in SceneId::ALL {
            assert_eq!(SceneId::parse(id.name()), Ok(id));
            assert_eq!(SceneId::parse(&id.name().to_uppercase()), Ok(id));
            assert_eq!(id.spec().id, id);
        }
        assert!(SceneId::parse("e2").is_err());
        assert_eq!(
            SceneId::ASSIGNMENT.to_vec(),
            SceneId::ALL
                .into_iter()
                .filter(|id| id.is_assignment())
                .collect::<Vec<_>>()
        );
        assert!(SceneId::ASSIGNMENT
            .iter()
            .all(|id| id.spec().textures.is_none()));
    }

    #[test]
    fn e1_is_a_textured_birch_with_leaf_cards_in_the_physical_wind() {
        use crate::mesh::LeafKind;
        use crate::texture::{BarkStyle, LeafForm};
        let e1 = SceneId::E1.spec();
        assert_eq!(
            (e1.preset, e1.view, e1.animated),
            ("silver-birch", View::Mesh, true)
        );
        assert_eq!(e1.sim, SimParams::physical());
        assert_eq!(e1.mesh.leaves, LeafKind::Cards);
        let tex = e1.textures.clone().unwrap();
        assert_eq!((tex.bark, tex.leaf), (BarkStyle::Smooth, LeafForm::Ovate));
        let trees = e1.grow(2).unwrap();
        let c = e1.content(&trees, 2).unwrap();
        let (m, t) = (c.mesh.unwrap(), c.textures.unwrap());
        // The cards index the atlas's grid; every vertex has a uv, the bark's
        // a tangent for the normal map (cards have none: no leaf normal map).
        assert_eq!(
            (e1.mesh.cards.cols, e1.mesh.cards.rows),
            (t.leaves.cols, t.leaves.rows)
        );
        for part in [&m.bark, &m.leaves] {
            assert!(part.triangle_count() > 0);
            assert_eq!(part.uvs.len(), part.vertex_count());
        }
        assert_eq!(m.bark.tangents.len(), m.bark.vertex_count());
        assert!(m.leaves.tangents.is_empty());
        // The camera sees the whole tree: every node's end inside the view.
        let vp = e1.camera.view_projection(16.0 / 9.0);
        for n in &trees[0].tree.skeleton().nodes {
            let p = vp.project_point3(n.p1);
            assert!(
                p.x.abs() < 1.0 && p.y.abs() < 1.0 && p.z > 0.0 && p.z < 1.0,
                "{p}"
            );
        }
        // Seeded: the same seed, the same textures.
        assert_eq!(e1.content(&trees, 2).unwrap().textures, Some(t));
        // An invalid size is an option error naming it.
        let mut bad = e1.clone();
        bad.textures = Some(crate::texture::TextureOptions::new().with_leaf_size(100));
        let e = bad.content(&trees, 2).unwrap_err().to_string();
        assert!(e.starts_with("textures.leaf_size = 100: "), "{e}");
    }

    #[test]
    fn table_values() {
        let a2 = SceneId::A2.spec();
        assert_eq!(a2.tree_offsets.len(), 10);
        assert_eq!(a2.tree_offsets[0].x, -18.0);
        assert_eq!(a2.tree_offsets[9].x, 18.0);
        let d2 = SceneId::D2.spec();
        let g = d2.grow;
        assert_eq!((g.iterations, g.stochastic), (Some(7), true));
        assert_eq!(g.simplify, Some(SIMPLIFY_THRESHOLD));
        assert_eq!(d2.mesh.leaves_density, 4);
        assert_eq!(SceneId::B2.spec().mesh.model, crate::mesh::Model::Rough);
        assert!(d2.animated && d2.has_mesh());
        let c1 = SceneId::C1.spec();
        assert_eq!(c1.camera.eye, Vec3::new(0.0, 2.0, 3.0));
        assert_eq!(Color::hex(0x87ceeb).to_rgb8(), [0x87, 0xce, 0xeb]);
    }

    #[test]
    fn projection_matches_three_js() {
        // A point on the view axis projects to the centre; the top of the
        // frustum at distance d sits at d * tan(fov/2) and maps to y = 1.
        let c = Camera::looking(Vec3::new(0.0, 3.0, 6.0), Vec3::new(0.0, 3.0, 0.0));
        let m = c.view_projection(16.0 / 9.0);
        let centre = m.project_point3(Vec3::new(0.0, 3.0, 0.0));
        assert!(centre.x.abs() < 1e-6 && centre.y.abs() < 1e-6);
        let top = 3.0 + 6.0 * (37.5f32).to_radians().tan();
        let p = m.project_point3(Vec3::new(0.0, top, 0.0));
        assert!((p.y - 1.0).abs() < 1e-5, "{p}");
        assert!(p.z > 0.0 && p.z < 1.0);
    }

    #[test]
    fn a1_grows_the_deterministic_small_tree() {
        let t = SceneId::A1.spec().grow(0).unwrap();
        assert_eq!(t.len(), 1);
        assert_eq!(t[0].tree.skeleton().len(), 2560);
        let b1 = SceneId::B1.spec().grow(0).unwrap();
        assert_eq!(b1[0].tree.skeleton().len(), 2560);
        let d1 = SceneId::D1.spec().grow(0).unwrap();
        assert!(d1[0].tree.skeleton().len() < d1[0].tree.raw.len());
        let c1 = SceneId::C1.spec();
        let c1c = c1.content(&c1.grow(0).unwrap(), 0).unwrap();
        assert_eq!(c1c.lines.len(), 3);
        assert!(c1c.mesh.is_none() && c1c.lines.iter().all(|l| !l.segments.is_empty()));
        let b2 = SceneId::B2.spec();
        let b2c = b2.content(&b2.grow(1).unwrap(), 1).unwrap();
        let m = b2c.mesh.unwrap();
        assert!(m.bark.triangle_count() > 0 && m.leaves.triangle_count() > 0);
        let d1 = SceneId::D1.spec();
        let tree = &d1.grow(0).unwrap()[0];
        assert_eq!(d1.sim, SimParams::tp3());
        let mut anim = Animated::new(tree, &d1.sim).unwrap();
        assert_eq!(anim.advance_to(0.5).unwrap(), 50);
        assert_eq!(anim.advance_to(0.2).unwrap(), 0, "never backwards");
        assert_eq!(anim.pose().len(), tree.tree.skeleton().len());
        assert_ne!(
            anim.segments(),
            skeleton_segments(tree.tree.skeleton(), tree.offset)
        );
        let a2 = SceneId::A2.spec().grow(3).unwrap();
        assert_eq!(a2.len(), 10);
        assert_ne!(a2[0].tree.raw, a2[1].tree.raw, "A2's trees differ");
        assert_eq!(a2, SceneId::A2.spec().grow(3).unwrap(), "seeded");
    }

    #[test]
    fn a_flat_tree_seen_edge_on_is_framed_face_on() {
        // A tree in the YZ plane (the assignment's turtle, `+` about X):
        // the view turns to look along -X, and the box spans the view.
        let (lo, hi) = (Vec3::new(-0.05, 0.0, -3.0), Vec3::new(0.05, 8.0, 3.0));
        let c = Camera::framing(lo, hi, 16.0 / 9.0);
        assert!((c.eye - c.target).normalize().x > 0.99, "{:?}", c.eye);
        let m = c.view_projection(16.0 / 9.0);
        let ndc_x = |z: f32| m.project_point3(Vec3::new(0.0, 4.0, z)).x;
        let (a, b) = (ndc_x(-3.0), ndc_x(3.0));
        assert!((a - b).abs() > 0.3, "the tree spans {a}..{b} of the view");
        // A round or flat-across box keeps the view along -Z, and the
        // viewer's orbit keeps its own azimuth unless it sees a flat box
        // edge-on.
        for (lo, hi) in [
            (Vec3::new(-3.0, 0.0, -3.0), Vec3::new(3.0, 8.0, 3.0)),
            (Vec3::new(-3.0, 0.0, -0.05), Vec3::new(3.0, 8.0, 0.05)),
        ] {
            assert_eq!(face_on_azimuth(lo, hi, 0.0), 0.0);
        }
        let q = std::f32::consts::FRAC_PI_2;
        assert_eq!(face_on_azimuth(lo, hi, q), q);
        assert_eq!(face_on_azimuth(lo, hi, 0.1), 0.1 + q);
        // Seen at an angle (a third of its width shows) it is left as it is.
        assert_eq!(face_on_azimuth(lo, hi, 0.3), 0.3);
        assert_eq!(face_on_azimuth(Vec3::ZERO, Vec3::ZERO, 0.3), 0.3);
    }

    #[test]
    fn framing_fits_the_box_and_covering_widens_the_shadow() {
        // The assignment's size, and an ABOP tree's (ternary-2.8 a: 1,100 units).
        for (lo, hi) in [
            (Vec3::new(-3.0, 0.0, -1.0), Vec3::new(3.0, 8.0, 1.0)),
            (
                Vec3::new(-544.0, 0.0, -479.0),
                Vec3::new(501.0, 1123.0, 510.0),
            ),
        ] {
            let c = Camera::framing(lo, hi, 16.0 / 9.0);
            let m = c.view_projection(16.0 / 9.0);
            for x in [lo.x, hi.x] {
                for y in [lo.y, hi.y] {
                    for z in [lo.z, hi.z] {
                        let p = m.project_point3(Vec3::new(x, y, z));
                        assert!(
                            p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && p.z > 0.0 && p.z < 1.0,
                            "{p}"
                        );
                    }
                }
            }
        }
        let w = World::assignment().covering(Vec3::new(-9.0, 0.0, -2.0), Vec3::new(4.0, 12.0, 2.0));
        let sun = w.sun.unwrap();
        assert!(sun.position.y >= 17.0);
        assert!(sun.shadow.unwrap().half_extent >= 9.9);
        // The assignment's own trees keep the assignment's light.
        let small = World::assignment().covering(Vec3::splat(-2.0), Vec3::splat(3.0));
        assert_eq!(small, World::assignment());
    }

    #[test]
    fn end_points_include_the_root_start() {
        let mut s = Skeleton::default();
        let a = s.push(None, Vec3::ZERO, Vec3::Y, 1.0, 0.5);
        s.push(Some(a), Vec3::Y, 2.0 * Vec3::Y, 0.5, 0.25);
        assert_eq!(end_points(&s), vec![Vec3::ZERO, Vec3::Y, 2.0 * Vec3::Y]);
    }
}
