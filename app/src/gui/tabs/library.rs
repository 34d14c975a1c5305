//! The Library tab: browse the motion database by category and name, preview a clip, import BVH
//! files or folders, export a clip.

use std::sync::Arc;

use egui_plot::{Line, Plot, PlotPoints, VLine};
use serde::{Deserialize, Serialize};

use choreo_core::db::{ClipId, ClipSummary};
use choreo_core::motion::{Category, Clip};

use choreo_core::synth::{CharacterChoice, SourceClip};

use super::{Tab, TabContext};
use crate::gui::model::{AppAction, ImportPick};
use crate::gui::widgets::panels;
use crate::gui::widgets::stage::{self, StageDancer};
use crate::gui::widgets::transport::{Playback, transport_ui};
use crate::gui::workers::bake::root_speed_points;
use crate::gui::workers::characters;
use crate::gui::workers::dbio::DbAccess;
use crate::gui::workers::services::ClipSlot;

/// Library settings kept between runs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LibraryState {
    /// Text the clip names must contain (case-insensitive).
    pub filter: String,
    /// Only this category (its identifier), or all.
    pub category: Option<String>,
    pub selected: Option<i64>,
    /// Who dances the preview.
    pub character: CharacterChoice,
    /// Camera and set of the preview stage.
    pub stage: crate::stage_bridge::StageView,
}

/// The Library tab.
pub struct LibraryTab {
    state: LibraryState,
    playback: Playback,
    /// Horizontal root speed per frame of the selected clip, for the plot.
    root_speed: Option<(ClipId, Vec<egui_plot::PlotPoint>)>,
}

impl LibraryTab {
    /// The tab's name.
    pub const NAME: &str = "Library";

    /// The tab with the settings saved in `storage`.
    pub fn new(storage: Option<&dyn eframe::Storage>) -> Self {
        Self {
            state: super::load_settings(storage, Self::NAME),
            playback: Playback::default(),
            root_speed: None,
        }
    }

    /// The selected clip.
    pub fn selected(&self) -> Option<ClipId> {
        self.state.selected.map(ClipId)
    }

    /// Selects a clip and rewinds the preview.
    pub fn select(&mut self, clip_id: ClipId, autoplay: bool) {
        self.state.selected = Some(clip_id.0);
        self.playback.time_s = 0.0;
        self.playback.playing = autoplay;
    }

    fn matches(&self, clip: &ClipSummary) -> bool {
        let filter = self.state.filter.trim().to_lowercase();
        (filter.is_empty()
            || clip.name.to_lowercase().contains(&filter)
            || clip.source.to_lowercase().contains(&filter))
            && self
                .state
                .category
                .as_deref()
                .is_none_or(|c| clip.category.as_str() == c)
    }

