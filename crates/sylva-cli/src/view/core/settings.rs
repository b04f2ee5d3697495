//! The viewer's settings between runs: the last parameters (preset or file,
//! grammar text, every slider) and the camera, as a small JSON file in the
//! XDG config folder (`$XDG_CONFIG_HOME/sylva/view.json`, else
//! `~/.config/sylva/view.json`), written atomically.

use super::camera::Orbit;
use super::params::Params;
use crate::output::write_atomic;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Largest settings file read (the grammar text is the only big part).
const MAX_SETTINGS_BYTES: u64 = 16 << 20;

/// What is saved.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// Format version (1).
    pub version: u32,
    /// The tree and the wind.
    pub params: Params,
    /// The camera.
    pub camera: Option<Orbit>,
    /// The path typed in the file field.
    pub path_field: String,
}

/// The default settings file, if a config folder can be found.
pub fn default_path() -> Option<PathBuf> {
    let base = match std::env::var_os("XDG_CONFIG_HOME") {
        Some(d) if !d.is_empty() && Path::new(&d).is_absolute() => PathBuf::from(d),
        _ => PathBuf::from(std::env::var_os("HOME")?).join(".config"),
    };
    Some(base.join("sylva").join("view.json"))
}

/// Reads settings: `Ok(None)` when the file does not exist, an error
/// naming the file when it cannot be read or parsed.
pub fn load(path: &Path) -> Result<Option<Settings>> {
    match std::fs::metadata(path) {
        Ok(_) => {}
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
    let bytes = sylva::output::read_limited(path, MAX_SETTINGS_BYTES, "settings")?;
    let text =
        String::from_utf8(bytes).with_context(|| format!("{}: not UTF-8 text", path.display()))?;
    let mut s: Settings = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a viewer settings file", path.display()))?;
    s.params.sanitize();
    if let Some(c) = &mut s.camera {
        c.clamp();
    }
    Ok(Some(s))
}

/// Writes settings whole or not at all, creating the folder.
pub fn save(path: &Path, s: &Settings) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let json = serde_json::to_vec_pretty(s)?;
    write_atomic(path, |w| Ok(w.write_all(&json)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saves_and_loads_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("deep/er/view.json");
        assert_eq!(load(&path).unwrap(), None);
        let s = Settings {
            version: 1,
            params: Params::of_scene(sylva::scene::SceneId::B1),
            camera: Some(Orbit::default()),
            path_field: "trees/x.lsys".into(),
        };
        save(&path, &s).unwrap();
        assert_eq!(load(&path).unwrap(), Some(s));
        let names: Vec<_> = std::fs::read_dir(path.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(
            names,
            vec![std::ffi::OsString::from("view.json")],
            "no temporary left"
        );
        std::fs::write(&path, "{ not json").unwrap();
        let e = load(&path).unwrap_err().to_string();
        assert!(e.contains("view.json"), "{e}");
    }
}
