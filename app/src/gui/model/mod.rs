//! The GUI's model: the open project and its history, edits, and the actions the UI asks for.
//! No egui, no threads: the lowest layer of the GUI (model → workers → widgets → tabs → app).

pub mod action;
pub mod edit;
pub mod session;
pub mod undo;

pub use action::{AppAction, ImportPick, ImportSettings, MapAction, Message, PointPart};
pub use edit::{Edit, EditCommand, EditPhase};
pub use session::ProjectSession;
