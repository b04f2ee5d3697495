//! The procedural textures: tileable bark maps, leaf atlases that keep the
//! cell contract the leaf cards rely on, seeds, PNG round trips and errors.

use sylva::texture::{
    self, bark, leaf_atlas, BarkStyle, Image, LeafForm, TextureError, TextureOptions,
};

/// Mean absolute channel difference (RGB) between columns `a` and `b`.
fn column_diff(img: &Image, a: u32, b: u32) -> f64 {
    let mut sum = 0u64;
    for y in 0..img.height {
        let (p, q) = (img.get(a, y), img.get(b, y));
        sum += (0..3).map(|c| p[c].abs_diff(q[c]) as u64).sum::<u64>();
    }
    sum as f64 / (3 * img.height) as f64
}

/// The same for rows, through the transposed image.
fn transposed(img: &Image) -> Image {
    let mut t = img.clone();
    for y in 0..img.height {
        for x in 0..img.width {
            t.pixels[(x * img.height + y) as usize] = img.get(x, y);
        }
    }
    t
}

/// (wrap, mean neighbour, far) column differences: the last column against
/// the first, each column against the next one inside, and columns half
/// the image apart.
fn seam_stats(img: &Image) -> (f64, f64, f64) {
    let w = img.width;
    let inside = (0..w - 1).map(|x| column_diff(img, x, x + 1)).sum::<f64>() / (w - 1) as f64;
    let far = (0..w / 2)
        .map(|x| column_diff(img, x, x + w / 2))
        .sum::<f64>()
        / (w / 2) as f64;
    (column_diff(img, w - 1, 0), inside, far)
}

#[test]
fn bark_maps_tile_in_both_directions() {
    for style in BarkStyle::ALL {
        let maps = bark(style, 256, 11);
        for (name, img) in [("colour", &maps.base_color), ("normal", &maps.normal)] {
            for (dir, img) in [("u", img.clone()), ("v", transposed(img))] {
                let (wrap, inside, far) = seam_stats(&img);
                let what = format!(
                    "{style} {name} along {dir}: wrap {wrap:.2}, inside {inside:.2}, far {far:.2}"
                );
                assert!(inside > 0.1, "{what}: the map varies");
                // A seam would stand out of the neighbours' differences as
                // much as columns half the image apart do.
                assert!(far > 1.5 * inside, "{what}: the statistic can tell");
                assert!(wrap < 1.5 * inside, "{what}");
            }
        }
    }
}

#[test]
fn bark_styles_differ_and_are_opaque() {
    let maps: Vec<_> = BarkStyle::ALL.map(|s| bark(s, 64, 3)).into();
    for (i, a) in maps.iter().enumerate() {
        assert!(a.base_color.pixels.iter().all(|p| p[3] == 255));
        assert!(
            a.normal.pixels.iter().all(|p| p[2] > 128),
            "normals face out"
        );
        for b in &maps[i + 1..] {
            assert_ne!(a.base_color, b.base_color);
        }
    }
    // Colours in character: beech grey, pine redder than oak.
    let mean = |img: &Image| {
        let n = img.pixels.len() as f64;
        [0, 1, 2].map(|c| img.pixels.iter().map(|p| p[c] as f64).sum::<f64>() / n)
    };
    let [smooth, oak, pine] = [0, 1, 2].map(|i| mean(&maps[i].base_color));
    assert!(
        (smooth[0] - smooth[2]).abs() < 12.0,
        "grey beech {smooth:?}"
    );
    assert!(
        pine[0] - pine[2] > oak[0] - oak[2] + 20.0,
        "pine {pine:?} oak {oak:?}"
    );
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    for style in BarkStyle::ALL {
        assert_eq!(bark(style, 64, 7), bark(style, 64, 7));
        assert_ne!(bark(style, 64, 7).base_color, bark(style, 64, 8).base_color);
    }
    for form in LeafForm::ALL {
        assert_eq!(leaf_atlas(form, 64, 7), leaf_atlas(form, 64, 7));
        assert_ne!(leaf_atlas(form, 64, 7), leaf_atlas(form, 64, 8));
    }
    let opts = TextureOptions::new()
        .with_bark(BarkStyle::Plated)
        .with_leaf(LeafForm::Needles)
        .with_size(64)
        .with_leaf_size(32)
        .with_seed(5);
    let t = texture::generate(&opts);
    assert_eq!(t, texture::generate(&opts));
    assert_eq!(t.bark, bark(BarkStyle::Plated, 64, 5));
    assert_eq!(t.leaves, leaf_atlas(LeafForm::Needles, 32, 5));
    assert_eq!((t.bark.normal.width, t.leaves.image.width), (64, 32));
}

