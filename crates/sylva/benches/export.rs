//! Export throughput: the streaming GLB writer (the meshes' buffers written
//! as they are) and the OBJ writer (text) on SmallTree, deterministic, 14
//! iterations, L 4, R 8, leaves on (10.2 M vertices), into a sink (the
//! encoding alone) and into a file in the page cache (`/dev/shm` where
//! there is one, else `SYLVA_BENCH_DIR` or the temporary folder); and
//! `generate`'s file of SmallTree at 11 iterations with the default mesh
//! options (48 MB) written as `generate` writes it (a temporary file
//! renamed into place, with and without `--sync`'s fsync), quantized and
//! compressed by meshopt.

// criterion_group! defines an undocumented function.
#![allow(missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::io::Write;
use std::path::PathBuf;
use sylva::export::{Compression, GlbOptions};
use sylva::mesh::{MeshOptions, TreeMesh};
use sylva::output::{Output, Outputs};
use sylva::Tree;

fn workload() -> TreeMesh {
    let grown = Tree::from_preset("small-tree")
        .unwrap()
        .iterations(14)
        .grow()
        .unwrap();
    let opts = MeshOptions::new()
        .with_length_divisions(4)
        .with_radial_divisions(8);
    grown.mesh(&opts).unwrap()
}

fn bench_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SYLVA_BENCH_DIR") {
        return d.into();
    }
    let shm = PathBuf::from("/dev/shm");
    if shm.is_dir() {
        shm
    } else {
        std::env::temp_dir()
    }
}

fn export(c: &mut Criterion) {
    let tree = workload();
    let glb = sylva::export::glb_bytes(&tree).unwrap().len() as u64;
    let mut obj = Vec::new();
    sylva::export::write_obj(&tree, "t.mtl", &mut obj).unwrap();
    let obj = obj.len() as u64;
    let path = bench_dir().join(format!("sylva-bench-{}.glb", std::process::id()));

    let mut g = c.benchmark_group("export");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(glb));
    g.bench_function("glb to a sink", |b| {
        b.iter(|| sylva::export::write_glb(&tree, &mut std::io::sink()).unwrap())
    });
    g.bench_function("glb to a file (write_glb, page cache)", |b| {
        b.iter(|| {
            let f = std::fs::File::create(&path).unwrap();
            let mut w = std::io::BufWriter::with_capacity(sylva::output::WRITE_BUFFER, f);
            sylva::export::write_glb(&tree, &mut w).unwrap();
            w.flush().unwrap();
        })
    });
    g.bench_function(
        "glb through TreeMesh::write_glb (temporary file, rename)",
        |b| b.iter(|| tree.write_glb(&path).unwrap()),
    );
    g.throughput(Throughput::Bytes(obj));
    g.bench_function("obj to a sink", |b| {
        b.iter(|| sylva::export::write_obj(&tree, "t.mtl", &mut std::io::sink()).unwrap())
    });
    g.finish();
    let _ = std::fs::remove_file(&path);
}

/// `generate small-tree -n 11 -o FILE.glb` as it writes its file: through
/// [`Outputs`], with or without sync, in each compression.
fn generate_file(c: &mut Criterion) {
    let grown = Tree::from_preset("small-tree")
        .unwrap()
        .iterations(11)
        .grow()
        .unwrap();
    let tree = grown.mesh(&MeshOptions::default()).unwrap();
    let path = bench_dir().join(format!("sylva-bench-11-{}.glb", std::process::id()));
    let write = |sync: bool, compression: Compression| {
        let out = Output::check(&path).unwrap();
        let mut outputs = Outputs::new().with_sync(sync);
        let opts = GlbOptions::default().with_compression(compression);
        tree.write_glb_to(&mut outputs, &out, None, &opts).unwrap();
        outputs.commit().unwrap();
    };
    let mut g = c.benchmark_group("generate small-tree 11");
    g.sample_size(20);
    for (name, sync, compression) in [
        ("glb (temporary file, rename)", false, Compression::None),
        ("glb --sync (fsync, rename)", true, Compression::None),
        ("glb --compress quantize", false, Compression::Quantize),
        ("glb --compress meshopt", false, Compression::Meshopt),
    ] {
        write(sync, compression);
        let size = std::fs::metadata(&path).unwrap().len();
        g.throughput(Throughput::Bytes(size));
        g.bench_function(format!("{name}, {size} bytes"), |b| {
            b.iter(|| write(sync, compression))
        });
    }
    g.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, generate_file, export);
criterion_main!(benches);
