//! Colour cameras aligned with their stations' depth sensors, for the colour cues of Choreo's fit
//! ([`crate::capture::track::colour`]).
//!
//! A rig file places a station's colour camera only as well as it was measured, and half a degree
//! moves a forearm off its own pixels at 3 m, so colour read where a depth point projects belongs
//! to the wall beside it. ICP calibrates the depth sensors only. Here each colour camera's pose
//! relative to its station's depth sensor is corrected from the take itself: the dancer's depth
//! points, projected into the colour image, must land on pixels that differ from the empty room.
//! The room is learned as the take goes (pixels far from where the dancer projects, as the paper's
//! tracker learns it, [`ColourBackground`]). For every image shift, each point on a pixel that
//! shows the dancer scores one and each on the empty room loses one (a pixel never seen empty
//! says nothing), summed over the take's moments: the score falls on every side of the true
//! shift, as the silhouette's border slides onto the room. (The colour edges along the depth
//! silhouette's edge were tried first: a costume's own edges and the room's pulled the best shift
//! off by up to a degree.) The best shift, refined to a fraction of a pixel, becomes a rotation of
//! the camera about its centre: at the dancer's distance a turn of the camera is what moves the
//! image, and a centimetre's parallax is a pixel or two.

use glam::{Quat, Vec2, Vec3};
use rayon::prelude::*;

use crate::capture::rig::{Rig, RigidTransform};
use crate::capture::track::DepthMoment;
use crate::capture::track::colour::{Camera, station_camera};
use crate::capture::track::paper::cues::{ColourBackground, DancerMask};
use crate::capture::track::view::{DepthView, Volume};
use crate::sensors::Channel;

/// How far off a station's colour camera may be, relative to its depth sensor: two rig-file poses
/// each measured to half a degree per axis differ by up to three degrees (three standard
/// deviations over two axes).
const MAX_MISALIGNMENT_RAD: f32 = 0.055;

/// The room is learned only this much farther from where the dancer projects than the largest
/// misalignment, so that no shift tried reads the dancer as the room.
const LEARN_MARGIN_PX: f32 = 6.0;

/// Depth points per moment scored.
const POINTS_PER_MOMENT: usize = 600;

/// One colour camera's alignment with its station's depth sensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColourAlignment {
    /// The station's depth sensor (rig index).
    pub station: usize,
    /// The colour camera's sensor (rig index): the station's own for a Kinect.
    pub camera_sensor: usize,
    /// The colour camera's frame from the depth camera's, as the rig file has it.
    pub nominal_camera_from_depth: RigidTransform,
    pub camera_from_depth: RigidTransform,
    /// How far the colour image was off where depth points project, in pixels.
    pub shift_px: Vec2,
    /// Moments scored.
    pub moments: usize,
}

/// The score of every image shift for one station, summed over moments.
struct StationScores {
    station: usize,
    camera_sensor: usize,
    /// The colour camera placed by the rig file.
    camera: Camera,
    /// Its frame from the depth camera's, as the rig file has them.
    nominal_camera_from_depth: RigidTransform,
    background: ColourBackground,
    reach_px: i32,
    /// Row-major over shifts −reach..=reach in both axes.
    scores: Vec<i64>,
    moments: usize,
}

impl StationScores {
    fn side(&self) -> usize {
        2 * self.reach_px as usize + 1
    }

    /// Adds one moment: its depth points (segmented by `volume`, placed by the rig file) scored
    /// against its colour frame at every shift.
    fn add(&mut self, rig: &Rig, moment: &DepthMoment, volume: &Volume) {
        let (Some(depth), Some(colour)) = (
            moment.frames.iter().find(|f| f.sensor == self.station),
            moment.latest_colour(self.camera_sensor),
        ) else {
            return;
        };
        let sensor = &rig.sensors[self.station];
        let Some(intrinsics) = sensor.depth else {
            return;
        };
        let view = DepthView::new(
            self.station,
            intrinsics,
            &sensor.world_from_sensor,
            &depth.depth_mm,
            volume,
            POINTS_PER_MOMENT,
        );
        if view.points_m.is_empty() {
            return;
        }
        // Learning the room nearer the dancer around the best shift so far was tried: an early
        // wrong estimate then learned the dancer as the room and held itself (25 px off).
        let margin_px = self.reach_px as f32 + LEARN_MARGIN_PX;
        let mask = DancerMask::with_margin(&view, &self.camera, margin_px);
        self.background.learn(&colour.rgb, &mask);
        let k = &self.camera.intrinsics;
        let (width, height) = (k.width_px as i32, k.height_px as i32);
        // Per pixel: +1 the dancer, −1 the empty room, 0 never seen empty.
        let evidence: Vec<i8> = (0..(width * height) as usize)
            .map(|i| match self.background.differs(&colour.rgb, i) {
                Some(true) => 1,
                Some(false) => -1,
                None => 0,
            })
            .collect();
        let projected: Vec<(i32, i32)> = view
            .points_m
            .iter()
            .filter_map(|&p| self.camera.project(p))
            .map(|(at, _)| (at.x.round() as i32, at.y.round() as i32))
            .collect();
        let at = |u: i32, v: i32| -> i64 {
            if u < 0 || v < 0 || u >= width || v >= height {
                return 0;
            }
            i64::from(evidence[(v * width + u) as usize])
        };
        let (side, reach) = (self.side(), self.reach_px);
        for (k, score) in self.scores.iter_mut().enumerate() {
            let (dx, dy) = ((k % side) as i32 - reach, (k / side) as i32 - reach);
            *score += projected
                .iter()
                .map(|&(u, v)| at(u + dx, v + dy))
                .sum::<i64>();
        }
        self.moments += 1;
    }

