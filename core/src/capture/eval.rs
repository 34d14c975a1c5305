//! The accuracy harness (paper Fig. 10): trackers run over takes, joints scored against the
//! simulator's ground truth.
//!
//! The harness is the only reader of a take's [`Truth`]. Trackers see depth moments only. Per
//! joint it counts the scored frames within 5, 10 and 15 cm of the truth and the mean error;
//! frames in which a tracker gives no skeleton count as misses. The registration lead-in (the
//! T-pose and the move into the clip) is not scored.
//!
//! Variants, all over the same frames:
//! - `choreo`: Choreo's tracker, one fit over every sensor;
//! - `front`: the same tracker on the front sensor alone;
//! - `fused`: one fit per sensor, fused by eq. 8 (jump rejection, confidence weights) — the
//!   paper's structure;
//! - `average`: one fit per sensor, naively averaged;
//! - `paper`: the paper's tracker (eqs. 1–3), a particle filter per RGB-D station on colour and
//!   depth cues, fused by eq. 8.
//!
//! Moments carry colour frames only when a variant reads them ([`channels`]): the paper's tracker
//! always, Choreo's while its colour cues are on.
//!
//! A take tracked once already ([`super::archive::track_source`], as the Capture tab does) is
//! scored by [`score_take`] on the same path: each moment's take time from its front frame's
//! sequence number, the same per-joint counts and error curves.

use std::time::Instant;

use super::archive::{PerSensorTracker, TrackedTake};
use super::fusion::{Fusion, FusionRule};
use super::rig::Rig;
use super::studio::{Studio, StudioFrames, Truth};
use super::track::{
    ChoreoTracker, DepthMoment, MomentChannels, MomentError, PaperSettings, PaperTracker,
    PoseProposals, TrackerSettings, for_each_moment,
};
use crate::sensors::{Channel, FrameSource};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions};

/// The distances the harness counts within, metres.
pub const THRESHOLDS_M: [f32; 3] = [0.05, 0.10, 0.15];

/// The paper's figures (within 10 cm): its system, then its multi-Kinect comparison.
pub const PAPER_WITHIN_10CM: [(&str, [f32; 3]); 2] = [
    ("paper (Table 2)", [89.5, 82.5, 92.0]),
    ("paper's multi-Kinect comparison", [69.3, 58.8, 74.3]),
];

/// The joints reported: (label, the joints averaged).
pub const REPORTED: [(&str, &[Joint]); 3] = [
    ("wrist", &[Joint::WristLeft, Joint::WristRight]),
    ("ankle", &[Joint::AnkleLeft, Joint::AnkleRight]),
    ("head", &[Joint::Head]),
];

/// Which tracking pipeline a result is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Variant {
    Choreo,
    Front,
    Fused,
    Average,
    Paper,
}

impl Variant {
    pub const ALL: [Self; 5] = [
        Self::Choreo,
        Self::Front,
        Self::Fused,
        Self::Average,
        Self::Paper,
    ];

    pub const fn name(self) -> &'static str {
        match self {
            Self::Choreo => "choreo",
            Self::Front => "front",
            Self::Fused => "fused",
            Self::Average => "average",
            Self::Paper => "paper",
        }
    }

    pub const fn label(self) -> &'static str {
        match self {
            Self::Choreo => "Choreo (all sensors, one fit)",
            Self::Front => "Choreo, front sensor only",
            Self::Fused => "per-sensor fits + eq. 8 fusion",
            Self::Average => "per-sensor fits, naive average",
            Self::Paper => "paper's particle filter + eq. 8",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }

    /// Whether it reads colour: the paper's tracker always, Choreo's when its colour cues are on.
    pub const fn reads_colour(self, settings: &TrackerSettings) -> bool {
        matches!(self, Self::Paper) || settings.colour_cues
    }
}

/// The channels a source must deliver for `variants`: colour only when one reads it, so
/// a depth-only evaluation never pays for rendering or decoding it.
pub fn channels(variants: &[Variant], settings: &TrackerSettings) -> Vec<Channel> {
    moment_channels(variants, settings).channels()
}

