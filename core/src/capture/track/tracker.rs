//! Choreo's tracker: registration from a T-pose, then one model fit over every sensor per moment.
//!
//! **Registration** (paper: "an initial skeleton of the dancer"): the first moment that shows a
//! person is taken as the T-pose facing the front sensor. Stature comes from the top of the point
//! cloud and arm length from the arm span; the default skeleton is scaled to them, then fitted to
//! the T-pose with the bone lengths free. Those lengths are held fixed inside the model from then
//! on (eq. 10). Refining them moment by moment while the dancer moves let them follow each
//! moment's fit errors (feet grew from 13 to 29 cm, forearms by 8 cm) and cost the wrists more
//! than it won: on the harness's four held-out takes (hex6, every sensor imperfection), wrists
//! within 10 cm went from 53 to 93 % without it.
//!
//! **Tracking:** the prediction is the last pose (zero velocity: a constant-velocity prediction is
//! thrown off by mocap glitches and fast turns), the fit ([`super::fit`]) refines it against every
//! view's points and silhouettes at once.
//!
//! **Recovery:** a lost limb leaves its points unexplained. After the fit, every limb that could
//! reach those points is restarted straight toward the farthest one in reach (an extremity, as
//! geodesic extrema are in Plagemann et al. 2010), fitted briefly, and kept when the energy falls.
//!
//! **Database pose prior** (when given one, [`ChoreoTracker::with_proposals`]): where points are
//! still unexplained after the restarts, the motion database's postures nearest the tracked one
//! are fitted too, turned to the tracked torso and placed at its root, and the best kept when
//! the energy falls. On the harness's eight held-out takes (hex6, every imperfection, seed 1,
//! rig calibrated, levelled and placed on the stage, each take's own clip left out of the
//! database) it changed wrists within 10 cm not at all (92.6 %) and ankles from 98.3 to 97.7 %
//! at less than half the frame rate, so it is asked for (`capture eval --prior`), not the default.
//! (Before every sensor was levelled on its floor it lifted ankles from 95.2 to 99.1 %, probably
//! by recovering feet from the floor that leaked into tilted sensors' views.)

use std::time::Instant;

use glam::{Quat, Vec3};

use super::body::{BodyModel, Limb, Pose, torso_facing};
use super::colour::{Camera, ColourCounts, ColourModel, station_camera};
use super::fit::{Fit, FitSettings, fit, unexplained_points};
use super::sync::{DepthMoment, MomentChannels};
use super::view::{DepthView, Volume};
use crate::capture::rig::Rig;
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// How the tracker runs.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerSettings {
    /// The rig sensors to use (indices); `None` for every depth sensor.
    pub sensors: Option<Vec<usize>>,
    /// Points kept per view after thinning.
    pub points_per_view: usize,
    /// Returns below this height are the floor ([`Volume::floor_m`]).
    pub floor_m: f32,
    pub fit: FitSettings,
    /// Iterations of the registration fit.
    pub registration_iterations: usize,
    /// Bone lengths known beforehand (a dancer registered earlier in the session, or the
    /// harness's true lengths, labelled so); registration then measures only where they stand.
    pub known_skeleton: Option<Skeleton>,
    /// Whether a point whose colour a capsule's clothes do not have counts farther from it
    /// ([`super::colour`]); the moments then carry colour. Off by default: on calibrated takes it
    /// has not yet beaten depth alone on every category (see `capture eval --colour`).
    pub colour_cues: bool,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            sensors: None,
            points_per_view: 700,
            floor_m: Volume::STUDIO_FLOOR_M,
            fit: FitSettings::default(),
            registration_iterations: 30,
            known_skeleton: None,
            colour_cues: false,
        }
    }
}

impl TrackerSettings {
    /// What the tracker's moments must carry: colour too while its colour cues are on.
    pub fn moment_channels(&self) -> MomentChannels {
        if self.colour_cues {
            MomentChannels::DepthAndColour
        } else {
            MomentChannels::Depth
        }
    }
}

/// One tracked moment.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracked {
    pub joints_m: JointPositions,
    /// Per joint in [0, 1]: how well the views agree with it.
    pub confidence: [f32; JOINT_COUNT],
    /// The pose's world rotations (twist hints for positions → rotations).
    pub world_rotations: [Quat; JOINT_COUNT],
}

/// Where the tracker's time went, summed over moments (wall clock, seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Segmentation, back-projection and silhouette distance transforms.
    pub views_s: f64,
    /// The model fit (registration included).
    pub fit_s: f64,
    /// Limb restarts.
    pub recovery_s: f64,
    pub moments: u32,
}

