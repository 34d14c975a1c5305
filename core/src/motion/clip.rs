//! `Clip`: a canonical motion, `[root position, 21 local unit quaternions]` per frame (paper eq. 9).

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::{Category, fk};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// The frame rate of the motion archive (paper: "down-sampled to 30 fps").
pub const ARCHIVE_FPS: f32 = 30.0;

/// Descriptive data of a clip.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClipMeta {
    /// Display name, e.g. "05_06".
    pub name: String,
    pub category: Category,
    /// Where the motion came from (file name, capture session, …).
    pub source: String,
    /// Terms of use of the data, as stated by its provider.
    pub licence: String,
    /// What import did to the data (rate override, rescaling, skipped frames), one line per step.
    pub notes: String,
}

/// Why a clip's arrays are inconsistent.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ClipError {
    #[error("frame rate must be positive and finite, got {0}")]
    BadFrameRate(f32),
    #[error("clip has no frames")]
    Empty,
    #[error("expected {expected} local rotations ({frames} frames × 21 joints), got {actual}")]
    RotationCount {
        frames: usize,
        expected: usize,
        actual: usize,
    },
    #[error("frame {frame}: non-finite value")]
    NonFinite { frame: usize },
    #[error("bone length of joint {joint} is {length_m} m")]
    BadBoneLength { joint: usize, length_m: f32 },
}

/// A motion on the canonical skeleton.
///
/// Rotations are stored frame-major: `local_rotations[frame * 21 + joint]` rotates the joint's frame
/// relative to its parent's (the root's is relative to the world). Root positions are SpineBase in
/// world space (Y up, metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    pub meta: ClipMeta,
    pub fps: f32,
    pub skeleton: Skeleton,
    pub root_positions_m: Vec<Vec3>,
    pub local_rotations: Vec<Quat>,
}

impl Clip {
    /// Builds a clip, checking that the arrays agree and hold finite values.
    pub fn new(
        meta: ClipMeta,
        fps: f32,
        skeleton: Skeleton,
        root_positions_m: Vec<Vec3>,
        local_rotations: Vec<Quat>,
    ) -> Result<Self, ClipError> {
        let clip = Self {
            meta,
            fps,
            skeleton,
            root_positions_m,
            local_rotations,
        };
        clip.validate()?;
        Ok(clip)
    }

    /// Checks the invariants that [`Clip::new`] enforces; use after mutating fields directly.
    pub fn validate(&self) -> Result<(), ClipError> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(ClipError::BadFrameRate(self.fps));
        }
        let frames = self.root_positions_m.len();
        if frames == 0 {
            return Err(ClipError::Empty);
        }
        let expected = frames * JOINT_COUNT;
        if self.local_rotations.len() != expected {
            return Err(ClipError::RotationCount {
                frames,
                expected,
                actual: self.local_rotations.len(),
            });
        }
        for (joint, &length_m) in self.skeleton.bone_lengths_m.iter().enumerate() {
            if !(length_m.is_finite() && length_m >= 0.0) {
                return Err(ClipError::BadBoneLength { joint, length_m });
            }
        }
        for frame in 0..frames {
            let finite = self.root_positions_m[frame].is_finite()
                && self.pose(frame).iter().all(|q| q.is_finite());
            if !finite {
                return Err(ClipError::NonFinite { frame });
            }
        }
        Ok(())
    }

    /// Number of frames.
    #[inline]
    pub fn frame_count(&self) -> usize {
        self.root_positions_m.len()
    }

    /// Duration in seconds: frames × frame time.
    pub fn duration_s(&self) -> f32 {
        self.frame_count() as f32 / self.fps
    }

    /// The 21 local rotations of one frame. Panics if `frame` is out of range.
    #[inline]
    pub fn pose(&self, frame: usize) -> &[Quat] {
        &self.local_rotations[frame * JOINT_COUNT..(frame + 1) * JOINT_COUNT]
    }

    /// Mutable local rotations of one frame.
    #[inline]
    pub fn pose_mut(&mut self, frame: usize) -> &mut [Quat] {
        &mut self.local_rotations[frame * JOINT_COUNT..(frame + 1) * JOINT_COUNT]
    }

    /// A visitor striking a pose at a kiosk: the `approach_frames` frames that lead to `frame`,
    /// then `frame` held still for `hold_frames` more, turned and moved so that while holding it
    /// the visitor stands at the origin facing +Z (the screen). `None` when `frame` is out of
    /// range.
    pub fn held_pose(
        &self,
        frame: usize,
        approach_frames: usize,
        hold_frames: usize,
    ) -> Option<Self> {
        if frame >= self.frame_count() {
            return None;
        }
        let held = self.joint_positions(frame);
        let p = |j: Joint| held[j.index()];
        let facing = (p(Joint::ShoulderLeft) - p(Joint::SpineMid))
            .cross(p(Joint::ShoulderRight) - p(Joint::SpineMid))
            .with_y(0.0)
            .try_normalize()
            .unwrap_or(Vec3::Z);
        let yaw = Quat::from_rotation_arc(facing, Vec3::Z);
        let centre_m = self.root_positions_m[frame].with_y(0.0);
        let first = frame.saturating_sub(approach_frames);
        let frames: Vec<usize> = (first..=frame)
            .chain(std::iter::repeat_n(frame, hold_frames))
            .collect();
        let mut local_rotations: Vec<Quat> =
            frames.iter().flat_map(|&f| self.pose(f)).copied().collect();
        for pose in local_rotations.chunks_exact_mut(JOINT_COUNT) {
            pose[Joint::ROOT.index()] = (yaw * pose[Joint::ROOT.index()]).normalize();
        }
        Some(Self {
            meta: self.meta.clone(),
            fps: self.fps,
            skeleton: self.skeleton.clone(),
            root_positions_m: frames
                .iter()
                .map(|&f| yaw * (self.root_positions_m[f] - centre_m))
                .collect(),
            local_rotations,
        })
    }

    /// World joint positions of one frame.
    pub fn joint_positions(&self, frame: usize) -> JointPositions {
        let mut positions = [Vec3::ZERO; JOINT_COUNT];
        fk::positions(
            &self.skeleton,
            self.root_positions_m[frame],
            self.pose(frame),
            &mut positions,
        );
        positions
    }

    /// World joint positions of every frame, frame-major.
    pub fn all_joint_positions(&self) -> Vec<JointPositions> {
        (0..self.frame_count())
            .map(|frame| self.joint_positions(frame))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_inconsistent_arrays() {
        let meta = ClipMeta::default();
        let skeleton = Skeleton::default();
        let err = Clip::new(
            meta.clone(),
            30.0,
            skeleton.clone(),
            vec![Vec3::ZERO; 2],
            vec![Quat::IDENTITY; 21],
        )
        .unwrap_err();
        assert_eq!(
            err,
            ClipError::RotationCount {
                frames: 2,
                expected: 42,
                actual: 21
            }
        );
        let mut rotations = vec![Quat::IDENTITY; 42];
        rotations[30] = Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0);
        let err = Clip::new(
            meta.clone(),
            30.0,
            skeleton.clone(),
            vec![Vec3::ZERO; 2],
            rotations,
        )
        .unwrap_err();
        assert_eq!(err, ClipError::NonFinite { frame: 1 });
        assert_eq!(
            Clip::new(
                meta,
                0.0,
                skeleton,
                vec![Vec3::ZERO],
                vec![Quat::IDENTITY; 21]
            )
            .unwrap_err(),
            ClipError::BadFrameRate(0.0)
        );
    }
}
