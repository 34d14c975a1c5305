//! Static calibration: every depth sensor's `front_from_sensor`, estimated once for a session from
//! a take of the dancer.
//!
//! Each moment of the take gives a voxel cloud of the dancer per sensor ([`Cloud::of_dancer`],
//! segmented with the rig file's poses). Sensors 60° apart share only a strip of the body, and
//! sensors facing each other share almost nothing, so the sensors are registered outward from the
//! front one: nearest first by viewing direction, each against the union of the clouds already
//! registered at the same moments, over many moments at once (the dancer moves, so the shared
//! surface builds up). Each starts from the rig file's pose and from the head-and-hands
//! pre-alignment R_N ([`super::prealign`]) at the moment the arms are spread widest; the start
//! whose ICP pairs the most points wins. Refinement passes then fit every sensor against all the
//! others, which spreads the chain's error instead of piling it on the last sensor. A jump to
//! the R_N start needs as much overlap as would have kept the rig file's pose. Last, the front
//! sensor, whose frame every other sensor now inherits, is levelled on the floor it sees
//! ([`super::floor`]): ICP cannot see the rig file's error in the front sensor itself. So is
//! every other sensor, about the dancer, since ICP fits the dancer's centre well but leaves a
//! sensor's tilt a degree or two off.

use glam::{Quat, Vec3};
use rayon::prelude::*;

use super::cloud::{Cloud, CloudSettings};
use super::colour::{ColourAligner, ColourAlignment, place_colour_cameras};
use super::floor::{fit_plane, floor_candidates, levelling};
use super::icp::{IcpPair, IcpResult, IcpSettings, icp};
use super::prealign::{Landmarks, prealign};
use crate::capture::rig::{Rig, RigidTransform};
use crate::capture::track::sync::SyncError;
use crate::capture::track::view::Volume;
use crate::capture::track::{DepthMoment, MomentChannels, MomentSync};
use crate::sensors::{Channel, FrameSource, FrameSourceError};

/// How a session is calibrated.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationSettings {
    pub cloud: CloudSettings,
    pub icp: IcpSettings,
    /// Moments used, spread evenly over the take.
    pub max_moments: usize,
    /// A sensor's frame further than this from the front one's is left out of its moment (the
    /// dancer moves between them).
    pub max_skew_s: f64,
    /// Passes fitting every sensor against all the others after the outward chain.
    pub refinement_passes: usize,
    /// Below this overlap from the rig file's pose, the head-and-hands starts are tried too.
    pub min_overlap_ratio: f32,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            cloud: CloudSettings::default(),
            icp: IcpSettings::default(),
            max_moments: 40,
            max_skew_s: 0.008,
            refinement_passes: 5,
            min_overlap_ratio: 0.1,
        }
    }
}

/// Where a sensor's ICP started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// The front sensor: the reference, not fitted.
    Reference,
    /// The rig file's pose.
    RigFile,
    /// The head-and-hands pre-alignment R_N applied to the rig file's pose.
    Landmarks,
}

impl Start {
    pub fn name(self) -> &'static str {
        match self {
            Self::Reference => "reference",
            Self::RigFile => "rig file",
            Self::Landmarks => "head and hands",
        }
    }
}

/// One depth sensor's calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorCalibration {
    /// Index in the rig.
    pub sensor: usize,
    /// As the rig file has it.
    pub nominal_front_from_sensor: RigidTransform,
    pub front_from_sensor: RigidTransform,
    pub start: Start,
    /// The last ICP fit (`None` for the front sensor, or a sensor never seen with another).
    pub fit: Option<IcpResult>,
    /// Moments in which the sensor's cloud was fitted.
    pub moments: usize,
    /// Whether, after ICP, the sensor was levelled on the floor it sees.
    pub levelled: bool,
}

impl SensorCalibration {
    /// How far the estimate moved the sensor from the rig file: metres and radians.
    pub fn correction(&self) -> (f32, f32) {
        pose_difference(&self.nominal_front_from_sensor, &self.front_from_sensor)
    }
}

