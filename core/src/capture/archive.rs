//! A take tracked, and archived as a clip (paper eqs. 9–10).
//!
//! [`track_source`] runs Choreo's tracker over every moment of a source: one fit over every
//! sensor, and when asked, also one tracker per depth sensor ([`PerSensorTracker`]) whose
//! skeletons are fused by eq. 8 — the paper's structure, shown beside the one fit. [`to_clip`]
//! resamples the one fit's joints to 30 fps and turns them into rotations with the registered
//! (fixed) bone lengths.

use glam::Quat;

use super::fusion::{Fusion, FusionRule, Observation};
use super::rig::Rig;
use super::track::{
    ChoreoTracker, DepthMoment, MomentError, PoseProposals, Tracked, TrackerSettings,
    for_each_moment,
};
use crate::motion::ik::{self, IkError, IkResidual, RotationHints};
use crate::motion::{ARCHIVE_FPS, Clip, ClipMeta};
use crate::sensors::FrameSource;
use crate::skeleton::{JointPositions, Skeleton};

/// One moment of a take as the tracker saw it.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackedMoment {
    /// Seconds from the first moment (the front sensor's arrival clock).
    pub time_s: f64,
    /// The front depth frame's sequence number (the truth's capture times are indexed by it).
    pub front_sequence: u64,
    /// The one fit over every sensor; `None` while no dancer was registered or seen.
    pub tracked: Option<Tracked>,
}

/// Every moment of a take as the tracker saw it.
#[derive(Clone, Debug)]
pub struct TrackedTake {
    pub moments: Vec<TrackedMoment>,
    /// The registered body's bone lengths, when a dancer was registered.
    pub skeleton: Option<Skeleton>,
    /// Tracker time of the one fit, seconds.
    pub tracker_s: f64,
    /// The per-sensor trackers' view of the same moments, when asked for.
    pub per_sensor: Option<PerSensorTake>,
}

impl TrackedTake {
    /// Moments with a skeleton.
    pub fn tracked(&self) -> usize {
        self.moments.iter().filter(|m| m.tracked.is_some()).count()
    }
}

/// A take tracked by one tracker per depth sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct PerSensorTake {
    /// The sensors tracked (rig indices, rig order).
    pub sensors: Vec<usize>,
    /// Per moment, in the order of [`TrackedTake::moments`].
    pub moments: Vec<SensorSkeletons>,
    /// Tracker and fusion time, seconds.
    pub tracker_s: f64,
}

/// Each sensor's skeleton at one moment, and their fusion.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorSkeletons {
    /// Per tracked sensor, in the order of [`PerSensorTracker::sensors`]: its skeleton (world),
    /// `None` while it has none.
    pub observations: Vec<Option<Observation>>,
    pub fused: Option<JointPositions>,
}

/// One Choreo tracker per depth sensor, each registering and tracking from its own view, their
/// skeletons fused by a [`FusionRule`] (the harness's `fused` and `average` variants).
pub struct PerSensorTracker {
    trackers: Vec<(usize, ChoreoTracker)>,
    fusion: Fusion,
}

impl PerSensorTracker {
    /// A tracker for each depth sensor of `rig`, with `settings` but that sensor alone.
    pub fn new(rig: &Rig, settings: &TrackerSettings, rule: FusionRule) -> Self {
        let trackers = (0..rig.sensors.len())
            .filter(|&i| rig.sensors[i].depth.is_some())
            .map(|i| {
                let settings = TrackerSettings {
                    sensors: Some(vec![i]),
                    ..settings.clone()
                };
                (i, ChoreoTracker::new(rig.clone(), settings))
            })
            .collect();
        Self {
            trackers,
            fusion: Fusion::new(rule),
        }
    }

    /// The sensors tracked (rig indices, rig order).
    pub fn sensors(&self) -> Vec<usize> {
        self.trackers.iter().map(|(i, _)| *i).collect()
    }

    /// Tracks one moment with every sensor's tracker and fuses what they saw.
    pub fn track(&mut self, moment: &DepthMoment) -> SensorSkeletons {
        let observations: Vec<Option<Observation>> = self
            .trackers
            .iter_mut()
            .map(|(_, tracker)| {
                tracker.track(moment).map(|t| Observation {
                    joints_m: t.joints_m,
                    confidence: t.confidence,
                })
            })
            .collect();
        let seen: Vec<Observation> = observations.iter().flatten().copied().collect();
        SensorSkeletons {
            fused: self.fusion.next_frame(&seen),
            observations,
        }
    }
}

/// Which trackers [`track_source`] runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorFits {
    /// One fit over every sensor.
    OneFit,
    /// That, and one tracker per depth sensor fused by eq. 8 (about twice the time in all).
    AlsoPerSensor,
}

