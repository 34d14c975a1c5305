//! Autosave: a few seconds after the last edit the composition is written (atomically, on a
//! worker thread) to a recovery file; a clean exit with nothing unsaved removes it, so finding it
//! at start-up means the last session crashed or quit with unsaved work.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;

use super::jobs::Job;
use super::project_io;
use crate::gui::model::ProjectSession;

/// Seconds of quiet after an edit before autosaving.
const QUIET_S: f64 = 2.0;

/// The autosave file and its writer.
#[derive(Debug)]
pub struct Autosave {
    path: PathBuf,
    recovery_available: bool,
    saved_revision: u64,
    seen_revision: u64,
    changed_at_s: f64,
    job: Option<Job<anyhow::Result<()>>>,
    last_error: Option<String>,
}

impl Autosave {
    /// Autosave to `path`; a file already there is offered for recovery.
    pub fn new(path: PathBuf) -> Self {
        let recovery_available = path.is_file();
        Self {
            path,
            recovery_available,
            saved_revision: 1,
            seen_revision: 1,
            changed_at_s: 0.0,
            job: None,
            last_error: None,
        }
    }

    /// The recovery file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether a previous session left unsaved work.
    pub fn recovery_available(&self) -> bool {
        self.recovery_available
    }

    /// The last autosave failure, if the last attempt failed.
    pub fn last_error(&self) -> Option<&str> {
        self.last_error.as_deref()
    }

    /// Deletes the recovery file (after a save, a clean exit, or when the user discards it).
    pub fn discard(&mut self) {
        self.recovery_available = false;
        match std::fs::remove_file(&self.path) {
            Ok(()) => {}
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => {}
            Err(err) => self.last_error = Some(format!("removing {:?}: {err}", self.path)),
        }
    }

    /// Whether the recovery file holds `project` as it is now (written, nothing pending).
    pub fn is_current(&self, project: &ProjectSession) -> bool {
        self.job.is_none() && self.last_error.is_none() && self.saved_revision == project.revision
    }

    /// Called once per frame: starts a save when the project changed and then stayed quiet.
    pub fn tick(&mut self, ctx: &egui::Context, project: &ProjectSession) {
        if let Some(job) = &mut self.job
            && let Some(result) = job.poll()
        {
            self.job = None;
            self.last_error = result.err().map(|e| format!("{e:#}"));
        }
        let now_s = ctx.input(|i| i.time);
        if project.revision != self.seen_revision {
            self.seen_revision = project.revision;
            self.changed_at_s = now_s;
        }
        let pending = project.is_dirty() && project.revision != self.saved_revision;
        if !pending || self.job.is_some() || project.undo.gesture_open() {
            return;
        }
        let wait_s = self.changed_at_s + QUIET_S - now_s;
        if wait_s > 0.0 {
            ctx.request_repaint_after(Duration::from_secs_f64(wait_s));
            return;
        }
        // Once this session writes its own autosave the old one is gone.
        self.recovery_available = false;
        self.saved_revision = project.revision;
        let path = self.path.clone();
        let doc = project.doc.clone();
        self.job = Some(Job::spawn("autosave", ctx, move || {
            // On a first run the data folder may not exist yet (eframe makes it only when it
            // first saves its own settings).
            if let Some(folder) = path.parent() {
                std::fs::create_dir_all(folder)
                    .with_context(|| format!("creating {}", folder.display()))?;
            }
            project_io::save(&path, &doc)
        }));
    }
}
