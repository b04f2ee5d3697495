//! `sylva generate`: grammar -> skeleton -> meshes -> a .glb or .obj file,
//! with the counts and the time of each stage.

use crate::args::{parse_size, JunctionsArg, MeshArgs, MeshModel, Size, TextureArgs};
use crate::output::{keep_stdout_for, Output, Outputs};
use crate::source::{flag_error, mesh_flag_error, SimplifyArg, TreeArgs};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use sylva::mesh::{self, Junctions, LeafKind, Model};
use sylva::pipeline::{BarkSource, LeafSource, TextureChoice};

/// Arguments of `sylva generate`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub tree: TreeArgs,
    #[command(flatten)]
    pub simplify: SimplifyArg,
    /// Bark model.
    #[arg(long, value_enum, default_value_t = MeshModel::Hermite)]
    pub model: MeshModel,
    #[command(flatten)]
    pub mesh: MeshArgs,
    #[command(flatten)]
    pub textures: TextureArgs,
    #[command(flatten)]
    pub animate: super::simulate::AnimateArgs,
    /// Output file: `.glb` (glTF 2.0 binary), `.obj` (with a `.mtl` beside
    /// it) or `.stl` (binary STL of the bark, welded, for 3D printing); `-`, a
    /// device or a FIFO is written directly (as .glb unless named .obj or .stl).
    #[arg(long, short = 'o')]
    pub output: PathBuf,
    /// STL only: scale the tree to this height in millimetres (else 1 unit = 1 mm).
    #[arg(long, value_name = "MM")]
    pub height: Option<f32>,
    /// STL only: thicken branches to at least this radius in millimetres.
    #[arg(long, value_name = "MM")]
    pub min_radius: Option<f32>,
    /// Also render a preview of the tree in the world into this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub png: Option<PathBuf>,
    /// Size of the preview, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_name = "WxH", value_parser = parse_size)]
    pub png_size: Size,
    /// .glb only: how vertex data is stored (quantize: KHR_mesh_quantization;
    /// meshopt: those integers compressed, EXT_meshopt_compression, which
    /// some importers refuse).
    #[arg(long, value_enum, default_value_t = CompressArg::None)]
    pub compress: CompressArg,
    /// .glb only: N levels of detail in one file (nodes NAME_LOD0 to
    /// NAME_LOD<N-1>), level k aiming at a 4^k-th of level 0's
    /// triangles, the last an impostor whose atlas Sylva's renderer draws
    /// (without a GPU adapter: the mesh levels only).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(2..=8))]
    pub lod: Option<u32>,
    /// With --lod: side in pixels of each of the impostor's 8 views (a 4 x 2 atlas).
    #[arg(long, value_name = "PX", default_value_t = sylva_render::impostor::DEFAULT_CELL, requires = "lod",
          value_parser = clap::value_parser!(u32).range(16..=2048))]
    pub impostor_size: u32,
    /// Sync each written file to the disk (fsync) before moving it into
    /// place; without it a file is complete under its name at once but may
    /// be lost if the machine fails before the system writes it out.
    #[arg(long)]
    pub sync: bool,
}

/// `--compress`: how a .glb stores its vertex data.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompressArg {
    /// 32-bit floats, as the meshes hold them.
    None,
    /// KHR_mesh_quantization: 16-bit positions, 8-bit normals, tangents and weights.
    Quantize,
    /// The quantized data compressed by meshoptimizer (EXT_meshopt_compression).
    Meshopt,
}

impl From<CompressArg> for sylva::export::Compression {
    fn from(c: CompressArg) -> Self {
        match c {
            CompressArg::None => sylva::export::Compression::None,
            CompressArg::Quantize => sylva::export::Compression::Quantize,
            CompressArg::Meshopt => sylva::export::Compression::Meshopt,
        }
    }
}

/// The output formats, chosen by extension.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Format {
    /// glTF 2.0 binary.
    Glb,
    /// Wavefront OBJ + MTL.
    Obj,
    /// Binary STL (the bark only).
    Stl,
}

