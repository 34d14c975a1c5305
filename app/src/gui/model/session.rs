//! The open project, its file and its history. All edits go through [`ProjectSession::apply`],
//! which hands core's [`EditCommand`](choreo_core::synth::EditCommand)s to
//! [`Project::apply`] and records undo steps.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use choreo_core::synth::Project;

use super::edit::{Edit, EditPhase};
use super::undo::UndoStack;

/// Revisions are numbered across sessions, so a bake or autosave of a project closed earlier is
/// never taken for one of the open project (a new session used to start again at 1).
static NEXT_REVISION: AtomicU64 = AtomicU64::new(1);

fn next_revision() -> u64 {
    NEXT_REVISION.fetch_add(1, Ordering::Relaxed)
}

/// The open project: document, file, history and change counters.
#[derive(Debug)]
pub struct ProjectSession {
    pub doc: Project,
    /// Where the project was opened from or last saved to.
    pub file: Option<PathBuf>,
    pub undo: UndoStack<Project>,
    /// New on every change (edits, undo, redo, open), unique in the process; bakes and autosave
    /// key on it.
    pub revision: u64,
    /// The revision that matches the file on disk.
    pub saved_revision: u64,
}

impl Default for ProjectSession {
    fn default() -> Self {
        Self::from_doc(Project::default(), None)
    }
}

impl ProjectSession {
    /// A session over a freshly opened document.
    pub fn from_doc(doc: Project, file: Option<PathBuf>) -> Self {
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
        self.doc.apply(edit.command);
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
    use choreo_core::db::ClipId;
    use choreo_core::synth::{ClipRef, EditCommand, SourceClip};

    fn clip(name: &str) -> SourceClip {
        SourceClip {
            clip_ref: ClipRef {
                clip_id: ClipId(1),
                content_hash: String::new(),
            },
            name: name.to_owned(),
            duration_s: 4.0,
        }
    }

    #[test]
    fn a_drag_undoes_in_one_step() {
        let mut session = ProjectSession::default();
        session.apply(Edit::done(EditCommand::AddClip {
            source: clip("a"),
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
        assert!(!session.undo());
        assert!(session.redo() && session.redo());
        assert_eq!(session.doc.clips[0].start_s, 1.5);
        assert!(session.is_dirty());
    }
}
