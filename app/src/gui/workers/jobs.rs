//! Background work for the UI: every query, load, bake, import and file write runs on a named
//! worker thread; the UI polls for the result once per frame and is woken when it arrives.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

/// A one-shot background computation.
#[derive(Debug)]
pub struct Job<T> {
    receiver: Receiver<T>,
    finished: bool,
}

impl<T: Send + 'static> Job<T> {
    /// Runs `work` on a new thread named `name`; the UI is repainted when it finishes.
    pub fn spawn(
        name: &str,
        ctx: &egui::Context,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> Self {
        let (sender, receiver) = channel();
        let ctx = ctx.clone();
        let spawned = std::thread::Builder::new()
            .name(name.to_owned())
            .spawn(move || {
                // The receiver may be gone if the UI dropped the job; nothing to do then.
                sender.send(work()).ok();
                ctx.request_repaint();
            });
        Self {
            receiver,
            // A thread that could not start never reports; poll() then says so by returning None
            // forever, and is_running() is false.
            finished: spawned.is_err(),
        }
    }
}

impl<T> Job<T> {
    /// The result, once, when the work has finished.
    pub fn poll(&mut self) -> Option<T> {
        if self.finished {
            return None;
        }
        match self.receiver.try_recv() {
            Ok(value) => {
                self.finished = true;
                Some(value)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.finished = true;
                None
            }
        }
    }

    /// True until the result has been taken (or the worker died).
    pub fn is_running(&self) -> bool {
        !self.finished
    }
}

/// Progress of a long job shared with its worker: done/total counts and a cancel flag.
#[derive(Clone, Debug, Default)]
pub struct Progress {
    done: Arc<AtomicUsize>,
    total: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
}

impl Progress {
    /// Records that `done` of `total` steps have finished.
    pub fn set(&self, done: usize, total: usize) {
        self.total.store(total, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
    }

    /// (done, total).
    pub fn counts(&self) -> (usize, usize) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }

    /// Fraction done in [0, 1].
    pub fn ratio(&self) -> f32 {
        let (done, total) = self.counts();
        if total == 0 {
            0.0
        } else {
            done as f32 / total as f32
        }
    }

    /// Asks the worker to stop at the next file boundary.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The flag the worker checks.
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }

    /// Whether cancelling was asked for.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}
