//! Snapshot undo/redo for the composition: one step per finished edit, a drag counts once.

/// Undo and redo stacks of document snapshots.
///
/// [`UndoStack::before_edit`] is called before every change; the snapshot taken at the first
/// change of a gesture is kept until [`UndoStack::end_gesture`] turns it into one undo step, so a
/// drag that moved a clip through 40 frames undoes in one go.
#[derive(Debug)]
pub struct UndoStack<T> {
    undo: Vec<T>,
    redo: Vec<T>,
    gesture_start: Option<T>,
    limit: usize,
}

impl<T: Clone + PartialEq> UndoStack<T> {
    /// An empty stack keeping at most `limit` steps.
    pub fn new(limit: usize) -> Self {
        Self {
            undo: Vec::new(),
            redo: Vec::new(),
            gesture_start: None,
            limit: limit.max(1),
        }
    }

    /// Remembers `current` as the state before a gesture, unless a gesture is already open.
    pub fn before_edit(&mut self, current: &T) {
        if self.gesture_start.is_none() {
            self.gesture_start = Some(current.clone());
        }
    }

    /// Closes the open gesture: records one step if the document changed since it began.
    pub fn end_gesture(&mut self, current: &T) {
        let Some(before) = self.gesture_start.take() else {
            return;
        };
        if before != *current {
            self.undo.push(before);
            if self.undo.len() > self.limit {
                self.undo.remove(0);
            }
            self.redo.clear();
        }
    }

    /// True while a drag is in progress.
    pub fn gesture_open(&self) -> bool {
        self.gesture_start.is_some()
    }

    /// Steps back: replaces `current` with the previous state. Returns false if there is none.
    pub fn undo(&mut self, current: &mut T) -> bool {
        self.end_gesture(current);
        let Some(previous) = self.undo.pop() else {
            return false;
        };
        self.redo.push(std::mem::replace(current, previous));
        true
    }

    /// Steps forward again after an undo. Returns false if there is nothing to redo.
    pub fn redo(&mut self, current: &mut T) -> bool {
        self.end_gesture(current);
        let Some(next) = self.redo.pop() else {
            return false;
        };
        self.undo.push(std::mem::replace(current, next));
        true
    }

    /// Whether [`UndoStack::undo`] would do something.
    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    /// Whether [`UndoStack::redo`] would do something.
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// Forgets all history (after opening another project).
    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
        self.gesture_start = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drag_is_one_step_and_redo_is_cleared_by_new_edits() {
        let mut stack = UndoStack::new(10);
        let mut doc = 0;
        for _ in 0..5 {
            stack.before_edit(&doc);
            doc += 1;
        }
        stack.end_gesture(&doc);
        assert!(stack.undo(&mut doc));
        assert_eq!(doc, 0);
        assert!(stack.redo(&mut doc));
        assert_eq!(doc, 5);
        stack.undo(&mut doc);
        stack.before_edit(&doc);
        doc = 7;
        stack.end_gesture(&doc);
        assert!(!stack.can_redo());
        // A gesture that ends where it began records nothing.
        stack.before_edit(&doc);
        stack.end_gesture(&doc);
        assert!(stack.undo(&mut doc));
        assert_eq!(doc, 0);
        assert!(!stack.undo(&mut doc));
    }
}
