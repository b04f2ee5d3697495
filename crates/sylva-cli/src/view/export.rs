//! Export from the window (temporary: filled in once `sylva::export` lands).

use super::app::ViewerApp;
use std::path::Path;

/// (button label, extension, animated) of the mesh formats offered.
pub const MESH_FORMATS: &[(&str, &str, bool)] = &[];

impl ViewerApp {
    /// Writes the tree on screen to `path`.
    pub(super) fn export_mesh(&mut self, path: &Path, _animated: bool) {
        self.say(format!("{}: mesh export is not available", path.display()));
    }
}
