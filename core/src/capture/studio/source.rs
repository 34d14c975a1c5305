//! The studio as a live source: frames rendered on demand, in arrival order, as a rig would
//! deliver them, without writing a take. The harness and benchmarks read it like a take replay.

use std::collections::{HashSet, VecDeque};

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

impl StudioFrames<'_> {
    /// Keeps, of the colour frames, only the last of each stream that arrives before each of
    /// `front_sensor`'s depth frames: the frame a tracker reading each moment's latest colour
    /// reads ([`crate::capture::track::MomentChannels`]), so the harness renders no colour frame
    /// nobody reads (at 120 fps, three in four).
    pub fn last_colour_per_moment(mut self, front_sensor: &str) -> Self {
        let streams = self.studio.streams();
        let front_times_ns: Vec<i64> = self
            .jobs
            .iter()
            .filter(|job| {
                let stream = &streams[job.stream];
                stream.sensor == front_sensor && stream.channel == Channel::Depth
            })
            .map(|job| job.host_time_ns)
            .collect();
        // Walking back, the first colour frame met of a stream in a moment is its last.
        let mut seen = HashSet::new();
        let mut kept: Vec<FrameJob> = self
            .jobs
            .iter()
            .rev()
            .filter(|job| {
                streams[job.stream].channel != Channel::Colour || {
                    let moment = front_times_ns.partition_point(|&t| t < job.host_time_ns);
                    seen.insert((job.stream, moment))
                }
            })
            .copied()
            .collect();
        kept.reverse();
        self.jobs = kept.into();
        self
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
