//! Synthetic clips for unit tests of the pure parts (real clips are used once they can be loaded).

use glam::{Quat, Vec2, Vec3};

use crate::motion::{Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// A clip whose root follows `track(t)` with facing `yaw(t)`, at 30 fps.
pub fn clip_from_track(
    seconds: f32,
    track: impl Fn(f32) -> Vec2,
    yaw: impl Fn(f32) -> f32,
) -> Clip {
    let frames = (seconds * 30.0) as usize;
    let mut roots = Vec::new();
    let mut rotations = Vec::new();
    for f in 0..frames {
        let t = f as f32 / 30.0;
        let p = track(t);
        roots.push(Vec3::new(p.x, 0.95, p.y));
        rotations.push(Quat::from_rotation_y(yaw(t)));
        rotations.extend(std::iter::repeat_n(Quat::IDENTITY, JOINT_COUNT - 1));
    }
    Clip::new(
        ClipMeta::default(),
        30.0,
        Skeleton::default(),
        roots,
        rotations,
    )
    .unwrap()
}
