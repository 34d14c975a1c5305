//! The UI's access to the motion database and the engines: every database read, import, export
//! and search runs on a worker thread; the UI asks, polls once per frame, and shows what arrived.

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use choreo_core::db::{ClipId, ClipSummary};
use choreo_core::motion::{Category, Clip};
use choreo_core::synth::Project;

use super::bake;
use super::characters::CharacterShelf;
use super::dbio::{self, Catalog, DbAccess, FileOutcome, ImportResult, MapChoice};
use super::jobs::{Job, Progress};
use super::mapping::MapReview;
use crate::gui::model::{MapAction, Message};

/// Whether the 3D stage renderer is registered with egui's wgpu renderer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StageBackend {
    Wgpu,
    /// No wgpu (or the stage failed to initialise): the flat fallback view.
    Flat,
}

/// A clip being loaded, loaded, or failed.
#[derive(Clone, Debug)]
pub enum ClipSlot {
    Loading,
    Ready(Arc<Clip>),
    Failed(String),
}

/// An import in progress.
#[derive(Debug)]
pub struct ImportRun {
    pub progress: Progress,
    job: Job<ImportResult>,
    request: ImportRequest,
}

/// Files to import, and how.
#[derive(Clone, Debug)]
struct ImportRequest {
    paths: Vec<PathBuf>,
    category: Category,
    map: MapChoice,
    /// A follow-up of the last import (files its dialog mapped): the outcomes join its report.
    follow_up: bool,
}

/// Database access for the UI.
pub struct Services {
    access: DbAccess,
    catalog: Arc<Catalog>,
    list_job: Option<Job<anyhow::Result<Vec<ClipSummary>>>>,
    list_error: Option<String>,
    load_requests: Sender<ClipId>,
    loaded: Receiver<(ClipId, Result<Clip, String>)>,
    clips: HashMap<ClipId, ClipSlot>,
    import: Option<ImportRun>,
    /// Imports of mapped files waiting for the one running.
    import_queue: VecDeque<ImportRequest>,
    /// Per-file results of the last finished import (with the files its dialog mapped since).
    pub last_import: Vec<FileOutcome>,
    /// The files the last import paused for a joint map, and the map being chosen.
    map_review: Option<MapReview>,
    exports: Vec<Job<anyhow::Result<Vec<PathBuf>>>>,
    /// How the last finished export ended: the files written, or why not.
    pub last_export: Option<Result<Vec<PathBuf>, String>>,
    stage_backend: StageBackend,
    /// Characters for the stage's dancers.
    pub characters: CharacterShelf,
    /// Messages raised outside `poll` (start-up), handed out by the next `poll`.
    pending: Vec<Message>,
}

impl Services {
    /// Opens the database at `db_path` (listing runs in the background), registers the stage
    /// for egui's pass (single-sampled, with `egui_depth_bits` of depth) and offers the robot
    /// character at `robot_path`.
    pub fn open(
        ctx: &egui::Context,
        db_path: &Path,
        access: DbAccess,
        render_state: Option<&egui_wgpu::RenderState>,
        egui_depth_bits: u8,
        robot_path: Option<PathBuf>,
    ) -> Self {
        let (stage_backend, stage_error) = match render_state.map(|rs| {
            let pass = choreo_stage::EguiPass {
                depth_format: egui_wgpu::depth_format_from_bits(egui_depth_bits, 0),
                ..choreo_stage::EguiPass::color_only(rs.target_format)
            };
            crate::stage_bridge::register_stage(rs, pass)
        }) {
            Some(Ok(())) => (StageBackend::Wgpu, None),
            Some(Err(err)) => (
                StageBackend::Flat,
                Some(format!("the 3D stage is off: {err:#}")),
            ),
            None => (StageBackend::Flat, None),
        };
        let (load_requests, requests) = channel::<ClipId>();
        let (done, loaded) = channel();
        let loader_path = db_path.to_path_buf();
        let loader_ctx = ctx.clone();
        // One loader thread with its own connection serves clip loads in request order.
        let spawned = std::thread::Builder::new()
            .name("clip-loader".to_owned())
            .spawn(move || {
                let mut db: Option<choreo_core::db::MotionDb> = None;
                for clip_id in requests {
                    let result =
                        dbio::load_clip(&mut db, &loader_path, DbAccess::ReadOnly, clip_id)
                            .map_err(|e| format!("{e:#}"));
                    if done.send((clip_id, result)).is_err() {
                        break;
                    }
                    loader_ctx.request_repaint();
                }
            });
        let list_error = spawned
            .err()
            .map(|e| format!("starting the clip loader: {e}"));
        let mut services = Self {
            access,
            catalog: Arc::new(Catalog {
                db_path: db_path.to_path_buf(),
                clips: Vec::new(),
            }),
            list_job: None,
            list_error,
            load_requests,
            loaded,
            clips: HashMap::new(),
            import: None,
            import_queue: VecDeque::new(),
            last_import: Vec::new(),
            map_review: None,
            exports: Vec::new(),
            last_export: None,
            stage_backend,
            characters: CharacterShelf::new(
                render_state
                    .filter(|_| stage_backend == StageBackend::Wgpu)
                    .cloned(),
                robot_path,
            ),
            pending: stage_error
                .map(|text| Message {
                    text,
                    is_error: true,
                })
                .into_iter()
                .collect(),
        };
        services.refresh(ctx);
        services
    }

