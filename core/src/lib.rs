//! Choreo's engine: everything but the GUI.
//!
//! Layers: `skeleton`, `motion` and `character` are the foundation that every other module may
//! use. Above them data flows left to right, and a module uses only modules to its left:
//! `sensors → capture → io → db → search → synth`. `sensors` holds the input seams (postures, raw
//! RGB-D frames); `capture` the rig, the synthetic studio and recorded takes. `shared_data` locates the test data and is for tests and the sample build
//! only. See `ARCHITECTURE.md` for the map.
//!
//! Spaces: `world` is the stage floor frame (Y up, metres, right-handed); `model` is a skeleton's
//! own frame (root at the origin, facing +Z); `floor` is the x–z plane of drawn paths.

pub mod capture;
pub mod character;
pub mod db;
pub mod io;
pub mod motion;
pub mod search;
pub mod sensors;
pub mod shared_data;
pub mod skeleton;
pub mod synth;
