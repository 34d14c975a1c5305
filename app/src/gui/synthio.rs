//! The bridge to `choreo_core::synth`: the composition document becomes a `synth::Composition`,
//! baked by a long-lived worker whose `Baker` keeps clip analyses and reuses unchanged frames.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use anyhow::Context as _;
use glam::{Vec2, Vec3};

use choreo_core::character::{gltf_character, mannequin};
use choreo_core::db::{ClipId, MotionDb};
use choreo_core::io::{bvh, gltf};
use choreo_core::motion::Clip;
use choreo_core::skeleton::{Joint, JointPositions};
use choreo_core::synth::{self, Baker, Character, Composition, FloorPath, PathParams, Trim};

use super::dbio;
use super::project::ComposeDoc;
use super::services::DbAccess;

/// The path used while none is drawn: straight across the stage, left to right.
pub const DEFAULT_PATH_M: [Vec2; 2] = [Vec2::new(-3.0, 0.0), Vec2::new(3.0, 0.0)];

/// Points sampled along a path for drawing.
const CURVE_SAMPLES: usize = 240;

/// The floor path of a document: its control points if any, else the default line.
pub fn floor_path(doc: &ComposeDoc) -> anyhow::Result<FloorPath> {
    let params = PathParams::default();
    let path = if doc.control_points_m.len() >= 4 {
        FloorPath::from_control_points(
            doc.raw_path_m.clone(),
            doc.control_points_m.clone(),
            &params,
        )
    } else {
        FloorPath::fit(&DEFAULT_PATH_M, &params)
    };
    path.context("building the floor path")
}

/// The fitted control points of a drawn stroke (empty if the stroke cannot be fitted).
pub fn fit_control_points(raw_points_m: &[Vec2]) -> Vec<Vec2> {
    FloorPath::fit(raw_points_m, &PathParams::default())
        .map(|path| path.control_points_m().to_vec())
        .unwrap_or_default()
}

/// `path` sampled evenly in its parameter, for drawing.
pub fn sample_curve(path: &FloorPath) -> Vec<Vec2> {
    (0..=CURVE_SAMPLES)
        .map(|i| path.point_at_u(i as f32 / CURVE_SAMPLES as f32))
        .collect()
}

/// The composition of `doc` with its clips taken from `clips`.
pub fn composition(
    doc: &ComposeDoc,
    clips: &HashMap<ClipId, Arc<Clip>>,
) -> anyhow::Result<Composition> {
    let mut composition = Composition::new("Choreo dance", floor_path(doc)?);
    for placed in &doc.clips {
        let clip = clips.get(&placed.clip.clip_id).with_context(|| {
            format!(
                "clip {} ({}) is not loaded",
                placed.clip.clip_id, placed.clip.name
            )
        })?;
        let mut synth_clip = synth::PlacedClip::new(
            synth::ClipRef {
                clip_id: placed.clip.clip_id,
                content_hash: placed.clip.content_hash.clone(),
            },
            Arc::clone(clip),
            placed.start_s,
        );
        synth_clip.trim = Trim {
            in_s: placed.in_s,
            out_s: Some(placed.out_s),
        };
        composition.add_clip(synth_clip);
    }
    Ok(composition)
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
    /// Blend weight per frame: 0 inside a clip, rising to 1 across a blend into the next.
    pub blend_weights: Vec<f32>,
    /// The path the dance follows, sampled for drawing.
    pub path_curve_m: Vec<Vec2>,
}

impl Baked {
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

    /// Root speed (m/s) over timeline time (s), for the plot.
    pub fn root_speed_points(&self) -> Vec<[f64; 2]> {
        let Some(clip) = &self.clip else {
            return Vec::new();
        };
        clip.root_positions_m
            .windows(2)
            .enumerate()
            .map(|(frame, pair)| {
                let step = pair[1] - pair[0];
                let speed = Vec2::new(step.x, step.z).length() * clip.fps;
                [
                    f64::from(self.start_s + frame as f32 / clip.fps),
                    f64::from(speed),
                ]
            })
            .collect()
    }