    /// Re-reads the clip list.
    pub fn refresh(&mut self, ctx: &egui::Context) {
        let path = self.catalog.db_path.clone();
        // Reading never opens the file for writing (that would switch a bundled database to
        // WAL mode); only imports do.
        self.list_job = Some(Job::spawn("list-clips", ctx, move || {
            dbio::list_clips(&path, DbAccess::ReadOnly)
        }));
    }

    /// The current clip list snapshot.
    pub fn catalog(&self) -> Arc<Catalog> {
        Arc::clone(&self.catalog)
    }

    /// The clips, in database order.
    pub fn clips(&self) -> &[ClipSummary] {
        &self.catalog.clips
    }

    /// The categories that have clips, sorted, each once.
    pub fn categories(&self) -> Vec<Category> {
        let mut categories: Vec<Category> =
            self.clips().iter().map(|c| c.category.clone()).collect();
        categories.sort();
        categories.dedup();
        categories
    }

    /// True until the first clip list arrived.
    pub fn is_listing(&self) -> bool {
        self.list_job.as_ref().is_some_and(Job::is_running)
    }

    /// How stages are drawn.
    pub fn stage_backend(&self) -> StageBackend {
        self.stage_backend
    }

    /// Whether the database is writable.
    pub fn access(&self) -> DbAccess {
        self.access
    }

    /// The clip's display name (its id if unknown).
    pub fn clip_name(&self, clip_id: ClipId) -> String {
        self.catalog
            .clip(clip_id)
            .map_or_else(|| format!("clip-{clip_id}"), |c| c.name.clone())
    }

    /// The decoded clip if loaded; otherwise requests it and returns `None` for now.
    pub fn clip(&mut self, clip_id: ClipId) -> Option<Arc<Clip>> {
        match self.clips.get(&clip_id) {
            Some(ClipSlot::Ready(clip)) => Some(Arc::clone(clip)),
            Some(ClipSlot::Loading | ClipSlot::Failed(_)) => None,
            None => {
                self.clips.insert(clip_id, ClipSlot::Loading);
                self.load_requests.send(clip_id).ok();
                None
            }
        }
    }

    /// The load state of a clip, without requesting it.
    pub fn clip_slot(&self, clip_id: ClipId) -> Option<&ClipSlot> {
        self.clips.get(&clip_id)
    }

    /// Whether any requested clip is still loading.
    pub fn is_loading_clips(&self) -> bool {
        self.clips.values().any(|s| matches!(s, ClipSlot::Loading))
    }

    /// The import in progress.
    pub fn import(&self) -> Option<&ImportRun> {
        self.import.as_ref()
    }