/// Why a take could not be archived.
#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    #[error(transparent)]
    Moments(#[from] MomentError),
    #[error("no dancer was registered: the take needs a T-pose facing the front sensor first")]
    NotRegistered,
    #[error("fewer than two tracked moments after {start_s:.1} s")]
    TooShort { start_s: f64 },
    #[error(transparent)]
    Ik(#[from] IkError),
}

/// Runs Choreo's tracker over every moment of `source` (and the per-sensor trackers when `fits`
/// asks), its one fit with the pose `prior` when given; `progress(seconds)` after each moment.
pub fn track_source(
    source: &mut dyn FrameSource,
    rig: &Rig,
    settings: &TrackerSettings,
    fits: SensorFits,
    prior: Option<Box<dyn PoseProposals>>,
    progress: &mut dyn FnMut(f64),
) -> Result<TrackedTake, ArchiveError> {
    let mut tracker = ChoreoTracker::new(rig.clone(), settings.clone());
    if let Some(prior) = prior {
        tracker = tracker.with_proposals(prior);
    }
    let mut per_sensor = match fits {
        SensorFits::OneFit => None,
        SensorFits::AlsoPerSensor => {
            let trackers = PerSensorTracker::new(rig, settings, FusionRule::EQ8);
            let take = PerSensorTake {
                sensors: trackers.sensors(),
                moments: Vec::new(),
                tracker_s: 0.0,
            };
            Some((trackers, take))
        }
    };
    let mut moments = Vec::new();
    let mut first_ns = None;
    let mut tracker_s = 0.0;
    for_each_moment(source, rig, settings.moment_channels(), &mut |moment| {
        let host_ns = moment.front().host_time_ns;
        let time_s = (host_ns - *first_ns.get_or_insert(host_ns)) as f64 * 1e-9;
        let started = std::time::Instant::now();
        let tracked = tracker.track(&moment);
        tracker_s += started.elapsed().as_secs_f64();
        if let Some((trackers, take)) = &mut per_sensor {
            let started = std::time::Instant::now();
            take.moments.push(trackers.track(&moment));
            take.tracker_s += started.elapsed().as_secs_f64();
        }
        moments.push(TrackedMoment {
            time_s,
            front_sequence: moment.front().sequence,
            tracked,
        });
        progress(time_s);
    })?;
    Ok(TrackedTake {
        moments,
        skeleton: tracker.model().map(|m| m.skeleton.clone()),
        tracker_s,
        per_sensor: per_sensor.map(|(_, take)| take),
    })
}

/// The tracked moments from `start_s` on as a clip at [`ARCHIVE_FPS`]: joints interpolated
/// between tracked moments (gaps bridged), rotations solved with the registered skeleton and
/// the tracker's world rotations as twist hints.
pub fn to_clip(
    take: &TrackedTake,
    meta: ClipMeta,
    start_s: f64,
) -> Result<(Clip, IkResidual), ArchiveError> {
    let skeleton = take.skeleton.clone().ok_or(ArchiveError::NotRegistered)?;
    let tracked: Vec<(f64, &Tracked)> = take
        .moments
        .iter()
        .filter(|m| m.time_s >= start_s)
        .filter_map(|m| m.tracked.as_ref().map(|k| (m.time_s, k)))
        .collect();
    let (Some(first), Some(last)) = (tracked.first(), tracked.last()) else {
        return Err(ArchiveError::TooShort { start_s });
    };
    if tracked.len() < 2 {
        return Err(ArchiveError::TooShort { start_s });
    }
    let frames = ((last.0 - first.0) * f64::from(ARCHIVE_FPS)).floor() as usize + 1;
    let mut positions: Vec<JointPositions> = Vec::with_capacity(frames);
    let mut hints: Vec<RotationHints> = Vec::with_capacity(frames);
    let mut next = 1;
    for frame in 0..frames {
        let t = first.0 + frame as f64 / f64::from(ARCHIVE_FPS);
        while next + 1 < tracked.len() && tracked[next].0 < t {
            next += 1;
        }
        let (t0, a) = tracked[next - 1];
        let (t1, b) = tracked[next];
        let blend = if t1 > t0 {
            ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        positions.push(std::array::from_fn(|j| {
            a.joints_m[j].lerp(b.joints_m[j], blend)
        }));
        hints.push(std::array::from_fn(|j| {
            let (qa, qb): (Quat, Quat) = (a.world_rotations[j], b.world_rotations[j]);
            qa.slerp(qb, blend)
        }));
    }
    Ok(ik::solve(
        meta,
        ARCHIVE_FPS,
        skeleton,
        &positions,
        Some(&hints),
    )?)
}
