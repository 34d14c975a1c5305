//! The posture panel: where the search posture comes from — the mannequin posed on screen, a
//! frame of a database clip, a pose file, or a visitor tracked by a depth sensor
//! ([`super::sensor`]) — each a `PostureSource`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use choreo_core::db::ClipId;
use choreo_core::sensors::{FixedPosture, PostureSource};
use choreo_core::skeleton::JointPositions;

use super::ComposeTab;
use crate::gui::tabs::TabContext;
use crate::gui::widgets::mannequin::{Mannequin, mannequin_ui};
use crate::gui::widgets::stick_figure::{FigureView, stick_figure_ui};
use crate::gui::workers::jobs::Job;
use crate::gui::workers::searchio;

/// Where the search posture comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PostureKind {
    #[default]
    Mannequin,
    ClipFrame,
    PoseFile,
    /// The visitor in front of the depth sensor (`choreo --sensor …`).
    Sensor,
}

/// The posture sources and their editing state.
pub(super) struct PostureInputs {
    pub(super) mannequin: Mannequin,
    pub(super) mannequin_source: FixedPosture,
    clip_frame: Option<(ClipId, usize)>,
    clip_source: FixedPosture,
    file_path: String,
    pub(super) file_source: FixedPosture,
    pub(super) file_job: Option<Job<anyhow::Result<JointPositions>>>,
    pub(super) file_error: Option<String>,
    pub(super) sensor: super::sensor::SensorInput,
}

impl PostureInputs {
    pub(super) fn new() -> Self {
        let mannequin = Mannequin::default();
        let mut mannequin_source = FixedPosture::new("Mannequin");
        mannequin_source.set(mannequin.positions_m);
        Self {
            mannequin,
            mannequin_source,
            clip_frame: None,
            clip_source: FixedPosture::new("Clip frame"),
            file_path: String::new(),
            file_source: FixedPosture::new("Pose file"),
            file_job: None,
            file_error: None,
            sensor: super::sensor::SensorInput::default(),
        }
    }

    pub(super) fn source(&mut self, kind: PostureKind) -> &mut dyn PostureSource {
        match kind {
            PostureKind::Mannequin => &mut self.mannequin_source,
            PostureKind::ClipFrame => &mut self.clip_source,
            PostureKind::PoseFile => &mut self.file_source,
            PostureKind::Sensor => &mut self.sensor.source,
        }
    }
}

impl ComposeTab {
    pub(super) fn posture_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        ui.heading("Posture");
        ui.horizontal(|ui| {
            if self.sensor_spec.is_some() {
                ui.selectable_value(&mut self.settings.posture, PostureKind::Sensor, "Sensor");
            }
            ui.selectable_value(
                &mut self.settings.posture,
                PostureKind::Mannequin,
                "Mannequin",
            );
            ui.selectable_value(
                &mut self.settings.posture,
                PostureKind::ClipFrame,
                "Clip frame",
            );
            if !ctx.kiosk {
                ui.selectable_value(
                    &mut self.settings.posture,
                    PostureKind::PoseFile,
                    "Pose file",
                );
            }
        });
        match self.settings.posture {
            PostureKind::Mannequin => {
                let width = ui.available_width();
                let response = mannequin_ui(
                    ui,
                    &mut self.inputs.mannequin,
                    egui::vec2(width, width * 0.62),
                );
                if response.changed() {
                    self.inputs
                        .mannequin_source
                        .set(self.inputs.mannequin.positions_m);
                }
                if ui.button("Reset pose").clicked() {
                    self.inputs.mannequin = Mannequin::default();
                    self.inputs
                        .mannequin_source
                        .set(self.inputs.mannequin.positions_m);
                }
            }
            PostureKind::ClipFrame => self.clip_frame_ui(ui, ctx),
            PostureKind::PoseFile => self.pose_file_ui(ui),
            PostureKind::Sensor => self.sensor_ui(ui, ctx.kiosk),
        }
    }

    fn clip_frame_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let clips = ctx.services.clips().to_vec();
        let (mut clip_id, mut frame) = self
            .inputs
            .clip_frame
            .unwrap_or_else(|| (clips.first().map_or(ClipId(0), |c| c.clip_id), 0));
        let name = clips
            .iter()
            .find(|c| c.clip_id == clip_id)
            .map_or("—", |c| c.name.as_str());
        egui::ComboBox::from_label("Clip")
            .selected_text(name.to_owned())
            .height(300.0)
            .show_ui(ui, |ui| {
                for clip in &clips {
                    ui.selectable_value(&mut clip_id, clip.clip_id, &clip.name);
                }
            });
        if let Some(clip) = ctx.services.clip(clip_id) {
            let last = clip.frame_count().saturating_sub(1);
            ui.add(egui::Slider::new(&mut frame, 0..=last).text("frame"));
            frame = frame.min(last);
            let positions = clip.joint_positions(frame);
            let width = ui.available_width();
            stick_figure_ui(
                ui,
                &positions,
                FigureView::default(),
                egui::vec2(width, width * 0.6),
                "Clip frame posture",
            );
            if self.inputs.clip_frame != Some((clip_id, frame)) {
                self.inputs
                    .clip_source
                    .rename(format!("{} frame {frame}", clip.meta.name));
                self.inputs.clip_source.set(positions);
            }
            self.inputs.clip_frame = Some((clip_id, frame));
        } else {
            ui.spinner();
        }
    }

    fn pose_file_ui(&mut self, ui: &mut egui::Ui) {
        ui.label("A pose JSON file (21 joint positions in metres):");
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.inputs.file_path)
                    .hint_text("path/to/pose.json"),
            );
            if ui.button("Load").clicked() && self.inputs.file_job.is_none() {
                let path = PathBuf::from(self.inputs.file_path.trim());
                self.inputs.file_job = Some(Job::spawn("pose-file", ui.ctx(), move || {
                    searchio::load_pose(&path)
                }));
            }
        });
        if let Some(err) = &self.inputs.file_error {
            ui.colored_label(ui.visuals().error_fg_color, err);
        }
        if let Some(sample) = self.inputs.file_source.latest() {
            let width = ui.available_width();
            stick_figure_ui(
                ui,
                &sample.positions_m,
                FigureView::default(),
                egui::vec2(width, width * 0.6),
                "Pose file posture",
            );
        }
    }
}
