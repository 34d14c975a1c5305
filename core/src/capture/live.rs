//! The kiosk's live posture: one depth sensor in front of a visitor (the paper's "user posture
//! grabbed from a Kinect v2").
//!
//! A visitor steps in and holds a T-pose facing the screen; once the arms have been seen out for
//! a few frames, [`ChoreoTracker`] registers them with that one sensor and tracks them frame by
//! frame. When the posture holds still for [`LiveSettings::hold_s`], its average over the hold is
//! offered for search once; moving again arms the next hold. When nobody has been seen for
//! [`LiveSettings::leave_after_s`], the visitor is forgotten, so the next one registers afresh.
//!
//! The kiosk finds the floor itself: the sensor's height and tilt in the rig are only what the
//! operator measured, and a degree of tilt lifts the floor 5 cm at the visitor's feet, which
//! then count as body. Before the first visitor registers, a plane is fitted to the floor in
//! view and the sensor's pose corrected so that plane is y = 0
//! ([`floor_from_depth`](super::unify::floor::floor_from_depth)).
//!
//! One view is the hard case: the far side of the body is hidden and a chest can flip front to
//! back. The kiosk knows what a general tracker does not, and uses it:
//! - the visitor faces the screen, so a pose that faces away is refitted from the same pose
//!   turned to face the sensor, and kept when it explains the depth better;
//! - a held pose is averaged over its frames, which halves the noise of a single fit;
//! - the motion database holds the poses worth finding: [`LiveTracker::refine`] fits the last
//!   frame again from database postures. The caller searches (capture sits below search).

use std::collections::VecDeque;

use glam::{Quat, Vec3};

use super::rig::Rig;
use super::track::body::{Pose, torso_facing};
use super::track::fit::FitSettings;
use super::track::tracker::{MIN_PERSON_POINTS, percentile as quantile};
use super::track::{ChoreoTracker, DepthFrame, DepthMoment, Tracked, TrackerSettings};
use super::unify::floor::floor_from_depth;
use crate::skeleton::{Joint, JointPositions};

/// How the kiosk tracks.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveSettings {
    pub tracker: TrackerSettings,
    /// Consecutive frames that must show a T-pose before registering.
    pub t_pose_frames: usize,
    /// Nobody seen for this long means the visitor left.
    pub leave_after_s: f64,
    /// A posture is still while every end effector stays this close to its mean.
    pub still_m: f32,
    /// Over this much of the recent past.
    pub still_window_s: f64,
    /// How long a posture must be held to be searched.
    pub hold_s: f64,
}

impl Default for LiveSettings {
    fn default() -> Self {
        let tracker = TrackerSettings::default();
        Self {
            // One view has a fraction of a rig's points, so each may carry more detail, and a
            // visitor holding still gives the fit time: more points and iterations than a rig's
            // tracker, within a 30 fps budget on one core.
            tracker: TrackerSettings {
                points_per_view: 1000,
                // The kiosk levels its one sensor on the very floor it cuts (no calibration
                // carries another sensor's error into it), and sees each foot from one side
                // only, where the studio's 4 cm cut takes much of what is seen of a shoe: at
                // 2.5 cm, kiosk-eval's ankles within 10 cm rose from 85 to 94 % (seed 1) and
                // from 86 to 91 % (seed 2), and top-5 from 92 to 94 % and 86 to 88 %.
                floor_m: 0.025,
                fit: FitSettings {
                    iterations: 14,
                    ..tracker.fit
                },
                ..tracker
            },
            t_pose_frames: 8,
            leave_after_s: 1.0,
            still_m: 0.06,
            still_window_s: 0.3,
            hold_s: 1.2,
        }
    }
}

/// Where the kiosk is with its visitor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LiveState {
    /// Nobody in front of the sensor.
    NoVisitor,
    /// Somebody is there; the kiosk waits for a T-pose to register them.
    AwaitingTPose,
    Tracking,
}

