//! Every change to the composition is an [`EditCommand`], applied in one place so undo, autosave
//! and re-baking see all of them.

use glam::Vec2;

use choreo_core::synth::Character;

use super::project::{ClipRef, Dancer};

/// One change to the composition. Clip indices refer to the composition's clip list.
#[derive(Clone, Debug, PartialEq)]
pub enum EditCommand {
    /// Places the part `in_s..out_s` of a database clip at `start_s` on the timeline.
    AddClip {
        clip: ClipRef,
        start_s: f32,
        in_s: f32,
        out_s: f32,
    },
    /// Moves a placed clip on the timeline.
    MoveClip { index: usize, start_s: f32 },
    /// Changes which part of the source clip plays (`in_s..out_s`) and where it starts.
    TrimClip {
        index: usize,
        start_s: f32,
        in_s: f32,
        out_s: f32,
    },
    /// Takes a clip out of the composition.
    RemoveClip { index: usize },
    /// Replaces the drawn path with a new stroke (floor x–z, metres); the spline is refitted.
    SetPath { raw_points_m: Vec<Vec2> },
    /// Drags one spline control point.
    MoveControlPoint { index: usize, to_m: Vec2 },
    /// Removes the drawn path (clips then follow the default straight line).
    ClearPath,
    /// Shows the dance on another stage set (a `StagePreset` name, lower case).
    SetStage { stage: String },
    /// Adds a dancer in the next formation place (up to `project::MAX_DANCERS`).
    AddDancer { character: Character },
    /// Takes a dancer off stage (never the lead, index 0).
    RemoveDancer { index: usize },
    /// Changes a dancer's character, place, mirroring or canon delay.
    SetDancer { index: usize, dancer: Dancer },
}

/// Whether an edit finishes a user gesture: undo records one step per finished gesture.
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
