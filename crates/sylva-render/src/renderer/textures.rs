//! Surface textures on the GPU: a bark's base colour and normal map and a
//! leaf atlas, each uploaded once with a mip chain made on the CPU (a 2 x 2
//! box filter: in linear light for colours, alpha-weighted for the atlas,
//! renormalised for normals), cut down to the adapter's largest texture side,
//! and bound with its sampler as one bind group that every tree of a scene shares.

use crate::RenderError;
use sylva::texture::{BarkMaps, Image, LeafAtlas};

/// How a map's texels are averaged into the next mip level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum MapKind {
    /// sRGB colour, opaque: averaged in linear light.
    Color,
    /// sRGB colour with alpha: colour weighted by alpha in linear light, alpha averaged.
    ColorAlpha,
    /// A tangent-space normal map: vectors averaged and made unit again.
    Normal,
}

impl MapKind {
    fn format(self) -> wgpu::TextureFormat {
        match self {
            MapKind::Color | MapKind::ColorAlpha => wgpu::TextureFormat::Rgba8UnormSrgb,
            MapKind::Normal => wgpu::TextureFormat::Rgba8Unorm,
        }
    }
}

/// The sRGB decoding of each byte value, as linear light.
pub(crate) fn decode_table() -> [f32; 256] {
    std::array::from_fn(|i| crate::srgb_to_linear(i as f32 / 255.0))
}

/// A linear-light value in 0..=1 encoded as an sRGB byte.
pub(crate) fn encode_srgb(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// The next mip level of `img` (each side halved, at least 1): each texel
/// the average of the 2 x 2 texels above it (edge texels repeated for odd sides).
pub(super) fn half(img: &Image, kind: MapKind, table: &[f32; 256]) -> Image {
    let (w, h) = ((img.width / 2).max(1), (img.height / 2).max(1));
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let xs = [(2 * x).min(img.width - 1), (2 * x + 1).min(img.width - 1)];
            let ys = [(2 * y).min(img.height - 1), (2 * y + 1).min(img.height - 1)];
            let quad = [
                img.get(xs[0], ys[0]),
                img.get(xs[1], ys[0]),
                img.get(xs[0], ys[1]),
                img.get(xs[1], ys[1]),
            ];
            pixels.push(average(&quad, kind, table));
        }
    }
    Image {
        width: w,
        height: h,
        pixels,
    }
}

/// The average of four texels of a map of `kind`.
fn average(quad: &[[u8; 4]; 4], kind: MapKind, table: &[f32; 256]) -> [u8; 4] {
    let alpha = quad.iter().map(|p| p[3] as f32).sum::<f32>() / 4.0;
    let a = (alpha + 0.5) as u8;
    match kind {
        MapKind::Normal => {
            let v = quad.iter().fold([0.0f32; 3], |s, p| {
                std::array::from_fn(|c| s[c] + p[c] as f32 / 127.5 - 1.0)
            });
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let n = if len > 1e-6 {
                v.map(|c| c / len)
            } else {
                [0.0, 0.0, 1.0]
            };
            let e = |c: f32| ((c * 0.5 + 0.5) * 255.0 + 0.5) as u8;
            [e(n[0]), e(n[1]), e(n[2]), a]
        }
        MapKind::Color | MapKind::ColorAlpha => {
            let weight = |p: &[u8; 4]| match kind {
                MapKind::ColorAlpha => p[3] as f32,
                _ => 1.0,
            };
            let total: f32 = quad.iter().map(weight).sum();
            // Fully transparent: the plain average (the colour is never seen).
            let (weights, total) = if total > 0.0 {
                (quad.map(|p| weight(&p)), total)
            } else {
                ([1.0; 4], 4.0)
            };
            let c: [f32; 3] = std::array::from_fn(|c| {
                quad.iter()
                    .zip(weights)
                    .map(|(p, w)| table[p[c] as usize] * w)
                    .sum::<f32>()
                    / total
            });
            [encode_srgb(c[0]), encode_srgb(c[1]), encode_srgb(c[2]), a]
        }
    }
}