    /// Starts importing `paths` (files or folders) with `category`; files the automatic mapping
    /// is unsure of wait for the mapping dialog ([`Self::map_review`]).
    pub fn start_import(&mut self, ctx: &egui::Context, paths: Vec<PathBuf>, category: Category) {
        if self.access == DbAccess::ReadOnly || self.import.is_some() || self.map_review.is_some() {
            return;
        }
        self.run_import(
            ctx,
            ImportRequest {
                paths,
                category,
                map: MapChoice::Automatic,
                follow_up: false,
            },
        );
    }

    fn run_import(&mut self, ctx: &egui::Context, request: ImportRequest) {
        if self.import.is_some() {
            self.import_queue.push_back(request);
            return;
        }
        let progress = Progress::default();
        let worker_progress = progress.clone();
        let db_path = self.catalog.db_path.clone();
        let worker_request = request.clone();
        let job = Job::spawn("import", ctx, move || {
            dbio::import(
                &db_path,
                &worker_request.paths,
                &worker_request.category,
                &worker_request.map,
                &worker_progress,
            )
        });
        self.import = Some(ImportRun {
            progress,
            job,
            request,
        });
    }

    /// The files an import paused for a joint map, while any is undecided.
    pub fn map_review(&self) -> Option<&MapReview> {
        self.map_review.as_ref()
    }

    /// Carries out what the mapping dialog asked for (saving aside: the app does that).
    pub fn map_action(&mut self, ctx: &egui::Context, action: MapAction) {
        let Some(review) = &mut self.map_review else {
            return;
        };
        let map = review.draft().and_then(|d| d.map().ok());
        let category = review.category.clone();
        match action {
            MapAction::Choose { joint, part, point } => review.choose(ctx, joint, part, point),
            MapAction::Import | MapAction::UseForRemaining => {
                let Some(map) = map else {
                    return;
                };
                let mut paths = Vec::new();
                if action == MapAction::UseForRemaining {
                    paths = review.take_remaining();
                }
                paths.splice(0..0, review.finish(ctx));
                self.run_import(
                    ctx,
                    ImportRequest {
                        paths,
                        category,
                        map: MapChoice::Use(Box::new(map)),
                        follow_up: true,
                    },
                );
            }
            MapAction::Skip => {
                if let Some(path) = review.finish(ctx) {
                    self.report_follow_up(vec![FileOutcome {
                        path,
                        result: Err("skipped: no joint map chosen".to_owned()),
                    }]);
                }
            }
            MapAction::SaveDialog | MapAction::SaveTo(_) => {}
        }
        if !review_open(self.map_review.as_ref()) {
            self.map_review = None;
        }
    }

    /// Adds outcomes to the last import's report.
    fn report_follow_up(&mut self, outcomes: Vec<FileOutcome>) {
        self.last_import.extend(outcomes);
        self.last_import.sort_by(|a, b| a.path.cmp(&b.path));
    }

    /// Asks the running import to stop after the current file.
    pub fn cancel_import(&self) {
        if let Some(run) = &self.import {
            run.progress.cancel();
        }
    }

    /// Exports a clip to a BVH file.
    pub fn export_clip(&mut self, ctx: &egui::Context, clip_id: ClipId, path: PathBuf) {
        let db_path = self.catalog.db_path.clone();
        let access = DbAccess::ReadOnly;
        self.exports.push(Job::spawn("export-clip", ctx, move || {
            dbio::export_clip(&db_path, access, clip_id, &path)?;
            Ok(vec![path])
        }));
    }

    /// Bakes `project` from scratch and exports the dance with its formation to `path` (`.glb`,
    /// else BVH files, one per dancer).
    pub fn export_dance(&mut self, ctx: &egui::Context, project: Project, path: PathBuf) {
        let db_path = self.catalog.db_path.clone();
        self.exports.push(Job::spawn("export-dance", ctx, move || {
            bake::export_dance(&db_path, DbAccess::ReadOnly, &project, &path)
        }));
    }