#[test]
fn png_round_trip_is_exact() {
    let t = texture::generate(
        &TextureOptions::new()
            .with_size(64)
            .with_leaf_size(64)
            .with_seed(2),
    );
    for img in [&t.bark.base_color, &t.bark.normal, &t.leaves.image] {
        assert_eq!(&Image::from_png(&img.to_png(), "mem").unwrap(), img);
    }
}

#[test]
fn atlas_cells_keep_the_leaf_card_contract() {
    let size = 256;
    for form in LeafForm::ALL {
        for seed in [0, 1, 2] {
            let atlas = leaf_atlas(form, size, seed);
            assert_eq!((atlas.cols, atlas.rows), (2, 2));
            let cell = size / 2;
            for [u0, v0, _, _] in atlas.cells() {
                let (x0, y0) = ((u0 * size as f32) as u32, (v0 * size as f32) as u32);
                let alpha = |x: u32, y: u32| atlas.image.get(x0 + x, y0 + y)[3];
                let what = format!("{form} seed {seed} cell at ({x0}, {y0})");
                for (cx, cy) in [(0, 0), (cell - 1, 0), (0, cell - 1), (cell - 1, cell - 1)] {
                    assert_eq!(alpha(cx, cy), 0, "{what}: corner ({cx}, {cy})");
                }
                // The petiole's base: the bottom rows at the centre.
                for y in cell - 3..cell {
                    for x in cell / 2 - 1..=cell / 2 {
                        assert!(alpha(x, y) > 200, "{what}: petiole base ({x}, {y})");
                    }
                }
                // The centre line, from the base to well above the middle.
                for y in (cell * 3 / 10)..cell {
                    let a = alpha(cell / 2, y).max(alpha(cell / 2 - 1, y));
                    assert!(a > 127, "{what}: centre line at row {y}");
                }
                // Fills most of the height: opaque in the top fifth.
                let top = (0..cell)
                    .find(|&y| (0..cell).any(|x| alpha(x, y) > 127))
                    .unwrap();
                assert!(top < cell / 5, "{what}: topmost opaque row {top}");
                let opaque = (0..cell * cell)
                    .filter(|&i| alpha(i % cell, i / cell) > 127)
                    .count();
                let share = opaque as f64 / (cell * cell) as f64;
                let least = if form == LeafForm::Needles {
                    0.03
                } else {
                    0.15
                };
                assert!(share > least && share < 0.7, "{what}: {share:.3} opaque");
            }
        }
    }
}

#[test]
fn bad_sizes_and_pngs_are_errors_that_say_what() {
    for size in [0, 15, 48, 16384] {
        let e = TextureOptions::new()
            .with_size(size)
            .validate()
            .unwrap_err();
        assert!(matches!(
            e,
            TextureError::InvalidSize { option: "size", .. }
        ));
        assert!(
            e.to_string().contains("power of two from 16 to 8192"),
            "{e}"
        );
    }
    let png = bark(BarkStyle::Smooth, 16, 0).base_color.to_png();
    let e = Image::from_png(&png[..png.len() - 20], "tex/bark.png").unwrap_err();
    assert!(e.to_string().starts_with("tex/bark.png: "), "{e}");
    let e = Image::from_png(b"", "empty.png").unwrap_err();
    assert!(e.to_string().contains("empty.png: not a PNG"), "{e}");
}