/// What one frame gave.
#[derive(Clone, Debug, PartialEq)]
pub struct LiveUpdate {
    pub state: LiveState,
    /// The tracked joints (world frame of the rig, metres) while tracking.
    pub tracked: Option<Tracked>,
    /// How far the current hold is, 0 to 1 (1 once searched).
    pub hold_progress: f32,
    /// A posture held for [`LiveSettings::hold_s`]: its average over the hold, given once.
    pub held: Option<JointPositions>,
}

/// The kiosk's tracker of one visitor at a time.
pub struct LiveTracker {
    rig: Rig,
    settings: LiveSettings,
    tracker: ChoreoTracker,
    state: LiveState,
    t_pose_seen: usize,
    last_person_s: f64,
    /// Recent tracked postures with their times.
    recent: VecDeque<(f64, JointPositions)>,
    hold_since_s: Option<f64>,
    hold_given: bool,
    last_moment: Option<DepthMoment>,
    /// Where the visitor was last seen before registration (floor).
    entry_centre_m: Vec3,
    /// Whether the sensor's pose has been corrected from the floor.
    floor_found: bool,
}

impl LiveTracker {
    /// A tracker for the front sensor of `rig`.
    pub fn new(rig: Rig, settings: LiveSettings) -> Self {
        let tracker = Self::fresh_tracker(&rig, &settings);
        Self {
            rig,
            settings,
            tracker,
            state: LiveState::NoVisitor,
            t_pose_seen: 0,
            last_person_s: f64::NEG_INFINITY,
            recent: VecDeque::new(),
            hold_since_s: None,
            hold_given: false,
            last_moment: None,
            entry_centre_m: Vec3::ZERO,
            floor_found: false,
        }
    }

    fn fresh_tracker(rig: &Rig, settings: &LiveSettings) -> ChoreoTracker {
        ChoreoTracker::new(
            rig.clone(),
            TrackerSettings {
                sensors: Some(vec![rig.front]),
                ..settings.tracker.clone()
            },
        )
    }

    pub fn state(&self) -> LiveState {
        self.state
    }

    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// Tracks one depth frame of the front sensor, taken at `time_s` (any monotonic clock).
    pub fn push(&mut self, frame: DepthFrame, time_s: f64) -> LiveUpdate {
        if !self.floor_found {
            self.find_floor(&frame.depth_mm);
        }
        let moment = DepthMoment {
            frames: vec![frame],
            skew_s: 0.0,
            colour: Vec::new(),
        };
        let update = self.track(&moment, time_s);
        self.last_moment = Some(moment);
        update
    }

    fn track(&mut self, moment: &DepthMoment, time_s: f64) -> LiveUpdate {
        if self.state == LiveState::Tracking {
            // The tracker segments the frame itself and sees nobody when too few points remain
            // (the same threshold as here), so the frame is segmented once.
            let Some(tracked) = self.tracker.track(moment) else {
                self.note_absence(time_s);
                return self.update(None, 0.0, None);
            };
            self.last_person_s = time_s;
            return self.tracked(moment, time_s, tracked);
        }
        // Whoever steps up may stand off the spot: look again around where they are.
        let first = self.points(moment, self.entry_centre_m);
        if first.len() >= MIN_PERSON_POINTS {
            self.entry_centre_m = centroid(&first).with_y(0.0);
            self.tracker.look_for_person_at(self.entry_centre_m);
        }
        let points = self.points(moment, self.entry_centre_m);
        if points.len() < MIN_PERSON_POINTS {
            self.note_absence(time_s);
            return self.update(None, 0.0, None);
        }
        self.last_person_s = time_s;
        self.state = LiveState::AwaitingTPose;
        let toward_sensor_m = self.sensor_position_m() - centroid(&points);
        self.t_pose_seen = if is_t_pose(&points, toward_sensor_m) {
            self.t_pose_seen + 1
        } else {
            0
        };
        if self.t_pose_seen < self.settings.t_pose_frames {
            return self.update(None, 0.0, None);
        }
        let Some(tracked) = self.tracker.track(moment) else {
            return self.update(None, 0.0, None);
        };
        // The registration T-pose is not a pose to search: a hold counts once they move.
        self.hold_given = true;
        self.state = LiveState::Tracking;
        self.tracked(moment, time_s, tracked)
    }