/// The studio's frames for evaluating `variants` on `rig`: the channels they read, and of the
/// colour frames only those a moment's last colour frame is, unless the paper's tracker (which
/// steps on every one) runs.
pub fn studio_frames<'a>(
    studio: &'a Studio,
    rig: &Rig,
    variants: &[Variant],
    settings: &TrackerSettings,
) -> StudioFrames<'a> {
    let frames = StudioFrames::new(studio, &channels(variants, settings));
    if variants.contains(&Variant::Paper) {
        frames
    } else {
        frames.last_colour_per_moment(&rig.sensors[rig.front].name)
    }
}

fn moment_channels(variants: &[Variant], settings: &TrackerSettings) -> MomentChannels {
    if variants.iter().any(|v| v.reads_colour(settings)) {
        MomentChannels::DepthAndColour
    } else {
        MomentChannels::Depth
    }
}

/// Counts for one joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointScore {
    /// Scored frames, misses included.
    pub frames: u32,
    /// Frames within each of [`THRESHOLDS_M`].
    pub within: [u32; 3],
    /// Sum of errors over tracked frames, and how many those were.
    pub error_sum_m: f64,
    pub tracked: u32,
}

impl JointScore {
    fn add(&mut self, error_m: Option<f32>) {
        self.frames += 1;
        if let Some(e) = error_m {
            self.tracked += 1;
            self.error_sum_m += f64::from(e);
            for (count, limit) in self.within.iter_mut().zip(THRESHOLDS_M) {
                *count += u32::from(e <= limit);
            }
        }
    }

    pub fn merge(&mut self, other: &Self) {
        self.frames += other.frames;
        self.tracked += other.tracked;
        self.error_sum_m += other.error_sum_m;
        for (a, b) in self.within.iter_mut().zip(other.within) {
            *a += b;
        }
    }

    /// Share of frames within threshold `i`, in percent.
    pub fn within_pct(&self, i: usize) -> f32 {
        if self.frames == 0 {
            return 0.0;
        }
        100.0 * self.within[i] as f32 / self.frames as f32
    }
}

/// One variant's scores.
#[derive(Clone, Debug, PartialEq)]
pub struct Scores {
    pub joints: [JointScore; JOINT_COUNT],
    /// Tracker time (wall clock on this machine), seconds.
    pub tracker_s: f64,
    pub moments: u32,
}

impl Default for Scores {
    fn default() -> Self {
        Self {
            joints: [JointScore::default(); JOINT_COUNT],
            tracker_s: 0.0,
            moments: 0,
        }
    }
}

impl Scores {
    pub fn merge(&mut self, other: &Self) {
        for (a, b) in self.joints.iter_mut().zip(&other.joints) {
            a.merge(b);
        }
        self.tracker_s += other.tracker_s;
        self.moments += other.moments;
    }

    /// A reported group's counts (both wrists together, …).
    pub fn group(&self, joints: &[Joint]) -> JointScore {
        let mut total = JointScore::default();
        for j in joints {
            total.merge(&self.joints[j.index()]);
        }
        total
    }

    /// Mean per-joint position error over every joint and tracked frame, metres.
    pub fn mpjpe_m(&self) -> f64 {
        let (sum, n) = self
            .joints
            .iter()
            .fold((0.0, 0u32), |(s, n), j| (s + j.error_sum_m, n + j.tracked));
        if n == 0 { f64::NAN } else { sum / f64::from(n) }
    }

    /// Moments tracked per second of tracker time.
    pub fn fps(&self) -> f64 {
        f64::from(self.moments) / self.tracker_s.max(1e-9)
    }
}

/// One variant over one take.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantRun {
    pub variant: Variant,
    pub scores: Scores,
    /// Per scored moment: take time (s) and per-joint error (m; NaN when lost), for plots.
    pub errors: Vec<(f64, [f32; JOINT_COUNT])>,
}

/// Why a take cannot be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Moments(#[from] MomentError),
    #[error("the truth has no depth stream of the front sensor {0:?}")]
    NoFrontTruth(String),
}