    fn list_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        ui.heading("Motion library");
        ui.add(
            egui::TextEdit::singleline(&mut self.state.filter)
                .hint_text("Search by name or source")
                .desired_width(f32::INFINITY),
        );
        let categories = ctx.services.categories();
        ui.horizontal_wrapped(|ui| {
            if ui
                .selectable_label(self.state.category.is_none(), "All")
                .clicked()
            {
                self.state.category = None;
            }
            for category in &categories {
                let id = category.as_str().to_owned();
                let count = ctx
                    .services
                    .clips()
                    .iter()
                    .filter(|c| &c.category == category)
                    .count();
                let selected = self.state.category.as_deref() == Some(&id);
                if ui
                    .selectable_label(selected, format!("{} ({count})", category.label()))
                    .clicked()
                {
                    self.state.category = Some(id);
                }
            }
        });
        ui.separator();
        if ctx.services.is_listing() {
            ui.spinner();
        }
        let row_h = ui.spacing().interact_size.y * 1.6;
        let visible: Vec<ClipSummary> = ctx
            .services
            .clips()
            .iter()
            .filter(|c| self.matches(c))
            .cloned()
            .collect();
        ui.weak(format!(
            "{} of {} clips",
            visible.len(),
            ctx.services.clips().len()
        ));
        let import_h = if ctx.kiosk { 0.0 } else { 150.0 };
        egui::ScrollArea::vertical()
            .max_height((ui.available_height() - import_h).max(120.0))
            .auto_shrink([false, false])
            .show_rows(ui, row_h, visible.len(), |ui, range| {
                for clip in &visible[range] {
                    let selected = self.state.selected == Some(clip.clip_id.0);
                    let response = ui.add_sized(
                        [ui.available_width(), row_h],
                        egui::Button::selectable(
                            selected,
                            format!(
                                "{}   ·   {}   ·   {:.1} s\n{}",
                                clip.name,
                                clip.category.label(),
                                clip.duration_s(),
                                clip.source
                            ),
                        ),
                    );
                    if response.clicked() {
                        self.select(clip.clip_id, !ctx.reduce_motion);
                    }
                }
            });
        if !ctx.kiosk {
            Self::import_ui(ui, ctx);
        }
    }

    fn import_ui(ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        ui.separator();
        if ctx.services.access() == DbAccess::ReadOnly {
            ui.weak("The database is open read-only.");
            return;
        }
        if let Some(run) = ctx.services.import() {
            let (done, total) = run.progress.counts();
            ui.add(
                egui::ProgressBar::new(run.progress.ratio())
                    .text(format!("Importing {done}/{total}")),
            );
            if ui.button("Cancel import").clicked() {
                ctx.services.cancel_import();
            }
            return;
        }
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("category for imports")
                .selected_text(Category::parse(&ctx.import.category).label().to_owned())
                .show_ui(ui, |ui| {
                    for category in Category::BUILT_IN {
                        ui.selectable_value(
                            &mut ctx.import.category,
                            category.as_str().to_owned(),
                            category.label(),
                        );
                    }
                });
        });
        ui.horizontal(|ui| {
            if ui.button("Import BVH files…").clicked() {
                ctx.actions.push(AppAction::ImportDialog(ImportPick::Files));
            }
            if ui.button("Import folder…").clicked() {
                ctx.actions
                    .push(AppAction::ImportDialog(ImportPick::Folder));
            }
        });
        let failures: Vec<_> = ctx
            .services
            .last_import
            .iter()
            .filter(|o| o.result.is_err())
            .collect();
        if !ctx.services.last_import.is_empty() {
            egui::CollapsingHeader::new(format!(
                "Last import: {} ok, {} failed",
                ctx.services.last_import.len() - failures.len(),
                failures.len()
            ))
            .default_open(!failures.is_empty())
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .max_height(80.0)
                    .show(ui, |ui| {
                        for outcome in &ctx.services.last_import {
                            match &outcome.result {
                                Ok(summary) => {
                                    ui.label(format!("ok {}: {summary}", outcome.path.display()));
                                }
                                Err(err) => {
                                    ui.colored_label(
                                        ui.visuals().error_fg_color,
                                        format!("failed {}: {err}", outcome.path.display()),
                                    );
                                }
                            }
                        }
                    });
            });
        }
    }

    fn preview_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let Some(clip_id) = self.selected() else {
            ui.centered_and_justified(|ui| {
                ui.label("Pick a clip to preview it on the stage.");
            });
            return;
        };
        let info = ctx
            .services
            .clips()
            .iter()
            .find(|c| c.clip_id == clip_id)
            .cloned();
        let clip = ctx.services.clip(clip_id);
        ui.horizontal(|ui| {
            ui.heading(info.as_ref().map_or("…", |i| i.name.as_str()));
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                let export_allowed = !ctx.kiosk || ctx.export_allowed;
                if export_allowed && ui.button("Export BVH…").clicked() {
                    ctx.actions.push(AppAction::ExportClip { clip_id });
                }
                if ui.button("Add to composition").clicked()
                    && let Some(info) = &info
                {
                    ctx.actions.push(AppAction::AddToComposition {
                        source: SourceClip::from_summary(info),
                    });
                }
            });
        });
        if let Some(info) = &info {
            ui.weak(format!(
                "{} · {:.1} s · {} frames at {} fps · {}",
                info.category.label(),
                info.duration_s(),
                info.frame_count,
                info.fps,
                info.source
            ));
        }
        match (clip, ctx.services.clip_slot(clip_id)) {
            (Some(clip), _) => self.clip_preview_ui(ui, ctx, clip_id, &clip),
            (None, Some(ClipSlot::Failed(err))) => {
                ui.colored_label(ui.visuals().error_fg_color, err);
            }
            _ => {
                ui.spinner();
            }
        }
    }

    fn clip_preview_ui(
        &mut self,
        ui: &mut egui::Ui,
        ctx: &mut TabContext<'_>,
        clip_id: ClipId,
        clip: &Arc<Clip>,
    ) {
        let duration_s = clip.duration_s();
        let clock_s = ui.input(|i| i.time);
        if self.playback.advance(clock_s, duration_s) {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(16));
        }
        let frame = self.playback.frame(clip.fps, clip.frame_count());
        let plot_h = 110.0;
        let stage_h = (ui.available_height() - plot_h - 60.0).max(160.0);
        let character = ctx
            .services
            .characters
            .stage_id(ui.ctx(), &self.state.character);
        let dancer = StageDancer {
            character,
            ..StageDancer::solo(clip.as_ref(), frame)
        };
        let stage = stage::stage_ui(
            ui,
            ctx.services.stage_backend(),
            &mut self.state.stage,
            &[dancer],
            egui::vec2(ui.available_width(), stage_h),
        );
        // The character picker sits in the stage's top-left corner.
        let picker = egui::Rect::from_min_size(
            stage.rect.left_top() + egui::vec2(6.0, 6.0),
            egui::vec2(200.0, 24.0),
        );
        let mut picker_ui = ui.new_child(egui::UiBuilder::new().max_rect(picker));
        let choices = ctx.services.characters.choices();
        egui::ComboBox::from_label("Dancer")
            .width(136.0)
            .selected_text(characters::label(&self.state.character))
            .show_ui(&mut picker_ui, |ui| {
                for (label, choice) in &choices {
                    ui.selectable_value(&mut self.state.character, choice.clone(), label);
                }
            });
        transport_ui(ui, &mut self.playback, duration_s);
        if self
            .root_speed
            .as_ref()
            .is_none_or(|(id, _)| *id != clip_id)
        {
            self.root_speed = Some((clip_id, root_speed_points(clip, 0.0)));
        }
        if let Some((_, points)) = &self.root_speed {
            Plot::new("root speed")
                .height(plot_h)
                .allow_scroll(false)
                .allow_zoom(false)
                .allow_drag(false)
                .y_axis_label("root m/s")
                .x_axis_label("s")
                .show(ui, |plot_ui| {
                    plot_ui.line(Line::new("root speed", PlotPoints::Borrowed(points)));
                    plot_ui.vline(VLine::new("playhead", f64::from(self.playback.time_s)));
                });
        }
    }
}

impl Tab for LibraryTab {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        egui::Panel::left("library list")
            .frame(panels::side_panel_frame(ui.style()))
            .resizable(true)
            .default_size(400.0)
            .show(ui, |ui| self.list_ui(ui, ctx));
        egui::CentralPanel::default()
            .frame(panels::central_panel_frame(ui.style()))
            .show(ui, |ui| self.preview_ui(ui, ctx));
    }

    fn save(&self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, &super::settings_key(Self::NAME), &self.state);
    }
}
