//! The search results: the dances that hold the posture, each looping its matched window, with
//! a button that adds the motion around the match to the composition.

use std::time::Duration;

use choreo_core::synth::SourceClip;

use super::{ADDED_LENGTH_S, ComposeTab};
use crate::gui::model::{AppAction, Edit, EditCommand, ProjectSession};
use crate::gui::tabs::TabContext;
use crate::gui::widgets::stick_figure::{FigureView, stick_figure_ui};
use crate::gui::workers::searchio::DanceMatch;

impl ComposeTab {
    pub(super) fn results_ui(
        &mut self,
        ui: &mut egui::Ui,
        ctx: &mut TabContext<'_>,
        project: &ProjectSession,
    ) {
        ui.horizontal(|ui| {
            ui.heading("Matching dances");
            if self.search_pending() {
                ui.spinner();
            }
        });
        let categories = ctx.services.categories();
        let before = self.settings.category.clone();
        ui.horizontal_wrapped(|ui| {
            ui.selectable_value(&mut self.settings.category, None, "All");
            for category in categories {
                ui.selectable_value(
                    &mut self.settings.category,
                    Some(category.as_str().to_owned()),
                    category.label(),
                );
            }
        });
        if before != self.settings.category {
            // Same posture, new filter: search again.
            self.searched = None;
        }
        if let Some(err) = &self.search_error {
            ui.colored_label(ui.visuals().error_fg_color, err);
        }
        // Only the result under the pointer plays its match; the others hold its first frame,
        // so the tab draws nothing new while nobody looks (no repaints while nothing changes).
        let playing = self.hovered_result.filter(|_| !ctx.reduce_motion);
        let time_s = ui.input(|i| i.time);
        let mut hovered = None;
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                for (rank, hit) in self.results.iter().enumerate() {
                    let row = ui.horizontal(|ui| {
                        let size = egui::vec2(56.0, 72.0);
                        match ctx.services.clip(hit.clip_id) {
                            Some(clip) => {
                                // Loop the matched window, 2 s around the best frame.
                                let window = hit.window_frames.max(1);
                                let offset = if playing == Some(rank) {
                                    ((time_s * f64::from(clip.fps)) as usize) % window
                                } else {
                                    0
                                };
                                let frame = (hit.start_frame + offset)
                                    .min(clip.frame_count().saturating_sub(1));
                                stick_figure_ui(
                                    ui,
                                    &clip.joint_positions(frame),
                                    FigureView::default(),
                                    size,
                                    &format!("Preview of {}", hit.name),
                                );
                            }
                            None => {
                                ui.allocate_exact_size(size, egui::Sense::hover());
                            }
                        }
                        ui.vertical(|ui| {
                            ui.strong(format!("{}. {}", rank + 1, hit.name));
                            ui.label(format!(
                                "{:.0} % similar · {}",
                                hit.similarity_pct,
                                hit.category.label()
                            ));
                            ui.weak(format!(
                                "at {:.1} s",
                                hit.start_frame as f32 / hit.fps.max(1.0)
                            ));
                        });
                        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                            if ui.button(format!("Add {}", hit.name)).clicked() {
                                let info = ctx
                                    .services
                                    .clips()
                                    .iter()
                                    .find(|c| c.clip_id == hit.clip_id)
                                    .cloned();
                                if let Some(info) = info {
                                    let (in_s, out_s) =
                                        hit.added_range_s(info.duration_s(), ADDED_LENGTH_S);
                                    ctx.actions.push(AppAction::Edit(Edit::done(
                                        EditCommand::AddClip {
                                            source: SourceClip::from_summary(&info),
                                            start_s: project.doc.next_start_s(),
                                            in_s,
                                            out_s,
                                        },
                                    )));
                                }
                            }
                        });
                    });
                    if row.response.contains_pointer() {
                        hovered = Some(rank);
                    }
                    ui.separator();
                }
                if self.results.is_empty() && !self.search_pending() {
                    ui.weak("Pose the mannequin to find dances that contain the posture.");
                }
            });
        if hovered != self.hovered_result {
            self.hovered_result = hovered;
            ui.ctx().request_repaint();
        } else if playing.is_some() {
            ui.ctx().request_repaint_after(Duration::from_millis(33));
        }
    }
}

impl DanceMatch {
    /// The part of the clip added to the composition: `length_s` centred on the matched window.
    pub fn added_range_s(&self, clip_duration_s: f32, length_s: f32) -> (f32, f32) {
        let fps = self.fps.max(1.0);
        let centre_s = (self.start_frame as f32 + self.window_frames as f32 * 0.5) / fps;
        let length_s = length_s.min(clip_duration_s);
        let in_s = (centre_s - length_s * 0.5).clamp(0.0, (clip_duration_s - length_s).max(0.0));
        (in_s, in_s + length_s)
    }
}
