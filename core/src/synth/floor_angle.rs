//! Angles on the floor (x–z plane, yaw about +Y): headings of rotations, yaw rotations of floor
//! vectors, wrapping. A leaf that path, spline and travel share, so they need not import each
//! other for them.

use glam::{Quat, Vec2, Vec3};

/// Yaw of a rotation: the heading of its +Z axis on the floor, radians.
pub fn facing_rad(rotation: Quat) -> f32 {
    let forward = rotation * Vec3::Z;
    forward.x.atan2(forward.z)
}

/// Rotates a floor vector by a yaw about +Y (`Quat::from_rotation_y(yaw_rad)` on x–z).
#[inline]
pub fn rotate_yaw(v: Vec2, yaw_rad: f32) -> Vec2 {
    let (sin, cos) = yaw_rad.sin_cos();
    Vec2::new(v.x * cos + v.y * sin, -v.x * sin + v.y * cos)
}

/// Rotates a floor vector by the yaw whose heading is the unit vector `direction` (`rotate_yaw`
/// by `atan2(direction.x, direction.y)`, without the trigonometry).
#[inline]
pub fn rotate_to(v: Vec2, direction: Vec2) -> Vec2 {
    let (sin, cos) = (direction.x, direction.y);
    Vec2::new(v.x * cos + v.y * sin, -v.x * sin + v.y * cos)
}

/// The angle in (−π, π] equal to `angle_rad` modulo 2π.
pub fn wrap_angle(angle_rad: f32) -> f32 {
    // Most angles met (differences of nearby headings) are in range already: they are returned
    // as they are, without the remainder (a software `fmodf`, costly per frame).
    if -std::f32::consts::PI < angle_rad && angle_rad <= std::f32::consts::PI {
        return angle_rad;
    }
    let wrapped =
        (angle_rad + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
    if wrapped <= -std::f32::consts::PI {
        wrapped + std::f32::consts::TAU
    } else {
        wrapped
    }
}

/// Removes 2π jumps between consecutive angles.
pub(crate) fn unwrap_angles(angles_rad: &[f32]) -> Vec<f32> {
    let mut out = Vec::with_capacity(angles_rad.len());
    let mut previous: Option<f32> = None;
    for &a in angles_rad {
        let a = match previous {
            Some(p) => p + wrap_angle(a - p),
            None => a,
        };
        out.push(a);
        previous = Some(a);
    }
    out
}
