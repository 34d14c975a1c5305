//! From a tracked take to an archived clip (paper eqs. 9–10): the tracker's joints resampled to
//! 30 fps and turned into rotations with the registered (fixed) bone lengths.

use glam::Quat;

use super::rig::Rig;
use super::track::{
    ChoreoTracker, MomentChannels, MomentError, Tracked, TrackerSettings, for_each_moment,
};
use crate::motion::ik::{self, IkError, IkResidual, RotationHints};
use crate::motion::{ARCHIVE_FPS, Clip, ClipMeta};
use crate::sensors::FrameSource;
use crate::skeleton::{JointPositions, Skeleton};

/// Every moment of a take as the tracker saw it.
#[derive(Clone, Debug)]
pub struct TrackedTake {
    /// Per moment: seconds from the first moment (the front sensor's arrival clock), and the
    /// tracked skeleton (`None` while no dancer was registered or seen).
    pub moments: Vec<(f64, Option<Tracked>)>,
    /// The registered body's bone lengths, when a dancer was registered.
    pub skeleton: Option<Skeleton>,
    /// Tracker time, seconds.
    pub tracker_s: f64,
}

impl TrackedTake {
    /// Moments with a skeleton.
    pub fn tracked(&self) -> usize {
        self.moments.iter().filter(|(_, t)| t.is_some()).count()
    }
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

/// Runs Choreo's tracker over every moment of `source`; `progress(seconds)` after each.
pub fn track_source(
    source: &mut dyn FrameSource,
    rig: &Rig,
    settings: &TrackerSettings,
    progress: &mut dyn FnMut(f64),
) -> Result<TrackedTake, ArchiveError> {
    let mut tracker = ChoreoTracker::new(rig.clone(), settings.clone());
    let mut moments = Vec::new();
    let mut first_ns = None;
    let mut tracker_s = 0.0;
    for_each_moment(source, rig, MomentChannels::Depth, &mut |moment| {
        let host_ns = moment.front().host_time_ns;
        let time_s = (host_ns - *first_ns.get_or_insert(host_ns)) as f64 * 1e-9;
        let started = std::time::Instant::now();
        let tracked = tracker.track(&moment);
        tracker_s += started.elapsed().as_secs_f64();
        moments.push((time_s, tracked));
        progress(time_s);
    })?;
    Ok(TrackedTake {
        moments,
        skeleton: tracker.model().map(|m| m.skeleton.clone()),
        tracker_s,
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
        .filter(|(t, _)| *t >= start_s)
        .filter_map(|(t, tracked)| tracked.as_ref().map(|k| (*t, k)))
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