/// Postures to restart from where a fit leaves the dancer's points unexplained: the motion
/// database's postures nearest the tracked one (capture sits below search, so the caller brings
/// them).
pub trait PoseProposals: Send {
    /// Postures near `joints_m`, as joint positions in any frame and of any body size.
    fn propose(&mut self, joints_m: &JointPositions) -> Vec<JointPositions>;
}

/// Choreo's model-fitting tracker.
pub struct ChoreoTracker {
    rig: Rig,
    settings: TrackerSettings,
    model: Option<BodyModel>,
    pose: Option<Pose>,
    /// Per rig sensor: its station's colour camera (rig index, camera), for colour cues.
    colour_cameras: Vec<Option<(usize, Camera)>>,
    /// The registered body's clothes, once learned ([`LEARN_COLOUR_MOMENTS`]).
    colours: Option<ColourModel>,
    /// The colours seen so far on each capsule, while they are being learned.
    colour_counts: Option<ColourCounts>,
    /// Where to look for a person before one is registered (the stage centre by default).
    entry_centre_m: Vec3,
    times: StageTimes,
    /// The pose prior from the motion database, when the tracker was given one.
    proposals: Option<Box<dyn PoseProposals>>,
}

/// Moments from registration on whose fits teach the colour cues what the dancer wears: the
/// registration's T-pose alone shows some parts in few pixels, and each moment's colour noise
/// and edges differ.
const LEARN_COLOUR_MOMENTS: usize = 10;

/// Fewest foreground points over all views that count as a person.
pub(crate) const MIN_PERSON_POINTS: usize = 150;

/// How far a proposal's fit may move the hips or the head from the tracked pose (a torso turned
/// to face the sensor moves the head about 10 cm).
const START_MAX_SHIFT_M: f32 = 0.25;

impl ChoreoTracker {
    pub fn new(rig: Rig, settings: TrackerSettings) -> Self {
        let colour_cameras: Vec<_> = (0..rig.sensors.len())
            .map(|i| station_camera(&rig, i).filter(|_| settings.colour_cues))
            .collect();
        Self {
            rig,
            settings,
            model: None,
            pose: None,
            colour_cameras,
            colours: None,
            colour_counts: None,
            entry_centre_m: Vec3::ZERO,
            times: StageTimes::default(),
            proposals: None,
        }
    }

    /// The tracker restarting from database postures where its fit leaves points unexplained
    /// (see [`PoseProposals`]).
    pub fn with_proposals(mut self, proposals: Box<dyn PoseProposals>) -> Self {
        self.proposals = Some(proposals);
        self
    }

    /// Time spent per stage so far.
    pub fn times(&self) -> StageTimes {
        self.times
    }

    /// Looks for the person to register around `centre_m` (on the floor) instead of the stage
    /// centre: a kiosk visitor may step up anywhere in view.
    pub fn look_for_person_at(&mut self, centre_m: Vec3) {
        self.entry_centre_m = centre_m.with_y(0.0);
    }

    /// The registered body, once registered.
    pub fn model(&self) -> Option<&BodyModel> {
        self.model.as_ref()
    }

    /// The segmented views of a moment around `centre_m`, each point with the capsules that may
    /// explain it once the dancer's colours are known.
    pub fn views(&self, moment: &DepthMoment, centre_m: Vec3) -> Vec<DepthView> {
        let volume = Volume {
            floor_m: self.settings.floor_m,
            ..Volume::around(centre_m)
        };
        let mut views: Vec<DepthView> = moment
            .frames
            .iter()
            .filter(|f| {
                self.settings
                    .sensors
                    .as_ref()
                    .is_none_or(|chosen| chosen.contains(&f.sensor))
            })
            .filter_map(|frame| {
                let sensor = self.rig.sensors.get(frame.sensor)?;
                let intrinsics = sensor.depth?;
                let mut view = DepthView::new(
                    frame.sensor,
                    intrinsics,
                    &sensor.world_from_sensor,
                    &frame.depth_mm,
                    &volume,
                    self.settings.points_per_view,
                );
                if let Some((camera_sensor, camera)) = &self.colour_cameras[frame.sensor]
                    && let Some(colour) = moment.latest_colour(*camera_sensor)
                {
                    view.sample_colours(camera, &colour.rgb);
                }
                Some(view)
            })
            .collect();
        if let Some(colours) = &self.colours {
            colours.label(&mut views);
        }
        views
    }

