//! `sylva check FILE`: reads a .glb, .obj or binary .stl back and reports the
//! mesh checks of each mesh in it, and for the bark its Euler characteristic,
//! components, self-intersecting face pairs and whether it is a closed
//! 2-manifold; for a .glb also its materials (textures' images, alpha mode,
//! sides) and the extensions it requires (quantized and meshopt-compressed
//! files are decoded). Finds defects ([`Defects`], exit 1) when a mesh has bad
//! indices, non-finite values, degenerate or duplicate faces or inconsistent
//! winding, or when a mesh named `bark` is not closed (has boundary edges);
//! any other error (a file it cannot read or parse) exits 2.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use sylva::budget::Budget;
use sylva::mesh::check::{check, solid_of, CheckReport};

/// Arguments of `sylva check`.
#[derive(clap::Args)]
pub struct Args {
    /// A .glb, .obj or .stl file (as `sylva generate` writes them).
    pub file: PathBuf,
    /// Print the reports as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub memory: crate::source::MemoryArg,
}

/// The finding of a check that ran: some meshes have defects (exit 1, where
/// every other error of `check` exits 2).
#[derive(Debug, thiserror::Error)]
#[error("{path}: {failed} of {total} mesh(es) failed the checks")]
pub struct Defects {
    /// The file checked.
    pub path: String,
    /// Meshes with defects.
    pub failed: usize,
    /// Meshes in the file.
    pub total: usize,
}

/// The largest file read: a GLB's length field is 32 bits.
const MAX_FILE: u64 = u32::MAX as u64;

/// Bytes `sylva check` holds per byte of the file it checks, at most: the
/// file, the meshes read from it and the checks' edge lists and vertex grid
/// (about 4.4 for a file `sylva generate` wrote).
pub const BYTES_PER_FILE_BYTE: u64 = 6;

/// What the first bytes say the file is.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Kind {
    Glb,
    Obj,
    Stl,
}

/// Reads the file to check with a bound (the memory budget's share and the
/// GLB format's own), failing at its first chunk when the content cannot be
/// what it claims: no `glTF` magic, a GLB longer than its header says, NUL
/// bytes or bad UTF-8 in an OBJ.
fn read_mesh_file(path: &Path, budget: Budget) -> Result<(Kind, Vec<u8>)> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let by_budget = budget.bytes() / BYTES_PER_FILE_BYTE;
    let limit = by_budget.min(MAX_FILE);
    let over = |size: u64| {
        anyhow::anyhow!(
            "{}: {} bytes to check, over the {} that fit the memory budget of {budget} \
             (checking holds about {BYTES_PER_FILE_BYTE} bytes per byte of the file)",
            path.display(),
            size,
            by_budget
        )
    };
    if let Ok(m) = std::fs::metadata(path) {
        if m.is_file() && m.len() > by_budget {
            return Err(over(m.len()));
        }
    }
    let mut kind = None;
    let mut text_ok = 0usize;
    let check = &mut |b: &[u8], _: usize| -> Result<(), String> {
        if kind.is_none() && (b.len() >= 4 || ext.is_some()) {
            kind = Some(if b.starts_with(b"glTF") || ext.as_deref() == Some("glb") {
                Kind::Glb
            } else if ext.as_deref() == Some("obj") {
                Kind::Obj
            } else if ext.as_deref() == Some("stl") {
                Kind::Stl
            } else {
                return Err(
                    "not a GLB file and no .obj or .stl extension (use .glb, .obj or .stl)".into(),
                );
            });
        }
        match kind {
            Some(Kind::Glb) if b.len() >= 4 && !b.starts_with(b"glTF") => {
                Err("not a GLB file (no `glTF` magic at its start)".into())
            }
            Some(Kind::Glb) if b.len() >= 12 => {
                let declared = u32::from_le_bytes(b[8..12].try_into().expect("4 bytes")) as u64;
                if declared > limit {
                    Err(format!(
                        "invalid GLB: its header declares {declared} bytes, over the {limit} that can be checked"
                    ))
                } else if b.len() as u64 > declared {
                    Err(format!(
                        "invalid GLB: more bytes than the {declared} its header declares"
                    ))
                } else {
                    Ok(())
                }
            }
            Some(Kind::Obj) => {
                if let Some(i) = b[text_ok..].iter().position(|&c| c == 0) {
                    return Err(format!(
                        "byte {} is NUL: binary data, not OBJ text",
                        text_ok + i
                    ));
                }
                match std::str::from_utf8(&b[text_ok..]) {
                    Ok(_) => text_ok = b.len(),
                    // A character cut at the chunk's end: checked with the next one.
                    Err(e) if e.error_len().is_none() => text_ok += e.valid_up_to(),
                    Err(e) => {
                        return Err(format!(
                            "byte {} is not UTF-8: not OBJ text",
                            text_ok + e.valid_up_to()
                        ))
                    }
                }
                Ok(())
            }
            _ => Ok(()),
        }
    };
    let bytes = match sylva::output::read_checked(path, limit, "mesh file", check) {
        Err(sylva::output::ReadError::TooLarge { .. }) if limit == by_budget => {
            return Err(over(limit + 1).context("reading stopped at the limit"))
        }
        r => r?,
    };
    let kind = match kind {
        Some(k) => k,
        None if bytes.starts_with(b"glTF") || ext.as_deref() == Some("glb") => Kind::Glb,
        None if ext.as_deref() == Some("obj") => Kind::Obj,
        None if ext.as_deref() == Some("stl") => Kind::Stl,
        None => bail!(
            "{}: not a GLB file and no .obj or .stl extension (use .glb, .obj or .stl)",
            path.display()
        ),
    };
    Ok((kind, bytes))
}

