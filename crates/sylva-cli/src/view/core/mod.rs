//! The viewer's logic that needs no window toolkit, so another front end
//! could reuse it: the parameters and their text ([`params`], [`text`],
//! [`brackets`]), generation off the UI thread ([`worker`]), the 3D view's
//! own render thread ([`render`]), the wind ([`motion`]), the orbit camera
//! ([`camera`]), timing ([`stats`]), settings ([`settings`]) and exports
//! ([`export`]). Nothing here imports egui or eframe.

pub mod brackets;
pub mod camera;
pub mod export;
pub mod motion;
pub mod params;
pub mod render;
pub mod settings;
pub mod stats;
pub mod text;
pub mod worker;
