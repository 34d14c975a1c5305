//! The composition being edited, its file and its history. All edits go through
//! [`ProjectSession::apply`], the one place where [`EditCommand`]s change the document.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec2;

use choreo_core::db::ClipId;
use choreo_core::synth::Character;

use super::commands::{Edit, EditCommand, EditPhase};
use super::undo::UndoStack;
use super::widgets::timeline::{MIN_CLIP_S, TimelineBlock};
use choreo_core::db::ClipSummary;

/// A database clip as the composition refers to it.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipRef {
    pub clip_id: ClipId,
    /// The database's content hash (hex): a project can tell when the clip changed.
    pub content_hash: String,
    pub name: String,
    pub duration_s: f32,
}

impl ClipRef {
    /// The reference to a listed database clip.
    pub fn from_info(info: &ClipSummary) -> Self {
        Self {
            clip_id: info.clip_id,
            content_hash: info.content_hash_hex(),
            name: info.name.clone(),
            duration_s: info.duration_s(),
        }
    }
}

/// One clip placed on the timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedClip {
    pub clip: ClipRef,
    /// Where the played part starts on the timeline.
    pub start_s: f32,
    /// The played part of the clip, in seconds from its first frame.
    pub in_s: f32,
    pub out_s: f32,
}

impl PlacedClip {
    /// Where the played part ends on the timeline.
    pub fn end_s(&self) -> f32 {
        self.start_s + self.out_s - self.in_s
    }
}

/// Most dancers on stage at once.
pub const MAX_DANCERS: usize = 8;

/// Whether a dancer dances the mirror image of the composition.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Mirror {
    #[default]
    No,
    /// Left and right swapped, reflected across the stage's centre line (x = 0).
    Yes,
}

/// One dancer of the formation; all of them dance the composition.
#[derive(Clone, Debug, PartialEq)]
pub struct Dancer {
    pub character: Character,
    /// Floor offset `[x, z]` from the composed dance, world axes, metres.
    pub offset_m: Vec2,
    pub mirror: Mirror,
    /// Canon: starts this many seconds after the lead.
    pub delay_s: f32,
}

impl Dancer {
    /// The lead: the composed dance itself.
    pub fn lead(character: Character) -> Self {
        Self {
            character,
            offset_m: Vec2::ZERO,
            mirror: Mirror::No,
            delay_s: 0.0,
        }
    }

    /// Where the `index`-th dancer stands by default: alternating left and right of the lead, a
    /// row further back every two dancers (a V opening towards the audience).
    pub fn in_formation(index: usize, character: Character) -> Self {
        let rank = index.div_ceil(2) as f32;
        let side = if index % 2 == 1 { -1.0 } else { 1.0 };
        Self {
            offset_m: Vec2::new(side * 1.2 * rank, -0.9 * rank),
            ..Self::lead(character)
        }
    }
}

/// The editable composition: the drawn path and the placed clips. Undo snapshots this.
#[derive(Clone, Debug, PartialEq)]
pub struct ComposeDoc {
    /// Display name (also the exported clip's name).
    pub name: String,
    /// The stage set it is shown on (`StagePreset` name, lower case).
    pub stage: String,
    /// The stroke as drawn (floor x–z, metres).
    pub raw_path_m: Vec<Vec2>,
    /// Control points of the spline fitted to the stroke (editable).
    pub control_points_m: Vec<Vec2>,
    pub clips: Vec<PlacedClip>,
    /// The formation, lead first (never empty).
    pub dancers: Vec<Dancer>,
}

impl Default for ComposeDoc {
    fn default() -> Self {
        Self {
            name: "Choreo dance".to_owned(),
            stage: "theatre".to_owned(),
            raw_path_m: Vec::new(),
            control_points_m: Vec::new(),
            clips: Vec::new(),
            dancers: vec![Dancer::lead(Character::Mannequin)],
        }
    }
}

impl ComposeDoc {
    /// End of the last clip on the timeline.
    pub fn duration_s(&self) -> f32 {
        self.clips.iter().map(PlacedClip::end_s).fold(0.0, f32::max)
    }

    /// The clips as the timeline draws them.
    pub fn timeline_blocks(&self) -> Vec<TimelineBlock> {
        self.clips
            .iter()
            .map(|c| TimelineBlock {
                label: c.clip.name.clone(),
                start_s: c.start_s,
                in_s: c.in_s,
                out_s: c.out_s,
                source_duration_s: c.clip.duration_s,
            })
            .collect()
    }
}

