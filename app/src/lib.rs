//! The Choreo app: command line and GUI over `choreo_core`.

pub mod cli;
pub mod gui;
#[cfg(any(feature = "kinect2", feature = "kinect2-playback"))]
pub mod kinect_frames;
pub mod live_posture;
pub mod stage_bridge;
pub mod user_data;
