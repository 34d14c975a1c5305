//! The GUI's workers: everything slow runs on threads — database reads, imports and exports,
//! searches, bakes, project files, character loading, the joint maps of paused imports — and the UI polls for what arrived once
//! per frame. Above the model, below widgets, tabs and the app.

pub mod autosave;
pub mod bake;
pub mod capture;
pub mod characters;
pub mod dbio;
pub mod jobs;
pub mod live_sensor;
pub mod mapping;
pub mod project_io;
pub mod searchio;
pub mod services;
