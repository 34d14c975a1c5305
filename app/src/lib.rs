//! The Choreo app: command line and GUI over `choreo_core`.

pub mod cli;
pub mod gui;
pub mod stage_bridge;
pub mod user_data;
