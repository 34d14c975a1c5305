//! The Compose tab (paper Fig. 11): posture input and motion search on the left; the stage, the
//! path canvas and the timing editor on the right.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use egui_plot::{Corner, Legend, Line, Plot, PlotPoints, VLine};
use serde::{Deserialize, Serialize};

use choreo_core::db::ClipId;
use choreo_core::motion::Category;
use choreo_core::sensors::{FixedPosture, PostureSource};
use choreo_core::skeleton::JointPositions;

use super::{Tab, TabContext, TabId};
use crate::gui::AppAction;
use crate::gui::commands::{Edit, EditCommand};
use crate::gui::jobs::Job;
use crate::gui::preview::{self, StageDancer};
use crate::gui::project::{ClipRef, Mirror, ProjectSession};
use crate::gui::searchio::{self, SearchHit, SearchRequest, SearchWorker};
use crate::gui::services::{DbAccess, Services};
use crate::gui::synthio::{self, BakeWorker, Baked};
use crate::gui::widgets::dancers::{DancersView, dancers_panel_height, dancers_ui};
use crate::gui::widgets::mannequin::{Mannequin, mannequin_ui};
use crate::gui::widgets::path_canvas::{PathView, path_canvas_ui};
use crate::gui::widgets::stick_figure::{FigureView, stick_figure_ui};
use crate::gui::widgets::timeline::{TimelineView, timeline_ui};
use crate::gui::widgets::transport::{Playback, transport_ui};
use crate::stage_bridge::StageView;

/// Seconds a posture must stay still before it is searched.
const SEARCH_DEBOUNCE_S: f64 = 0.15;
/// Default blend gap before a newly added clip, in seconds.
const ADD_GAP_S: f32 = 0.5;
/// A result is added as this much motion around the matched window, in seconds.
const ADDED_LENGTH_S: f32 = 4.0;

/// Where the search posture comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum PostureKind {
    #[default]
    Mannequin,
    ClipFrame,
    PoseFile,
}

/// Compose settings kept between runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ComposeSettings {
    pub posture: PostureKind,
    pub bpm: f32,
    pub snap_to_beat: bool,
    /// Only search this category (identifier), or all.
    pub category: Option<String>,
    /// Camera and set of the compose stage.
    pub stage: StageView,
}

impl Default for ComposeSettings {
    fn default() -> Self {
        Self {
            posture: PostureKind::Mannequin,
            bpm: 120.0,
            snap_to_beat: false,
            category: None,
            stage: StageView::default(),
        }
    }
}

/// The posture sources and their editing state.
struct PostureInputs {
    mannequin: Mannequin,
    mannequin_source: FixedPosture,
    clip_frame: Option<(ClipId, usize)>,
    clip_source: FixedPosture,
    file_path: String,
    file_source: FixedPosture,
    file_job: Option<Job<anyhow::Result<JointPositions>>>,
    file_error: Option<String>,
}

impl PostureInputs {
    fn new() -> Self {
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
        }
    }

    fn source(&mut self, kind: PostureKind) -> &mut dyn PostureSource {
        match kind {
            PostureKind::Mannequin => &mut self.mannequin_source,
            PostureKind::ClipFrame => &mut self.clip_source,
            PostureKind::PoseFile => &mut self.file_source,
        }
    }
}

/// The Compose tab.
pub struct ComposeTab {
    settings: ComposeSettings,
    inputs: PostureInputs,
    /// The posture timestamp (and source) last sent to the search, and when it last changed.
    searched: Option<(PostureKind, f64)>,
    pending_since_s: Option<f64>,
    searcher: Option<SearchWorker>,
    /// Number of the last query sent, and of the last one answered.
    search_sent: u64,
    search_answered: u64,
    pub results: Vec<SearchHit>,
    search_error: Option<String>,
    baker: Option<BakeWorker>,
    /// The revision last sent to the baker.
    bake_requested: Option<u64>,
    pub baked: Option<Arc<Baked>>,
    bake_error: Option<String>,
    export_job: Option<Job<anyhow::Result<PathBuf>>>,
    /// How the last export ended: the file written, or why not.
    pub last_export: Option<Result<PathBuf, String>>,
    pub playback: Playback,
    pub selected: Option<usize>,
}

impl ComposeTab {
    /// The tab with persisted settings.
    pub fn new(settings: ComposeSettings) -> Self {
        Self {
            settings,
            inputs: PostureInputs::new(),
            searched: None,
            pending_since_s: None,
            searcher: None,
            search_sent: 0,
            search_answered: 0,
            results: Vec::new(),
            search_error: None,
            baker: None,
            bake_requested: None,
            baked: None,
            bake_error: None,
            export_job: None,
            last_export: None,
            playback: Playback::default(),
            selected: None,
        }
    }