/// Every depth sensor's `front_from_sensor` for a session.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The rig's depth sensors, the front one first.
    pub sensors: Vec<SensorCalibration>,
    /// Moments the take gave and the ones fitted.
    pub moments_read: usize,
    pub moments_used: usize,
    /// Index (among the moments used) of the moment R_N came from, if the arms were ever spread.
    pub landmark_moment: Option<usize>,
    /// The world correction that levels the front sensor's floor ([`super::floor`]), when it saw
    /// enough of it.
    pub levelling: Option<RigidTransform>,
    /// The turn about the vertical and the shift across the floor that then place the whole
    /// calibrated rig on the stage as every sensor's rig-file pose has it ([`stage_placement`]),
    /// when there are sensors to place it by.
    pub placement: Option<RigidTransform>,
    /// The stations' colour cameras aligned with their depth sensors ([`super::colour`]), when
    /// the take brought colour.
    pub colour: Vec<ColourAlignment>,
}

impl Calibration {
    /// The rig with every calibrated sensor placed by the front sensor's pose (the rig file's,
    /// levelled on the floor it sees, then the whole rig placed on the stage) and its estimated
    /// `front_from_sensor`, and every aligned colour camera placed from its station; other colour
    /// cameras as they were.
    pub fn corrected_rig(&self, rig: &Rig) -> Rig {
        let mut corrected = rig.clone();
        let Some(nominal) = rig.sensors.get(rig.front).map(|s| s.world_from_sensor) else {
            return corrected;
        };
        let mut world_from_front = self
            .levelling
            .map_or(nominal, |levelling| levelling.then(&nominal));
        if let Some(placement) = self.placement {
            world_from_front = placement.then(&world_from_front);
        }
        for calibration in &self.sensors {
            if let Some(sensor) = corrected.sensors.get_mut(calibration.sensor) {
                sensor.world_from_sensor = world_from_front.then(&calibration.front_from_sensor);
            }
        }
        place_colour_cameras(&mut corrected, &self.colour);
        corrected
    }
}

/// Translation (metres) and rotation angle (radians) between two transforms.
pub fn pose_difference(a: &RigidTransform, b: &RigidTransform) -> (f32, f32) {
    (
        a.translation_m.distance(b.translation_m),
        a.rotation.angle_between(b.rotation),
    )
}

