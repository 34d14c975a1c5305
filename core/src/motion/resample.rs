//! Any frame rate → another (the archive's 30 fps): slerp for rotations, lerp for root positions.
//!
//! Interpolation works on quaternions along the shorter arc, never on Euler angles: the CMU
//! channels wrap at ±180°, and interpolating raw angles across a wrap would spin a joint round.

use glam::Quat;

use super::{Clip, ClipError};
use crate::skeleton::JOINT_COUNT;

/// Rates closer than this (relative) count as equal, and the clip is returned unchanged.
const SAME_RATE_RATIO: f64 = 1e-6;

/// The clip resampled to `target_fps`.
///
/// Output frame k lies at time k / `target_fps`; frames run while that time is within the source's
/// last frame time ((frames − 1) / fps), so the motion is not extrapolated. A clip whose rate is
/// already `target_fps` is returned as a copy, bit for bit.
pub fn to_fps(clip: &Clip, target_fps: f32) -> Result<Clip, ClipError> {
    if !(target_fps.is_finite() && target_fps > 0.0) {
        return Err(ClipError::BadFrameRate(target_fps));
    }
    clip.validate()?;
    let (source_fps, target) = (f64::from(clip.fps), f64::from(target_fps));
    if ((source_fps - target) / target).abs() < SAME_RATE_RATIO {
        return Ok(clip.clone());
    }
    let last_frame = clip.frame_count() - 1;
    // The small tolerance keeps an exact end time (e.g. 120 → 30 fps with 4k+1 frames) in.
    let output_frames = (last_frame as f64 * target / source_fps + 1e-6).floor() as usize + 1;
    let mut root_positions_m = Vec::with_capacity(output_frames);
    let mut local_rotations = Vec::with_capacity(output_frames * JOINT_COUNT);
    for k in 0..output_frames {
        let source_frame = k as f64 * source_fps / target;
        let before = (source_frame.floor() as usize).min(last_frame);
        let after = (before + 1).min(last_frame);
        let t = (source_frame - before as f64).clamp(0.0, 1.0) as f32;
        root_positions_m.push(clip.root_positions_m[before].lerp(clip.root_positions_m[after], t));
        for (a, b) in clip.pose(before).iter().zip(clip.pose(after)) {
            local_rotations.push(slerp_shortest(*a, *b, t));
        }
    }
    Clip::new(
        clip.meta.clone(),
        target_fps,
        clip.skeleton.clone(),
        root_positions_m,
        local_rotations,
    )
}

/// Spherical interpolation along the shorter of the two arcs between `a` and `b`.
pub fn slerp_shortest(a: Quat, b: Quat, t: f32) -> Quat {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    a.slerp(b, t).normalize()
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::motion::ClipMeta;
    use crate::skeleton::Skeleton;

    fn turning_clip(frames: usize, fps: f32, rad_per_frame: f32) -> Clip {
        let mut rotations = Vec::new();
        for frame in 0..frames {
            let mut pose = [Quat::IDENTITY; JOINT_COUNT];
            // Alternate signs: the same rotations written as q and −q must not matter.
            let q = Quat::from_rotation_y(rad_per_frame * frame as f32);
            pose[3] = if frame % 2 == 0 { q } else { -q };
            rotations.extend_from_slice(&pose);
        }
        let roots = (0..frames).map(|f| Vec3::new(f as f32, 1.0, 0.0)).collect();
        Clip::new(
            ClipMeta::default(),
            fps,
            Skeleton::default(),
            roots,
            rotations,
        )
        .unwrap()
    }

    #[test]
    fn downsamples_120_to_30_keeping_duration_and_shortest_arcs() {
        let clip = turning_clip(121, 120.0, 0.05);
        let out = to_fps(&clip, 30.0).unwrap();
        assert_eq!(out.frame_count(), 31);
        assert_eq!(out.fps, 30.0);
        assert!((out.root_positions_m[30].x - 120.0).abs() < 1e-4);
        let q = out.pose(10)[3];
        assert!(
            q.angle_between(Quat::from_rotation_y(0.05 * 40.0)) < 1e-4,
            "{q}"
        );
    }

    #[test]
    fn interpolates_between_frames_on_the_short_arc() {
        // 179° to −179° (via the 180° wrap) in one step: the midpoint is 180°, not 0°.
        let mut clip = turning_clip(2, 10.0, 0.0);
        clip.pose_mut(0)[3] = Quat::from_rotation_y(179f32.to_radians());
        clip.pose_mut(1)[3] = Quat::from_rotation_y(-179f32.to_radians());
        let out = to_fps(&clip, 20.0).unwrap();
        assert_eq!(out.frame_count(), 3);
        let mid = out.pose(1)[3];
        assert!(mid.angle_between(Quat::from_rotation_y(std::f32::consts::PI)) < 1e-4);
        assert!((out.root_positions_m[1].x - 0.5).abs() < 1e-6);
    }

    #[test]
    fn same_rate_is_a_copy_and_bad_rates_are_errors() {
        let clip = turning_clip(5, 30.0, 0.1);
        assert_eq!(to_fps(&clip, 30.0).unwrap(), clip);
        assert_eq!(
            to_fps(&clip, 0.0).unwrap_err(),
            ClipError::BadFrameRate(0.0)
        );
        assert_eq!(to_fps(&clip, 60.0).unwrap().frame_count(), 9);
    }
}
