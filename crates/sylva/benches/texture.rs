//! Texture generation: everything at the defaults (bark maps 1024 and leaf
//! atlas 1024, made side by side), each bark style's maps and each leaf
//! form's atlas alone at 1024, and PNG encoding of one 1024 map.

// criterion_group! defines an undocumented function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use sylva::texture::{self, BarkStyle, LeafForm, TextureOptions};

fn textures(c: &mut Criterion) {
    let mut g = c.benchmark_group("texture");
    g.sample_size(10);
    g.bench_function("generate_defaults", |b| {
        b.iter(|| texture::generate(&TextureOptions::new()))
    });
    for style in BarkStyle::ALL {
        g.bench_function(format!("bark_{}_1024", style.name()), |b| {
            b.iter(|| texture::bark(style, 1024, 0))
        });
    }
    for form in LeafForm::ALL {
        g.bench_function(format!("leaf_{}_1024", form.name()), |b| {
            b.iter(|| texture::leaf_atlas(form, 1024, 0))
        });
    }
    let maps = texture::bark(BarkStyle::Furrowed, 1024, 0);
    g.throughput(Throughput::Bytes(4 << 20));
    g.bench_function("png_encode_1024", |b| b.iter(|| maps.base_color.to_png()));
    g.finish();
}

criterion_group!(benches, textures);
criterion_main!(benches);