/// The defects that fail the check, as (name, count).
fn failures(name: &str, r: &CheckReport) -> Vec<(&'static str, usize)> {
    let mut f = vec![
        ("bad indices", r.bad_indices),
        ("non-finite values", r.non_finite),
        ("degenerate faces", r.degenerate_faces),
        ("duplicate faces", r.duplicate_faces),
        ("inconsistently wound edges", r.inconsistent_edges),
    ];
    if name == "bark" {
        f.push(("boundary edges", r.boundary_edges));
    }
    f.retain(|&(_, n)| n > 0);
    f
}

/// One material in words: its textures' images, alpha mode and sides.
fn material_line(m: &sylva::export::MaterialInfo) -> String {
    let image = |what: &str, i: &Option<sylva::export::ImageInfo>| {
        i.as_ref().map(|i| {
            format!(
                "{what} {}x{} {} ({} bytes)",
                i.width, i.height, i.mime_type, i.bytes
            )
        })
    };
    let mut parts: Vec<String> = [
        image("base colour", &m.base_color),
        image("normal map", &m.normal),
    ]
    .into_iter()
    .flatten()
    .collect();
    if parts.is_empty() {
        parts.push("flat colour".into());
    }
    parts.push(match (m.alpha_mode.as_str(), m.alpha_cutoff) {
        ("MASK", c) => format!("alpha MASK at {}", c.unwrap_or(0.5)),
        (mode, _) => format!("alpha {mode}"),
    });
    if m.double_sided {
        parts.push("double-sided".into());
    }
    format!("{}: {}", m.name, parts.join(", "))
}

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let path = &a.file;
    let (kind, bytes) = read_mesh_file(path, a.memory.budget())?;
    let meshes = match kind {
        Kind::Glb => sylva::export::read_glb(&bytes),
        Kind::Obj => {
            let text = std::str::from_utf8(&bytes)
                .with_context(|| format!("{} is not UTF-8 text", path.display()))?;
            sylva::export::read_obj(text)
        }
        Kind::Stl => sylva::export::read_stl(&bytes),
    }
    .with_context(|| format!("reading {}", path.display()))?;
    if meshes.is_empty() {
        bail!("{}: no triangle mesh in the file", path.display());
    }
    let (materials, extensions) = match kind {
        Kind::Glb => (
            sylva::export::read_glb_materials(&bytes)
                .with_context(|| format!("reading {}", path.display()))?,
            sylva::export::read_glb_extensions(&bytes)
                .with_context(|| format!("reading {}", path.display()))?,
        ),
        Kind::Obj | Kind::Stl => (Vec::new(), Vec::new()),
    };
    let reports: Vec<_> = meshes.iter().map(|m| (m, check(&m.mesh))).collect();
    // The bark's topology and self-intersections.
    let solids: Vec<_> = reports
        .iter()
        .map(|(m, r)| (m.name == "bark").then(|| solid_of(&m.mesh, r)))
        .collect();
    let mut failed = 0;
    if a.json {
        let v: Vec<_> = reports
            .iter()
            .zip(&solids)
            .map(|((m, r), s)| {
                let f = failures(&m.name, r);
                // The mesh's material (a .glb's, of the same name), or null.
                let material = materials.iter().find(|mat| mat.name == m.name);
                serde_json::json!({
                    "name": m.name,
                    "ok": f.is_empty(),
                    "report": r,
                    "solid": s,
                    "material": material,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        failed = reports
            .iter()
            .filter(|(m, r)| !failures(&m.name, r).is_empty())
            .count();
    } else {
        println!("{}: {} mesh(es)", path.display(), meshes.len());
        for ((m, r), s) in reports.iter().zip(&solids) {
            println!(
                "{}: {} vertices, {} triangles",
                m.name, r.vertices, r.triangles
            );
            let rows = [
                ("boundary edges", r.boundary_edges, "edges of one face"),
                (
                    "non-manifold edges",
                    r.non_manifold_edges,
                    "edges of 3+ faces: in a hermite bark, the rings shared at branch points",
                ),
                (
                    "inconsistent winding",
                    r.inconsistent_edges,
                    "edges whose faces disagree",
                ),
                ("duplicate faces", r.duplicate_faces, ""),
                ("degenerate faces", r.degenerate_faces, "zero area"),
                (
                    "duplicate vertices",
                    r.duplicate_vertices,
                    "within 1e-6 of another with the same uv",
                ),
                (
                    "seam splits",
                    r.seam_splits,
                    "same position, different uv: welded for the topology, not a defect",
                ),
                ("non-finite values", r.non_finite, ""),
                ("bad indices", r.bad_indices, ""),
            ];
            for (what, n, note) in rows {
                if note.is_empty() || n == 0 {
                    println!("  {what:<22} {n}");
                } else {
                    println!("  {what:<22} {n} ({note})");
                }
            }
            if let Some(s) = s {
                println!(
                    "  {:<22} {}",
                    "euler characteristic", s.euler_characteristic
                );
                println!("  {:<22} {}", "components", s.components);
                println!(
                    "  {:<22} {} (faces that cross without sharing a vertex)",
                    "self-intersecting", s.self_intersecting_pairs
                );
                println!(
                    "  {:<22} {}",
                    "non-manifold vertices", s.non_manifold_vertices
                );
                println!("  {:<22} {:.6}", "volume", s.volume);
                let verdict = if s.closed_manifold {
                    "a closed, consistently oriented 2-manifold"
                } else {
                    "not a closed 2-manifold"
                };
                println!("  {:<22} {verdict}", "surface");
            }
            let f = failures(&m.name, r);
            if f.is_empty() {
                let closed = if r.boundary_edges == 0 {
                    "closed, "
                } else {
                    "open, "
                };
                println!("  => ok ({closed}consistently wound)");
            } else {
                failed += 1;
                let list: Vec<_> = f.iter().map(|(w, n)| format!("{n} {w}")).collect();
                println!("  => FAILED: {}", list.join(", "));
            }
        }
    }
    if !a.json && !materials.is_empty() {
        println!("materials:");
        for m in &materials {
            println!("  {}", material_line(m));
        }
    }
    if !a.json && !extensions.is_empty() {
        // read_glb decoded what these extensions encode, or refused the file.
        println!("requires: {} (decoded)", extensions.join(", "));
    }
    if failed > 0 {
        return Err(Defects {
            path: path.display().to_string(),
            failed,
            total: meshes.len(),
        }
        .into());
    }
    Ok(())
}
