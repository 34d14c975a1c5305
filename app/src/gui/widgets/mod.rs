//! Reusable widgets; each takes plain data and reports edits instead of changing documents.
//! Above the model and the workers, below the tabs.

pub mod dance_plot;
pub mod dancers;
pub mod mannequin;
pub mod map_dialog;
pub mod panels;
pub mod path_canvas;
pub mod stage;
pub mod stick_figure;
pub mod timeline;
pub mod transport;