/// The truth's joints at a take time, `None` during the registration lead-in or past the end.
pub fn truth_at(truth: &Truth, take_time_s: f64) -> Option<JointPositions> {
    if take_time_s < truth.lead_in_s || truth.joint_positions_m.is_empty() {
        return None;
    }
    let clip_time_s = truth.clip_start_s + take_time_s - truth.lead_in_s;
    let at = clip_time_s * f64::from(truth.clip_fps) - truth.first_frame as f64;
    let last = truth.joint_positions_m.len() - 1;
    if at < 0.0 || at > last as f64 {
        return None;
    }
    let i0 = at.floor() as usize;
    let i1 = (i0 + 1).min(last);
    let blend = (at - i0 as f64) as f32;
    let (a, b) = (&truth.joint_positions_m[i0], &truth.joint_positions_m[i1]);
    Some(std::array::from_fn(|j| a[j].lerp(b[j], blend)))
}

impl VariantRun {
    fn new(variant: Variant) -> Self {
        Self {
            variant,
            scores: Scores::default(),
            errors: Vec::new(),
        }
    }

    /// Scores one moment's skeleton (`None`: lost) against the truth's joints then.
    fn score(
        &mut self,
        take_time_s: f64,
        tracked: Option<&JointPositions>,
        truth: &JointPositions,
    ) {
        let errors: [f32; JOINT_COUNT] = std::array::from_fn(|j| {
            tracked.map_or(f32::NAN, |t: &JointPositions| t[j].distance(truth[j]))
        });
        for (score, e) in self.scores.joints.iter_mut().zip(errors) {
            score.add((!e.is_nan()).then_some(e));
        }
        self.errors.push((take_time_s, errors));
    }
}

/// The truth on the take's clock: a moment's take time from its front depth frame's sequence
/// number, so every tracker, whenever it ran, is scored against the same instants.
struct TruthClock<'a> {
    truth: &'a Truth,
    front_times_s: &'a [f64],
}

impl<'a> TruthClock<'a> {
    fn new(rig: &Rig, truth: &'a Truth) -> Result<Self, EvalError> {
        let front_name = &rig.sensors[rig.front].name;
        let front_times_s = &truth
            .streams
            .iter()
            .find(|s| s.sensor == *front_name && s.channel == "depth")
            .ok_or_else(|| EvalError::NoFrontTruth(front_name.clone()))?
            .capture_times_s;
        Ok(Self {
            truth,
            front_times_s,
        })
    }

    /// The take time of the moment whose front frame is `front_sequence`; NaN past the truth.
    fn take_time_s(&self, front_sequence: u64) -> f64 {
        usize::try_from(front_sequence)
            .ok()
            .and_then(|i| self.front_times_s.get(i))
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// The true joints at that moment, `None` where it is not scored.
    fn truth_at(&self, take_time_s: f64) -> Option<JointPositions> {
        truth_at(self.truth, take_time_s)
    }
}

/// The trackers of a pipeline.
enum Trackers {
    /// One Choreo tracker over the sensors its settings name.
    One(Box<ChoreoTracker>),
    /// One Choreo tracker per depth sensor, fused.
    PerSensor(PerSensorTracker),
    /// The paper's tracker, one filter per station inside, fused by eq. 8.
    Paper(Box<PaperTracker>, Fusion),
}

/// A tracking pipeline under test.
struct Pipeline {
    trackers: Trackers,
    run: VariantRun,
}

impl Pipeline {
    fn new(
        variant: Variant,
        rig: &Rig,
        settings: &TrackerSettings,
        paper_settings: &PaperSettings,
        prior: &mut Option<Box<dyn PoseProposals>>,
    ) -> Self {
        let one = |sensors: Option<Vec<usize>>| {
            ChoreoTracker::new(
                rig.clone(),
                TrackerSettings {
                    sensors,
                    ..settings.clone()
                },
            )
        };
        let trackers = match variant {
            Variant::Choreo => {
                let tracker = one(None);
                Trackers::One(Box::new(match prior.take() {
                    Some(prior) => tracker.with_proposals(prior),
                    None => tracker,
                }))
            }
            Variant::Front => Trackers::One(Box::new(one(Some(vec![rig.front])))),
            Variant::Fused => {
                Trackers::PerSensor(PerSensorTracker::new(rig, settings, FusionRule::EQ8))
            }
            Variant::Average => {
                Trackers::PerSensor(PerSensorTracker::new(rig, settings, FusionRule::Average))
            }
            Variant::Paper => Trackers::Paper(
                Box::new(PaperTracker::new(rig.clone(), settings, *paper_settings)),
                Fusion::new(FusionRule::EQ8),
            ),
        };
        Self {
            trackers,
            run: VariantRun::new(variant),
        }
    }

