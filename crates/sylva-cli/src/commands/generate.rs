//! `sylva generate`: grammar -> skeleton -> meshes -> a .glb or .obj file,
//! with the counts and the time of each stage.

use crate::output::{keep_stdout_for, Output, Outputs};
use crate::source::{flag_error, mesh_flag_error, SimplifyArg, TreeArgs};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use sylva::mesh::{self, MeshOptions, Model};

/// The mesh model's options on the command line (shared by the commands that build meshes).
#[derive(clap::Args, Clone, Debug)]
pub struct MeshArgs {
    /// Bark model: `hermite` (continuous, triangle leaves) or `rough` (cylinders, square leaves).
    #[arg(long, default_value = "hermite", value_parser = parse_model)]
    pub model: Model,
    /// Hermite samples per branch (rings at t = 0, 1/L, ..., 1).
    #[arg(long, default_value_t = 4, value_name = "L")]
    pub length_divisions: u32,
    /// Points per ring.
    #[arg(long, default_value_t = 5, value_name = "R")]
    pub radial_divisions: u32,
    /// Branches thinner than alpha * CUTOFF at their start carry leaves.
    #[arg(long, default_value_t = 0.1, value_name = "CUTOFF")]
    pub leaves_cutoff: f32,
    /// Leaves per leafy branch.
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub leaves_density: u32,
    /// Refuse meshes with more vertices than this (bark and leaves together); the memory
    /// budget (--max-memory) also bounds them, at 49 bytes per vertex and 12 per triangle.
    #[arg(long, default_value_t = mesh::options::DEFAULT_MAX_VERTICES)]
    pub max_vertices: u64,
}

fn parse_model(s: &str) -> Result<Model, String> {
    s.parse::<Model>().map_err(|e| e.to_string())
}

impl MeshArgs {
    /// The library's options, with the leaves' seed.
    pub fn options(&self, seed: u64) -> MeshOptions {
        MeshOptions {
            model: self.model,
            length_divisions: self.length_divisions,
            radial_divisions: self.radial_divisions,
            leaves_cutoff: self.leaves_cutoff,
            leaves_density: self.leaves_density,
            seed,
            max_vertices: self.max_vertices,
        }
    }
}

/// Arguments of `sylva generate`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub tree: TreeArgs,
    #[command(flatten)]
    pub simplify: SimplifyArg,
    #[command(flatten)]
    pub mesh: MeshArgs,
    #[command(flatten)]
    pub animate: super::simulate::AnimateArgs,
    /// Output file: `.glb` (glTF 2.0 binary) or `.obj` (with a `.mtl` beside it); `-`, a
    /// device or a FIFO is written directly (as .glb unless named .obj).
    #[arg(long, short = 'o')]
    pub output: PathBuf,
    /// Also render a preview of the tree in the world into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// Size of the preview, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_name = "WxH")]
    pub png_size: String,
}

/// The output formats, chosen by extension.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Format {
    /// glTF 2.0 binary.
    Glb,
    /// Wavefront OBJ + MTL.
    Obj,
}

/// The format of `path` from its extension (case-insensitive).
pub fn format_of(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("glb") => Ok(Format::Glb),
        Some("obj") => Ok(Format::Obj),
        Some(e) => bail!(
            "{}: unknown output extension `.{e}` (use .glb or .obj)",
            path.display()
        ),
        None => bail!(
            "{}: no extension to choose the format by (use .glb or .obj)",
            path.display()
        ),
    }
}