/// Checks that `img` (named `what`) has a texel for every pixel of its sides.
fn check_image(img: &Image, what: &'static str) -> Result<(), RenderError> {
    let want = img.width as u64 * img.height as u64;
    if img.width == 0 || img.height == 0 || img.pixels.len() as u64 != want {
        return Err(RenderError::Texture {
            texture: what,
            problem: format!(
                "a {} x {} image holds {} pixels, not {want}",
                img.width,
                img.height,
                img.pixels.len()
            ),
        });
    }
    Ok(())
}

/// The mip chain of `img` down to 1 x 1, its levels larger than `max` on a side dropped.
pub(super) fn mip_chain(img: &Image, kind: MapKind, max: u32) -> Vec<Image> {
    let table = decode_table();
    let mut levels = vec![img.clone()];
    while let Some(last) = levels.last() {
        if last.width == 1 && last.height == 1 {
            break;
        }
        let next = half(last, kind, &table);
        levels.push(next);
    }
    let first = levels
        .iter()
        .position(|l| l.width <= max && l.height <= max)
        .unwrap_or(levels.len() - 1);
    levels.split_off(first)
}

/// `img` uploaded as a mipmapped texture of `kind` (cut down to the adapter's largest side).
fn upload_map(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    img: &Image,
    kind: MapKind,
    what: &'static str,
) -> Result<wgpu::TextureView, RenderError> {
    check_image(img, what)?;
    let max = device.limits().max_texture_dimension_2d;
    let levels = mip_chain(img, kind, max);
    let size = |l: &Image| wgpu::Extent3d {
        width: l.width,
        height: l.height,
        depth_or_array_layers: 1,
    };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(what),
        size: size(&levels[0]),
        mip_level_count: levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: kind.format(),
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (level, l) in levels.iter().enumerate() {
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            bytemuck::cast_slice(&l.pixels),
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * l.width),
                rows_per_image: Some(l.height),
            },
            size(l),
        );
    }
    Ok(texture.create_view(&Default::default()))
}

/// A linear, mipmapped sampler that repeats (bark) or clamps (the atlas).
fn sampler(device: &wgpu::Device, address: wgpu::AddressMode, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: address,
        address_mode_v: address,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        anisotropy_clamp: 1,
        ..Default::default()
    })
}

/// A 1 x 1 flat normal (the atlas's group has a normal slot it never reads).
fn flat_normal(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
) -> Result<wgpu::TextureView, RenderError> {
    upload_map(
        device,
        queue,
        &Image::new(1, 1, [128, 128, 255, 255]),
        MapKind::Normal,
        "flat normal",
    )
}

