//! Impostor atlases: a tree drawn from each face of its impostor
//! ([`sylva::mesh::lod::impostor`]) into that face's atlas cell, once as
//! unlit colour and once as normals, on any adapter (llvmpipe included).
//!
//! Each face is an orthographic view along its normal over exactly its
//! quad's rectangle, on a transparent background, 4x MSAA: the resolved
//! alpha is the coverage, and the colour, premultiplied by it against the
//! black clear, is divided back out (in linear light, where the resolve
//! averaged). Normals are turned from world space into the face's texture
//! frame (right, up, normal), which is the glTF tangent space of its quad.
//! Transparent texels take their nearest covered neighbours' colour and
//! normal (a few dilation passes), so mip levels do not darken the outline.

use crate::renderer::textures::{decode_table, encode_srgb};
use crate::renderer::{Frame, Output};
use crate::{Gpu, Offscreen, RenderError, OFFSCREEN_FORMAT};
use glam::Vec3;
use sylva::mesh::lod::{Impostor, ImpostorView};
use sylva::mesh::TreeMesh;
use sylva::scene::{Camera, Materials, World};
use sylva::texture::{BarkMaps, Image, LeafAtlas, Textures};

/// The default side of one atlas cell, pixels (the atlas is 4 x 2 cells).
pub const DEFAULT_CELL: u32 = 256;
/// The largest cell side.
pub const MAX_CELL: u32 = 2048;
/// Dilation passes that carry colour into the transparent texels.
const DILATE: usize = 8;

/// The impostor's two maps, each `grid.0 * cell` x `grid.1 * cell`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImpostorMaps {
    /// Unlit base colour (sRGB) with the coverage as alpha.
    pub color: Image,
    /// Tangent-space normal map of the cards (linear, glTF convention).
    pub normal: Image,
}

/// What the baker draws: the tree's meshes and how they are dressed.
pub struct Dressed<'a> {
    /// The tree (the impostor's own level 0).
    pub mesh: &'a TreeMesh,
    /// Its bark maps and leaf atlas, when textured.
    pub bark: Option<&'a BarkMaps>,
    /// Its leaf atlas, when its leaves are cards.
    pub leaves: Option<&'a LeafAtlas>,
    /// Flat colours of the untextured surfaces.
    pub materials: Materials,
}

impl<'a> Dressed<'a> {
    /// `mesh` in a scene's `textures` (both maps, when it has them) and
    /// `materials`.
    pub fn in_textures(
        mesh: &'a TreeMesh,
        textures: Option<&'a Textures>,
        materials: Materials,
    ) -> Dressed<'a> {
        Dressed {
            mesh,
            bark: textures.map(|t| &t.bark),
            leaves: textures.map(|t| &t.leaves),
            materials,
        }
    }
}

/// Draws `tree` from every face of `imp` into cells of `cell` x `cell`
/// pixels and assembles both atlases.
pub fn bake(
    gpu: &Gpu,
    tree: &Dressed<'_>,
    imp: &Impostor,
    cell: u32,
) -> Result<ImpostorMaps, RenderError> {
    if !(16..=MAX_CELL).contains(&cell) {
        return Err(RenderError::Gpu(format!(
            "impostor cell of {cell} pixels: expected 16 to {MAX_CELL}"
        )));
    }
    let mut off = Offscreen::with_format(gpu, cell, cell, OFFSCREEN_FORMAT)?;
    let (device, queue) = (&gpu.device, &gpu.queue);
    let joints = tree
        .mesh
        .bark
        .joints
        .iter()
        .chain(&tree.mesh.leaves.joints)
        .map(|j| j[0].max(j[1]) as usize + 1)
        .max()
        .unwrap_or(1);
    let textures = match (tree.bark, tree.leaves) {
        (None, None) => None,
        (b, l) => Some(off.renderer.upload_textures(device, queue, b, l)?),
    };
    let gpu_tree = match &textures {
        Some(t) => off
            .renderer
            .upload_textured_tree(device, tree.mesh, joints, t)?,
        None => off.renderer.upload_tree(device, tree.mesh, joints)?,
    };
    let (cols, rows) = imp.grid;
    let mut color = Image::new(cols * cell, rows * cell, [0; 4]);
    let mut normal = Image::new(cols * cell, rows * cell, [128, 128, 255, 0]);
    let world = World::void();
    let trees = [&gpu_tree];
    for view in &imp.views {
        let frame = Frame {
            camera: camera_of(view),
            world: &world,
            materials: &tree.materials,
            trees: &trees,
            lines: &[],
            points: &[],
        };
        off.renderer.set_output(Output::Albedo);
        let c = off.render(gpu, &frame)?;
        off.renderer.set_output(Output::Normals);
        let n = off.render(gpu, &frame)?;
        let (c, n) = cell_maps(&c, &n, view);
        color.paste(&c, view.cell.0 * cell, view.cell.1 * cell);
        normal.paste(&n, view.cell.0 * cell, view.cell.1 * cell);
    }
    off.renderer.set_output(Output::Shaded);
    Ok(ImpostorMaps { color, normal })
}

