//! The bridge to `choreo_core::search`: a long-lived worker that builds the feature table once
//! (from the database's stored columns) and answers posture queries, newest first.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use anyhow::Context as _;

use choreo_core::db::ClipId;
use choreo_core::motion::Category;
use choreo_core::motion::features::PostureFeatures;
use choreo_core::search::pose_json::PoseFile;
use choreo_core::search::{self, Doubt, FeatureTable, Query, SearchOptions, WindowCache};
use choreo_core::skeleton::JointPositions;

use super::dbio;
use super::dbio::{Catalog, DbAccess};

/// A single-posture query.
#[derive(Clone, Debug)]
pub struct SearchRequest {
    pub posture_m: JointPositions,
    pub category: Option<Category>,
    /// End effectors that may be wrong (a posture tracked from one depth sensor).
    pub doubt: Option<Doubt>,
}

/// One search result as the Compose tab lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct DanceMatch {
    pub clip_id: ClipId,
    pub name: String,
    pub category: Category,
    /// First frame of the matched window.
    pub start_frame: usize,
    pub window_frames: usize,
    pub fps: f32,
    /// 0–100 % similarity for display.
    pub similarity_pct: f32,
}

/// The search worker: one thread owning the feature table.
pub struct SearchWorker {
    requests: Sender<(u64, SearchRequest, Arc<Catalog>)>,
    results: Receiver<(u64, anyhow::Result<Vec<DanceMatch>>)>,
}

impl SearchWorker {
    /// Starts the worker on the database at `db_path`; the table is built on the first query.
    pub fn spawn(ctx: &egui::Context, db_path: PathBuf, access: DbAccess) -> anyhow::Result<Self> {
        let (requests, inbox) = channel::<(u64, SearchRequest, Arc<Catalog>)>();
        let (outbox, results) = channel();
        let ctx = ctx.clone();
        std::thread::Builder::new()
            .name("search".to_owned())
            .spawn(move || {
                // The table and the window tables its queries build, kept for later queries.
                let mut table: Option<(FeatureTable, WindowCache)> = None;
                while let Ok(mut request) = inbox.recv() {
                    // Only the newest posture matters.
                    while let Ok(newer) = inbox.try_recv() {
                        request = newer;
                    }
                    let (sequence, request, catalog) = request;
                    let result = match &table {
                        Some((table, windows)) => run(table, windows, &catalog, &request),
                        None => build_table(&db_path, access).and_then(|built| {
                            let windows = WindowCache::default();
                            let result = run(&built, &windows, &catalog, &request);
                            table = Some((built, windows));
                            result
                        }),
                    };
                    if outbox.send((sequence, result)).is_err() {
                        break;
                    }
                    ctx.request_repaint();
                }
            })
            .context("starting the search worker")?;
        Ok(Self { requests, results })
    }

    /// Queues query number `sequence` (a newer one replaces it if the worker is busy).
    pub fn request(&self, sequence: u64, request: SearchRequest, catalog: Arc<Catalog>) {
        self.requests.send((sequence, request, catalog)).ok();
    }

    /// The newest finished result with the number of the query it answers, if any arrived.
    pub fn poll(&self) -> Option<(u64, anyhow::Result<Vec<DanceMatch>>)> {
        let mut newest = None;
        while let Ok(result) = self.results.try_recv() {
            newest = Some(result);
        }
        newest
    }
}

fn build_table(db_path: &Path, access: DbAccess) -> anyhow::Result<FeatureTable> {
    let db = dbio::open(db_path, access)?;
    let stored = db
        .feature_columns()
        .with_context(|| format!("reading the search features of {}", db_path.display()))?;
    FeatureTable::from_stored(stored).context("building the search table")
}

fn run(
    table: &FeatureTable,
    windows: &WindowCache,
    catalog: &Catalog,
    request: &SearchRequest,
) -> anyhow::Result<Vec<DanceMatch>> {
    let features = PostureFeatures::from_positions_measured(&request.posture_m);
    let options = SearchOptions {
        categories: request.category.iter().cloned().collect(),
        ..SearchOptions::default()
    };
    let hits = match &request.doubt {
        Some(doubt) => search::search_doubting(table, windows, &features, &options, doubt),
        None => search::search(table, windows, &Query::Posture(features), &options),
    }
    .context("searching")?;
    Ok(hits
        .into_iter()
        .filter_map(|hit| {
            let info = catalog.clip(hit.clip_id)?;
            Some(DanceMatch {
                clip_id: hit.clip_id,
                name: info.name.clone(),
                category: info.category.clone(),
                start_frame: hit.start_frame as usize,
                window_frames: hit.window_frames as usize,
                fps: info.fps,
                similarity_pct: hit.similarity_pct,
            })
        })
        .collect())
}

/// Reads a pose JSON file (`choreo_core::search::pose_json`).
pub fn load_pose(path: &Path) -> anyhow::Result<JointPositions> {
    let pose =
        PoseFile::read(path).with_context(|| format!("reading the pose {}", path.display()))?;
    Ok(pose.joints_m)
}
