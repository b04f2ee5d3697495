//! `sylva check FILE`: reads a .glb or .obj back and reports the mesh checks
//! of each mesh in it. Finds defects ([`Defects`], exit 1) when a mesh has
//! bad indices, non-finite values, degenerate or duplicate faces or
//! inconsistent winding, or when a mesh named `bark` is not closed (has
//! boundary edges); any other error (a file it cannot read or parse) exits 2.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use sylva::mesh::check::{check, CheckReport};

/// Arguments of `sylva check`.
#[derive(clap::Args)]
pub struct Args {
    /// A .glb or .obj file (as `sylva generate` writes them).
    pub file: PathBuf,
    /// Print the reports as JSON instead of text.
    #[arg(long)]
    pub json: bool,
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

/// The largest file read.
const MAX_FILE: u64 = 4 << 30;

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

/// Runs the command.
pub fn run(a: Args) -> Result<()> {
    let path = &a.file;
    let bytes = sylva::output::read_limited(path, MAX_FILE, "mesh file")?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let meshes = if bytes.starts_with(b"glTF") || ext.as_deref() == Some("glb") {
        sylva::export::read_glb(&bytes)
    } else if ext.as_deref() == Some("obj") {
        let text = std::str::from_utf8(&bytes)
            .with_context(|| format!("{} is not UTF-8 text", path.display()))?;
        sylva::export::read_obj(text)
    } else {
        bail!(
            "{}: not a GLB file and no .obj extension (use .glb or .obj)",
            path.display()
        );
    }
    .with_context(|| format!("reading {}", path.display()))?;
    if meshes.is_empty() {
        bail!("{}: no triangle mesh in the file", path.display());
    }
    let reports: Vec<_> = meshes.iter().map(|m| (m, check(&m.mesh))).collect();
    let mut failed = 0;
    if a.json {
        let v: Vec<_> = reports
            .iter()
            .map(|(m, r)| {
                let f = failures(&m.name, r);
                serde_json::json!({ "name": m.name, "ok": f.is_empty(), "report": r })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&v)?);
        failed = reports
            .iter()
            .filter(|(m, r)| !failures(&m.name, r).is_empty())
            .count();
    } else {
        println!("{}: {} mesh(es)", path.display(), meshes.len());
        for (m, r) in &reports {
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
                    "within 1e-6 of another",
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