    /// Settings to persist.
    pub fn settings(&self) -> &ComposeSettings {
        &self.settings
    }

    /// Forgets view state tied to the previous project (selection, playhead, posture).
    pub fn reset_view(&mut self) {
        self.selected = None;
        self.playback = Playback::default();
        self.baked = None;
        self.bake_requested = None;
        self.inputs.mannequin = Mannequin::default();
        self.inputs
            .mannequin_source
            .set(self.inputs.mannequin.positions_m);
    }

    /// Whether the shown bake is older than the project.
    pub fn bake_pending(&self, project: &ProjectSession) -> bool {
        self.baked
            .as_ref()
            .is_none_or(|b| b.revision != project.revision)
    }

    /// Whether a search is running or waiting to run.
    pub fn search_pending(&self) -> bool {
        self.search_sent != self.search_answered || self.pending_since_s.is_some()
    }

    /// Exports the composed dance to BVH or, for a `.glb` path, glTF (baked on a worker thread).
    pub fn export_dance(
        &mut self,
        ctx: &egui::Context,
        services: &Services,
        project: &ProjectSession,
        path: PathBuf,
    ) {
        let doc = project.doc.clone();
        let db_path = services.catalog().db_path.clone();
        let access = DbAccess::ReadOnly;
        self.export_job = Some(Job::spawn("export-dance", ctx, move || {
            synthio::export_dance(&db_path, access, &doc, &path)?;
            Ok(path)
        }));
    }

    /// Background work after the frame: debounced search, re-bake after edits, exports.
    pub fn after_frame(
        &mut self,
        ctx: &egui::Context,
        services: &Services,
        project: &ProjectSession,
    ) {
        let now_s = ctx.input(|i| i.time);
        self.poll_jobs();
        // Search when the posture changed and then held still for the debounce time.
        let kind = self.settings.posture;
        if let Some(sample) = self.inputs.source(kind).latest() {
            let key = (kind, sample.timestamp_s);
            if self.searched != Some(key) {
                let since = *self.pending_since_s.get_or_insert(now_s);
                if now_s - since >= SEARCH_DEBOUNCE_S {
                    self.pending_since_s = None;
                    self.searched = Some(key);
                    let request = SearchRequest {
                        posture_m: sample.positions_m,
                        category: self.settings.category.as_deref().map(Category::parse),
                    };
                    self.start_search(ctx, services, request);
                } else {
                    ctx.request_repaint_after(Duration::from_secs_f64(
                        SEARCH_DEBOUNCE_S - (now_s - since),
                    ));
                }
            }
        }
        // Re-bake whenever the composition changed (the worker skips stale requests).
        if self.bake_requested != Some(project.revision) {
            if self.baker.is_none() {
                match BakeWorker::spawn(ctx, services.catalog().db_path.clone(), DbAccess::ReadOnly)
                {
                    Ok(worker) => self.baker = Some(worker),
                    Err(err) => self.bake_error = Some(format!("{err:#}")),
                }
            }
            if let Some(baker) = &self.baker {
                baker.request(project.revision, &project.doc);
                self.bake_requested = Some(project.revision);
            }
        }
    }

    fn start_search(&mut self, ctx: &egui::Context, services: &Services, request: SearchRequest) {
        if self.searcher.is_none() {
            match SearchWorker::spawn(ctx, services.catalog().db_path.clone(), DbAccess::ReadOnly) {
                Ok(worker) => self.searcher = Some(worker),
                Err(err) => self.search_error = Some(format!("{err:#}")),
            }
        }
        if let Some(searcher) = &self.searcher {
            self.search_sent += 1;
            searcher.request(self.search_sent, request, services.catalog());
        }
    }

    fn poll_jobs(&mut self) {
        if let Some((sequence, result)) = self.searcher.as_ref().and_then(SearchWorker::poll) {
            // The worker answers only the newest of the queries it found waiting.
            self.search_answered = sequence;
            match result {
                Ok(hits) => {
                    self.results = hits;
                    self.search_error = None;
                }
                Err(err) => self.search_error = Some(format!("{err:#}")),
            }
        }
        if let Some(result) = self.baker.as_ref().and_then(BakeWorker::poll) {
            match result {
                Ok(baked) => {
                    self.baked = Some(Arc::new(baked));
                    self.bake_error = None;
                }
                Err(err) => self.bake_error = Some(format!("{err:#}")),
            }
        }
        if let Some(job) = &mut self.inputs.file_job
            && let Some(result) = job.poll()
        {
            self.inputs.file_job = None;
            match result {
                Ok(positions) => {
                    self.inputs.file_source.set(positions);
                    self.inputs.file_error = None;
                }
                Err(err) => self.inputs.file_error = Some(format!("{err:#}")),
            }
        }
        if let Some(job) = &mut self.export_job
            && let Some(result) = job.poll()
        {
            self.export_job = None;
            self.bake_error = result
                .as_ref()
                .err()
                .map(|e| format!("export failed: {e:#}"));
            self.last_export = Some(result.map_err(|e| format!("{e:#}")));
        }
    }

