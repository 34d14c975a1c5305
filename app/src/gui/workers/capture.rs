//! The bridge to `choreo_core::capture` for the Capture tab: recording simulated takes with
//! progress, listing the takes in the data folder, a replay worker that answers "the latest
//! frame of every stream at time t" by reading the take forward (and reopening it to go back),
//! and tracking, scoring and archiving a take.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use anyhow::Context as _;

use choreo_core::capture::archive::{SensorFits, TrackedTake, to_clip, track_source};
use choreo_core::capture::eval::{VariantRun, score_take};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Costume, Realism, Studio, StudioOptions, Truth};
use choreo_core::capture::take::{TakeMeta, TakeReplay, read_truth, record_simulated_take};
use choreo_core::capture::track::{PoseProposals, TrackerSettings};
use choreo_core::db::{ClipId, ImportOutcome, MotionDb, OpenMode};
use choreo_core::motion::{Category, ClipMeta};
use choreo_core::sensors::{FrameSource as _, SensorFrame, StreamInfo};

use super::dbio::{self, DbAccess};
use super::jobs::Progress;
use crate::live_posture::DatabasePrior;

/// The folder of the data folder that recorded takes go into.
pub const TAKES_DIR: &str = "takes";

/// What to record.
#[derive(Clone, Debug)]
pub struct RecordRequest {
    pub db_path: PathBuf,
    pub clip_id: ClipId,
    pub rig: Rig,
    pub duration_s: f64,
    pub registration_s: f64,
    pub realism: Realism,
    pub seed: u64,
    /// The take folder to create.
    pub out: PathBuf,
}

/// Records a simulated take of a database clip on the worker thread that calls it, reporting
/// progress per frame; returns the take folder.
pub fn record_take(request: &RecordRequest, progress: &Progress) -> anyhow::Result<PathBuf> {
    let mut db = None;
    let clip = dbio::load_clip(
        &mut db,
        &request.db_path,
        DbAccess::ReadOnly,
        request.clip_id,
    )?;
    let options = StudioOptions {
        realism: request.realism,
        seed: request.seed,
        costume: Costume::None,
        clip_start_s: 0.0,
        duration_s: request.duration_s,
        registration_s: request.registration_s,
    };
    let studio = Studio::new(&request.rig, &clip, options)
        .with_context(|| format!("simulating {} on {}", clip.meta.name, request.rig.name))?;
    if let Some(folder) = request.out.parent() {
        std::fs::create_dir_all(folder)
            .with_context(|| format!("creating {}", folder.display()))?;
    }
    record_simulated_take(&studio, &request.rig, &request.out, &mut |done, total| {
        progress.set(done, total);
    })
    .with_context(|| format!("recording the take {}", request.out.display()))?;
    Ok(request.out.clone())
}

/// A take found in the takes folder.
#[derive(Clone, Debug)]
pub struct TakeListing {
    pub dir: PathBuf,
    pub name: String,
    /// Its metadata, or why it could not be read.
    pub meta: Result<TakeMeta, String>,
}

/// The takes under `dir`, newest first.
pub fn list_takes(dir: &Path) -> Vec<TakeListing> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut takes: Vec<TakeListing> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .map(|dir| TakeListing {
            name: dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            meta: TakeMeta::load(&dir).map_err(|e| e.to_string()),
            dir,
        })
        .collect();
    takes
        .sort_by_key(|t| std::cmp::Reverse(t.meta.as_ref().map_or(i64::MIN, |m| m.created_unix_s)));
    takes
}

/// The latest frame of every stream of a take at one moment.
#[derive(Clone, Debug)]
pub struct ReplayFrames {
    /// Seconds from the take's first frame.
    pub time_s: f64,
    pub rig: Arc<Rig>,
    pub streams: Arc<[StreamInfo]>,
    /// Per stream: its latest frame at `time_s`, if it has delivered one yet.
    pub frames: Vec<Option<Arc<SensorFrame>>>,
    /// The take's length in seconds, as recorded.
    pub duration_s: f64,
}

