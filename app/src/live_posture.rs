//! The kiosk's live posture over the motion database, below both the command line
//! (`choreo capture kiosk-eval`) and the GUI (the Compose tab's sensor posture).
//!
//! [`PostureFinder`] closes the loop the core cannot (capture sits below search): a held posture
//! is searched, the best windows' centre postures go back to the tracker as pose proposals
//! ([`LiveTracker::refine`]), and the refined posture is what the visitor's search uses.

use std::collections::hash_map::Entry;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use anyhow::Context as _;
use choreo_core::capture::live::LiveTracker;
use choreo_core::capture::rig::Rig;
use choreo_core::capture::take::{TakeReplay, TakeSource};
use choreo_core::capture::track::{DepthFrame, PoseProposals};
use choreo_core::db::{ClipId, MotionDb};
use choreo_core::motion::Clip;
use choreo_core::motion::features::PostureFeatures;
use choreo_core::search::{
    Doubt, FeatureTable, Query, SearchHit, SearchOptions, SearchWeights, WindowCache, search,
    search_doubting,
};
use choreo_core::sensors::{Channel, FrameImage, FrameSource, SensorFrame, StreamInfo};
use choreo_core::skeleton::JointPositions;

/// The searches that propose poses for a held one: (end-effector weights for SpineBase →
/// HandRight, HandLeft, AnkleRight, AnkleLeft, Head; windows kept). One view loses arms more
/// than anything, so most proposals come from a search that barely weighs the hands: poses
/// whose legs, head and torso match, with arms the depth then chooses between.
///
/// Twice the windows first kept (6, 14, 6): in most of kiosk-eval's misses, where the tracked
/// posture had both arms or a leg wrong, the true posture fitted as a proposal beat the one
/// refine kept, so the proposals fell short, not the fit (top-5 88.2 → 92.2 % on seed 2; seed 1
/// stayed at 94.1 %).
const PROPOSAL_SEARCHES: [([f32; 5], usize); 3] = [
    ([1.0, 1.0, 1.0, 1.0, 1.0], 12),
    ([0.1, 0.1, 1.0, 1.0, 1.0], 28),
    ([1.0, 1.0, 0.1, 0.1, 1.0], 12),
];

/// Windows of the kiosk's own search ([`PostureFinder::search_tracked`]) also proposed, so those
/// just outside the five it shows are tried against the depth too (top-5 92.2 → 93.1 % on
/// seed 2).
const KIOSK_PROPOSALS: usize = 10;

/// Rounds of search and refit for one held pose (a better fit finds better proposals).
const PROPOSAL_ROUNDS: usize = 3;

/// Posture search over one database, with the clips it proposes from kept loaded.
pub struct PostureFinder {
    db: MotionDb,
    table: FeatureTable,
    windows: WindowCache,
    clips: HashMap<ClipId, Clip>,
}

impl PostureFinder {
    /// The finder over the database at `path` (opened read-only).
    pub fn open(path: &Path) -> anyhow::Result<Self> {
        Self::open_without(path, None)
    }

    /// The finder over the database at `path` without the clip `held_out` (the clip a
    /// simulated take performs, when its tracking is scored: a capture session's database does
    /// not hold the dance being captured).
    pub fn open_without(path: &Path, held_out: Option<ClipId>) -> anyhow::Result<Self> {
        let db = crate::user_data::open_read_only(path)?;
        let mut stored = db
            .feature_columns()
            .with_context(|| format!("reading the search features of {}", path.display()))?;
        stored.retain(|s| Some(s.clip_id) != held_out);
        let table = FeatureTable::from_stored(stored).context("building the search table")?;
        Ok(Self {
            db,
            table,
            windows: WindowCache::default(),
            clips: HashMap::new(),
        })
    }

    /// The `top_k` windows best matching one posture.
    pub fn search(
        &self,
        posture_m: &JointPositions,
        top_k: usize,
    ) -> anyhow::Result<Vec<SearchHit>> {
        self.search_weighted(posture_m, top_k, SearchWeights::default())
    }

    /// The `top_k` windows best matching a tracked posture, either hand of which may be wrong
    /// ([`Doubt::one_hand`]): what the kiosk shows.
    pub fn search_tracked(
        &self,
        posture_m: &JointPositions,
        top_k: usize,
    ) -> anyhow::Result<Vec<SearchHit>> {
        let options = SearchOptions {
            top_k,
            ..SearchOptions::default()
        };
        let features = PostureFeatures::from_positions_measured(posture_m);
        search_doubting(
            &self.table,
            &self.windows,
            &features,
            &options,
            &Doubt::one_hand(),
        )
        .context("searching the posture")
    }

    fn search_weighted(
        &self,
        posture_m: &JointPositions,
        top_k: usize,
        weights: SearchWeights,
    ) -> anyhow::Result<Vec<SearchHit>> {
        let query = Query::Posture(PostureFeatures::from_positions_measured(posture_m));
        let options = SearchOptions {
            top_k,
            weights,
            ..SearchOptions::default()
        };
        search(&self.table, &self.windows, &query, &options).context("searching the posture")
    }