/// The orthographic camera that sees `view`'s rectangle, the whole tree
/// between its near and far planes.
pub fn camera_of(view: &ImpostorView) -> Camera {
    let margin = (view.depth * 0.1).max(1e-2);
    let eye = view.centre + view.normal * (view.depth + margin);
    let mut c = Camera::looking(eye, view.centre);
    c.up = view.up;
    c.near = margin * 0.5;
    c.far = 2.0 * (view.depth + margin);
    c.ortho = Some(view.half);
    c
}

/// One cell of each map from the two readbacks: colour divided by the
/// coverage, normals in the face's frame, both dilated into the
/// transparent texels.
fn cell_maps(
    color: &image::RgbaImage,
    normal: &image::RgbaImage,
    view: &ImpostorView,
) -> (Image, Image) {
    let (w, h) = color.dimensions();
    let linear = decode_table();
    let mut c = Image::new(w, h, [0; 4]);
    let mut n = Image::new(w, h, [128, 128, 255, 0]);
    for (i, (cp, np)) in color.pixels().zip(normal.pixels()).enumerate() {
        let a = cp[3];
        if a == 0 {
            continue;
        }
        let k = 255.0 / a as f32;
        let un = |v: u8| encode_srgb(linear[v as usize] * k);
        c.pixels[i] = [un(cp[0]), un(cp[1]), un(cp[2]), a];
        let world = Vec3::new(
            un(np[0]) as f32 / 127.5 - 1.0,
            un(np[1]) as f32 / 127.5 - 1.0,
            un(np[2]) as f32 / 127.5 - 1.0,
        );
        let mut t = Vec3::new(
            world.dot(view.right),
            world.dot(view.up),
            world.dot(view.normal),
        );
        // Seen faces face the viewer: a normal turned away is interpolation's.
        t.z = t.z.max(0.05);
        let t = t.normalize_or(Vec3::Z);
        let b = |x: f32| ((x * 0.5 + 0.5) * 255.0).round() as u8;
        n.pixels[i] = [b(t.x), b(t.y), b(t.z), a];
    }
    dilate(&mut c, &mut n);
    (c, n)
}

/// Gives every transparent texel next to covered ones their mean colour
/// and normal (alpha stays 0), `DILATE` rings deep.
fn dilate(c: &mut Image, n: &mut Image) {
    let (w, h) = (c.width as usize, c.height as usize);
    let mut known: Vec<bool> = c.pixels.iter().map(|p| p[3] > 0).collect();
    for _ in 0..DILATE {
        let mut fills = Vec::new();
        for y in 0..h {
            for x in 0..w {
                if known[y * w + x] {
                    continue;
                }
                let (mut sc, mut sn, mut k) = ([0u32; 3], [0u32; 3], 0u32);
                for (dx, dy) in [
                    (-1i32, 0i32),
                    (1, 0),
                    (0, -1),
                    (0, 1),
                    (-1, -1),
                    (1, 1),
                    (-1, 1),
                    (1, -1),
                ] {
                    let (xx, yy) = (x as i32 + dx, y as i32 + dy);
                    if xx < 0 || yy < 0 || xx >= w as i32 || yy >= h as i32 {
                        continue;
                    }
                    let j = yy as usize * w + xx as usize;
                    if known[j] {
                        for ch in 0..3 {
                            sc[ch] += c.pixels[j][ch] as u32;
                            sn[ch] += n.pixels[j][ch] as u32;
                        }
                        k += 1;
                    }
                }
                if k > 0 {
                    fills.push((
                        y * w + x,
                        sc.map(|s| (s / k) as u8),
                        sn.map(|s| (s / k) as u8),
                    ));
                }
            }
        }
        if fills.is_empty() {
            break;
        }
        for (i, fc, fne) in fills {
            c.pixels[i] = [fc[0], fc[1], fc[2], 0];
            n.pixels[i] = [fne[0], fne[1], fne[2], 0];
            known[i] = true;
        }
    }
}
