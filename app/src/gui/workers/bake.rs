//! The bridge to `choreo_core::synth`: a long-lived worker bakes the open project (its `Baker`
//! keeps clip analyses and reuses unchanged frames), and exports bake it afresh.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use anyhow::Context as _;
use glam::{Vec2, Vec3};

use choreo_core::db::{ClipId, MotionDb};
use choreo_core::motion::Clip;
use choreo_core::skeleton::{Joint, JointPositions};
use choreo_core::synth::{Bake, Baker, FloorPath, Project, export};
use egui_plot::PlotPoint;

use super::dbio::{self, DbAccess};

/// Points sampled along a path for drawing.
const CURVE_SAMPLES: usize = 240;

/// `path` sampled evenly in its parameter, for drawing.
pub fn sample_curve(path: &FloorPath) -> Vec<Vec2> {
    (0..=CURVE_SAMPLES)
        .map(|i| path.point_at_u(i as f32 / CURVE_SAMPLES as f32))
        .collect()
}

/// Horizontal speed of a clip's root (m/s) over time (s) from `start_s`, for plots.
pub fn root_speed_points(clip: &Clip, start_s: f32) -> Vec<PlotPoint> {
    clip.root_positions_m
        .windows(2)
        .enumerate()
        .map(|(frame, pair)| {
            let step = pair[1] - pair[0];
            let speed = Vec2::new(step.x, step.z).length() * clip.fps;
            PlotPoint::new(start_s + frame as f32 / clip.fps, speed)
        })
        .collect()
}

/// A baked composition ready to show.
#[derive(Clone, Debug)]
pub struct Baked {
    /// The project revision this bake shows.
    pub revision: u64,
    /// The composed dance (30 fps), empty of frames when the composition has no clips.
    pub clip: Option<Arc<Clip>>,
    /// Timeline time of the clip's first frame.
    pub start_s: f32,
    /// The path the dance follows, sampled for drawing.
    pub path_curve_m: Vec<Vec2>,
    /// Root speed (m/s) over timeline time (s), for the plot (made once per bake, not per frame).
    pub root_speed_points: Vec<PlotPoint>,
    /// Blend weight over timeline time (s): 0 inside a clip, rising to 1 across a blend into the
    /// next.
    pub blend_weight_points: Vec<PlotPoint>,
}

impl Baked {
    /// A bake of `revision` showing `clip` from timeline time `start_s`, with each frame's blend
    /// weight.
    pub fn new(
        revision: u64,
        clip: Option<Arc<Clip>>,
        start_s: f32,
        blend_weights: &[f32],
        path_curve_m: Vec<Vec2>,
    ) -> Self {
        let fps = clip.as_ref().map_or(30.0, |c| c.fps);
        let root_speed_points = clip
            .as_ref()
            .map_or_else(Vec::new, |clip| root_speed_points(clip, start_s));
        let blend_weight_points = blend_weights
            .iter()
            .enumerate()
            .map(|(frame, w)| PlotPoint::new(start_s + frame as f32 / fps, *w))
            .collect();
        Self {
            revision,
            clip,
            start_s,
            path_curve_m,
            root_speed_points,
            blend_weight_points,
        }
    }

    /// End of the dance on the timeline.
    pub fn duration_s(&self) -> f32 {
        self.clip
            .as_ref()
            .map_or(0.0, |c| self.start_s + c.duration_s())
    }

    /// The output frame under timeline time `time_s`.
    pub fn frame_at(&self, time_s: f32) -> Option<usize> {
        let clip = self.clip.as_ref()?;
        let frame = ((time_s - self.start_s).max(0.0) * clip.fps) as usize;
        Some(frame.min(clip.frame_count().saturating_sub(1)))
    }

    /// Joint positions under the playhead.
    pub fn pose_at(&self, time_s: f32) -> Option<JointPositions> {
        let frame = self.frame_at(time_s)?;
        self.clip.as_ref().map(|c| c.joint_positions(frame))
    }

    /// The root's floor position and facing (unit, floor x–z) under the playhead.
    pub fn root_on_floor(&self, time_s: f32) -> Option<(Vec2, Vec2)> {
        let pose = self.pose_at(time_s)?;
        let root = pose[Joint::SpineBase.index()];
        let across: Vec3 = pose[Joint::HipLeft.index()] - pose[Joint::HipRight.index()];
        // The body's left is +X when it faces +Z, so facing = left rotated a quarter turn.
        let facing = Vec2::new(-across.z, across.x)
            .try_normalize()
            .unwrap_or(Vec2::Y);
        Some((Vec2::new(root.x, root.z), facing))
    }
}

