//! An edit as the UI reports it: one of core's [`EditCommand`]s and whether it finishes the
//! user's gesture, so undo records one step per finished gesture (a drag counts once).

pub use choreo_core::synth::EditCommand;

/// Whether an edit finishes a user gesture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EditPhase {
    /// Part of a drag that is still going on.
    Ongoing,
    /// A complete step (a click, or the last event of a drag).
    Done,
}

/// An edit with its phase.
#[derive(Clone, Debug, PartialEq)]
pub struct Edit {
    pub command: EditCommand,
    pub phase: EditPhase,
}

impl Edit {
    /// A complete one-step edit.
    pub fn done(command: EditCommand) -> Self {
        Self {
            command,
            phase: EditPhase::Done,
        }
    }
}
