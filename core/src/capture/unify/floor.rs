//! The floor a depth sensor sees, and the correction that puts it back at y = 0.
//!
//! A sensor pose is only as good as its rig file (or the operator's tape measure): a degree of
//! tilt lifts the floor 5 cm at 3 m, which the stage volume then takes for the dancer's feet (a
//! tracker registers a body half made of floor). The floor fixes three of a sensor's six degrees
//! of freedom, its height, pitch and roll, from its own returns: a trimmed plane fit, then the
//! smallest rotation that levels the plane, about the sensor, and a lift. Yaw and the place on
//! the floor are not seen by the floor and stay as given.
//!
//! The kiosk levels its one sensor before the first visitor ([`floor_from_depth`]); calibration
//! levels every sensor after ICP, the others about the dancer rather than the sensor so that what
//! ICP fitted there holds ([`super::calibrate`]).

use glam::{Quat, Vec3};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::capture::geometry::back_project;
use crate::capture::rig::{Intrinsics, RigidTransform};

/// Returns the given pose puts within this of y = 0 are floor candidates, metres.
const FLOOR_WINDOW_M: f32 = 0.25;

/// Points farther than this from a fitted plane are not floor (a foot, a wall's foot), metres.
const TRIM_M: f32 = 0.03;

/// Fewest floor points worth a fit (at stride 2 on 512×424, a few percent of the image).
const MIN_FLOOR_POINTS: usize = 500;

/// A plane this far from level is not the floor (the sensor sees a wall): no correction.
const MAX_TILT_RAD: f32 = 10.0 * std::f32::consts::PI / 180.0;

/// A plane `normal · p + offset = 0`, the normal a unit vector pointing up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub normal: Vec3,
    pub offset_m: f32,
}

impl Plane {
    pub fn distance_m(&self, point_m: Vec3) -> f32 {
        self.normal.dot(point_m) + self.offset_m
    }
}

/// The floor candidates of one depth frame, in the world as `world_from_sensor` places them:
/// every `stride`-th pixel's return within [`FLOOR_WINDOW_M`] of y = 0.
pub fn floor_candidates(
    depth_mm: &[u16],
    intrinsics: &Intrinsics,
    world_from_sensor: &RigidTransform,
    stride: usize,
) -> Vec<Vec3> {
    let mut points = back_project(depth_mm, intrinsics, world_from_sensor, stride);
    points.retain(|p| p.y.abs() < FLOOR_WINDOW_M);
    points
}

/// `world_from_sensor` levelled on the floor seen in `depth_mm`; `None` when too little floor
/// is in view or it is too steep to be the floor.
pub fn floor_from_depth(
    depth_mm: &[u16],
    intrinsics: &Intrinsics,
    world_from_sensor: &RigidTransform,
) -> Option<RigidTransform> {
    let floor = fit_plane(&floor_candidates(
        depth_mm,
        intrinsics,
        world_from_sensor,
        2,
    ))?;
    Some(levelling(&floor, world_from_sensor.translation_m)?.then(world_from_sensor))
}

/// The least-squares plane through `points`, refitted twice without the points farther than
/// [`TRIM_M`] from it; `None` with fewer than [`MIN_FLOOR_POINTS`] left.
pub fn fit_plane(points: &[Vec3]) -> Option<Plane> {
    let mut plane = plane_through(points)?;
    for _ in 0..2 {
        let inliers: Vec<Vec3> = points
            .iter()
            .copied()
            .filter(|p| plane.distance_m(*p).abs() < TRIM_M)
            .collect();
        plane = plane_through(&inliers)?;
    }
    Some(plane)
}

/// The plane through the centroid, normal to the direction of least spread.
fn plane_through(points: &[Vec3]) -> Option<Plane> {
    if points.len() < MIN_FLOOR_POINTS {
        return None;
    }
    let centroid = points.iter().sum::<Vec3>() / points.len() as f32;
    let mut covariance = Matrix3::<f64>::zeros();
    for p in points {
        let d = *p - centroid;
        let d = Vector3::new(f64::from(d.x), f64::from(d.y), f64::from(d.z));
        covariance += d * d.transpose();
    }
    let eigen = SymmetricEigen::new(covariance);
    let least = eigen.eigenvalues.imin();
    let n = eigen.eigenvectors.column(least);
    let mut normal = Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32).try_normalize()?;
    if normal.y < 0.0 {
        normal = -normal;
    }
    Some(Plane {
        normal,
        offset_m: -normal.dot(centroid),
    })
}

/// The world-space correction that levels `floor_in_world` at y = 0: the smallest rotation about
/// `pivot_m` (the sensor, which then keeps its place over the floor, or where the pose is known
/// best), then a lift; `None` when the
/// plane is too steep to be the floor.
pub fn levelling(floor_in_world: &Plane, pivot_m: Vec3) -> Option<RigidTransform> {
    if floor_in_world.normal.angle_between(Vec3::Y) > MAX_TILT_RAD {
        return None;
    }
    let rotation = Quat::from_rotation_arc(floor_in_world.normal, Vec3::Y);
    // Levelled about the pivot, the floor lies its distance below the pivot.
    let lift_m = floor_in_world.distance_m(pivot_m) - pivot_m.y;
    Some(RigidTransform {
        rotation,
        translation_m: pivot_m - rotation * pivot_m + Vec3::Y * lift_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tilted_raised_floor_is_levelled_about_the_sensor() {
        // A floor tilted 3° about X and 4 cm high, sampled on a grid with a dancer's feet on it.
        let tilt = Quat::from_rotation_x(3f32.to_radians());
        let mut points: Vec<Vec3> = (0..40)
            .flat_map(|i| (0..40).map(move |k| (i, k)))
            .map(|(i, k)| {
                tilt * Vec3::new(i as f32 * 0.1 - 2.0, 0.0, k as f32 * 0.1 - 2.0) + Vec3::Y * 0.04
            })
            .collect();
        points.extend((0..200).map(|i| Vec3::new(0.1, 0.05 + i as f32 * 0.001, 0.1)));
        let plane = fit_plane(&points).expect("a floor");
        assert!(plane.normal.angle_between(tilt * Vec3::Y) < 1e-3);
        let pivot_m = Vec3::new(0.0, 1.5, 3.0);
        let correction = levelling(&plane, pivot_m).expect("level enough");
        for p in points.iter().take(1600) {
            assert!(correction.transform_point(*p).y.abs() < 1e-3, "{p}");
        }
        // The sensor keeps its place over the floor.
        let moved = correction.transform_point(pivot_m);
        assert!((moved - pivot_m).with_y(0.0).length() < 1e-4, "{moved}");
        // A wall is not a floor.
        let wall = Plane {
            normal: Vec3::Z,
            offset_m: 1.0,
        };
        assert!(levelling(&wall, pivot_m).is_none());
    }
}