    /// Blend weight over timeline time (s), for the plot.
    pub fn blend_weight_points(&self) -> Vec<[f64; 2]> {
        let fps = self.clip.as_ref().map_or(30.0, |c| c.fps);
        self.blend_weights
            .iter()
            .enumerate()
            .map(|(frame, w)| [f64::from(self.start_s + frame as f32 / fps), f64::from(*w)])
            .collect()
    }
}

/// Background baking: requests go to one worker thread that keeps a `Baker` (incremental) and the
/// clips it loaded; only the newest waiting request is baked.
pub struct BakeWorker {
    requests: Sender<(u64, ComposeDoc)>,
    results: Receiver<anyhow::Result<Baked>>,
}

impl BakeWorker {
    /// Starts the worker on the database at `db_path`.
    pub fn spawn(ctx: &egui::Context, db_path: PathBuf, access: DbAccess) -> anyhow::Result<Self> {
        let (requests, inbox) = channel::<(u64, ComposeDoc)>();
        let (outbox, results) = channel();
        let ctx = ctx.clone();
        std::thread::Builder::new()
            .name("bake".to_owned())
            .spawn(move || {
                let mut state = BakeState {
                    db_path,
                    access,
                    db: None,
                    clips: HashMap::new(),
                    baker: Baker::new(),
                };
                while let Ok(mut request) = inbox.recv() {
                    // Skip to the newest request: older ones are already out of date.
                    while let Ok(newer) = inbox.try_recv() {
                        request = newer;
                    }
                    let (revision, doc) = request;
                    if outbox.send(state.bake(revision, &doc)).is_err() {
                        break;
                    }
                    ctx.request_repaint();
                }
            })
            .context("starting the bake worker")?;
        Ok(Self { requests, results })
    }

    /// Asks for a bake of `doc` at `revision`.
    pub fn request(&self, revision: u64, doc: &ComposeDoc) {
        self.requests.send((revision, doc.clone())).ok();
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
    fn bake(&mut self, revision: u64, doc: &ComposeDoc) -> anyhow::Result<Baked> {
        let path = floor_path(doc)?;
        let path_curve_m = sample_curve(&path);
        if doc.clips.is_empty() {
            return Ok(Baked {
                revision,
                clip: None,
                start_s: 0.0,
                blend_weights: Vec::new(),
                path_curve_m,
            });
        }
        for placed in &doc.clips {
            let clip_id = placed.clip.clip_id;
            if !self.clips.contains_key(&clip_id) {
                let clip = dbio::load_clip(&mut self.db, &self.db_path, self.access, clip_id)?;
                self.clips.insert(clip_id, Arc::new(clip));
            }
        }
        let composition = composition(doc, &self.clips)?;
        let bake = self
            .baker
            .bake(&composition)
            .context("composing the dance")?;
        Ok(Baked {
            revision,
            clip: Some(Arc::new(bake.clip.clone())),
            start_s: bake.start_s(),
            blend_weights: bake
                .mixes
                .iter()
                .map(|m| if m.is_blend() { m.weight } else { 0.0 })
                .collect(),
            path_curve_m,
        })
    }
}

/// Bakes `doc` from scratch and writes the dance: `.glb` as the lead dancer's character (the
/// mannequin built for the dance's skeleton, or its glTF file), anything else as BVH.
pub fn export_dance(
    db_path: &Path,
    access: DbAccess,
    doc: &ComposeDoc,
    out: &Path,
) -> anyhow::Result<()> {
    let mut state = BakeState {
        db_path: db_path.to_path_buf(),
        access,
        db: None,
        clips: HashMap::new(),
        baker: Baker::new(),
    };
    let baked = state.bake(0, doc)?;
    let clip = baked
        .clip
        .context("the composition has no clips to export")?;
    let writing = || format!("writing {}", out.display());
    let glb = out
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    if !glb {
        return bvh::write_file(out, &clip).with_context(writing);
    }
    let lead = doc
        .dancers
        .first()
        .map_or(Character::Mannequin, |d| d.character.clone());
    let character = match &lead {
        Character::Mannequin => {
            mannequin::mannequin(&clip.skeleton).context("building the mannequin")?
        }
        Character::Gltf { path } => gltf_character::load(path)
            .with_context(|| format!("loading the character {}", path.display()))?,
    };
    gltf::write_glb(out, &clip, &character).with_context(writing)
}