    /// Tracks one moment: `None` until a person has been registered, or while none is seen.
    pub fn track(&mut self, moment: &DepthMoment) -> Option<Tracked> {
        let started = Instant::now();
        self.times.moments += 1;
        let centre_m = self
            .pose
            .map_or(self.entry_centre_m, |p| p.root_m.with_y(0.0));
        let views = self.views(moment, centre_m);
        self.times.views_s += started.elapsed().as_secs_f64();
        let points: usize = views.iter().map(|v| v.points_m.len()).sum();
        if points < MIN_PERSON_POINTS {
            return None;
        }
        let (mut model, fitted) = match (&self.model, self.pose) {
            (Some(model), Some(previous)) => {
                let fit_started = Instant::now();
                let fitted = fit(
                    model,
                    &previous,
                    &previous,
                    None,
                    &views,
                    &self.settings.fit,
                );
                let recovery_started = Instant::now();
                self.times.fit_s += (recovery_started - fit_started).as_secs_f64();
                let fitted = self.recover(model, fitted, &previous, &views);
                let fitted = match self.proposals.as_mut() {
                    Some(proposals) => propose(
                        model,
                        fitted,
                        &previous,
                        &views,
                        proposals.as_mut(),
                        &self.settings,
                    ),
                    None => fitted,
                };
                self.times.recovery_s += recovery_started.elapsed().as_secs_f64();
                (model.clone(), fitted)
            }
            _ => {
                let (model, start) = self.register(&views)?;
                let settings = FitSettings {
                    iterations: self.settings.registration_iterations,
                    ..self.settings.fit
                };
                let estimate = self.settings.known_skeleton.is_none();
                let lengths = estimate.then_some(&model.skeleton);
                let fit_started = Instant::now();
                let fitted = fit(&model, &start, &start, lengths, &views, &settings);
                self.times.fit_s += fit_started.elapsed().as_secs_f64();
                (model, fitted)
            }
        };
        model.skeleton = fitted.skeleton.clone();
        if self.colours.is_none() {
            self.learn_colours(&model, &fitted.pose, &views);
        }
        self.model = Some(model);
        Some(self.accept(fitted))
    }

    /// The current pose, once registered.
    pub fn pose(&self) -> Option<&Pose> {
        self.pose.as_ref()
    }

    /// Fits the last tracked moment again from each of `starts` (proposals from outside: poses
    /// from the motion database, a pose facing the sensor) and keeps the best if it explains the
    /// views better than the tracked pose does. `None` when no start did.
    ///
    /// Each start is fitted with weak priors (a proposal is not a prediction to stay near), and
    /// so is the tracked pose, so all energies are measured alike. A start may re-pose the body,
    /// not move it: a fit whose hips or head end farther than [`START_MAX_SHIFT_M`] from the
    /// tracked pose's has folded the body onto another part of the cloud, whatever its energy.
    pub fn try_starts(&mut self, moment: &DepthMoment, starts: &[Pose]) -> Option<Tracked> {
        let model = self.model.clone()?;
        let current = self.pose?;
        let views = self.views(moment, current.root_m.with_y(0.0));
        let settings = FitSettings {
            iterations: self.settings.fit.iterations + 5,
            rotation_prior: 0.02,
            root_prior: 0.05,
            ..self.settings.fit
        };
        let started = Instant::now();
        let baseline = fit(&model, &current, &current, None, &views, &settings);
        let best = starts
            .iter()
            .map(|start| fit(&model, start, start, None, &views, &settings))
            .filter(|f| !moved_body(&model, &current, &f.pose))
            .min_by(|a, b| a.energy.total_cmp(&b.energy));
        self.times.recovery_s += started.elapsed().as_secs_f64();
        best.filter(|b| b.energy < baseline.energy)
            .map(|b| self.accept(b))
    }

    fn accept(&mut self, fitted: Fit) -> Tracked {
        let skeleton = self
            .model
            .as_ref()
            .map_or(&fitted.skeleton, |m| &m.skeleton);
        let joints_m = fitted.pose.positions(skeleton);
        self.pose = Some(fitted.pose);
        Tracked {
            joints_m,
            confidence: fitted.confidence,
            world_rotations: fitted.pose.world,
        }
    }

