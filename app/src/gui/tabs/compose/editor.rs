//! The composition editor: the path canvas beside the stage, the transport, the dancers of the
//! formation, the tool row, the timing editor and the root-speed / blend-weight plot.

use std::time::Duration;

use super::ComposeTab;
use crate::gui::model::{AppAction, Edit, EditCommand, ProjectSession};
use crate::gui::tabs::TabContext;
use crate::gui::widgets::dance_plot::dance_plot_ui;
use crate::gui::widgets::dancers::{DancersView, dancers_rows_height, dancers_ui};
use crate::gui::widgets::path_canvas::{PathView, path_canvas_ui};
use crate::gui::widgets::stage::{self, StageDancer, TINTS};
use crate::gui::widgets::timeline::{TimelineBlock, TimelineView, timeline_ui};
use crate::gui::widgets::transport::transport_ui;

/// Heights of the editor's fixed rows, in points.
const TIMELINE_H: f32 = 150.0;
const PLOT_H: f32 = 90.0;

/// Share of the editor's height the dancers' rows may take before they scroll.
const DANCERS_MAX_SHARE: f32 = 0.2;

impl ComposeTab {
    pub(super) fn editor_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let project = ctx.project;
        let duration_s = project
            .doc
            .duration_s()
            .max(self.baked.as_ref().map_or(0.0, |b| b.duration_s()));
        let clock_s = ui.input(|i| i.time);
        if self.playback.advance(clock_s, duration_s) {
            ui.ctx().request_repaint_after(Duration::from_millis(16));
        }
        let mut edits = Vec::new();
        // The rows of buttons (transport, dancers' title, tools) are as tall as the style's
        // controls: touch-sized in a kiosk.
        let row_h = ui.spacing().interact_size.y + ui.spacing().item_spacing.y;
        let rows_max_h = DANCERS_MAX_SHARE * ui.available_height();
        let dancers_h = dancers_rows_height(ui, project.doc.formation.dancers().len())
            .min(rows_max_h)
            + ui.spacing().item_spacing.y;
        // A kiosk's visitors have no use for the root-speed plot; the stage gets its room.
        let plot_h = if ctx.kiosk { 0.0 } else { PLOT_H };
        let top_h =
            (ui.available_height() - TIMELINE_H - plot_h - dancers_h - 3.0 * row_h).max(200.0);
        ui.horizontal(|ui| self.path_and_stage_ui(ui, ctx, top_h, &mut edits));
        ui.horizontal(|ui| {
            transport_ui(ui, &mut self.playback, duration_s);
        });
        let states: Vec<_> = project
            .doc
            .formation
            .dancers()
            .iter()
            .map(|d| ctx.services.characters.state(&d.character))
            .collect();
        let choices = ctx.services.characters.choices();
        let asked = dancers_ui(
            ui,
            &DancersView {
                dancers: project.doc.formation.dancers(),
                choices: &choices,
                states: &states,
                file_dialogs: !ctx.kiosk,
                rows_max_h,
            },
            &mut edits,
        );
        if let Some(dancer) = asked.load_character_for {
            ctx.actions.push(AppAction::LoadCharacterDialog { dancer });
        }
        self.tools_ui(ui, ctx, &mut edits);
        self.timing_ui(ui, project, &mut edits);
        if let Some(baked) = &self.baked
            && !ctx.kiosk
        {
            dance_plot_ui(ui, baked, self.playback.time_s, plot_h);
        }
        // Delete removes the selected clip, Space plays and pauses, when no text field has focus.
        let unfocused = ui.ctx().memory(|m| m.focused().is_none());
        if unfocused
            && ui.input(|i| i.key_pressed(egui::Key::Delete))
            && let Some(index) = self.selected.take()
        {
            edits.push(Edit::done(EditCommand::RemoveClip { index }));
        }
        if unfocused && ui.input(|i| i.key_pressed(egui::Key::Space)) {
            self.playback.playing = !self.playback.playing;
        }
        ctx.actions.extend(edits.into_iter().map(AppAction::Edit));
    }

    /// The path canvas (with the formation under the playhead) and the stage, side by side.
    fn path_and_stage_ui(
        &mut self,
        ui: &mut egui::Ui,
        ctx: &mut TabContext<'_>,
        height: f32,
        edits: &mut Vec<Edit>,
    ) {
        let project = ctx.project;
        let canvas_w = (ui.available_width() * 0.48).max(240.0);
        let baked = self.baked.clone();
        let time_s = self.playback.time_s;
        let curve = baked
            .as_ref()
            .map_or_else(Vec::new, |b| b.path_curve_m.clone());
        let dancer = baked.as_ref().and_then(|b| b.root_on_floor(time_s));
        let formation_m: Vec<(glam::Vec2, egui::Color32)> = baked
            .as_ref()
            .map(|b| {
                project
                    .doc
                    .formation
                    .dancers()
                    .iter()
                    .enumerate()
                    .skip(1)
                    .filter_map(|(i, d)| {
                        let (at_m, _) = b.root_on_floor(d.source_time_s(time_s))?;
                        let [r, g, bl] = TINTS[i % TINTS.len()];
                        Some((
                            d.place_on_floor_m(at_m),
                            egui::Rgba::from_rgb(r, g, bl).into(),
                        ))
                    })
                    .collect()
            })
            .unwrap_or_default();
        let view = PathView {
            drawn_points_m: &project.doc.drawn_points_m,
            curve_m: &curve,
            control_points_m: &project.doc.control_points_m,
            dancer,
            formation_m: &formation_m,
        };
        path_canvas_ui(ui, &view, egui::vec2(canvas_w, height), edits);
        let dance = baked.as_ref().and_then(|b| b.clip.clone());
        let mut dancers = Vec::new();
        if let (Some(baked), Some(clip)) = (&baked, &dance) {
            for dancer in project.doc.formation.dancers() {
                // A canon dancer holds the first pose until its delay has passed.
                let Some(frame) = baked.frame_at(dancer.source_time_s(time_s)) else {
                    continue;
                };
                dancers.push(StageDancer {
                    clip: clip.as_ref(),
                    frame,
                    character: ctx
                        .services
                        .characters
                        .stage_id(ui.ctx(), &dancer.character),
                    offset_m: dancer.offset_world_m(),
                    mirror: dancer.mirror,
                });
            }
        }
        // The set belongs to the project (saved, undoable); camera moves do not.
        self.settings.stage.preset = stage::parse_preset(&project.doc.stage);
        stage::stage_ui(
            ui,
            ctx.services.stage_backend(),
            &mut self.settings.stage,
            &dancers,
            egui::vec2(ui.available_width(), height),
        );
        let stage = stage::preset_key(self.settings.stage.preset);
        if stage != project.doc.stage {
            edits.push(Edit::done(EditCommand::SetStage { stage }));
        }
    }

    /// Tempo, snapping, and the buttons that act on the composition.
    fn tools_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>, edits: &mut Vec<Edit>) {
        let project = ctx.project;
        ui.horizontal(|ui| {
            ui.label("Tempo");
            ui.add(
                egui::DragValue::new(&mut self.settings.bpm)
                    .range(40.0..=240.0)
                    .suffix(" BPM"),
            );
            ui.checkbox(&mut self.settings.snap_to_beat, "Snap to beat");
            if ui
                .add_enabled(self.selected.is_some(), egui::Button::new("Remove clip"))
                .clicked()
                && let Some(index) = self.selected.take()
            {
                edits.push(Edit::done(EditCommand::RemoveClip { index }));
            }
            if ui
                .add_enabled(
                    !project.doc.drawn_points_m.is_empty(),
                    egui::Button::new("Clear path"),
                )
                .clicked()
            {
                edits.push(Edit::done(EditCommand::ClearPath));
            }
            if ui
                .add_enabled(project.undo.can_undo(), egui::Button::new("Undo"))
                .clicked()
            {
                ctx.actions.push(AppAction::Undo);
            }
            if ui
                .add_enabled(project.undo.can_redo(), egui::Button::new("Redo"))
                .clicked()
            {
                ctx.actions.push(AppAction::Redo);
            }
            if (!ctx.kiosk || ctx.export_allowed)
                && ui
                    .add_enabled(
                        !project.doc.clips.is_empty(),
                        egui::Button::new("Export dance…"),
                    )
                    .clicked()
            {
                ctx.actions.push(AppAction::ExportDance);
            }
            if let Some(err) = self.bake_error.as_ref() {
                ui.colored_label(ui.visuals().error_fg_color, err);
            }
        });
    }

    /// The timing editor; clicks select a clip or move the playhead.
    fn timing_ui(&mut self, ui: &mut egui::Ui, project: &ProjectSession, edits: &mut Vec<Edit>) {
        let blocks: Vec<TimelineBlock> = project
            .doc
            .clips
            .iter()
            .map(TimelineBlock::from_placement)
            .collect();
        let view = TimelineView {
            blocks: &blocks,
            playhead_s: self.playback.time_s,
            beat_s: self
                .settings
                .snap_to_beat
                .then(|| 60.0 / self.settings.bpm.max(1.0)),
            selected: self.selected,
        };
        let output = timeline_ui(ui, &view, edits);
        if let Some(seek_s) = output.seek_s {
            self.playback.time_s = seek_s;
        }
        if let Some(index) = output.clicked {
            self.selected = Some(index);
        }
        if self.selected.is_some_and(|i| i >= blocks.len()) {
            self.selected = None;
        }
    }
}