    /// The best shift, refined by a parabola through its neighbours on each axis.
    fn best_shift_px(&self) -> Option<Vec2> {
        let (side, reach) = (self.side(), self.reach_px);
        // Points on a sensor's interference or flying pixels lose at every shift alike, so only
        // where the maximum lies counts, not its sign.
        let (k, _) = self.scores.iter().enumerate().max_by_key(|(_, s)| **s)?;
        let (column, row) = (k % side, k / side);
        let at = |c: usize, r: usize| self.scores[r * side + c] as f64;
        let refine = |minus: f64, centre: f64, plus: f64| -> f32 {
            let curvature = minus - 2.0 * centre + plus;
            if curvature < 0.0 {
                (0.5 * (minus - plus) / curvature) as f32
            } else {
                0.0
            }
        };
        let dx = if column > 0 && column + 1 < side {
            refine(at(column - 1, row), at(column, row), at(column + 1, row))
        } else {
            0.0
        };
        let dy = if row > 0 && row + 1 < side {
            refine(at(column, row - 1), at(column, row), at(column, row + 1))
        } else {
            0.0
        };
        Some(Vec2::new(
            column as f32 - reach as f32 + dx,
            row as f32 - reach as f32 + dy,
        ))
    }

    fn alignment(&self) -> Option<ColourAlignment> {
        if self.moments == 0 {
            return None;
        }
        let shift_px = self.best_shift_px()?;
        let nominal = self.nominal_camera_from_depth;
        // The colour of what projects at the principal point lies `shift_px` away: turn the
        // camera so that ray lands there.
        let k = &self.camera.intrinsics;
        let centre = Vec2::new(k.cx_px, k.cy_px);
        let from = k.ray(centre.x, centre.y).try_normalize()?;
        let to = k
            .ray(centre.x + shift_px.x, centre.y + shift_px.y)
            .try_normalize()?;
        let turn = RigidTransform {
            translation_m: Vec3::ZERO,
            rotation: Quat::from_rotation_arc(from, to),
        };
        Some(ColourAlignment {
            station: self.station,
            camera_sensor: self.camera_sensor,
            nominal_camera_from_depth: nominal,
            camera_from_depth: turn.then(&nominal),
            shift_px,
            moments: self.moments,
        })
    }
}

/// Aligns every station's colour camera with its depth sensor over the moments of a take.
#[derive(Default)]
pub struct ColourAligner {
    stations: Vec<StationScores>,
}

impl ColourAligner {
    /// One alignment per depth sensor of `rig` with a colour camera at its station.
    pub fn new(rig: &Rig) -> Self {
        let stations = (0..rig.sensors.len())
            .filter_map(|station| {
                let sensor = &rig.sensors[station];
                sensor.depth?;
                let (camera_sensor, camera) = station_camera(rig, station)?;
                let reach_px = (camera.intrinsics.fx_px * MAX_MISALIGNMENT_RAD).ceil() as i32;
                let side = 2 * reach_px as usize + 1;
                Some(StationScores {
                    station,
                    camera_sensor,
                    camera,
                    // The depth camera's frame is its sensor's.
                    nominal_camera_from_depth: camera
                        .camera_from_world
                        .then(&sensor.world_from_sensor),
                    background: ColourBackground::new(&camera.intrinsics),
                    reach_px,
                    scores: vec![0; side * side],
                    moments: 0,
                })
            })
            .collect();
        Self { stations }
    }

    /// Whether any station has a colour camera to align (the moments must then carry colour).
    pub fn is_empty(&self) -> bool {
        self.stations.is_empty()
    }

    /// Scores one moment, the dancer segmented by `volume`.
    pub fn add(&mut self, rig: &Rig, moment: &DepthMoment, volume: &Volume) {
        self.stations
            .par_iter_mut()
            .for_each(|station| station.add(rig, moment, volume));
    }

    /// Every station's alignment, for those whose edges were seen.
    pub fn alignments(&self) -> Vec<ColourAlignment> {
        self.stations
            .iter()
            .filter_map(StationScores::alignment)
            .collect()
    }
}

/// `rig` with every aligned colour camera placed from its (already corrected) station: a
/// Kinect's `colour_from_depth`, a station camera's own pose.
pub fn place_colour_cameras(rig: &mut Rig, alignments: &[ColourAlignment]) {
    for alignment in alignments {
        let world_from_depth = rig.sensors[alignment.station].world_from_sensor;
        let camera = &mut rig.sensors[alignment.camera_sensor];
        if alignment.camera_sensor == alignment.station {
            camera.colour_from_depth = Some(alignment.camera_from_depth);
        } else {
            let world_from_camera = world_from_depth.then(&alignment.camera_from_depth.inverse());
            camera.world_from_sensor =
                world_from_camera.then(&camera.sensor_from_camera(Channel::Colour).inverse());
        }
    }
}
