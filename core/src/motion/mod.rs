//! The motion model: clips, forward kinematics, posture features, resampling, IK and mirror
//! images.

mod category;
mod clip;
pub mod features;
pub mod fk;
pub mod ik;
pub mod mirror;
pub mod resample;
pub mod two_bone_ik_job;

pub use category::Category;
pub use clip::{ARCHIVE_FPS, Clip, ClipError, ClipMeta};