    fn posture_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        ui.heading("Posture");
        ui.horizontal(|ui| {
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

    fn results_ui(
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
        let time_s = if ctx.reduce_motion {
            0.0
        } else {
            ui.input(|i| i.time)
        };
        let mut any_animated = false;
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                for (rank, hit) in self.results.iter().enumerate() {
                    ui.horizontal(|ui| {
                        let size = egui::vec2(56.0, 72.0);
                        match ctx.services.clip(hit.clip_id) {
                            Some(clip) => {
                                // Loop the matched window, 2 s around the best frame.
                                let window = hit.window_frames.max(1);
                                let offset = ((time_s * f64::from(clip.fps)) as usize) % window;
                                let frame = (hit.start_frame + offset)
                                    .min(clip.frame_count().saturating_sub(1));
                                stick_figure_ui(
                                    ui,
                                    &clip.joint_positions(frame),
                                    FigureView::default(),
                                    size,
                                    &format!("Preview of {}", hit.name),
                                );
                                any_animated = !ctx.reduce_motion;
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
                                            clip: ClipRef::from_info(&info),
                                            start_s: next_start_s(project),
                                            in_s,
                                            out_s,
                                        },
                                    )));
                                }
                            }
                        });
                    });
                    ui.separator();
                }
                if self.results.is_empty() && !self.search_pending() {
                    ui.weak("Pose the mannequin to find dances that contain the posture.");
                }
            });
        if any_animated {
            ui.ctx().request_repaint_after(Duration::from_millis(33));
        }
    }

    fn editor_ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let project = ctx.project;
        let duration_s = project
            .doc
            .duration_s()
            .max(self.baked.as_ref().map_or(0.0, |b| b.duration_s()));
        let dt = ui.input(|i| i.stable_dt).min(0.1);
        if self.playback.advance(dt, duration_s) {
            ui.ctx().request_repaint_after(Duration::from_millis(16));
        }
        let mut edits = Vec::new();
        let timeline_h = 150.0;
        let plot_h = 90.0;
        let dancers_h = dancers_panel_height(project.doc.dancers.len());
        // The rest: transport and tool rows, spacing.
        let rows_h = 30.0;
        let top_h = (ui.available_height() - timeline_h - plot_h - dancers_h - rows_h).max(200.0);
        ui.horizontal(|ui| {
            let canvas_w = (ui.available_width() * 0.48).max(240.0);
            let baked = self.baked.clone();
            let curve = baked
                .as_ref()
                .map_or_else(Vec::new, |b| b.path_curve_m.clone());
            let dancer = baked
                .as_ref()
                .and_then(|b| b.root_on_floor(self.playback.time_s));
            let formation_m: Vec<(glam::Vec2, egui::Color32)> = baked
                .as_ref()
                .map(|b| {
                    let time_s = self.playback.time_s;
                    project
                        .doc
                        .dancers
                        .iter()
                        .enumerate()
                        .skip(1)
                        .filter_map(|(i, d)| {
                            let (mut at_m, _) = b.root_on_floor(time_s - d.delay_s)?;
                            if d.mirror == Mirror::Yes {
                                at_m.x = -at_m.x;
                            }
                            let [r, g, bl] = preview::TINTS[i % preview::TINTS.len()];
                            let colour = egui::Rgba::from_rgb(r, g, bl).into();
                            Some((at_m + d.offset_m, colour))
                        })
                        .collect()
                })
                .unwrap_or_default();
            let view = PathView {
                raw_points_m: &project.doc.raw_path_m,
                curve_m: &curve,
                control_points_m: &project.doc.control_points_m,
                dancer,
                formation_m: &formation_m,
            };
            path_canvas_ui(ui, &view, egui::vec2(canvas_w, top_h), &mut edits);
            let dance = baked.as_ref().and_then(|b| b.clip.clone());
            let mut dancers = Vec::new();
            if let (Some(baked), Some(clip)) = (&baked, &dance) {
                for dancer in &project.doc.dancers {
                    // A canon dancer holds the first pose until its delay has passed.
                    let Some(frame) = baked.frame_at(self.playback.time_s - dancer.delay_s) else {
                        continue;
                    };
                    dancers.push(StageDancer {
                        clip: clip.as_ref(),
                        frame,
                        character: ctx
                            .services
                            .characters
                            .stage_id(ui.ctx(), &dancer.character),
                        offset_m: glam::Vec3::new(dancer.offset_m.x, 0.0, dancer.offset_m.y),
                        mirror: dancer.mirror,
                    });
                }
            }
            // The set belongs to the project (saved, undoable); camera moves do not.
            self.settings.stage.preset = preview::preset_from_key(&project.doc.stage);
            preview::stage_ui(
                ui,
                ctx.services.stage_backend(),
                &mut self.settings.stage,
                &dancers,
                egui::vec2(ui.available_width(), top_h),
            );
            let stage = preview::preset_key(self.settings.stage.preset);
            if stage != project.doc.stage {
                edits.push(Edit::done(EditCommand::SetStage { stage }));
            }
        });
        ui.horizontal(|ui| {
            transport_ui(ui, &mut self.playback, duration_s);
        });
        let states: Vec<_> = project
            .doc
            .dancers
            .iter()
            .map(|d| ctx.services.characters.state(&d.character))
            .collect();
        let choices = ctx.services.characters.choices();
        let asked = dancers_ui(
            ui,
            &DancersView {
                dancers: &project.doc.dancers,
                choices: &choices,
                states: &states,
                file_dialogs: !ctx.kiosk,
            },
            &mut edits,
        );
        if let Some(dancer) = asked.load_character_for {
            ctx.actions.push(AppAction::LoadCharacterDialog { dancer });
        }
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
                    !project.doc.raw_path_m.is_empty(),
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
        let blocks = project.doc.timeline_blocks();
        let view = TimelineView {
            blocks: &blocks,
            playhead_s: self.playback.time_s,
            beat_s: self
                .settings
                .snap_to_beat
                .then(|| 60.0 / self.settings.bpm.max(1.0)),
            selected: self.selected,
        };
        let output = timeline_ui(ui, &view, &mut edits);
        if let Some(seek_s) = output.seek_s {
            self.playback.time_s = seek_s;
        }
        if let Some(index) = output.clicked {
            self.selected = Some(index);
        }
        if self.selected.is_some_and(|i| i >= blocks.len()) {
            self.selected = None;
        }
        if let Some(baked) = &self.baked {
            Plot::new("blend weights")
                .height(plot_h)
                .allow_scroll(false)
                .allow_zoom(false)
                .allow_drag(false)
                .include_y(0.0)
                .include_y(1.0)
                .y_axis_label("m/s · weight")
                .legend(Legend::default().position(Corner::RightTop))
                .show(ui, |plot_ui| {
                    plot_ui.line(Line::new(
                        "root speed m/s",
                        PlotPoints::from(baked.root_speed_points()),
                    ));
                    plot_ui.line(Line::new(
                        "blend weight",
                        PlotPoints::from(baked.blend_weight_points()),
                    ));
                    plot_ui.vline(VLine::new("playhead", f64::from(self.playback.time_s)));
                });
        }
        // Delete removes the selected clip when no text field has focus.
        if ui.input(|i| i.key_pressed(egui::Key::Delete))
            && ui.ctx().memory(|m| m.focused().is_none())
            && let Some(index) = self.selected.take()
        {
            edits.push(Edit::done(EditCommand::RemoveClip { index }));
        }
        if ui.input(|i| i.key_pressed(egui::Key::Space))
            && ui.ctx().memory(|m| m.focused().is_none())
        {
            self.playback.playing = !self.playback.playing;
        }
        ctx.actions.extend(edits.into_iter().map(AppAction::Edit));
    }
}

