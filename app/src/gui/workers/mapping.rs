//! Files an import paused because their joints could not be mapped with confidence, and the map
//! the user is choosing for the one shown: the file is read and its map proposed on a worker,
//! and each change of choice is tried on a worker (the mapped pose and its retarget residual),
//! so the dialog never waits. The choices live here until the file is imported or skipped.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use choreo_core::io::bvh::{self, BvhFile, MapProposal, MapTrial};
use choreo_core::motion::Category;
use choreo_core::skeleton::retarget::{RetargetMap, SourcePoint};
use choreo_core::skeleton::{JOINT_COUNT, Joint};

use super::dbio::{self, FileOutcome, MapChoice, PausedFile};
use super::jobs::Job;
use crate::gui::model::PointPart;

/// The two parts of a canonical joint's point: the point, and the point it is halfway to.
pub type PointParts = [Option<SourcePoint>; 2];

/// A paused file read for the dialog.
#[derive(Debug)]
pub struct MapSubject {
    pub path: PathBuf,
    /// Why the import paused it.
    pub reason: String,
    file: BvhFile,
    /// The single points the file offers (joints and End Sites), then any other point the
    /// proposal names.
    pub choices: Vec<SourcePoint>,
    /// Where the choices started: the automatic map and its confidence.
    pub proposal: MapProposal,
}

impl MapSubject {
    fn read(paused: &PausedFile) -> anyhow::Result<Self> {
        let file = bvh::read_file(&paused.path)?;
        let options = dbio::import_options(&MapChoice::Automatic);
        let proposal = bvh::propose_points(&file, options.skip_leading_frames as usize);
        let mut choices = bvh::point_choices(&file);
        for part in proposal.points.iter().flat_map(|p| split(p.as_ref())) {
            if let Some(part) = part
                && !choices.contains(&part)
            {
                choices.push(part);
            }
        }
        Ok(Self {
            path: paused.path.clone(),
            reason: paused.reason.clone(),
            file,
            choices,
            proposal,
        })
    }

    /// The file's name, for titles.
    pub fn file_name(&self) -> String {
        self.path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
    }
}

/// A point split into its parts: `A+B` into A and B, anything else into itself and nothing.
fn split(point: Option<&SourcePoint>) -> PointParts {
    match point {
        Some(SourcePoint::Midpoint(a, b)) => [Some(a.as_ref().clone()), Some(b.as_ref().clone())],
        point => [point.cloned(), None],
    }
}

/// The point two parts make; `None` without a first part.
fn join(parts: &PointParts) -> Option<SourcePoint> {
    match parts {
        [Some(a), Some(b)] => Some(SourcePoint::Midpoint(
            Box::new(a.clone()),
            Box::new(b.clone()),
        )),
        [Some(a), None] => Some(a.clone()),
        [None, _] => None,
    }
}

/// How the current choices fare.
#[derive(Clone, Debug)]
pub enum TrialState {
    /// Being tried.
    Running,
    /// Joints still without a point.
    Incomplete(Vec<Joint>),
    Done(Arc<MapTrial>),
    /// The map does not convert (a point the file lacks, a child above its parent).
    Failed(String),
}

/// The file shown and the user's choices for it.
#[derive(Debug)]
pub struct MapDraft {
    pub subject: Arc<MapSubject>,
    /// The parts of each canonical joint's point, indexed by [`Joint::index`].
    pub parts: [PointParts; JOINT_COUNT],
    pub trial: TrialState,
    trial_job: Option<Job<Result<MapTrial, String>>>,
}

impl MapDraft {
    fn new(ctx: &egui::Context, subject: MapSubject) -> Self {
        let parts = subject.proposal.points.clone().map(|p| split(p.as_ref()));
        let mut draft = Self {
            subject: Arc::new(subject),
            parts,
            trial: TrialState::Running,
            trial_job: None,
        };
        draft.try_choices(ctx);
        draft
    }

    /// Whether the user changed this joint's point from the proposal.
    pub fn is_changed(&self, joint: Joint) -> bool {
        self.parts[joint.index()] != split(self.subject.proposal.points[joint.index()].as_ref())
    }

    /// The map the choices make, named after the file; the joints without a point if any.
    pub fn map(&self) -> Result<RetargetMap, Vec<Joint>> {
        let stem = self
            .subject
            .path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
        bvh::complete_map(
            &format!("chosen for {stem}"),
            &self.parts.clone().map(|p| join(&p)),
        )
    }

    /// The map's file text (`docs/retarget-maps.md`), named after the map file at `path`.
    pub fn map_file_text(&self, path: &Path) -> Result<String, Vec<Joint>> {
        let mut map = self.map()?;
        if let Some(stem) = path.file_stem() {
            map.name = stem.to_string_lossy().into_owned();
        }
        let header = format!(
            "Choreo retarget map chosen for {}: canonical joint = source point\n\
             (\"Joint\", \"Joint/end\" or \"A+B\"; docs/retarget-maps.md).\n\
             Use it with: choreo db import --map {} …",
            self.subject.path.display(),
            path.display()
        );
        Ok(choreo_core::skeleton::map_file::write_map_file(
            &map, &header, None,
        ))
    }