/// The format of `path` from its extension (case-insensitive).
pub fn format_of(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("glb") => Ok(Format::Glb),
        Some("obj") => Ok(Format::Obj),
        Some("stl") => Ok(Format::Stl),
        Some(e) => bail!(
            "{}: unknown output extension `.{e}` (use .glb, .obj or .stl)",
            path.display()
        ),
        None => bail!(
            "{}: no extension to choose the format by (use .glb, .obj or .stl)",
            path.display()
        ),
    }
}

/// `--height` and `--min-radius` (millimetres), checked; None unless the
/// output is STL (they are refused with other formats).
fn print_size(a: &Args, format: Format) -> Result<Option<(Option<f32>, Option<f32>)>> {
    if format != Format::Stl {
        for (flag, v) in [("--height", a.height), ("--min-radius", a.min_radius)] {
            if v.is_some() {
                bail!("{flag}: only for .stl output (3D printing)");
            }
        }
        return Ok(None);
    }
    if let Some(h) = a.height {
        if !(h.is_finite() && h > 0.0) {
            bail!("--height {h}: must be a finite number of millimetres > 0");
        }
    }
    if let Some(r) = a.min_radius {
        if !(r.is_finite() && r > 0.0) {
            bail!("--min-radius {r}: must be a finite number of millimetres > 0");
        }
    }
    Ok(Some((a.height, a.min_radius)))
}