/// Why a session could not be calibrated.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    #[error(transparent)]
    Sync(#[from] SyncError),
    #[error(transparent)]
    Source(#[from] FrameSourceError),
    #[error("the take has no moment in which the front sensor sees the dancer")]
    NoMoments,
}

/// The dancer's clouds at one moment, per rig sensor, each in its own sensor's frame.
#[derive(Clone, Debug, Default)]
pub struct MomentClouds {
    pub clouds: Vec<Option<Cloud>>,
    /// Per rig sensor, its floor candidates (near y = 0 as the rig file places the sensor), in
    /// the sensor's own frame.
    pub floors_m: Vec<Vec<Vec3>>,
}

/// Every this many pixels of a depth frame are floor candidates (a take has many moments, so
/// fewer per moment than a kiosk takes from its one frame).
const FLOOR_STRIDE: usize = 4;

/// The clouds of every moment of `source` (depth streams of `rig`). `progress` gets the number of
/// moments read so far.
pub fn collect_clouds(
    source: &mut dyn FrameSource,
    rig: &Rig,
    settings: &CalibrationSettings,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<MomentClouds>, CalibrationError> {
    collect(source, rig, settings, None, progress)
}

/// [`collect_clouds`], scoring each moment's colour alignment into `aligner` too (the source must
/// then deliver colour).
fn collect(
    source: &mut dyn FrameSource,
    rig: &Rig,
    settings: &CalibrationSettings,
    mut aligner: Option<&mut ColourAligner>,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<MomentClouds>, CalibrationError> {
    let channels = if aligner.is_some() {
        MomentChannels::DepthAndColour
    } else {
        MomentChannels::Depth
    };
    let mut sync = MomentSync::with_channels(rig, source.streams(), channels)?;
    let mut centre_m = Vec3::ZERO;
    let mut moments = Vec::new();
    let mut push = |moment: DepthMoment, moments: &mut Vec<MomentClouds>| {
        let (clouds, centre) = moment_clouds(&moment, rig, centre_m, settings);
        if let Some(aligner) = aligner.as_deref_mut() {
            aligner.add(rig, &moment, &Volume::around(centre));
        }
        centre_m = centre;
        moments.push(clouds);
        progress(moments.len());
    };
    while let Some(frame) = source.next_frame()? {
        if let Some(moment) = sync.push(frame) {
            push(moment, &mut moments);
        }
    }
    if let Some(moment) = sync.finish() {
        push(moment, &mut moments);
    }
    Ok(moments)
}

/// One moment's clouds, segmented around where the front sensor sees the dancer (`centre_m`, the
/// previous moment's, refined); returns the new centre.
fn moment_clouds(
    moment: &DepthMoment,
    rig: &Rig,
    centre_m: Vec3,
    settings: &CalibrationSettings,
) -> (MomentClouds, Vec3) {
    let front = moment.front();
    let mut centre_m = centre_m;
    if let Some(sensor) = rig.sensors.get(front.sensor)
        && let Some(intrinsics) = sensor.depth
    {
        // Twice: the second volume is centred on what the first found.
        for _ in 0..2 {
            let cloud = Cloud::of_dancer(
                &front.depth_mm,
                &intrinsics,
                &sensor.world_from_sensor,
                &Volume::around(centre_m),
                &settings.cloud,
            );
            if cloud.is_empty() {
                break;
            }
            let mean = cloud
                .points_m
                .iter()
                .map(|p| sensor.world_from_sensor.transform_point(*p))
                .sum::<Vec3>()
                / cloud.len() as f32;
            centre_m = mean.with_y(0.0);
        }
    }
    let volume = Volume::around(centre_m);
    let max_skew_ns = (settings.max_skew_s * 1e9) as i64;
    let built: Vec<(usize, Cloud, Vec<Vec3>)> = moment
        .frames
        .par_iter()
        .filter(|f| (f.host_time_ns - front.host_time_ns).abs() <= max_skew_ns)
        .filter_map(|f| {
            let sensor = rig.sensors.get(f.sensor)?;
            let intrinsics = sensor.depth?;
            let world_from_sensor = &sensor.world_from_sensor;
            let cloud = Cloud::of_dancer(
                &f.depth_mm,
                &intrinsics,
                world_from_sensor,
                &volume,
                &settings.cloud,
            );
            let sensor_from_world = world_from_sensor.inverse();
            let floor_m =
                floor_candidates(&f.depth_mm, &intrinsics, world_from_sensor, FLOOR_STRIDE)
                    .into_iter()
                    .map(|p| sensor_from_world.transform_point(p))
                    .collect();
            Some((f.sensor, cloud, floor_m))
        })
        .collect();
    let mut clouds = vec![None; rig.sensors.len()];
    let mut floors_m = vec![Vec::new(); rig.sensors.len()];
    for (sensor, cloud, floor_m) in built {
        if !cloud.is_empty() {
            clouds[sensor] = Some(cloud);
        }
        floors_m[sensor] = floor_m;
    }
    (MomentClouds { clouds, floors_m }, centre_m)
}

/// Calibrates every depth sensor of `rig` from the take (or live source) `source`, and aligns
/// the stations' colour cameras with them when the source delivers colour.
pub fn calibrate(
    source: &mut dyn FrameSource,
    rig: &Rig,
    settings: &CalibrationSettings,
    progress: &mut dyn FnMut(usize),
) -> Result<Calibration, CalibrationError> {
    let mut aligner = ColourAligner::new(rig);
    let colour = !aligner.is_empty()
        && source
            .streams()
            .iter()
            .any(|stream| stream.channel == Channel::Colour);
    let moments = collect(
        source,
        rig,
        settings,
        colour.then_some(&mut aligner),
        progress,
    )?;
    let mut calibration = calibrate_clouds(&moments, rig, settings)?;
    if colour {
        calibration.colour = aligner.alignments();
    }
    Ok(calibration)
}

/// Calibrates from clouds already collected.
pub fn calibrate_clouds(
    all: &[MomentClouds],
    rig: &Rig,
    settings: &CalibrationSettings,
) -> Result<Calibration, CalibrationError> {
    let front = rig.front;
    let usable: Vec<&MomentClouds> = all
        .iter()
        .filter(|m| m.clouds.get(front).is_some_and(Option::is_some))
        .collect();
    if usable.is_empty() {
        return Err(CalibrationError::NoMoments);
    }
    let count = settings.max_moments.clamp(1, usable.len());
    let moments: Vec<&MomentClouds> = (0..count)
        .map(|k| usable[k * usable.len() / count])
        .collect();
    let Some(world_from_front) = rig.sensors.get(front).map(|s| s.world_from_sensor) else {
        return Err(CalibrationError::NoMoments);
    };
    let front_from_world = world_from_front.inverse();
    let depth_sensors: Vec<usize> = (0..rig.sensors.len())
        .filter(|&i| i != front && rig.sensors[i].depth.is_some())
        .collect();
    let nominal = |i: usize| front_from_world.then(&rig.sensors[i].world_from_sensor);
    let mut estimates: Vec<RigidTransform> = (0..rig.sensors.len()).map(nominal).collect();

    // Outward from the front: the smallest angle between viewing directions first.
    let axis = |i: usize| rig.sensors[i].world_from_sensor.transform_vector(Vec3::Z);
    let mut order = depth_sensors.clone();
    order.sort_by(|&a, &b| {
        let front_axis = axis(front);
        front_axis.dot(axis(b)).total_cmp(&front_axis.dot(axis(a)))
    });

    let landmark_moment = widest_arms(&moments, rig);
    let mut results: Vec<Option<(Start, IcpResult, usize)>> = vec![None; rig.sensors.len()];
    let mut registered = vec![front];
    for &sensor in &order {
        let from_rig = fit_sensor(
            &moments,
            sensor,
            &registered,
            &estimates,
            estimates[sensor],
            &settings.icp,
        )
        .map(|(fit, used)| (Start::RigFile, fit, used));
        // R_N only when the rig file's pose finds too little overlap: a body seen from two sides
        // also half-fits turned round, so R_N's hand-order ambiguity must not outvote the rig.
        let best = match (from_rig, landmark_moment) {
            (Some(fit), _) if fit.1.overlap_ratio >= settings.min_overlap_ratio => Some(fit),
            (from_rig, Some(m)) => landmark_starts(moments[m], rig, sensor, &estimates)
                .into_iter()
                .filter_map(|start| {
                    fit_sensor(
                        &moments,
                        sensor,
                        &registered,
                        &estimates,
                        start,
                        &settings.icp,
                    )
                    .map(|(fit, used)| (Start::Landmarks, fit, used))
                })
                // A jump away from the rig file needs the overlap that would have kept the
                // rig file's pose: a turned-round half-fit of the body overlaps little.
                .filter(|(_, fit, _)| fit.overlap_ratio >= settings.min_overlap_ratio)
                .chain(from_rig)
                .max_by(|a, b| a.1.overlap_ratio.total_cmp(&b.1.overlap_ratio)),
            (from_rig, None) => from_rig,
        };
        if let Some((kind, fit, used)) = best {
            estimates[sensor] = fit.target_from_source;
            results[sensor] = Some((kind, fit, used));
        }
        registered.push(sensor);
    }
    for _ in 0..settings.refinement_passes {
        for &sensor in &order {
            let others: Vec<usize> = registered
                .iter()
                .copied()
                .filter(|&j| j != sensor)
                .collect();
            if let Some((fit, used)) = fit_sensor(
                &moments,
                sensor,
                &others,
                &estimates,
                estimates[sensor],
                &settings.icp,
            ) {
                estimates[sensor] = fit.target_from_source;
                if let Some(result) = &mut results[sensor] {
                    result.1 = fit;
                    result.2 = used;
                }
            }
        }
    }
    let mut sensors = vec![SensorCalibration {
        sensor: front,
        nominal_front_from_sensor: RigidTransform::IDENTITY,
        front_from_sensor: RigidTransform::IDENTITY,
        start: Start::Reference,
        fit: None,
        moments: moments.len(),
        levelled: false,
    }];
    for &sensor in &depth_sensors {
        let result = results[sensor];
        sensors.push(SensorCalibration {
            sensor,
            nominal_front_from_sensor: nominal(sensor),
            front_from_sensor: estimates[sensor],
            start: result.map_or(Start::RigFile, |r| r.0),
            fit: result.map(|r| r.1),
            moments: result.map_or(0, |r| r.2),
            levelled: false,
        });
    }
    let levelling = fit_plane(&floor_in_world(&moments, front, &world_from_front))
        .and_then(|floor| levelling(&floor, world_from_front.translation_m));
    let levelled_front = levelling.map_or(world_from_front, |l| l.then(&world_from_front));
    level_on_floors(&mut sensors, &moments, &levelled_front);
    let placement = stage_placement(rig, &sensors, &levelled_front);
    Ok(Calibration {
        sensors,
        moments_read: all.len(),
        moments_used: moments.len(),
        landmark_moment,
        levelling,
        placement,
        colour: Vec::new(),
    })
}

/// `sensor`'s floor candidates over `moments`, in the world as `world_from_sensor` places it.
fn floor_in_world(
    moments: &[&MomentClouds],
    sensor: usize,
    world_from_sensor: &RigidTransform,
) -> Vec<Vec3> {
    moments
        .iter()
        .filter_map(|m| m.floors_m.get(sensor))
        .flatten()
        .map(|p| world_from_sensor.transform_point(*p))
        .collect()
}

/// Levels every calibrated sensor on the floor it sees, as the front sensor is: ICP between
/// views that share only strips of the body leaves sensors a degree or two tilted (it fits the
/// dancer's centre to a centimetre, but a 2° tilt lifts the floor 3.5 cm a metre from the
/// dancer, which the tracker's stage volume then takes for the feet). The floor fixes pitch,
/// roll and height; the rotation is about the dancer's mean place, so what ICP fitted there
/// holds, and yaw and the place on the floor stay ICP's.
fn level_on_floors(
    sensors: &mut [SensorCalibration],
    moments: &[&MomentClouds],
    world_from_front: &RigidTransform,
) {
    let front_from_world = world_from_front.inverse();
    for calibration in sensors.iter_mut().filter(|c| c.fit.is_some()) {
        let world_from_sensor = world_from_front.then(&calibration.front_from_sensor);
        let dancer_m: Vec<Vec3> = moments
            .iter()
            .filter_map(|m| m.clouds.get(calibration.sensor)?.as_ref())
            .flat_map(|c| c.points_m.iter())
            .map(|p| world_from_sensor.transform_point(*p))
            .collect();
        if dancer_m.is_empty() {
            continue;
        }
        let pivot_m = dancer_m.iter().sum::<Vec3>() / dancer_m.len() as f32;
        let floor = fit_plane(&floor_in_world(
            moments,
            calibration.sensor,
            &world_from_sensor,
        ));
        if let Some(correction) = floor.and_then(|floor| levelling(&floor, pivot_m)) {
            calibration.front_from_sensor =
                front_from_world.then(&correction).then(&world_from_sensor);
            calibration.levelled = true;
        }
    }
}

/// Where each sensor's view is compared for the stage placement: its place, and the point it
/// aims at (so its turn counts as well as its place).
const PLACEMENT_POINTS_M: [Vec3; 2] = [Vec3::ZERO, Vec3::new(0.0, 0.0, 3.0)];

/// The turn about the vertical and the shift across the floor that best fit the calibrated rig
/// (`world_from_front` then each `front_from_sensor`) onto every sensor's rig-file pose, each
/// sensor's place and aim point weighed alike; `None` with fewer than two sensors.
///
/// Calibration fixes the sensors relative to the front one, but the front sensor's own rig-file
/// error (a yaw the floor cannot see: 0.7° turns the dancer 4 cm at 3 m) would otherwise move
/// the whole capture off the stage. The rig file's errors are the operator's, independent per
/// sensor, so their best fit places the rig on the stage better than any one sensor does.
pub fn stage_placement(
    rig: &Rig,
    sensors: &[SensorCalibration],
    world_from_front: &RigidTransform,
) -> Option<RigidTransform> {
    let pairs: Vec<(Vec3, Vec3)> = sensors
        .iter()
        .filter_map(|s| {
            let nominal = rig.sensors.get(s.sensor)?.world_from_sensor;
            Some((world_from_front.then(&s.front_from_sensor), nominal))
        })
        .flat_map(|(calibrated, nominal)| {
            PLACEMENT_POINTS_M.map(|p| (calibrated.transform_point(p), nominal.transform_point(p)))
        })
        .collect();
    if pairs.len() < 2 * PLACEMENT_POINTS_M.len() {
        return None;
    }
    let n = pairs.len() as f32;
    let from_mean = pairs.iter().map(|p| p.0).sum::<Vec3>().with_y(0.0) / n;
    let to_mean = pairs.iter().map(|p| p.1).sum::<Vec3>().with_y(0.0) / n;
    // The yaw θ maximising Σ b · R_y(θ) a over the centred floor positions (2-D Procrustes).
    let (mut cos_sum, mut sin_sum) = (0.0, 0.0);
    for (a, b) in &pairs {
        let (a, b) = (*a - from_mean, *b - to_mean);
        cos_sum += a.x * b.x + a.z * b.z;
        sin_sum += a.z * b.x - a.x * b.z;
    }
    let rotation = Quat::from_rotation_y(sin_sum.atan2(cos_sum));
    Some(RigidTransform {
        translation_m: to_mean - rotation * from_mean,
        rotation,
    })
}

/// ICP of one sensor's clouds against the union of `reference` sensors' clouds at the same
/// moments (placed by `estimates`), from `start`; with the number of moments that took part.
fn fit_sensor(
    moments: &[&MomentClouds],
    sensor: usize,
    reference: &[usize],
    estimates: &[RigidTransform],
    start: RigidTransform,
    settings: &IcpSettings,
) -> Option<(IcpResult, usize)> {
    let prepared: Vec<(&Cloud, Cloud)> = moments
        .par_iter()
        .filter_map(|moment| {
            let source = moment.clouds.get(sensor)?.as_ref()?;
            let mut target = Cloud::default();
            for &j in reference {
                if let Some(Some(cloud)) = moment.clouds.get(j) {
                    target.extend(&cloud.transformed(&estimates[j]));
                }
            }
            (!target.is_empty()).then_some((source, target))
        })
        .collect();
    if prepared.is_empty() {
        return None;
    }
    let pairs: Vec<IcpPair<'_>> = prepared
        .iter()
        .map(|(source, target)| IcpPair { source, target })
        .collect();
    let fit = icp(&pairs, start, settings);
    (fit.pairs >= 3).then_some((fit, pairs.len()))
}

/// The moment whose front cloud has its arms spread widest (a usable head-and-hands plane).
fn widest_arms(moments: &[&MomentClouds], rig: &Rig) -> Option<usize> {
    let front = rig.sensors.get(rig.front)?;
    let (up, viewpoint) = (
        front.world_from_sensor.inverse().transform_vector(Vec3::Y),
        Vec3::ZERO,
    );
    moments
        .iter()
        .enumerate()
        .filter_map(|(m, moment)| {
            let cloud = moment.clouds.get(rig.front)?.as_ref()?;
            let landmarks = Landmarks::find(&cloud.points_m, up, viewpoint)?;
            Some((m, landmarks.span_m()))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(m, _)| m)
}

/// Starts for `sensor` from R_N: its landmarks and the front's at one moment, both in the front
/// frame by the current estimates; R_N then corrects the estimate.
fn landmark_starts(
    moment: &MomentClouds,
    rig: &Rig,
    sensor: usize,
    estimates: &[RigidTransform],
) -> Vec<RigidTransform> {
    let (Some(Some(reference)), Some(Some(cloud)), Some(front)) = (
        moment.clouds.get(rig.front),
        moment.clouds.get(sensor),
        rig.sensors.get(rig.front),
    ) else {
        return Vec::new();
    };
    let up = front.world_from_sensor.inverse().transform_vector(Vec3::Y);
    let Some(reference) = Landmarks::find(&reference.points_m, up, Vec3::ZERO) else {
        return Vec::new();
    };
    let front_from_sensor = estimates[sensor];
    let moved = cloud.transformed(&front_from_sensor);
    let viewpoint = front_from_sensor.translation_m;
    let Some(landmarks) = Landmarks::find(&moved.points_m, up, viewpoint) else {
        return Vec::new();
    };
    prealign(&reference, &landmarks)
        .into_iter()
        .map(|r_n| r_n.then(&front_from_sensor))
        .collect()
}