    /// Counts the colours on every capsule with the body at `pose`, the moment's fit, and after
    /// [`LEARN_COLOUR_MOMENTS`] moments learns what the dancer wears from them.
    fn learn_colours(&mut self, model: &BodyModel, pose: &Pose, views: &[DepthView]) {
        if views.iter().all(|v| v.colours.is_empty()) {
            return;
        }
        let counts = self
            .colour_counts
            .get_or_insert_with(|| ColourCounts::new(model));
        counts.add(model, pose, views);
        if counts.moments() >= LEARN_COLOUR_MOMENTS {
            self.colours = counts.model();
            self.colour_counts = None;
        }
    }

    /// The body and starting pose from a T-pose facing the front sensor.
    fn register(&self, views: &[DepthView]) -> Option<(BodyModel, Pose)> {
        let points: Vec<Vec3> = views
            .iter()
            .flat_map(|v| v.points_m.iter().copied())
            .collect();
        if points.len() < MIN_PERSON_POINTS {
            return None;
        }
        let centroid = points.iter().sum::<Vec3>() / points.len() as f32;
        let front_m = self
            .rig
            .sensors
            .get(self.rig.front)
            .map_or(Vec3::Z * 3.0, |s| s.world_from_sensor.translation_m);
        let facing = (front_m - centroid).with_y(0.0).try_normalize()?;
        let across = Vec3::Y.cross(facing);
        let mut heights: Vec<f32> = points.iter().map(|p| p.y).collect();
        let stature_m = percentile(&mut heights, 0.995);
        // The span from the front view alone: other views' flying pixels spread along their
        // lines of sight, which for the side sensors is across the arms.
        let front_points = views
            .iter()
            .filter(|v| v.sensor == self.rig.front)
            .flat_map(|v| v.points_m.iter());
        let mut spans: Vec<f32> = front_points
            .filter(|p| p.y > 0.7 * stature_m)
            .map(|p| (*p - centroid).dot(across))
            .collect();
        let span_m = percentile(&mut spans, 0.995) - percentile(&mut spans, 0.005);

        let default = Skeleton::default();
        let mut skeleton = default.scaled(stature_m / default.standing_height_m());
        if let Some(known) = &self.settings.known_skeleton {
            skeleton = known.clone();
        } else {
            // Arms from the span: shoulders, arm bones and the hand's radius out to each fingertip.
            let arm_joints = [Joint::ElbowLeft, Joint::WristLeft, Joint::HandLeft];
            let arm_m: f32 = arm_joints
                .iter()
                .map(|j| skeleton.bone_lengths_m[j.index()])
                .sum();
            let shoulders_m = skeleton.bone_lengths_m[Joint::ShoulderLeft.index()];
            let hand_radius_m = 0.05 * stature_m / 1.75;
            let measured_arm_m = 0.5 * span_m - shoulders_m - hand_radius_m;
            if !spans.is_empty() && measured_arm_m > 0.5 * arm_m && measured_arm_m < 1.5 * arm_m {
                let k = measured_arm_m / arm_m;
                for side in [
                    [Joint::ElbowLeft, Joint::WristLeft, Joint::HandLeft],
                    [Joint::ElbowRight, Joint::WristRight, Joint::HandRight],
                ] {
                    for j in side {
                        skeleton.bone_lengths_m[j.index()] *= k;
                    }
                }
            }
        }
        let lowest_m = skeleton
            .rest_positions_m()
            .iter()
            .map(|p| p.y)
            .fold(0.0, f32::min);
        let ankle_height_m = 0.08 * stature_m / 1.75;
        let yaw = Quat::from_rotation_arc(Vec3::Z, facing);
        let mut pose = Pose::rest(Vec3::new(centroid.x, ankle_height_m - lowest_m, centroid.z));
        pose.world = [yaw; JOINT_COUNT];
        Some((BodyModel::new(skeleton), pose))
    }

    /// Restarts limbs toward the points the fit left unexplained (data-driven, as a lost limb
    /// leaves its own points behind): each limb that could reach them is tried straight out to
    /// the farthest one in reach, briefly fitted, and kept when the energy falls.
    fn recover(&self, model: &BodyModel, fitted: Fit, previous: &Pose, views: &[DepthView]) -> Fit {
        let unexplained = unexplained_points(
            model,
            &fitted.pose,
            views,
            UNEXPLAINED_M,
            &self.settings.fit,
        );
        if unexplained.len() < MIN_UNEXPLAINED {
            return fitted;
        }
        let settings = FitSettings {
            iterations: 6,
            ..self.settings.fit
        };
        let mut best = fitted;
        for limb in Limb::LIMBS {
            let positions_m = best.pose.positions(&model.skeleton);
            let base_m = positions_m[limb.base().index()];
            let reach_m: f32 = limb
                .rotating_joints()
                .iter()
                .filter_map(|j| j.primary_child())
                .map(|c| model.skeleton.bone_lengths_m[c.index()])
                .sum::<f32>()
                * 1.15;
            let in_reach: Vec<&Vec3> = unexplained
                .iter()
                .filter(|p| p.distance(base_m) < reach_m)
                .collect();
            if in_reach.len() < MIN_UNEXPLAINED {
                continue;
            }
            let Some(far_m) = in_reach
                .iter()
                .max_by(|a, b| a.distance(base_m).total_cmp(&b.distance(base_m)))
            else {
                continue;
            };
            let Some(direction) = (**far_m - base_m).try_normalize() else {
                continue;
            };
            let start = straight_limb(&best.pose, limb, direction);
            let candidate = fit(model, &start, previous, None, views, &settings);
            if candidate.energy < best.energy {
                best = candidate;
            }
        }
        best
    }
}