/// Applies one command to the document. Out-of-range indices are ignored (a stale edit from a
/// widget drawn before the list changed).
pub fn apply_command(doc: &mut ComposeDoc, command: EditCommand) {
    match command {
        EditCommand::AddClip {
            clip,
            start_s,
            in_s,
            out_s,
        } => {
            let in_s = in_s.clamp(0.0, (clip.duration_s - MIN_CLIP_S).max(0.0));
            let out_s = out_s.clamp(in_s + MIN_CLIP_S, clip.duration_s.max(in_s + MIN_CLIP_S));
            doc.clips.push(PlacedClip {
                clip,
                start_s: start_s.max(0.0),
                in_s,
                out_s,
            });
        }
        EditCommand::MoveClip { index, start_s } => {
            if let Some(placed) = doc.clips.get_mut(index) {
                placed.start_s = start_s.max(0.0);
            }
        }
        EditCommand::TrimClip {
            index,
            start_s,
            in_s,
            out_s,
        } => {
            if let Some(placed) = doc.clips.get_mut(index) {
                let in_s = in_s.clamp(0.0, (placed.clip.duration_s - MIN_CLIP_S).max(0.0));
                placed.in_s = in_s;
                placed.out_s = out_s.clamp(
                    in_s + MIN_CLIP_S,
                    placed.clip.duration_s.max(in_s + MIN_CLIP_S),
                );
                placed.start_s = start_s.max(0.0);
            }
        }
        EditCommand::RemoveClip { index } => {
            if index < doc.clips.len() {
                doc.clips.remove(index);
            }
        }
        EditCommand::SetPath { raw_points_m } => {
            doc.control_points_m = super::synthio::fit_control_points(&raw_points_m);
            doc.raw_path_m = raw_points_m;
        }
        EditCommand::MoveControlPoint { index, to_m } => {
            if let Some(point) = doc.control_points_m.get_mut(index) {
                *point = to_m;
            }
        }
        EditCommand::SetStage { stage } => doc.stage = stage,
        EditCommand::ClearPath => {
            doc.raw_path_m.clear();
            doc.control_points_m.clear();
        }
        EditCommand::AddDancer { character } => {
            if doc.dancers.len() < MAX_DANCERS {
                let dancer = Dancer::in_formation(doc.dancers.len(), character);
                doc.dancers.push(dancer);
            }
        }
        EditCommand::RemoveDancer { index } => {
            // The lead stays: a composition always has someone dancing it.
            if index > 0 && index < doc.dancers.len() {
                doc.dancers.remove(index);
            }
        }
        EditCommand::SetDancer { index, dancer } => {
            if let Some(slot) = doc.dancers.get_mut(index) {
                let finite = dancer.offset_m.is_finite() && dancer.delay_s.is_finite();
                if finite {
                    *slot = Dancer {
                        delay_s: dancer.delay_s.max(0.0),
                        ..dancer
                    };
                }
            }
        }
    }
}

/// Revisions are numbered across sessions, so a bake or autosave of a project closed earlier is
/// never taken for one of the open project (a new session used to start again at 1).
static NEXT_REVISION: AtomicU64 = AtomicU64::new(1);

fn next_revision() -> u64 {
    NEXT_REVISION.fetch_add(1, Ordering::Relaxed)
}

/// The open project: document, file, history and change counters.
#[derive(Debug)]
pub struct ProjectSession {
    pub doc: ComposeDoc,
    /// Where the project was opened from or last saved to.
    pub file: Option<PathBuf>,
    pub undo: UndoStack<ComposeDoc>,
    /// New on every change (edits, undo, redo, open), unique in the process; bakes and autosave
    /// key on it.
    pub revision: u64,
    /// The revision that matches the file on disk.
    pub saved_revision: u64,
}

impl Default for ProjectSession {
    fn default() -> Self {
        Self::from_doc(ComposeDoc::default(), None)
    }
}

impl ProjectSession {
    /// A session over a freshly opened document.
    pub fn from_doc(doc: ComposeDoc, file: Option<PathBuf>) -> Self {
        let revision = next_revision();
        Self {
            doc,
            file,
            undo: UndoStack::new(200),
            revision,
            saved_revision: revision,
        }
    }

    /// Applies an edit, recording an undo step when its gesture is done.
    pub fn apply(&mut self, edit: Edit) {
        self.undo.before_edit(&self.doc);
        apply_command(&mut self.doc, edit.command);
        if edit.phase == EditPhase::Done {
            self.undo.end_gesture(&self.doc);
        }
        self.revision = next_revision();
    }

    /// Undoes the last step. Returns false if there was none.
    pub fn undo(&mut self) -> bool {
        let changed = self.undo.undo(&mut self.doc);
        if changed {
            self.revision = next_revision();
        }
        changed
    }

    /// Redoes the last undone step. Returns false if there was none.
    pub fn redo(&mut self) -> bool {
        let changed = self.undo.redo(&mut self.doc);
        if changed {
            self.revision = next_revision();
        }
        changed
    }

    /// Whether there are changes not written to the project file.
    pub fn is_dirty(&self) -> bool {
        self.revision != self.saved_revision
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clip(name: &str) -> ClipRef {
        ClipRef {
            clip_id: ClipId(1),
            content_hash: String::new(),
            name: name.to_owned(),
            duration_s: 4.0,
        }
    }

    #[test]
    fn drag_undoes_in_one_step_and_trims_stay_valid() {
        let mut session = ProjectSession::default();
        session.apply(Edit::done(EditCommand::AddClip {
            clip: clip("a"),
            start_s: 0.0,
            in_s: 0.0,
            out_s: 4.0,
        }));
        for step in 1..=10 {
            session.apply(Edit {
                command: EditCommand::MoveClip {
                    index: 0,
                    start_s: step as f32 * 0.1,
                },
                phase: EditPhase::Ongoing,
            });
        }
        session.apply(Edit::done(EditCommand::MoveClip {
            index: 0,
            start_s: 1.5,
        }));
        assert_eq!(session.doc.clips[0].start_s, 1.5);
        assert!(session.undo());
        assert_eq!(session.doc.clips[0].start_s, 0.0);
        assert!(session.undo());
        assert!(session.doc.clips.is_empty());
        assert!(session.redo() && session.redo());
        assert_eq!(session.doc.clips[0].start_s, 1.5);
        session.apply(Edit::done(EditCommand::TrimClip {
            index: 0,
            start_s: 2.0,
            in_s: 3.99,
            out_s: 1.0,
        }));
        let placed = &session.doc.clips[0];
        assert!(placed.out_s - placed.in_s >= MIN_CLIP_S - 1e-6);
        assert!(placed.out_s <= 4.0 + 1e-6);
        session.apply(Edit::done(EditCommand::RemoveClip { index: 5 }));
        assert_eq!(session.doc.clips.len(), 1);
        assert!(session.is_dirty());
    }
}