/// The bind group of one surface: base colour, normal map and sampler.
fn surface_bind(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    color: &wgpu::TextureView,
    normal: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("sylva surface textures"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(color),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(normal),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// A tree's textures on the GPU, uploaded once and shared by every tree
/// drawn with them (cloning shares the uploads).
#[derive(Clone, Debug)]
pub struct GpuTextures {
    /// The bark's base colour and normal map (repeating), if the bark is textured.
    pub(super) bark: Option<wgpu::BindGroup>,
    /// The leaf atlas (clamped), if the leaves are textured.
    pub(super) leaves: Option<wgpu::BindGroup>,
}

impl GpuTextures {
    /// Uploads `bark` and `leaves` (either may be absent: that part stays
    /// flat-coloured) bound through `layout`.
    pub(super) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layout: &wgpu::BindGroupLayout,
        bark: Option<&BarkMaps>,
        leaves: Option<&LeafAtlas>,
        leaf_normals: Option<&Image>,
    ) -> Result<GpuTextures, RenderError> {
        let bark = match bark {
            Some(b) => {
                let color = upload_map(
                    device,
                    queue,
                    &b.base_color,
                    MapKind::Color,
                    "bark base colour",
                )?;
                let normal =
                    upload_map(device, queue, &b.normal, MapKind::Normal, "bark normal map")?;
                let s = sampler(device, wgpu::AddressMode::Repeat, "sylva bark sampler");
                Some(surface_bind(device, layout, &color, &normal, &s))
            }
            None => None,
        };
        let leaves = match leaves {
            Some(a) => {
                let color = upload_map(device, queue, &a.image, MapKind::ColorAlpha, "leaf atlas")?;
                let normal = match leaf_normals {
                    Some(n) => upload_map(device, queue, n, MapKind::Normal, "leaf normal map")?,
                    None => flat_normal(device, queue)?,
                };
                let s = sampler(device, wgpu::AddressMode::ClampToEdge, "sylva leaf sampler");
                Some(surface_bind(device, layout, &color, &normal, &s))
            }
            None => None,
        };
        Ok(GpuTextures { bark, leaves })
    }

    /// Whether the bark is textured.
    pub fn has_bark(&self) -> bool {
        self.bark.is_some()
    }
    /// Whether the leaves are textured.
    pub fn has_leaves(&self) -> bool {
        self.leaves.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mips_average_in_linear_light_and_reach_one_texel() {
        let mut img = Image::new(4, 2, [0, 0, 0, 255]);
        for y in 0..2 {
            img.pixels[y * 4] = [255, 255, 255, 255];
            img.pixels[y * 4 + 1] = [255, 255, 255, 255];
        }
        let chain = mip_chain(&img, MapKind::Color, 8192);
        let sides: Vec<_> = chain.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sides, [(4, 2), (2, 1), (1, 1)]);
        assert_eq!(chain[1].pixels, [[255, 255, 255, 255], [0, 0, 0, 255]]);
        // Half white, half black is 0.5 in linear light: 188 in sRGB, not 128.
        assert_eq!(chain[2].pixels[0], [188, 188, 188, 255]);
    }

    #[test]
    fn the_atlas_mips_keep_the_leaf_colour_at_its_edge() {
        // One green texel beside three transparent black ones.
        let mut img = Image::new(2, 2, [0, 0, 0, 0]);
        img.pixels[0] = [40, 160, 30, 255];
        let m = &mip_chain(&img, MapKind::ColorAlpha, 8192)[1];
        assert_eq!(m.pixels[0], [40, 160, 30, 64]);
        let plain = &mip_chain(&img, MapKind::Color, 8192)[1];
        assert!(plain.pixels[0][1] < 100, "unweighted: darkened");
    }

    #[test]
    fn normals_stay_unit_and_large_maps_are_cut_to_the_limit() {
        let mut img = Image::new(2, 1, [128, 128, 255, 255]);
        img.pixels[1] = [255, 128, 128, 255]; // +X
        let m = &mip_chain(&img, MapKind::Normal, 8192)[1];
        let v: Vec<f32> = m.pixels[0][..3]
            .iter()
            .map(|&c| c as f32 / 127.5 - 1.0)
            .collect();
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        assert!((len - 1.0).abs() < 0.02, "{v:?}");
        assert!(
            (v[0] - v[2]).abs() < 0.02,
            "half way between +X and +Z: {v:?}"
        );
        let big = Image::new(64, 16, [9, 9, 9, 255]);
        let cut = mip_chain(&big, MapKind::Color, 16);
        assert_eq!((cut[0].width, cut[0].height), (16, 4));
        assert_eq!(
            (cut.last().unwrap().width, cut.last().unwrap().height),
            (1, 1)
        );
        assert_eq!(cut.len(), 5);
    }

    #[test]
    fn a_short_image_is_refused() {
        let mut img = Image::new(4, 4, [0; 4]);
        img.pixels.pop();
        let e = check_image(&img, "bark base colour")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "bark base colour texture: a 4 x 4 image holds 15 pixels, not 16"
        );
    }
}