/// Replays one take on its own thread; only the newest waiting request is answered.
pub struct ReplayWorker {
    requests: Sender<f64>,
    results: Receiver<anyhow::Result<ReplayFrames>>,
}

impl ReplayWorker {
    /// Starts replaying the take in `dir`.
    pub fn spawn(ctx: &egui::Context, dir: PathBuf) -> anyhow::Result<Self> {
        let (requests, inbox) = channel::<f64>();
        let (outbox, results) = channel();
        let ctx = ctx.clone();
        std::thread::Builder::new()
            .name("take-replay".to_owned())
            .spawn(move || {
                let mut replay: Option<Replay> = None;
                while let Ok(mut time_s) = inbox.recv() {
                    while let Ok(newer) = inbox.try_recv() {
                        time_s = newer;
                    }
                    let answer = Replay::at(&mut replay, &dir, time_s);
                    if outbox.send(answer).is_err() {
                        break;
                    }
                    ctx.request_repaint();
                }
            })
            .context("starting the take replay")?;
        Ok(Self { requests, results })
    }

    /// Asks for the frames at `time_s` from the take's start.
    pub fn request(&self, time_s: f64) {
        self.requests.send(time_s).ok();
    }

    /// The newest answer, if any arrived.
    pub fn poll(&self) -> Option<anyhow::Result<ReplayFrames>> {
        let mut newest = None;
        while let Ok(result) = self.results.try_recv() {
            newest = Some(result);
        }
        newest
    }
}

/// A take being read forward.
struct Replay {
    take: TakeReplay,
    rig: Arc<Rig>,
    streams: Arc<[StreamInfo]>,
    duration_s: f64,
    /// Host time of the take's first frame (ns).
    start_ns: Option<i64>,
    latest: Vec<Option<Arc<SensorFrame>>>,
    /// A frame read but beyond the time asked for, delivered next.
    ahead: Option<SensorFrame>,
    time_s: f64,
}

impl Replay {
    fn open(dir: &Path) -> anyhow::Result<Self> {
        let take = TakeReplay::open(dir).with_context(|| format!("opening {}", dir.display()))?;
        let streams: Arc<[StreamInfo]> = take.streams().to_vec().into();
        Ok(Self {
            rig: Arc::new(take.rig().clone()),
            duration_s: take.meta().source.duration_s,
            latest: vec![None; streams.len()],
            streams,
            take,
            start_ns: None,
            ahead: None,
            time_s: 0.0,
        })
    }

    /// The frames at `time_s`, reopening the take when asked to go back.
    fn at(replay: &mut Option<Self>, dir: &Path, time_s: f64) -> anyhow::Result<ReplayFrames> {
        if replay.as_ref().is_none_or(|r| time_s < r.time_s) {
            *replay = Some(Self::open(dir)?);
        }
        let Some(replay) = replay.as_mut() else {
            anyhow::bail!("the take {} is not open", dir.display());
        };
        replay.advance_to(time_s)?;
        Ok(ReplayFrames {
            time_s,
            rig: Arc::clone(&replay.rig),
            streams: Arc::clone(&replay.streams),
            frames: replay.latest.clone(),
            duration_s: replay.duration_s,
        })
    }

    /// Reads on to `time_s`; until every stream has delivered a frame, also beyond it, so each
    /// sensor shows its first image from the start.
    fn advance_to(&mut self, time_s: f64) -> anyhow::Result<()> {
        self.time_s = time_s;
        loop {
            let frame = match self.ahead.take() {
                Some(frame) => frame,
                None => match self.take.next_frame()? {
                    Some(frame) => frame,
                    None => return Ok(()),
                },
            };
            let start_ns = *self.start_ns.get_or_insert(frame.host_time_ns);
            let frame_s = (frame.host_time_ns - start_ns) as f64 * 1e-9;
            let every_stream_shown = self.latest.iter().all(Option::is_some);
            if frame_s > time_s && every_stream_shown {
                self.ahead = Some(frame);
                return Ok(());
            }
            if let Some(slot) = self.latest.get_mut(frame.stream) {
                *slot = Some(Arc::new(frame));
            }
        }
    }
}

