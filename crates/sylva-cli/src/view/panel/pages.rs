//! The Numbers page (counts, stage times, the UI's and the 3D view's frame
//! times, adapters, the 3D view's resolution) and the Export page (meshes
//! and PNGs, written exactly where the path field says).

use crate::view::app::{Shot, ViewerApp};
use crate::view::core::export;
use eframe::egui;
use std::path::PathBuf;

/// The hint of the 3D resolution slider.
const RESOLUTION_HINT: &str = "the highest fraction of the window's pixels the 3D view renders; \
it goes lower by itself while frames are slow";

impl ViewerApp {
    pub(super) fn numbers_section(&mut self, ui: &mut egui::Ui) {
        let (s, _) = self.readout();
        let ms = |d: std::time::Duration| format!("{:.1} ms", d.as_secs_f64() * 1e3);
        let view_ms = self.view.recent_ms();
        let scale = self.view.scale();
        let view_adapter = self.view.adapter();
        egui::Grid::new("numbers")
            .num_columns(2)
            .striped(true)
            .show(ui, |ui| {
                let kv = |ui: &mut egui::Ui, k: &str, v: String| {
                    ui.label(k);
                    ui.monospace(v);
                    ui.end_row();
                };
                if let Some(b) = &self.builds.built {
                    kv(ui, "symbols", b.symbols.to_string());
                    kv(
                        ui,
                        "nodes",
                        format!("{} (turtle: {})", b.nodes, b.raw_nodes),
                    );
                    let shown = match &b.detail {
                        Some(d) => format!("{} (full detail: {})", b.vertices, d.asked_vertices),
                        None => b.vertices.to_string(),
                    };
                    kv(ui, "vertices", shown);
                    kv(ui, "triangles", b.triangles.to_string());
                    kv(ui, "line segments", b.segments.to_string());
                    kv(ui, "rewrite", ms(b.times.rewrite));
                    kv(ui, "turtle", ms(b.times.turtle));
                    kv(ui, "simplify", ms(b.times.simplify));
                    kv(ui, "mesh", ms(b.times.mesh));
                }
                kv(
                    ui,
                    "UI frame",
                    format!("{:.2} ms, {:.0} fps", s.frame_ms, s.fps),
                );
                let cpu = if crate::view::core::stats::has_cpu_clock() {
                    format!("{:.2} ms/frame", s.thread_cpu_ms)
                } else {
                    "(no thread clock here)".into()
                };
                kv(ui, "UI thread CPU", cpu);
                kv(
                    ui,
                    "3D frame",
                    format!("{view_ms:.1} ms at {:.0}%", scale * 100.0),
                );
                ui.label("window adapter");
                ui.label(egui::RichText::new(&self.adapter).small());
                ui.end_row();
                ui.label("3D adapter");
                ui.label(egui::RichText::new(view_adapter.unwrap_or_default()).small());
                ui.end_row();
                ui.label("3D resolution").on_hover_text(RESOLUTION_HINT);
                ui.add(
                    egui::Slider::new(&mut self.view.resolution, 0.25..=1.0)
                        .step_by(0.05)
                        .custom_formatter(|v, _| format!("{:.0}%", v * 100.0)),
                );
                ui.end_row();
            });
    }

    pub(super) fn export_section(&mut self, ui: &mut egui::Ui) {
        let field = ui.add(
            egui::TextEdit::singleline(&mut self.export.path)
                .hint_text("output path")
                .desired_width(ui.available_width()),
        );
        self.place("export-path", &field);
        egui::Grid::new("export-grid")
            .num_columns(2)
            .show(ui, |ui| {
                ui.label("clip")
                    .on_hover_text("seconds of wind an animated .glb records");
                ui.add(
                    egui::DragValue::new(&mut self.export.seconds)
                        .range(0.1..=600.0)
                        .suffix(" s")
                        .update_while_editing(false),
                );
                ui.end_row();
                ui.label("fps")
                    .on_hover_text("frames per second of an animated .glb");
                ui.add(
                    egui::DragValue::new(&mut self.export.fps)
                        .range(1.0..=100.0)
                        .update_while_editing(false),
                );
                ui.end_row();
            });
        ui.horizontal_wrapped(|ui| {
            for (label, ext, animated) in export::MESH_FORMATS {
                let r = ui.button(*label);
                self.place(
                    &format!("export-{}", label.trim_start_matches('.').replace(' ', "-")),
                    &r,
                );
                if r.clicked() {
                    let p = with_extension(&self.export.path, ext);
                    self.export.path = p.to_string_lossy().to_string();
                    self.export_mesh(&p, *animated);
                }
            }
            let png = ui.button("PNG").on_hover_text(
                "the 3D view at full resolution (or the whole window, ticked below)",
            );
            self.place("export-png", &png);
            if png.clicked() {
                let p = with_extension(&self.export.path, "png");
                self.export.path = p.to_string_lossy().to_string();
                if self.export.whole_window {
                    let ctx = ui.ctx().clone();
                    self.request_shot(&ctx, Shot::Window(p));
                } else if self.builds.built.is_some() {
                    self.view.export_png(p);
                } else {
                    self.fail("no tree to export yet");
                }
            }
        });
        ui.checkbox(
            &mut self.export.whole_window,
            "PNG of the whole window (panel and overlays too)",
        );
    }

    /// Writes the tree on screen to `path`, saying how it went.
    fn export_mesh(&mut self, path: &std::path::Path, animated: bool) {
        let Some(b) = &self.builds.built else {
            self.fail("no tree to export yet");
            return;
        };
        let p = &self.params;
        let clip = animated.then(|| export::clip(self.export.seconds, self.export.fps));
        let result = export::mesh_of(b, p.seed, p.leaves_cutoff, p.leaves_density)
            .and_then(|m| export::export(path, b, &m, clip, p.wind.sim_params()));
        match result {
            Ok(msg) => self.say(msg),
            Err(e) => self.fail(format!("export failed: {e:#}")),
        }
    }
}

/// `path` with its extension set to `ext` (the name typed is kept otherwise).
fn with_extension(path: &str, ext: &str) -> PathBuf {
    let p = PathBuf::from(if path.trim().is_empty() {
        "tree"
    } else {
        path.trim()
    });
    p.with_extension(ext)
}