    /// The held posture refined by database proposals: searched (see [`PROPOSAL_SEARCHES`] and
    /// [`KIOSK_PROPOSALS`]), the windows' centre postures fitted to the tracker's last frame, the
    /// best fit kept, and again from what it found.
    pub fn refine(
        &mut self,
        live: &mut LiveTracker,
        held_m: &JointPositions,
    ) -> anyhow::Result<JointPositions> {
        let mut posture_m = *held_m;
        for _ in 0..PROPOSAL_ROUNDS {
            let proposals = self.proposals(&posture_m)?;
            match live.refine(&proposals) {
                Some(better) => posture_m = better,
                None => break,
            }
        }
        Ok(posture_m)
    }

    fn proposals(&mut self, posture_m: &JointPositions) -> anyhow::Result<Vec<JointPositions>> {
        let mut hits = Vec::new();
        for (vectors, top_k) in PROPOSAL_SEARCHES {
            let weights = SearchWeights {
                vectors,
                ..SearchWeights::default()
            };
            hits.extend(self.search_weighted(posture_m, top_k, weights)?);
        }
        hits.extend(self.search_tracked(posture_m, KIOSK_PROPOSALS)?);
        self.centre_postures(hits)
    }

    /// The centre postures of the `count` windows best matching `posture_m`.
    pub fn nearest_postures(
        &mut self,
        posture_m: &JointPositions,
        count: usize,
    ) -> anyhow::Result<Vec<JointPositions>> {
        let hits = self.search(posture_m, count)?;
        self.centre_postures(hits)
    }

    /// The postures at the centres of `hits`' windows; a window found by several searches once.
    fn centre_postures(&mut self, hits: Vec<SearchHit>) -> anyhow::Result<Vec<JointPositions>> {
        let mut tried = HashSet::new();
        let mut proposals = Vec::with_capacity(hits.len());
        for hit in hits {
            let centre = hit.start_frame + hit.window_frames / 2;
            if !tried.insert((hit.clip_id, centre)) {
                continue;
            }
            let clip = match self.clips.entry(hit.clip_id) {
                Entry::Occupied(e) => e.into_mut(),
                Entry::Vacant(e) => e.insert(
                    self.db
                        .load_clip(hit.clip_id)
                        .with_context(|| format!("loading clip {}", hit.clip_id.0))?,
                ),
            };
            let frame = (centre as usize).min(clip.frame_count() - 1);
            proposals.push(clip.joint_positions(frame));
        }
        Ok(proposals)
    }
}

/// The motion database as Choreo's tracker's pose prior ([`PoseProposals`]): the centre postures
/// of the windows nearest the tracked posture.
pub struct DatabasePrior {
    finder: PostureFinder,
    count: usize,
    stopped: bool,
}

/// Postures the database pose prior proposes at a time.
const PRIOR_POSTURES: usize = 5;

impl DatabasePrior {
    /// Proposes `count` postures at a time from `finder`.
    pub fn new(finder: PostureFinder, count: usize) -> Self {
        Self {
            finder,
            count,
            stopped: false,
        }
    }

    /// The database at `db_path` as the prior of tracking a take of `source`. A simulated take's
    /// own clip is left out: a capture session's database does not hold the dance being
    /// captured, and with it the prior would hand the tracker the answer.
    pub fn for_take(db_path: &Path, source: &TakeSource) -> anyhow::Result<Self> {
        let held_out = if source.kind == "simulated" && !source.clip.is_empty() {
            crate::user_data::open_read_only(db_path)?
                .find_clip(&source.clip)
                .ok()
                .map(|c| c.clip_id)
        } else {
            None
        };
        Self::open_without(db_path, held_out)
    }

    /// The database at `db_path` without the clip `held_out` as the prior
    /// ([`PostureFinder::open_without`]).
    pub fn open_without(db_path: &Path, held_out: Option<ClipId>) -> anyhow::Result<Self> {
        let finder = PostureFinder::open_without(db_path, held_out)?;
        Ok(Self::new(finder, PRIOR_POSTURES))
    }
}

impl PoseProposals for DatabasePrior {
    fn propose(&mut self, joints_m: &JointPositions) -> Vec<JointPositions> {
        if self.stopped {
            return Vec::new();
        }
        self.finder
            .nearest_postures(joints_m, self.count)
            .unwrap_or_else(|error| {
                // Tracking goes on without the prior; the operator hears why once.
                eprintln!("warning: the database pose prior stopped: {error:#}");
                self.stopped = true;
                Vec::new()
            })
    }
}

/// The index of the depth stream of `sensor` among `streams`.
pub fn depth_stream(streams: &[StreamInfo], sensor: &str) -> Option<usize> {
    streams
        .iter()
        .position(|s| s.channel == Channel::Depth && s.sensor == sensor)
}