fn ms(d: Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    // Every output is checked before any work.
    let out = Output::check(&a.output)?;
    let format = match format_of(&a.output) {
        Err(_) if out.is_direct() => Format::Glb,
        f => f?,
    };
    if format == Format::Obj && out.is_direct() {
        bail!(
            "{}: an .obj is written with its .mtl beside it, so it needs a file path",
            a.output.display()
        );
    }
    let mtl = match format {
        Format::Obj => Some(Output::check(sylva::TreeMesh::mtl_path(&a.output))?),
        Format::Glb => None,
    };
    let png = a.png.as_deref().map(Output::check).transpose()?;
    let preview_size = match &a.png {
        Some(p) => {
            let is_png = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
            // A device or FIFO takes the PNG whatever its name.
            if !is_png && !png.as_ref().is_some_and(Output::is_direct) {
                bail!(
                    "--png {}: the preview is written as PNG (use a .png name)",
                    p.display()
                );
            }
            Some(super::render::parse_size_of("--png-size", &a.png_size)?)
        }
        None => None,
    };
    keep_stdout_for(
        [Some(&out), mtl.as_ref(), png.as_ref()]
            .into_iter()
            .flatten(),
    )?;
    a.animate.options(format == Format::Glb)?;
    let opts = a.mesh.options(a.tree.grow.seed);
    opts.validate().map_err(|e| mesh_flag_error(&e))?;

    let grown = crate::source::grow(&a.tree.tree(a.simplify)?)?;
    grown.require_branches()?;
    let sk = grown.skeleton();
    a.animate.check_skeleton(sk.len())?;
    let counts = grown.mesh_counts(&opts);
    let t = Instant::now();
    let tree = grown.mesh(&opts).map_err(flag_error)?;
    let mesh_time = t.elapsed();
    debug_assert_eq!(tree.bark.vertex_count() as u64, counts.bark_vertices);

    // The preview is rendered before any file is written, so a failure
    // (no adapter, say) leaves nothing behind.
    let mut preview = None;
    if let (Some(path), Some((w, h))) = (&a.png, preview_size) {
        let t = Instant::now();
        let gpu = sylva_render::Gpu::new().context("rendering the preview")?;
        let img =
            sylva_render::preview(&gpu, &tree, sk.len(), w, h).context("rendering the preview")?;
        preview = Some((path, img, t.elapsed()));
    }

    // All outputs or none: each is moved into place at the commit.
    let t = Instant::now();
    let mut outputs = Outputs::new();
    let mut written = vec![a.output.clone()];
    let mut animated = None;
    match (format, &mtl) {
        (Format::Glb, _) if a.animate.animate.is_some() => {
            animated = Some(a.animate.write(&mut outputs, &out, &grown, &tree)?)
        }
        (Format::Obj, Some(mtl)) => {
            tree.write_obj_to(&mut outputs, &out, mtl)?;
            written.push(mtl.path().to_path_buf());
        }
        _ => tree.write_glb_to(&mut outputs, &out)?,
    }
    let write_time = t.elapsed();
    let mut preview_time = None;
    if let (Some((path, img, d)), Some(png)) = (preview, &png) {
        outputs.write(png, |w| {
            anyhow::Ok(sylva_render::animation::write_png(w, &img)?)
        })?;
        written.push(path.clone());
        preview_time = Some(d);
    }
    outputs.commit()?;

    println!(
        "grammar:  {} ({} iterations, {} symbols)",
        grown.name(),
        grown.iterations,
        grown.string.symbols
    );
    match grown.simplified {
        Some(_) => println!(
            "nodes:    {} ({} before simplification)",
            sk.len(),
            grown.raw.len()
        ),
        None => println!("nodes:    {}", sk.len()),
    }
    let model = match opts.model {
        Model::Hermite => format!(
            "hermite, L {}, R {}",
            opts.length_divisions, opts.radial_divisions
        ),
        Model::Rough => format!("rough, R {}", opts.radial_divisions),
    };
    println!(
        "bark:     {} vertices, {} triangles ({model})",
        tree.bark.vertex_count(),
        tree.bark.triangle_count()
    );
    println!(
        "leaves:   {} vertices, {} triangles ({} leafy branches x {})",
        tree.leaves.vertex_count(),
        tree.leaves.triangle_count(),
        counts.leafy_branches,
        opts.leaves_density
    );
    let times = grown.times;
    println!(
        "time:     rewrite {}, turtle {}, simplify {}, mesh {}, write {}",
        ms(times.rewrite),
        ms(times.turtle),
        times.simplify.map_or("-".into(), ms),
        ms(mesh_time),
        ms(write_time)
    );
    if let Some(d) = preview_time {
        println!("preview:  {} ({})", ms(d), a.png_size);
    }
    if let Some(line) = animated {
        println!("animated: {line}");
    }
    for p in written {
        // A device or FIFO has no size to show.
        match std::fs::metadata(&p) {
            Ok(m) if m.is_file() => println!("wrote     {} ({} bytes)", p.display(), m.len()),
            _ => println!("wrote     {}", p.display()),
        }
    }
    Ok(())
}