    /// Starts trying the current choices; a trial still running for older ones is dropped.
    fn try_choices(&mut self, ctx: &egui::Context) {
        self.trial_job = None;
        match self.map() {
            Err(missing) => self.trial = TrialState::Incomplete(missing),
            Ok(map) => {
                let subject = Arc::clone(&self.subject);
                self.trial = TrialState::Running;
                self.trial_job = Some(Job::spawn("map-trial", ctx, move || {
                    let options = dbio::import_options(&MapChoice::Automatic);
                    bvh::try_map(&subject.file, &map, &options).map_err(|e| e.to_string())
                }));
            }
        }
    }

    fn poll(&mut self) {
        if let Some(job) = &mut self.trial_job
            && let Some(result) = job.poll()
        {
            self.trial_job = None;
            self.trial = match result {
                Ok(trial) => TrialState::Done(Arc::new(trial)),
                Err(err) => TrialState::Failed(err),
            };
        }
    }
}

/// The paused files of an import and the map being chosen for the first of them.
pub struct MapReview {
    /// The category the files are imported with.
    pub category: Category,
    pending: VecDeque<PausedFile>,
    reading: Option<Job<(PausedFile, anyhow::Result<MapSubject>)>>,
    draft: Option<MapDraft>,
}

impl MapReview {
    /// Starts reviewing `paused`, imported with `category`.
    pub fn new(ctx: &egui::Context, category: Category, paused: Vec<PausedFile>) -> Self {
        let mut review = Self {
            category,
            pending: VecDeque::new(),
            reading: None,
            draft: None,
        };
        review.extend(ctx, paused);
        review
    }

    /// Adds files to the end of the queue.
    pub fn extend(&mut self, ctx: &egui::Context, paused: Vec<PausedFile>) {
        self.pending.extend(paused);
        self.show_next(ctx);
    }

    /// The file shown and its choices, once read.
    pub fn draft(&self) -> Option<&MapDraft> {
        self.draft.as_ref()
    }

    /// Files waiting after the one shown.
    pub fn remaining(&self) -> usize {
        self.pending.len()
    }

    /// Whether a file is still to be decided.
    pub fn is_open(&self) -> bool {
        self.draft.is_some() || self.reading.is_some() || !self.pending.is_empty()
    }

    /// Whether a file is being read or choices tried.
    pub fn is_busy(&self) -> bool {
        self.reading.is_some()
            || self
                .draft
                .as_ref()
                .is_some_and(|d| matches!(d.trial, TrialState::Running))
    }

    /// Sets one part of a joint's point and tries the new choices.
    pub fn choose(
        &mut self,
        ctx: &egui::Context,
        joint: Joint,
        part: PointPart,
        point: Option<SourcePoint>,
    ) {
        let Some(draft) = &mut self.draft else {
            return;
        };
        let parts = &mut draft.parts[joint.index()];
        match part {
            PointPart::Point => parts[0] = point,
            PointPart::HalfwayTo => parts[1] = point,
        }
        draft.try_choices(ctx);
    }

    /// Ends the file shown and starts reading the next; the path of the file ended.
    pub fn finish(&mut self, ctx: &egui::Context) -> Option<PathBuf> {
        let draft = self.draft.take()?;
        self.show_next(ctx);
        Some(draft.subject.path.clone())
    }

    /// Takes every file still waiting after the one shown.
    pub fn take_remaining(&mut self) -> Vec<PathBuf> {
        self.pending.drain(..).map(|p| p.path).collect()
    }

    fn show_next(&mut self, ctx: &egui::Context) {
        if self.draft.is_some() || self.reading.is_some() {
            return;
        }
        if let Some(paused) = self.pending.pop_front() {
            self.reading = Some(Job::spawn("map-read", ctx, move || {
                let subject = MapSubject::read(&paused);
                (paused, subject)
            }));
        }
    }

    /// Collects finished reads and trials; a file that can no longer be read is reported as
    /// failed and the next one shown.
    pub fn poll(&mut self, ctx: &egui::Context) -> Vec<FileOutcome> {
        let mut failed = Vec::new();
        if let Some(job) = &mut self.reading
            && let Some((paused, subject)) = job.poll()
        {
            self.reading = None;
            match subject {
                Ok(subject) => self.draft = Some(MapDraft::new(ctx, subject)),
                Err(err) => {
                    failed.push(FileOutcome {
                        path: paused.path,
                        result: Err(format!("{err:#}")),
                    });
                    self.show_next(ctx);
                }
            }
        }
        if let Some(draft) = &mut self.draft {
            draft.poll();
        }
        failed
    }
}