fn ms(d: Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

/// The PNG files an `.obj` at `obj` writes beside itself for `choice`.
fn obj_texture_files(obj: &Path, choice: &TextureChoice) -> Vec<PathBuf> {
    let paths = sylva::TreeMesh::obj_texture_paths(obj);
    let mut files = Vec::new();
    match &choice.bark {
        Some(BarkSource::Style(_)) => files.extend([paths.bark, paths.bark_normal]),
        Some(BarkSource::File(_)) => files.push(paths.bark),
        None => {}
    }
    if choice.leaves.is_some() {
        files.push(paths.leaves);
    }
    files
}

/// The textures of `choice` in words.
fn describe(choice: &TextureChoice, grid: Option<(u32, u32)>) -> String {
    let size = choice.size;
    let bark = match &choice.bark {
        Some(BarkSource::Style(s)) => format!("bark {s} {size}x{size} (base colour, normal map)"),
        Some(BarkSource::File(p)) => format!("bark {}", p.display()),
        None => "bark flat".into(),
    };
    let (cols, rows) = grid.unwrap_or((1, 1));
    let leaves = match &choice.leaves {
        Some(LeafSource::Form(f)) => format!("leaves {f} {size}x{size} ({cols}x{rows} atlas)"),
        Some(LeafSource::File { path, .. }) => {
            format!("leaves {} ({cols}x{rows} atlas)", path.display())
        }
        None => "leaves flat".into(),
    };
    format!("{bark}; {leaves}")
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
        Format::Glb | Format::Stl => None,
    };
    // The grammar, loaded before any work: its keys choose leaves and textures.
    let source = a.tree.tree(a.simplify)?;
    let dress = match format {
        Format::Stl => {
            if let Some(flag) = a.textures.first_flag() {
                bail!("{flag}: .stl output has no materials (the bark alone, for 3D printing)");
            }
            None
        }
        Format::Glb | Format::Obj => Some(a.textures.resolve(
            a.mesh.leaves,
            &source.grammar().look,
            a.tree.grow.seed,
        )?),
    };
    let choice = dress.as_ref().map(|d| &d.textures);
    let texture_files = match (format, choice) {
        (Format::Obj, Some(c)) => obj_texture_files(&a.output, c)
            .into_iter()
            .map(Output::check)
            .collect::<Result<Vec<_>, _>>()?,
        _ => Vec::new(),
    };
    let png = a.png.as_deref().map(Output::check).transpose()?;
    if let (Some(p), Some(png)) = (&a.png, &png) {
        // A device or FIFO takes the PNG whatever its name.
        let is_png = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if !is_png && !png.is_direct() {
            bail!(
                "--png {}: the preview is written as PNG (use a .png name)",
                p.display()
            );
        }
    }
    keep_stdout_for(
        [Some(&out), mtl.as_ref(), png.as_ref()]
            .into_iter()
            .flatten()
            .chain(&texture_files),
    )?;
    a.animate.options(format == Format::Glb)?;
    if format != Format::Glb && a.compress != CompressArg::None {
        bail!("--compress: only for .glb output");
    }
    if let Some(n) = a.lod {
        if format != Format::Glb {
            bail!("--lod {n}: only for .glb output (levels of detail are nodes of one glTF file)");
        }
    }
    let compression = sylva::export::Compression::from(a.compress);
    let mut opts = a
        .mesh
        .options(a.model.into(), a.tree.grow.seed, &source.grammar().look);
    opts.validate().map_err(|e| mesh_flag_error(&e))?;
    let print = print_size(&a, format)?;
    if format == Format::Stl {
        if opts.model != Model::Hermite {
            bail!(
                "--model {}: .stl output needs the hermite model (a welded bark)",
                opts.model.name()
            );
        }
        if a.mesh.junctions == Some(JunctionsArg::Shared) {
            bail!("--junctions shared: .stl output needs --junctions welded (a shared-ring bark is not a solid)");
        }
        opts.junctions = Junctions::Welded;
    }

    let grown = crate::source::grow(&source)?;
    grown.require_branches()?;
    let sk = grown.skeleton();
    a.animate.check_skeleton(sk.len())?;
    // Textures first: the leaf cards follow the atlas's grid.
    let t = Instant::now();
    let texturing = match choice {
        Some(c) if !c.is_empty() => Some(grown.textures(c).map_err(flag_error)?),
        _ => None,
    };
    let texture_time = t.elapsed();
    if let Some(d) = &dress {
        opts.leaves = d.leaves;
        opts.cards = opts.cards.with_crossed(d.crossed);
        if let Some((cols, rows)) = texturing.as_ref().and_then(|t| t.atlas_grid) {
            opts.cards = opts.cards.with_atlas(cols, rows);
        }
    }
    let pngs = texturing.as_ref().map(|t| &t.pngs);
    let t = Instant::now();
    let mut tree = grown.mesh(&opts).map_err(flag_error)?;
    // STL: the scale from the bark's height; thin branches thickened in model
    // units (a second pass, since thickening changes the height a little).
    let mut scale = 1.0f32;
    if let Some((height, min_radius)) = print {
        let tall = |m: &mesh::Mesh| {
            let (lo, hi) = m.bounds();
            let h = hi.y - lo.y;
            if h > 0.0 {
                h
            } else {
                (hi - lo).max_element().max(f32::MIN_POSITIVE)
            }
        };
        scale = height.map_or(1.0, |h| h / tall(&tree.bark));
        if let Some(r) = min_radius {
            opts.min_radius = r / scale;
            opts.validate().map_err(|e| mesh_flag_error(&e))?;
            tree = grown.mesh(&opts).map_err(flag_error)?;
            scale = height.map_or(1.0, |h| h / tall(&tree.bark));
        }
    }
    let lods = match a.lod {
        Some(n) => Some(
            grown
                .lods(&tree, &opts, n - 2, &mut sylva::pipeline::Silent)
                .map_err(flag_error)?,
        ),
        None => None,
    };
    let counts = grown.mesh_counts(&opts);
    let mesh_time = t.elapsed();
    let glb_opts = sylva::export::GlbOptions::default().with_compression(compression);
    grown
        .check_export_budget(&tree, &glb_opts)
        .map_err(flag_error)?;
    debug_assert_eq!(tree.bark.vertex_count() as u64, counts.bark_vertices);

    // The preview is rendered before any file is written, so a failure
    // (no adapter, say) leaves nothing behind.
    let mut preview = None;
    if let Some(path) = &a.png {
        let t = Instant::now();
        let gpu = sylva_render::Gpu::new().context("rendering the preview")?;
        let Size { width, height } = a.png_size;
        let img = sylva_render::preview(&gpu, &tree, sk.len(), width, height)
            .context("rendering the preview")?;
        preview = Some((path, img, t.elapsed()));
    }

    // The impostor too: drawn before anything is written.
    let t = Instant::now();
    let impostor = match &lods {
        Some(_) => {
            let imp = grown.impostor(&tree);
            let grid = texturing.as_ref().and_then(|t| t.atlas_grid);
            crate::lod::bake(&tree, &imp, pngs, grid, a.impostor_size)?.map(|p| (imp, p))
        }
        None => None,
    };
    let impostor_time = t.elapsed();

    // All outputs or none: each is moved into place at the commit.
    let t = Instant::now();
    let mut outputs = Outputs::new().with_sync(a.sync);
    let mut written = vec![a.output.clone()];
    let mut animated = None;
    let name = crate::lod::node_name(grown.name());
    let imp = impostor.as_ref().map(|(i, p)| (i, p));
    match (format, &mtl) {
        (Format::Glb, _) if a.animate.animate.is_some() => {
            let levels = lods.as_ref().map(|l| super::simulate::LodsOut {
                name: &name,
                lods: l,
                impostor: imp,
            });
            let line =
                a.animate
                    .write(&mut outputs, &out, &grown, &tree, pngs, compression, levels)?;
            animated = Some(line);
        }
        (Format::Obj, Some(mtl)) => {
            tree.write_obj_to(&mut outputs, &out, mtl, pngs)?;
            written.push(mtl.path().to_path_buf());
            written.extend(texture_files.iter().map(|f| f.path().to_path_buf()));
        }
        (Format::Stl, _) => tree.write_stl_to(&mut outputs, &out, scale)?,
        (Format::Glb, _) if lods.is_some() => {
            if let Some(l) = &lods {
                l.write_glb_to(&mut outputs, &out, &name, &tree, imp, pngs, &glb_opts)?;
            }
        }
        _ => tree.write_glb_to(&mut outputs, &out, pngs, &glb_opts)?,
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
            "hermite, L {}, R {}, {} junctions",
            opts.length_divisions,
            opts.radial_divisions,
            opts.junctions.name()
        ),
        Model::Rough => format!("rough, R {}", opts.radial_divisions),
    };
    println!(
        "bark:     {} vertices, {} triangles ({model})",
        tree.bark.vertex_count(),
        tree.bark.triangle_count()
    );
    println!(
        "leaves:   {} vertices, {} triangles ({} leafy branches x {}), {}",
        tree.leaves.vertex_count(),
        tree.leaves.triangle_count(),
        counts.leafy_branches,
        opts.leaves_density,
        match opts.leaves.resolve(opts.model) {
            LeafKind::Cards if opts.cards.crossed => "crossed cards",
            kind => kind.name(),
        }
    );
    if let (Some(t), Some(c)) = (&texturing, choice) {
        println!(
            "textures: {}, {} bytes of PNG ({})",
            describe(c, t.atlas_grid),
            t.pngs.byte_len(),
            ms(texture_time)
        );
    }
    if let Some(l) = &lods {
        let tri0 = tree.bark.triangle_count() + tree.leaves.triangle_count();
        println!(
            "lod:      {} {tri0} triangles",
            sylva::export::lod::level_name(&name, 0)
        );
        for (k, level) in l.levels.iter().enumerate() {
            println!(
                "          {} {} triangles ({:.1} % of LOD0; R {}, L {}, {} branches kept, none dropped thicker than {:.4}, {:.1} leaves merged into one)",
                sylva::export::lod::level_name(&name, k + 1),
                level.triangles(),
                100.0 * level.triangles() as f64 / tri0.max(1) as f64,
                level.radial_divisions,
                level.length_divisions,
                level.branches,
                level.cut_radius,
                level.leaf_merge
            );
        }
        match &impostor {
            Some((imp, _)) => println!(
                "          {} {} triangles (impostor: {} views of {px} x {px} px, drawn in {})",
                sylva::export::lod::level_name(&name, l.levels.len() + 1),
                imp.mesh.triangle_count(),
                imp.views.len(),
                ms(impostor_time),
                px = a.impostor_size,
            ),
            None => println!("          no impostor (no GPU adapter)"),
        }
    }
    let times = grown.times;
    println!(
        "time:     rewrite {}, turtle {}, simplify {}, mesh {}, write {}",
        ms(times.rewrite),
        ms(times.turtle),
        times.simplify.map_or("-".into(), ms),
        ms(mesh_time),
        ms(write_time)
    );
    if format == Format::Stl {
        let (lo, hi) = tree.bark.bounds();
        let size = (hi - lo) * scale;
        println!(
            "print:    {:.1} x {:.1} x {:.1} mm (scale {scale:.4} mm per unit)",
            size.x, size.y, size.z
        );
    }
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
