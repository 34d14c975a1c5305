//! Colour cues of Choreo's fit: which body parts may explain a depth point, from its colour.
//!
//! Depth alone cannot tell a forearm lying on the chest from the chest, and the fit's data term
//! gives every point to its nearest capsule, so a torso a few centimetres off claims the arm's
//! points and the arm is lost. Clothes tell them apart (the paper's eq. 3 reads colour for the
//! same reason): in the first moments after registration every capsule learns the colours of
//! the points on its surface, a histogram of linear-light chromaticity; from then on the capsules whose colours a point could have (those
//! giving its colour at least [`COMPATIBLE`] of the likeliest capsule's probability) explain it
//! first: another counts a few centimetres farther in the fit
//! ([`super::fit::FitSettings::colour_mismatch_m`]). A hard rule did worse: when a forearm was
//! lost, its points pulled the other arm across the body. A colour no capsule learned (a
//! shadow, a dropout) constrains nothing.
//!
//! A point's colour is read where it projects in its station's colour camera (the sensor's own
//! for a Kinect, the RGB camera beside it on the studio's stations), in the moment's last colour
//! frame — the one nearest the depth frame in time — averaged over a few pixels against the
//! 120 fps cameras' read noise in low light. The colour cameras must be aligned with their
//! depth sensors (`capture calibrate`, [`crate::capture::unify::colour`]): half a degree off, a
//! forearm's points read the wall beside it.

use glam::{Vec2, Vec3};

use super::body::{BodyModel, Pose};
use super::fit::nearest_capsule;
use super::view::DepthView;
use crate::capture::rig::{Intrinsics, Rig, RigidTransform};
use crate::sensors::Channel;

/// How far a colour-only sensor may stand from a depth sensor to be its station's camera.
pub const STATION_RADIUS_M: f32 = 0.5;

/// A camera's model and pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub intrinsics: Intrinsics,
    pub camera_from_world: RigidTransform,
}

impl Camera {
    /// The pixel a world point projects to and its depth, when in front of the camera.
    #[inline]
    pub(crate) fn project(&self, point_m: Vec3) -> Option<(Vec2, f32)> {
        let p = self.camera_from_world.transform_point(point_m);
        if p.z < 0.1 {
            return None;
        }
        let (u, v) = self.intrinsics.project(p)?;
        Some((Vec2::new(u, v), p.z))
    }

    /// The row-major index of the pixel nearest to pixel coordinates, when inside the image.
    #[inline]
    pub(crate) fn pixel(&self, at: Vec2) -> Option<usize> {
        if at.x < -0.5 || at.y < -0.5 {
            return None;
        }
        // Truncating a non-negative value rounds it (`f32::round` is a libm call here, and
        // this runs for every sample of every particle).
        let (column, row) = ((at.x + 0.5) as usize, (at.y + 0.5) as usize);
        let width = self.intrinsics.width_px as usize;
        (column < width && row < self.intrinsics.height_px as usize).then(|| row * width + column)
    }

    /// The mean colour of the 3×3 pixels around where `point_m` projects in `rgb` (row-major
    /// RGB8), when it lands inside the image.
    pub(crate) fn colour_at(&self, rgb: &[u8], point_m: Vec3) -> Option<[u8; 3]> {
        let (at, _) = self.project(point_m)?;
        self.colour_around(rgb, at)
    }

    fn colour_around(&self, rgb: &[u8], at: Vec2) -> Option<[u8; 3]> {
        let mut sum = [0u32; 3];
        let mut count = 0;
        for dy in [-1.0, 0.0, 1.0] {
            for dx in [-1.0, 0.0, 1.0] {
                let Some(i) = self.pixel(at + Vec2::new(dx, dy)) else {
                    continue;
                };
                let Some(pixel) = rgb.get(3 * i..3 * i + 3) else {
                    continue;
                };
                for (s, &value) in sum.iter_mut().zip(pixel) {
                    *s += u32::from(value);
                }
                count += 1;
            }
        }
        (count > 0).then(|| sum.map(|s| (s / count) as u8))
    }
}