/// What the UI shows of `bake`.
pub fn baked_of(revision: u64, bake: &Bake, path_curve_m: Vec<Vec2>) -> Baked {
    let blend_weights: Vec<f32> = bake
        .mixes
        .iter()
        .map(|m| if m.is_blend() { m.weight } else { 0.0 })
        .collect();
    Baked::new(
        revision,
        Some(Arc::new(bake.clip.clone())),
        bake.start_s(),
        &blend_weights,
        path_curve_m,
    )
}

/// Background baking: requests go to one worker thread that keeps a `Baker` (incremental) and the
/// clips it loaded; only the newest waiting request is baked.
pub struct BakeWorker {
    requests: Sender<(u64, Project)>,
    results: Receiver<anyhow::Result<Baked>>,
}

impl BakeWorker {
    /// Starts the worker on the database at `db_path`.
    pub fn spawn(ctx: &egui::Context, db_path: PathBuf, access: DbAccess) -> anyhow::Result<Self> {
        let (requests, inbox) = channel::<(u64, Project)>();
        let (outbox, results) = channel();
        let ctx = ctx.clone();
        std::thread::Builder::new()
            .name("bake".to_owned())
            .spawn(move || {
                let mut state = BakeState::new(db_path, access);
                while let Ok(mut request) = inbox.recv() {
                    // Skip to the newest request: older ones are already out of date.
                    while let Ok(newer) = inbox.try_recv() {
                        request = newer;
                    }
                    let (revision, project) = request;
                    if outbox.send(state.bake(revision, &project)).is_err() {
                        break;
                    }
                    ctx.request_repaint();
                }
            })
            .context("starting the bake worker")?;
        Ok(Self { requests, results })
    }

    /// Asks for a bake of `project` at `revision`.
    pub fn request(&self, revision: u64, project: &Project) {
        self.requests.send((revision, project.clone())).ok();
    }

    /// The newest finished bake, if any arrived.
    pub fn poll(&self) -> Option<anyhow::Result<Baked>> {
        let mut newest = None;
        while let Ok(result) = self.results.try_recv() {
            newest = Some(result);
        }
        newest
    }
}

/// What the bake worker keeps between requests.
struct BakeState {
    db_path: PathBuf,
    access: DbAccess,
    db: Option<MotionDb>,
    clips: HashMap<ClipId, Arc<Clip>>,
    baker: Baker,
}

impl BakeState {
    fn new(db_path: PathBuf, access: DbAccess) -> Self {
        Self {
            db_path,
            access,
            db: None,
            clips: HashMap::new(),
            baker: Baker::new(),
        }
    }

    fn bake(&mut self, revision: u64, project: &Project) -> anyhow::Result<Baked> {
        let path = project.floor_path().context("building the floor path")?;
        let path_curve_m = sample_curve(&path);
        if project.clips.is_empty() {
            return Ok(Baked::new(revision, None, 0.0, &[], path_curve_m));
        }
        for placed in &project.clips {
            let clip_id = placed.source.clip_ref.clip_id;
            if !self.clips.contains_key(&clip_id) {
                let clip = dbio::load_clip(&mut self.db, &self.db_path, self.access, clip_id)?;
                self.clips.insert(clip_id, Arc::new(clip));
            }
        }
        let composition = project
            .composition(&self.clips)
            .context("composing the dance")?;
        let bake = self
            .baker
            .bake(&composition)
            .context("composing the dance")?;
        Ok(baked_of(revision, bake, path_curve_m))
    }
}

/// Bakes `project` from scratch and writes the dance with its formation (see
/// `synth::export`); returns the files written.
pub fn export_dance(
    db_path: &Path,
    access: DbAccess,
    project: &Project,
    out: &Path,
) -> anyhow::Result<Vec<PathBuf>> {
    let baked = BakeState::new(db_path.to_path_buf(), access).bake(0, project)?;
    let clip = baked
        .clip
        .context("the composition has no clips to export")?;
    let written = export::export_dance(&clip, &project.formation, out)?;
    Ok(written.files)
}
