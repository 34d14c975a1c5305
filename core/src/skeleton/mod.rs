//! The canonical 21-joint skeleton: joints, hierarchy, bone lengths and rest pose.

mod joint;
pub mod map_file;
pub mod names;
pub mod retarget;
#[expect(
    clippy::module_inception,
    reason = "skeleton::Skeleton is the natural name"
)]
mod skeleton;

pub use joint::{JOINT_COUNT, Joint};
pub use skeleton::{STATURE_PER_HEAD_ANKLE_CHAIN, Skeleton};

/// Global positions of all 21 joints, indexed by [`Joint::index`], in metres.
pub type JointPositions = [glam::Vec3; JOINT_COUNT];
