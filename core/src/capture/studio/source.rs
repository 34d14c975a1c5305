//! The studio as a live source: frames rendered on demand, in arrival order, as a rig would
//! deliver them, without writing a take. The harness and benchmarks read it like a take replay.

use std::collections::VecDeque;

use rayon::prelude::*;

use super::{FrameJob, Studio};
use crate::sensors::{Channel, FrameSource, FrameSourceError, SensorFrame, StreamInfo};

/// Frames rendered in parallel this many at a time.
const BATCH: usize = 24;

/// The studio's frames of some channels, rendered as they are pulled.
pub struct StudioFrames<'a> {
    studio: &'a Studio,
    name: String,
    jobs: VecDeque<FrameJob>,
    ready: VecDeque<SensorFrame>,
}

impl<'a> StudioFrames<'a> {
    /// The frames of `channels` (every stream keeps its index; others deliver nothing).
    pub fn new(studio: &'a Studio, channels: &[Channel]) -> Self {
        let jobs = studio
            .jobs()
            .iter()
            .filter(|job| channels.contains(&studio.streams()[job.stream].channel))
            .copied()
            .collect();
        Self {
            studio,
            name: format!("studio: {}", studio.truth().clip),
            jobs,
            ready: VecDeque::new(),
        }
    }
}

impl FrameSource for StudioFrames<'_> {
    fn name(&self) -> &str {
        &self.name
    }

    fn streams(&self) -> &[StreamInfo] {
        self.studio.streams()
    }

    fn next_frame(&mut self) -> Result<Option<SensorFrame>, FrameSourceError> {
        if self.ready.is_empty() {
            let batch: Vec<FrameJob> = self.jobs.drain(..BATCH.min(self.jobs.len())).collect();
            let studio = self.studio;
            self.ready = batch.par_iter().map(|job| studio.render(job)).collect();
        }
        Ok(self.ready.pop_front())
    }
}