/// The colour camera of the station of depth sensor `depth_sensor`: its own, else the nearest
/// colour-only sensor within [`STATION_RADIUS_M`]. (rig index, camera).
pub fn station_camera(rig: &Rig, depth_sensor: usize) -> Option<(usize, Camera)> {
    let sensor = rig.sensors.get(depth_sensor)?;
    let position_m = sensor.world_from_sensor.translation_m;
    let colour_sensor = if sensor.colour.is_some() {
        depth_sensor
    } else {
        rig.sensors
            .iter()
            .enumerate()
            .filter(|(_, s)| s.depth.is_none() && s.colour.is_some())
            .map(|(i, s)| (i, s.world_from_sensor.translation_m.distance(position_m)))
            .filter(|(_, d)| *d <= STATION_RADIUS_M)
            .min_by(|a, b| a.1.total_cmp(&b.1))?
            .0
    };
    let sensor = &rig.sensors[colour_sensor];
    let intrinsics = sensor.colour?;
    let world_from_camera = sensor
        .world_from_sensor
        .then(&sensor.sensor_from_camera(Channel::Colour));
    Some((
        colour_sensor,
        Camera {
            intrinsics,
            camera_from_world: world_from_camera.inverse(),
        },
    ))
}

/// Capsules of the body model as bits (bit `i` for `BodyModel::capsules[i]`).
pub type CapsuleMask = u32;

/// Every capsule may explain the point.
pub const ANY_CAPSULE: CapsuleMask = CapsuleMask::MAX;

/// A capsule may explain a colour when it gives it at least this share of the likeliest
/// capsule's probability.
pub const COMPATIBLE: f32 = 0.1;

/// Chromaticity bins per axis (r and g of r + g + b = 1).
const CHROMA_BINS: usize = 16;
/// The chromaticity bins, then one for colours too dark to have a reliable chromaticity.
const BINS: usize = CHROMA_BINS * CHROMA_BINS + 1;
const DARK_BIN: usize = BINS - 1;
/// Below this sum of the channels (of 765) a colour is dark: its chromaticity is mostly noise.
const DARK_SUM: u32 = 60;

/// Pseudo-count of every bin, so a capsule seen in few points does not rule colours out on
/// their absence alone.
const PSEUDO_COUNT: f32 = 0.1;

/// A point teaches its capsule its colour at registration only when it lies this close to that
/// capsule's surface, and every other capsule's is at least [`LEARN_MARGIN_M`] farther (points
/// between parts, where a neck meets the shirt or a forearm the sleeve, are ambiguous).
const LEARN_WITHIN_M: f32 = 0.02;
const LEARN_MARGIN_M: f32 = 0.01;

/// A capsule that learned from fewer points than this rules no colour out: a hand seen in a
/// dozen points, a few of them on the room behind it, is no evidence of what it wears.
const MIN_LEARNED: f32 = 40.0;

/// The chromaticity bin of a camera's (gamma-encoded) colour. Chromaticity is taken of linear
/// light: a cloth in shade keeps its ratios there, while gamma pulls a dark shirt's channels
/// together toward skin's (with encoded values the torso learned skin from its own shading).
fn bin(rgb: [u8; 3]) -> usize {
    if rgb.iter().map(|&c| u32::from(c)).sum::<u32>() < DARK_SUM {
        return DARK_BIN;
    }
    let [r, g, b] = rgb.map(|c| (f32::from(c) / 255.0).powf(CAMERA_GAMMA));
    let sum = r + g + b;
    let axis = |c: f32| ((c / sum * CHROMA_BINS as f32) as usize).min(CHROMA_BINS - 1);
    axis(r) * CHROMA_BINS + axis(g)
}

/// The colour cameras' encoding gamma (the studio's, and a typical camera's).
const CAMERA_GAMMA: f32 = 2.2;