/// Fewest unexplained points left after limb restarts worth asking the database for postures.
const MIN_UNEXPLAINED_FOR_PROPOSALS: usize = 2 * MIN_UNEXPLAINED;

/// Refits from the database's postures nearest `fitted` when it still leaves points
/// unexplained (a limb the restarts could not recover, a body folded wrongly), each turned to
/// the tracked torso's facing and placed at its root; a fit is kept when its energy is lower and
/// it did not move the body ([`START_MAX_SHIFT_M`]).
fn propose(
    model: &BodyModel,
    fitted: Fit,
    previous: &Pose,
    views: &[DepthView],
    proposals: &mut dyn PoseProposals,
    settings: &TrackerSettings,
) -> Fit {
    let unexplained = unexplained_points(model, &fitted.pose, views, UNEXPLAINED_M, &settings.fit);
    if unexplained.len() < MIN_UNEXPLAINED_FOR_PROPOSALS {
        return fitted;
    }
    let joints_m = fitted.pose.positions(&model.skeleton);
    let Some(facing) = torso_facing(&joints_m) else {
        return fitted;
    };
    let fit_settings = FitSettings {
        iterations: 6,
        ..settings.fit
    };
    let fitted_pose = fitted.pose;
    let mut best = fitted;
    for posture_m in proposals.propose(&joints_m) {
        let Some(start) =
            Pose::from_posture_facing(&model.skeleton, &posture_m, facing, fitted_pose.root_m)
        else {
            continue;
        };
        let candidate = fit(model, &start, previous, None, views, &fit_settings);
        if candidate.energy < best.energy && !moved_body(model, &fitted_pose, &candidate.pose) {
            best = candidate;
        }
    }
    best
}

/// Whether a fit from an outside start moved the body rather than re-posed it: its hips or head
/// ended farther than [`START_MAX_SHIFT_M`] from `tracked`'s, folded onto another part of the
/// cloud, whatever its energy.
fn moved_body(model: &BodyModel, tracked: &Pose, fitted: &Pose) -> bool {
    let (a, b) = (
        tracked.positions(&model.skeleton),
        fitted.positions(&model.skeleton),
    );
    [Joint::ROOT, Joint::Head]
        .iter()
        .any(|j| a[j.index()].distance(b[j.index()]) >= START_MAX_SHIFT_M)
}

/// Points farther than this from the body are unexplained.
const UNEXPLAINED_M: f32 = 0.07;

/// Fewest unexplained points (over all views) worth a restart.
const MIN_UNEXPLAINED: usize = 25;

/// The pose with `limb` straight along `direction` (a foot keeps its angle to the shin).
fn straight_limb(pose: &Pose, limb: Limb, direction: Vec3) -> Pose {
    let mut start = *pose;
    let [base, middle, end] = limb.rotating_joints();
    let Some(child) = base.primary_child() else {
        return start;
    };
    let rotation = Quat::from_rotation_arc(Skeleton::rest_direction(child), direction);
    let is_leg = matches!(limb, Limb::LegLeft | Limb::LegRight);
    let end_local = pose.world[middle.index()].inverse() * pose.world[end.index()];
    start.world[base.index()] = rotation;
    start.world[middle.index()] = rotation;
    start.world[end.index()] = if is_leg {
        rotation * end_local
    } else {
        rotation
    };
    start
}

/// The `q` quantile of `values` (reordered).
pub(crate) fn percentile(values: &mut [f32], q: f32) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let i = ((values.len() - 1) as f32 * q).round() as usize;
    let (_, v, _) = values.select_nth_unstable_by(i, f32::total_cmp);
    *v
}
