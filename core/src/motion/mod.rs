//! The motion model: clips, forward kinematics, and (in submodules) resampling and IK.

mod category;
mod clip;
pub mod fk;

pub use category::Category;
pub use clip::{ARCHIVE_FPS, Clip, ClipError, ClipMeta};