/// A view's points that lie on a capsule with the body at `pose` (within [`LEARN_WITHIN_M`] of
/// its surface; points between parts are left out): (point index, capsule index).
pub fn labelled_points(model: &BodyModel, pose: &Pose, view: &DepthView) -> Vec<(usize, usize)> {
    let positions_m = pose.positions(&model.skeleton);
    view.points_m
        .iter()
        .enumerate()
        .filter_map(|(i, &p)| {
            let (k, d, ..) = nearest_capsule(model, &positions_m, p, ANY_CAPSULE, 0.0);
            let others = !(1 << k);
            let (_, second, ..) = nearest_capsule(model, &positions_m, p, others, f32::INFINITY);
            (d.abs() <= LEARN_WITHIN_M && second.abs() - d.abs() >= LEARN_MARGIN_M)
                .then_some((i, k))
        })
        .collect()
}

/// The colours each capsule of the registered body was seen in, counted over the moments after
/// registration ([`Self::add`]), until [`Self::model`] turns them into what each capsule wears.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourCounts {
    counts: Vec<[f32; BINS]>,
    moments: usize,
}

impl ColourCounts {
    pub fn new(model: &BodyModel) -> Self {
        Self {
            counts: vec![[0.0; BINS]; model.capsules.len()],
            moments: 0,
        }
    }

    /// Counts the coloured points of `views` on each capsule's surface with the body at `pose`
    /// ([`labelled_points`]).
    pub fn add(&mut self, model: &BodyModel, pose: &Pose, views: &[DepthView]) {
        for view in views {
            for (i, k) in labelled_points(model, pose, view) {
                if let (Some(Some(colour)), Some(counts)) =
                    (view.colours.get(i), self.counts.get_mut(k))
                {
                    counts[bin(*colour)] += 1.0;
                }
            }
        }
        self.moments += 1;
    }

    /// Moments counted so far.
    pub fn moments(&self) -> usize {
        self.moments
    }

    /// What each capsule wears; `None` when no coloured point was counted, or the body has more
    /// capsules than a mask holds.
    pub fn model(&self) -> Option<ColourModel> {
        if self.counts.len() > CapsuleMask::BITS as usize
            || self.counts.iter().flatten().all(|&n| n == 0.0)
        {
            return None;
        }
        let probabilities = self
            .counts
            .iter()
            .map(|c| {
                let learned: f32 = c.iter().sum();
                let total = learned + PSEUDO_COUNT * BINS as f32;
                (learned >= MIN_LEARNED).then(|| c.map(|n| (n + PSEUDO_COUNT) / total))
            })
            .collect();
        Some(ColourModel { probabilities })
    }
}

/// What colours each capsule of the registered body wears.
#[derive(Clone, Debug, PartialEq)]
pub struct ColourModel {
    /// Per capsule: the probability of each bin; `None` when it learned from too few points.
    probabilities: Vec<Option<[f32; BINS]>>,
}

impl ColourModel {
    /// The capsules that may explain a point of this colour.
    pub fn compatible(&self, colour: Option<[u8; 3]>) -> CapsuleMask {
        let Some(colour) = colour else {
            return ANY_CAPSULE;
        };
        let b = bin(colour);
        let likeliest = self
            .probabilities
            .iter()
            .flatten()
            .map(|p| p[b])
            .fold(0.0, f32::max);
        let mut mask = 0;
        for (i, p) in self.probabilities.iter().enumerate() {
            if p.is_none_or(|p| p[b] >= COMPATIBLE * likeliest) {
                mask |= 1 << i;
            }
        }
        mask
    }

    /// Sets every point's compatible capsules in `views`.
    pub fn label(&self, views: &mut [DepthView]) {
        for view in views {
            view.allowed = view.colours.iter().map(|&c| self.compatible(c)).collect();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chromaticity_bins_keep_shading_and_split_hues() {
        // The same cloth lit twice as brightly lands in the same bin; a different hue does not.
        let shirt = [150, 36, 24];
        let lit = [255, 61, 41];
        assert_eq!(bin(shirt), bin(lit));
        let skin = [144, 100, 80];
        assert_ne!(bin(shirt), bin(skin));
        assert_eq!(bin([10, 12, 9]), DARK_BIN);
    }
}