    /// Collects finished background work; returns messages for the status bar.
    pub fn poll(&mut self, ctx: &egui::Context) -> Vec<Message> {
        let mut messages = std::mem::take(&mut self.pending);
        messages.extend(self.characters.poll());
        if let Some(job) = &mut self.list_job
            && let Some(result) = job.poll()
        {
            self.list_job = None;
            match result {
                Ok(clips) => {
                    self.catalog = Arc::new(Catalog {
                        db_path: self.catalog.db_path.clone(),
                        clips,
                    });
                    self.list_error = None;
                }
                Err(err) => {
                    let text = format!("{err:#}");
                    self.list_error = Some(text.clone());
                    messages.push(Message {
                        text,
                        is_error: true,
                    });
                }
            }
        }
        while let Ok((clip_id, result)) = self.loaded.try_recv() {
            let slot = match result {
                Ok(clip) => ClipSlot::Ready(Arc::new(clip)),
                Err(text) => {
                    messages.push(Message {
                        text: text.clone(),
                        is_error: true,
                    });
                    ClipSlot::Failed(text)
                }
            };
            self.clips.insert(clip_id, slot);
        }
        if let Some(run) = &mut self.import
            && let Some(result) = run.job.poll()
        {
            let cancelled = run.progress.is_cancelled();
            if let Some(run) = self.import.take() {
                messages.push(self.import_finished(ctx, result, run.request, cancelled));
            }
            self.refresh(ctx);
            if let Some(next) = self.import_queue.pop_front() {
                self.run_import(ctx, next);
            }
        }
        if let Some(review) = &mut self.map_review {
            let failed = review.poll(ctx);
            self.report_follow_up(failed);
            if !review_open(self.map_review.as_ref()) {
                self.map_review = None;
            }
        }
        let mut finished = Vec::new();
        self.exports.retain_mut(|job| match job.poll() {
            Some(result) => {
                finished.push(result.map_err(|err| format!("export failed: {err:#}")));
                false
            }
            None => job.is_running(),
        });
        for result in finished {
            messages.push(match &result {
                Ok(files) => Message {
                    text: format!(
                        "Exported {}",
                        files
                            .iter()
                            .map(|f| f.display().to_string())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                    is_error: false,
                },
                Err(text) => Message {
                    text: text.clone(),
                    is_error: true,
                },
            });
            self.last_export = Some(result);
        }
        messages
    }

    /// Files an import's report and queues the files it paused for the mapping dialog (or,
    /// when cancelled, reports them not imported); the message for the status bar.
    fn import_finished(
        &mut self,
        ctx: &egui::Context,
        result: ImportResult,
        request: ImportRequest,
        cancelled: bool,
    ) -> Message {
        let ImportResult {
            mut outcomes,
            paused,
        } = result;
        let imported = outcomes.iter().filter(|o| o.result.is_ok()).count();
        let failed = outcomes.len() - imported;
        let waiting = if cancelled { 0 } else { paused.len() };
        if cancelled {
            outcomes.extend(paused.into_iter().map(|p| FileOutcome {
                path: p.path,
                result: Err(format!(
                    "not imported (cancelled while waiting for a joint map: {})",
                    p.reason
                )),
            }));
        } else if !paused.is_empty() {
            match &mut self.map_review {
                Some(review) => review.extend(ctx, paused),
                None => {
                    self.map_review = Some(MapReview::new(ctx, request.category.clone(), paused));
                }
            }
        }
        if request.follow_up {
            self.report_follow_up(outcomes);
        } else {
            outcomes.sort_by(|a, b| a.path.cmp(&b.path));
            self.last_import = outcomes;
        }
        let waiting = if waiting > 0 {
            format!(", {waiting} wait for a joint map")
        } else {
            String::new()
        };
        Message {
            text: format!(
                "Import {}: {imported} file(s) imported, {failed} failed{waiting}",
                if cancelled { "cancelled" } else { "finished" }
            ),
            is_error: failed > 0,
        }
    }

    /// One line for the status bar.
    pub fn status_line(&self) -> String {
        let name = self
            .catalog
            .db_path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let access = match self.access {
            DbAccess::ReadWrite => "",
            DbAccess::ReadOnly => " (read-only)",
        };
        match (&self.list_error, self.is_listing()) {
            (Some(err), _) => format!("{name}: {err}"),
            (None, true) => format!("{name}{access}: opening…"),
            (None, false) => format!("{name}{access}: {} clips", self.catalog.clips.len()),
        }
    }
}

fn review_open(review: Option<&MapReview>) -> bool {
    review.is_some_and(MapReview::is_open)
}