/// A take run through Choreo's tracker, scored against its truth when it has one.
#[derive(Clone, Debug)]
pub struct TakeAnalysis {
    pub tracked: TrackedTake,
    /// The ground truth of a simulated take.
    pub truth: Option<Truth>,
    /// The harness's scores and error curves of the one fit (simulated takes only).
    pub scores: Option<VariantRun>,
    /// The same for the per-sensor skeletons fused by eq. 8, when they were tracked.
    pub fused_scores: Option<VariantRun>,
}

/// Tracks the take in `dir` on the calling worker thread (with the per-sensor trackers when
/// `fits` asks, and the pose prior of the database at `prior_db` when given), then scores what
/// was tracked when the take has a truth. Progress counts tenths of a second of take.
pub fn analyse_take(
    dir: &Path,
    fits: SensorFits,
    prior_db: Option<&Path>,
    progress: &Progress,
) -> anyhow::Result<TakeAnalysis> {
    let settings = TrackerSettings::default();
    // Only what the tracker reads is decoded.
    let mut replay = TakeReplay::open(dir)
        .map(|replay| replay.only_channels(&settings.moment_channels().channels()))
        .with_context(|| format!("opening {}", dir.display()))?;
    let rig = replay.rig().clone();
    let total = (replay.meta().source.duration_s * 10.0).ceil() as usize;
    let prior = match prior_db {
        Some(path) => {
            let prior = DatabasePrior::for_take(path, &replay.meta().source)
                .with_context(|| format!("the pose prior of {}", path.display()))?;
            Some(Box::new(prior) as Box<dyn PoseProposals>)
        }
        None => None,
    };
    let tracked = track_source(&mut replay, &rig, &settings, fits, prior, &mut |t| {
        progress.set((t * 10.0) as usize, total)
    })
    .with_context(|| format!("tracking {}", dir.display()))?;
    let truth = read_truth(dir).ok();
    let (scores, fused_scores) = match &truth {
        Some(truth) => {
            let mut runs = score_take(&tracked, &rig, truth)
                .with_context(|| format!("scoring {}", dir.display()))?
                .into_iter();
            (runs.next(), runs.next())
        }
        None => (None, None),
    };
    Ok(TakeAnalysis {
        tracked,
        truth,
        scores,
        fused_scores,
    })
}

/// Stores a tracked take as a clip (after its registration pose) in the database at `db_path`;
/// returns what was done, for the status line.
pub fn archive_take(
    dir: &Path,
    tracked: &TrackedTake,
    db_path: &Path,
    category: &Category,
) -> anyhow::Result<String> {
    let meta = TakeMeta::load(dir).with_context(|| format!("reading {}", dir.display()))?;
    let name = dir
        .file_name()
        .map_or_else(|| "take".to_owned(), |n| n.to_string_lossy().into_owned());
    let start_s = meta.source.lead_in_s();
    let clip_meta = ClipMeta {
        name: name.clone(),
        category: category.clone(),
        source: format!("capture take {}", dir.display()),
        licence: String::new(),
        notes: format!("tracked by Choreo's tracker from {start_s:.1} s of the take"),
    };
    let (clip, residual) =
        to_clip(tracked, clip_meta, start_s).with_context(|| format!("archiving {name}"))?;
    let mut db = MotionDb::open(db_path, OpenMode::ReadWrite)
        .with_context(|| format!("opening {}", db_path.display()))?;
    let outcome = db
        .import_clip(&clip)
        .with_context(|| format!("archiving {name} in {}", db_path.display()))?;
    Ok(match outcome {
        ImportOutcome::Inserted(id) => format!(
            "Archived {name} as clip {} ({}, {:.1} s; rotations within {:.0} mm)",
            id.0,
            category.label(),
            clip.duration_s(),
            residual.mean_m * 1000.0
        ),
        ImportOutcome::Duplicate(id) => format!("{name} is already archived as clip {}", id.0),
    })
}
