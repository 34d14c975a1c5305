//! The Compose tab (paper Fig. 11): posture input ([`posture`]) and motion search ([`results`])
//! on the left; the path canvas, the stage and the timing editor ([`editor`]) on the right. This
//! file holds the tab's state and its background work: the debounced search and re-baking.

mod editor;
mod posture;
mod results;
mod sensor;

use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use choreo_core::motion::Category;
use choreo_core::search::Doubt;

use super::{Tab, TabContext};
use crate::gui::model::ProjectSession;
use crate::gui::widgets::mannequin::Mannequin;
use crate::gui::widgets::panels;
use crate::gui::widgets::transport::Playback;
use crate::gui::workers::bake::{BakeWorker, Baked};
use crate::gui::workers::dbio::DbAccess;
use crate::gui::workers::searchio::{DanceMatch, SearchRequest, SearchWorker};
use crate::gui::workers::services::Services;
use crate::stage_bridge::StageView;

use posture::PostureInputs;
pub use posture::PostureKind;

/// Seconds a posture must stay still before it is searched.
const SEARCH_DEBOUNCE_S: f64 = 0.15;
/// A result is added as this much motion around the matched window, in seconds.
const ADDED_LENGTH_S: f32 = 4.0;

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
    pub results: Vec<DanceMatch>,
    /// The result row under the pointer last frame: the one whose preview plays.
    hovered_result: Option<usize>,
    search_error: Option<String>,
    baker: Option<BakeWorker>,
    /// The revision last sent to the baker.
    bake_requested: Option<u64>,
    pub baked: Option<Arc<Baked>>,
    bake_error: Option<String>,
    pub playback: Playback,
    pub selected: Option<usize>,
    /// The sensor the app was started with, as the last frame's context said.
    sensor_spec: Option<crate::live_posture::SensorSpec>,
}

impl ComposeTab {
    /// The tab's name.
    pub const NAME: &str = "Compose";

    /// The tab with the settings saved in `storage`.
    pub fn new(storage: Option<&dyn eframe::Storage>) -> Self {
        Self {
            settings: super::load_settings(storage, Self::NAME),
            inputs: PostureInputs::new(),
            searched: None,
            pending_since_s: None,
            searcher: None,
            search_sent: 0,
            search_answered: 0,
            results: Vec::new(),
            hovered_result: None,
            search_error: None,
            baker: None,
            bake_requested: None,
            baked: None,
            bake_error: None,
            playback: Playback::default(),
            selected: None,
            sensor_spec: None,
        }
    }

    /// Forgets view state tied to the previous project (selection, playhead, posture).
    fn reset_view(&mut self) {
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

    /// Background work after the frame: debounced search, re-bake after edits.
    fn background_work(
        &mut self,
        ctx: &egui::Context,
        services: &Services,
        project: &ProjectSession,
    ) {
        let now_s = ctx.input(|i| i.time);
        self.poll_jobs();
        let catalog = services.catalog();
        let sensor_wanted = self
            .sensor_spec
            .as_ref()
            .filter(|_| self.settings.posture == PostureKind::Sensor)
            .map(|spec| (spec, catalog.db_path.as_path()));
        self.inputs.sensor.follow(ctx, sensor_wanted);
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
                        // One view places a hidden hand anywhere.
                        doubt: (kind == PostureKind::Sensor).then(Doubt::one_hand),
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
    }
}

impl Tab for ComposeTab {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let project = ctx.project;
        egui::Panel::left("compose input")
            .frame(panels::side_panel_frame(ui.style()))
            .resizable(true)
            .default_size(360.0)
            .show(ui, |ui| {
                self.posture_ui(ui, ctx);
                ui.separator();
                self.results_ui(ui, ctx, project);
            });
        egui::CentralPanel::default()
            .frame(panels::central_panel_frame(ui.style()))
            .show(ui, |ui| self.editor_ui(ui, ctx));
    }

    fn after_frame(&mut self, ctx: &egui::Context, services: &Services, project: &ProjectSession) {
        self.background_work(ctx, services, project);
    }

    fn project_replaced(&mut self) {
        self.reset_view();
    }

    fn busy(&self, project: &ProjectSession) -> bool {
        self.search_pending() || self.bake_pending(project)
    }

    fn visitor_present(&self) -> bool {
        self.sensor_sees_visitor()
    }

    fn save(&self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, &super::settings_key(Self::NAME), &self.settings);
    }
}
