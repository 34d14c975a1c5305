//! Synthetic clips for unit tests of the pure parts (real clips are used once they can be loaded).

use glam::{Quat, Vec2, Vec3};

use crate::motion::{Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// A clip whose root follows `track(t)` with facing `yaw(t)`, at 30 fps.
pub fn clip_along_track(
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

/// A clip of the shared data (`mocap/<relative>`), imported as the sample database does, with a
/// `ClipRef` made from its name.
pub fn shared_clip(relative: &str) -> (crate::synth::ClipRef, std::sync::Arc<Clip>) {
    use crate::io::bvh;
    let path = crate::shared_data::locate()
        .expect("shared data folder")
        .join("mocap")
        .join(relative);
    let (clip, _) = bvh::import_file(
        &path,
        &crate::db::sample::shared_file_preset(&path).options(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let hash = blake3::hash(relative.as_bytes()).to_hex().to_string();
    let clip_id = i64::from(u32::from_le_bytes(
        hash.as_bytes()[..4].try_into().expect("4 bytes"),
    ));
    (
        crate::synth::ClipRef {
            clip_id: crate::db::ClipId(clip_id),
            content_hash: hash,
        },
        std::sync::Arc::new(clip),
    )
}