    fn track(&mut self, moment: &DepthMoment) -> Option<JointPositions> {
        let started = Instant::now();
        let fused = match &mut self.trackers {
            Trackers::One(tracker) => tracker.track(moment).map(|t| t.joints_m),
            Trackers::PerSensor(trackers) => trackers.track(moment).fused,
            Trackers::Paper(tracker, fusion) => fusion.next_frame(&tracker.track(moment)),
        };
        self.run.scores.tracker_s += started.elapsed().as_secs_f64();
        self.run.scores.moments += 1;
        fused
    }
}

/// Scores a take tracked once already (the Capture tab's), the harness's way: the one fit as
/// [`Variant::Choreo`], then, when it was tracked per sensor too, their fusion as
/// [`Variant::Fused`].
pub fn score_take(
    take: &TrackedTake,
    rig: &Rig,
    truth: &Truth,
) -> Result<Vec<VariantRun>, EvalError> {
    let clock = TruthClock::new(rig, truth)?;
    let score = |variant, tracker_s, joints: &mut dyn Iterator<Item = Option<JointPositions>>| {
        let mut run = VariantRun::new(variant);
        run.scores.tracker_s = tracker_s;
        for (moment, joints) in take.moments.iter().zip(joints) {
            run.scores.moments += 1;
            let take_time_s = clock.take_time_s(moment.front_sequence);
            if let Some(truth_joints) = clock.truth_at(take_time_s) {
                run.score(take_time_s, joints.as_ref(), &truth_joints);
            }
        }
        run
    };
    let mut one_fit = take
        .moments
        .iter()
        .map(|m| m.tracked.as_ref().map(|t| t.joints_m));
    let mut runs = vec![score(Variant::Choreo, take.tracker_s, &mut one_fit)];
    if let Some(per_sensor) = &take.per_sensor {
        let mut fused = per_sensor.moments.iter().map(|m| m.fused);
        runs.push(score(Variant::Fused, per_sensor.tracker_s, &mut fused));
    }
    Ok(runs)
}

/// Runs the variants over every moment of `source` and scores them against `truth`.
/// `progress(take_time_s)` is called after each moment. A source for the paper's variant must
/// deliver colour too ([`channels`]).
pub fn evaluate(
    source: &mut dyn FrameSource,
    rig: &Rig,
    truth: &Truth,
    variants: &[Variant],
    settings: &TrackerSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<Vec<VariantRun>, EvalError> {
    let paper_settings = PaperSettings::default();
    evaluate_with(
        source,
        rig,
        truth,
        variants,
        (settings, &paper_settings),
        None,
        progress,
    )
}

/// [`evaluate`] with the paper's tracker sampling as `settings.1` says, and Choreo's one fit
/// ([`Variant::Choreo`]) restarting from `prior`'s postures where it leaves points unexplained.
pub fn evaluate_with(
    source: &mut dyn FrameSource,
    rig: &Rig,
    truth: &Truth,
    variants: &[Variant],
    settings: (&TrackerSettings, &PaperSettings),
    mut prior: Option<Box<dyn PoseProposals>>,
    progress: &mut dyn FnMut(f64),
) -> Result<Vec<VariantRun>, EvalError> {
    let (settings, paper_settings) = settings;
    let clock = TruthClock::new(rig, truth)?;
    let mut pipelines: Vec<Pipeline> = variants
        .iter()
        .map(|&v| Pipeline::new(v, rig, settings, paper_settings, &mut prior))
        .collect();
    let mut handle = |moment: DepthMoment| {
        let take_time_s = clock.take_time_s(moment.front().sequence);
        let truth_joints = clock.truth_at(take_time_s);
        for pipeline in &mut pipelines {
            let tracked = pipeline.track(&moment);
            if let Some(truth_joints) = &truth_joints {
                pipeline
                    .run
                    .score(take_time_s, tracked.as_ref(), truth_joints);
            }
        }
        progress(take_time_s);
    };
    for_each_moment(
        source,
        rig,
        moment_channels(variants, settings),
        &mut handle,
    )?;
    Ok(pipelines.into_iter().map(|p| p.run).collect())
}