/// Where a newly added clip goes: after the last one, with a blend gap.
fn next_start_s(project: &ProjectSession) -> f32 {
    if project.doc.clips.is_empty() {
        0.0
    } else {
        project.doc.duration_s() + ADD_GAP_S
    }
}

impl Tab for ComposeTab {
    fn id(&self) -> TabId {
        TabId::Compose
    }

    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let project = ctx.project;
        egui::Panel::left("compose input")
            .resizable(true)
            .default_size(360.0)
            .show(ui, |ui| {
                self.posture_ui(ui, ctx);
                ui.separator();
                self.results_ui(ui, ctx, project);
            });
        egui::CentralPanel::default().show(ui, |ui| self.editor_ui(ui, ctx));
    }
}

impl SearchHit {
    /// The part of the clip added to the composition: `length_s` centred on the matched window.
    pub fn added_range_s(&self, clip_duration_s: f32, length_s: f32) -> (f32, f32) {
        let fps = self.fps.max(1.0);
        let centre_s = (self.start_frame as f32 + self.window_frames as f32 * 0.5) / fps;
        let length_s = length_s.min(clip_duration_s);
        let in_s = (centre_s - length_s * 0.5).clamp(0.0, (clip_duration_s - length_s).max(0.0));
        (in_s, in_s + length_s)
    }
}