    /// A frame without anybody: after [`LiveSettings::leave_after_s`] of them the visitor left.
    fn note_absence(&mut self, time_s: f64) {
        if time_s - self.last_person_s > self.settings.leave_after_s {
            self.forget_visitor();
        }
    }

    /// A tracked frame: turned to face the sensor if it faced away, and followed for a hold.
    fn tracked(&mut self, moment: &DepthMoment, time_s: f64, mut tracked: Tracked) -> LiveUpdate {
        if let Some(turned) = self.facing_start(&tracked)
            && let Some(better) = self.tracker.try_starts(moment, &[turned])
        {
            tracked = better;
        }
        let (progress, held) = self.hold(time_s, &tracked.joints_m);
        self.update(Some(tracked), progress, held)
    }

    /// Corrects the sensor's pose so the floor in view is y = 0 (once it is seen).
    fn find_floor(&mut self, depth_mm: &[u16]) {
        let sensor = &self.rig.sensors[self.rig.front];
        let Some(intrinsics) = sensor.depth else {
            return;
        };
        let Some(corrected) = floor_from_depth(depth_mm, &intrinsics, &sensor.world_from_sensor)
        else {
            return;
        };
        self.rig.sensors[self.rig.front].world_from_sensor = corrected;
        self.tracker = Self::fresh_tracker(&self.rig, &self.settings);
        self.floor_found = true;
    }

    /// The visitor's points in the volume around `centre_m`.
    fn points(&self, moment: &DepthMoment, centre_m: Vec3) -> Vec<Vec3> {
        self.tracker
            .views(moment, centre_m.with_y(0.0))
            .iter()
            .flat_map(|v| v.points_m.iter().copied())
            .collect()
    }

    fn update(
        &self,
        tracked: Option<Tracked>,
        hold_progress: f32,
        held: Option<JointPositions>,
    ) -> LiveUpdate {
        LiveUpdate {
            state: self.state,
            tracked,
            hold_progress,
            held,
        }
    }

    fn forget_visitor(&mut self) {
        if self.state != LiveState::NoVisitor {
            self.tracker = Self::fresh_tracker(&self.rig, &self.settings);
            self.state = LiveState::NoVisitor;
        }
        self.entry_centre_m = Vec3::ZERO;
        self.t_pose_seen = 0;
        self.recent.clear();
        self.hold_since_s = None;
        self.hold_given = false;
    }

    fn sensor_position_m(&self) -> Vec3 {
        self.rig
            .sensors
            .get(self.rig.front)
            .map_or(Vec3::Z * 2.5, |s| s.world_from_sensor.translation_m)
    }

    /// The tracked pose turned to face the sensor, when it faces away from it.
    fn facing_start(&self, tracked: &Tracked) -> Option<Pose> {
        let pose = *self.tracker.pose()?;
        let facing = torso_facing(&tracked.joints_m)?;
        let toward = (self.sensor_position_m() - pose.root_m)
            .with_y(0.0)
            .try_normalize()?;
        if facing.dot(toward) > FACING_AWAY_COS {
            return None;
        }
        Some(pose.turned(Quat::from_rotation_arc(facing, toward)))
    }

