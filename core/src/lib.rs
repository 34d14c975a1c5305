//! Choreo's engine: everything but the GUI.
//!
//! Data flows left to right and a module uses only modules to its left (plus `skeleton`):
//! `sensors → capture → motion → io → db → search → synth`. See `ARCHITECTURE.md` for the map.
//!
//! Spaces: `world` is the stage floor frame (Y up, metres, right-handed); `model` is a skeleton's
//! own frame (root at the origin, facing +Z); `floor` is the x–z plane of drawn paths.

pub mod character;
pub mod db;
pub mod io;
pub mod motion;
pub mod search;
pub mod sensors;
pub mod shared_data;
pub mod skeleton;
pub mod synth;
