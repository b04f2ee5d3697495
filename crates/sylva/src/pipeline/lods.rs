//! Levels of detail on the pipeline: [`Grown::lods`] dresses the skeleton
//! at decreasing cost ([`crate::mesh::lod`]), budget-checked like one mesh,
//! and [`Lods`] writes them, with the impostor when a renderer drew its
//! atlas, into one `.glb`.

use super::{write_error, Error, Grown, Observer};
use crate::export::animated::{self, Clip};
use crate::export::{self, GlbOptions, ImpostorLevel, ImpostorPngs, TexturePngs};
use crate::mesh::lod::{self, Impostor, Level};
use crate::mesh::{MeshOptions, TreeMesh};
use crate::output::{Output, Outputs};

/// A tree's coarser mesh levels: 1, 2, ... after the full tree (level 0,
/// which the caller holds: [`Grown::mesh`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Lods {
    /// Levels 1, 2, ..., level k aiming at a 4^k-th of level 0's triangles.
    pub levels: Vec<Level>,
}

impl Grown {
    /// `count` coarser levels after `full`, the tree meshed with `opts`
    /// ([`lod::coarser`]); refused beforehand when they (at most a third of
    /// `full`) with their working copies, counted as `full` once more,
    /// would not fit the budget beside it.
    pub fn lods(
        &self,
        full: &TreeMesh,
        opts: &MeshOptions,
        count: u32,
        observer: &mut dyn Observer,
    ) -> Result<Lods, Error> {
        self.start_meshing(opts, 2, observer)?;
        let levels = lod::coarser(self.skeleton(), self.alpha(), opts, full, count)
            .map_err(|e| self.mesh_error(e))?;
        Ok(Lods { levels })
    }
}

impl Grown {
    /// The impostor of `full`, this tree's mesh, its planes through the
    /// first root's base ([`lod::impostor`]).
    pub fn impostor(&self, full: &TreeMesh) -> Impostor {
        let axis = self
            .skeleton()
            .nodes
            .first()
            .map_or(glam::Vec3::ZERO, |n| n.p0);
        lod::impostor(full, axis)
    }
}

impl Lods {
    /// The meshes of `full` (level 0) and of these levels after it.
    pub fn meshes<'a>(&'a self, full: &'a TreeMesh) -> Vec<&'a TreeMesh> {
        std::iter::once(full)
            .chain(self.levels.iter().map(|l| &l.mesh))
            .collect()
    }

    /// Writes `full` (level 0), these levels, then the impostor (its cards
    /// and atlas, [`Grown::impostor`] of `full`) when given, as one `.glb` at
    /// `out`, one of several outputs: nodes `<name>_LOD0`, `<name>_LOD1`,
    /// ... under a node `name`.
    #[allow(clippy::too_many_arguments)]
    pub fn write_glb_to(
        &self,
        outputs: &mut Outputs,
        out: &Output,
        name: &str,
        full: &TreeMesh,
        impostor: Option<(&Impostor, &ImpostorPngs)>,
        pngs: Option<&TexturePngs>,
        opts: &GlbOptions,
    ) -> Result<(), Error> {
        let meshes = self.meshes(full);
        let impostor = impostor.map(|(i, p)| ImpostorLevel {
            mesh: &i.mesh,
            pngs: p,
        });
        outputs
            .write(out, |w| {
                Ok(export::write_lod_glb(
                    name, &meshes, impostor, pngs, opts, w,
                )?)
            })
            .map_err(write_error(out.path()))
    }

    /// [`Lods::write_glb_to`] animated by `clip` (recorded from `grown`,
    /// the tree these levels are of): every mesh level skinned to one skin
    /// (rigged from `full` as `opts` say), the impostor static; returns the
    /// skin's joints.
    #[allow(clippy::too_many_arguments)]
    pub fn write_animated_glb_to(
        &self,
        grown: &Grown,
        outputs: &mut Outputs,
        out: &Output,
        name: &str,
        full: &TreeMesh,
        impostor: Option<(&Impostor, &ImpostorPngs)>,
        clip: &Clip,
        pngs: Option<&TexturePngs>,
        opts: &GlbOptions,
    ) -> Result<usize, Error> {
        grown.check_rig_budget(clip, opts)?;
        let meshes = self.meshes(full);
        let impostor = impostor.map(|(i, p)| ImpostorLevel {
            mesh: &i.mesh,
            pngs: p,
        });
        let glb =
            animated::encode_lods(grown.skeleton(), name, &meshes, impostor, clip, pngs, opts);
        grown.write_encoded(outputs, out, glb)
    }
}