    /// Follows the hold: its progress and, once, the posture averaged over it.
    fn hold(&mut self, time_s: f64, joints_m: &JointPositions) -> (f32, Option<JointPositions>) {
        self.recent.push_back((time_s, *joints_m));
        let keep_s = self.settings.hold_s + self.settings.still_window_s;
        while self
            .recent
            .front()
            .is_some_and(|(t, _)| time_s - t > keep_s)
        {
            self.recent.pop_front();
        }
        let window: Vec<&JointPositions> = self
            .recent
            .iter()
            .filter(|(t, _)| time_s - t <= self.settings.still_window_s)
            .map(|(_, j)| j)
            .collect();
        if !is_still(&window, self.settings.still_m) {
            self.hold_since_s = None;
            self.hold_given = false;
            return (0.0, None);
        }
        let since_s = *self.hold_since_s.get_or_insert(time_s);
        let progress = ((time_s - since_s) / self.settings.hold_s).min(1.0) as f32;
        if progress < 1.0 || self.hold_given {
            return (progress, None);
        }
        self.hold_given = true;
        let held: Vec<&JointPositions> = self
            .recent
            .iter()
            .filter(|(t, _)| *t >= since_s)
            .map(|(_, j)| j)
            .collect();
        (1.0, Some(mean_posture(&held)))
    }

    /// Fits the last frame again from each of `proposals` (postures of the motion database, in
    /// any frame and body size: each is turned to face the sensor and placed where the visitor
    /// stands) and keeps the best when it explains the depth better. The new joints, or `None`
    /// when no proposal did better.
    pub fn refine(&mut self, proposals: &[JointPositions]) -> Option<JointPositions> {
        let moment = self.last_moment.as_ref()?;
        let pose = *self.tracker.pose()?;
        let skeleton = self.tracker.model()?.skeleton.clone();
        let toward = (self.sensor_position_m() - pose.root_m)
            .with_y(0.0)
            .try_normalize()?;
        let starts: Vec<Pose> = proposals
            .iter()
            .filter_map(|p| Pose::from_posture_facing(&skeleton, p, toward, pose.root_m))
            .collect();
        let better = self.tracker.try_starts(moment, &starts)?;
        Some(better.joints_m)
    }
}

/// A torso facing farther than about 100° from the sensor faces away.
const FACING_AWAY_COS: f32 = -0.17;

/// Whether the points look like a person with both arms out to the sides, seen from the
/// direction `toward_sensor_m`: the arm span about the stature, measured across the view.
fn is_t_pose(points_m: &[Vec3], toward_sensor_m: Vec3) -> bool {
    let Some(toward) = toward_sensor_m.with_y(0.0).try_normalize() else {
        return false;
    };
    let across = Vec3::Y.cross(toward);
    let mut heights: Vec<f32> = points_m.iter().map(|p| p.y).collect();
    let stature_m = quantile(&mut heights, 0.995);
    let centre = centroid(points_m);
    let mut spans: Vec<f32> = points_m
        .iter()
        .filter(|p| p.y > 0.7 * stature_m && p.y < 0.9 * stature_m)
        .map(|p| (*p - centre).dot(across))
        .collect();
    if spans.len() < 20 || stature_m < 1.0 {
        return false;
    }
    let span_m = quantile(&mut spans, 0.99) - quantile(&mut spans, 0.01);
    span_m > 0.7 * stature_m
}

/// Whether every end effector and the head stay within `still_m` of their mean.
fn is_still(window: &[&JointPositions], still_m: f32) -> bool {
    if window.len() < 3 {
        return false;
    }
    let mean = mean_posture(window);
    window.iter().all(|joints| {
        STILL_JOINTS
            .iter()
            .all(|j| joints[j.index()].distance(mean[j.index()]) < still_m)
    })
}

const STILL_JOINTS: [Joint; 5] = [
    Joint::Head,
    Joint::HandLeft,
    Joint::HandRight,
    Joint::FootLeft,
    Joint::FootRight,
];

fn mean_posture(postures: &[&JointPositions]) -> JointPositions {
    let n = postures.len().max(1) as f32;
    std::array::from_fn(|j| postures.iter().map(|p| p[j]).sum::<Vec3>() / n)
}

fn centroid(points_m: &[Vec3]) -> Vec3 {
    points_m.iter().sum::<Vec3>() / points_m.len().max(1) as f32
}