/// A frame of the tracked depth stream as the tracker's depth frame of rig sensor `sensor`, or
/// `None` for any other frame.
pub fn kiosk_depth_frame(frame: SensorFrame, stream: usize, sensor: usize) -> Option<DepthFrame> {
    match frame.image {
        FrameImage::Depth(depth_mm) if frame.stream == stream => Some(DepthFrame {
            sensor,
            stream,
            sequence: frame.sequence,
            host_time_ns: frame.host_time_ns,
            depth_mm,
        }),
        _ => None,
    }
}

/// Where the kiosk's depth comes from (`choreo --sensor …`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SensorSpec {
    /// A Kinect v2 (the first found, or the one with this serial).
    Kinect2 { serial: Option<String> },
    /// A recorded take replayed in real time and in a loop (a visitor recorded earlier, or a
    /// simulated one): its front sensor is the kiosk's.
    Take(PathBuf),
}

impl std::str::FromStr for SensorSpec {
    type Err = String;

    /// `kinect2`, `kinect2:SERIAL`, or a take folder.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text.split_once(':') {
            _ if text == "kinect2" => Ok(Self::Kinect2 { serial: None }),
            Some(("kinect2", serial)) => Ok(Self::Kinect2 {
                serial: Some(serial.to_owned()),
            }),
            _ if Path::new(text).join("take.toml").is_file() => Ok(Self::Take(text.into())),
            _ => Err(format!(
                "{text:?} is neither kinect2, kinect2:SERIAL nor a take folder (with take.toml)"
            )),
        }
    }
}

impl std::fmt::Display for SensorSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Kinect2 { serial: None } => write!(f, "Kinect v2"),
            Self::Kinect2 { serial: Some(s) } => write!(f, "Kinect v2 {s}"),
            Self::Take(path) => write!(f, "take {}", path.display()),
        }
    }
}

/// An opened sensor: its frames, the rig that places it, and whether frames come at their own
/// pace (a device) or must be paced to their timestamps (a replay).
pub struct OpenedSensor {
    pub source: Box<dyn FrameSource>,
    pub rig: Rig,
    pub live: bool,
}

impl SensorSpec {
    /// Opens the sensor.
    pub fn open(&self) -> anyhow::Result<OpenedSensor> {
        match self {
            Self::Take(dir) => {
                // The kiosk tracks depth only: colour is neither read nor decoded.
                let replay = TakeReplay::open(dir)
                    .map(|replay| replay.only_channels(&[Channel::Depth]))
                    .with_context(|| format!("opening the take {}", dir.display()))?;
                Ok(OpenedSensor {
                    rig: replay.rig().clone(),
                    source: Box::new(replay),
                    live: false,
                })
            }
            Self::Kinect2 { serial } => open_kinect2(serial.as_deref()),
        }
    }
}

#[cfg(any(feature = "kinect2", feature = "kinect2-playback"))]
fn open_kinect2(serial: Option<&str>) -> anyhow::Result<OpenedSensor> {
    let frames = crate::kinect_frames::Kinect2Frames::open(serial)?;
    Ok(OpenedSensor {
        rig: frames.rig(),
        source: Box::new(frames),
        live: true,
    })
}

#[cfg(not(any(feature = "kinect2", feature = "kinect2-playback")))]
fn open_kinect2(_serial: Option<&str>) -> anyhow::Result<OpenedSensor> {
    anyhow::bail!(
        "this build has no Kinect v2 support: rebuild with --features kinect2 \
         (libfreenect2 must be installed: packaging/kinect2.md)"
    )
}

#[cfg(test)]
mod tests {
    use choreo_core::db::OpenMode;

    use super::*;

    #[test]
    fn the_database_prior_never_proposes_the_clip_it_leaves_out() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .join(crate::user_data::SAMPLE_DB_RELATIVE);
        let db = MotionDb::open(&path, OpenMode::ReadOnly).unwrap();
        let summary = db.find_clip("05_10").unwrap();
        let posture_m = db.load_clip(summary.clip_id).unwrap().joint_positions(90);
        // With the clip in the database, its own posture finds it first.
        let everything = PostureFinder::open(&path).unwrap();
        assert_eq!(
            everything.search(&posture_m, 1).unwrap()[0].clip_id,
            summary.clip_id
        );
        let held_out = PostureFinder::open_without(&path, Some(summary.clip_id)).unwrap();
        let hits = held_out.search(&posture_m, 20).unwrap();
        assert_eq!(hits.len(), 20);
        assert!(hits.iter().all(|h| h.clip_id != summary.clip_id));
        // The prior proposes the centre postures of the nearest other clips' windows.
        let mut prior = DatabasePrior::new(held_out, 5);
        let proposals = prior.propose(&posture_m);
        assert_eq!(proposals.len(), 5);
        assert!(proposals.iter().all(|p| p != &posture_m));
    }
}
