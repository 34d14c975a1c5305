//! Grouping depth frames of several free-running sensors into moments.
//!
//! Sensors are not hardware-synchronised, so a moment is built around each frame of the front
//! sensor: every other depth sensor contributes its frame nearest in host time, if one arrived
//! within half a frame period. A moment is emitted when the front sensor's next frame arrives
//! (or the source ends), so late arrivals from other sensors are not missed.
//!
//! Colour is carried only when asked for ([`MomentChannels::DepthAndColour`]): the paper's
//! tracker steps once per 120 fps colour frame, so a moment then also holds every colour frame
//! that arrived since the previous moment, up to the front depth frame's arrival. Choreo's
//! tracker reads only the last of them, for its colour cues; without those its moments never
//! copy a colour frame.

use crate::capture::rig::Rig;
use crate::sensors::{Channel, FrameImage, FrameSource, FrameSourceError, SensorFrame, StreamInfo};

/// One depth frame of a moment.
#[derive(Clone, Debug)]
pub struct DepthFrame {
    /// The sensor's index in the rig.
    pub sensor: usize,
    /// The stream's index in the source.
    pub stream: usize,
    pub sequence: u64,
    pub host_time_ns: i64,
    pub depth_mm: Vec<u16>,
}

/// One colour frame of a moment.
#[derive(Clone, Debug)]
pub struct ColourFrame {
    /// The sensor's index in the rig.
    pub sensor: usize,
    pub sequence: u64,
    pub host_time_ns: i64,
    /// Row-major RGB8.
    pub rgb: Vec<u8>,
}

/// Which channels moments carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MomentChannels {
    Depth,
    /// Depth, and the colour frames since the previous moment.
    DepthAndColour,
}

impl MomentChannels {
    /// The source channels these moments are built from.
    pub fn channels(self) -> Vec<Channel> {
        match self {
            Self::Depth => vec![Channel::Depth],
            Self::DepthAndColour => vec![Channel::Depth, Channel::Colour],
        }
    }
}

/// Depth from every sensor at about one instant, and the colour frames that led up to it.
#[derive(Clone, Debug)]
pub struct DepthMoment {
    /// The front sensor's frame comes first.
    pub frames: Vec<DepthFrame>,
    /// Largest host-time difference from the front frame, seconds.
    pub skew_s: f64,
    /// Every colour frame that arrived after the previous moment's front frame and up to this
    /// one's, in arrival order; empty unless [`MomentChannels::DepthAndColour`].
    pub colour: Vec<ColourFrame>,
}

impl DepthMoment {
    /// The front sensor's frame.
    pub fn front(&self) -> &DepthFrame {
        &self.frames[0]
    }

    /// The last colour frame of rig sensor `sensor`: the one nearest the depth in time.
    pub fn latest_colour(&self, sensor: usize) -> Option<&ColourFrame> {
        self.colour.iter().rfind(|c| c.sensor == sensor)
    }
}

/// Why frames cannot be grouped.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum SyncError {
    #[error("the front sensor {0:?} delivers no depth stream")]
    NoFrontDepth(String),
}

/// Builds moments from frames in arrival order.
pub struct MomentSync {
    /// Per source stream: the rig sensor it belongs to, for depth streams.
    sensor_of_stream: Vec<Option<usize>>,
    /// Per source stream: the rig sensor it belongs to, for colour streams when colour is kept.
    colour_sensor_of_stream: Vec<Option<usize>>,
    /// Colour frames not yet given to a moment, in arrival order.
    colour: Vec<ColourFrame>,
    front_stream: usize,
    /// Per source stream, the last few depth frames.
    recent: Vec<Vec<DepthFrame>>,
    pending_front: Option<DepthFrame>,
    window_ns: i64,
}

/// Frames kept per stream while waiting for the front sensor's next frame.
const RECENT_FRAMES: usize = 3;

impl MomentSync {
    /// Moments for `rig`'s depth sensors among `streams`.
    pub fn new(rig: &Rig, streams: &[StreamInfo]) -> Result<Self, SyncError> {
        Self::with_channels(rig, streams, MomentChannels::Depth)
    }

    /// Moments for `rig`'s depth sensors among `streams`, with colour when `channels` says so.
    pub fn with_channels(
        rig: &Rig,
        streams: &[StreamInfo],
        channels: MomentChannels,
    ) -> Result<Self, SyncError> {
        let sensors_of = |channel: Channel| -> Vec<Option<usize>> {
            streams
                .iter()
                .map(|info| {
                    (info.channel == channel)
                        .then(|| rig.sensors.iter().position(|s| s.name == info.sensor))
                        .flatten()
                })
                .collect()
        };
        let sensor_of_stream = sensors_of(Channel::Depth);
        let colour_sensor_of_stream = match channels {
            MomentChannels::Depth => vec![None; streams.len()],
            MomentChannels::DepthAndColour => sensors_of(Channel::Colour),
        };
        let front_name = rig
            .sensors
            .get(rig.front)
            .map_or_else(String::new, |s| s.name.clone());
        let front_stream = sensor_of_stream
            .iter()
            .position(|s| *s == Some(rig.front))
            .ok_or(SyncError::NoFrontDepth(front_name))?;
        let rate_hz = streams[front_stream].rate_hz.max(1.0);
        Ok(Self {
            recent: vec![Vec::new(); streams.len()],
            sensor_of_stream,
            colour_sensor_of_stream,
            colour: Vec::new(),
            front_stream,
            pending_front: None,
            window_ns: (0.5e9 / f64::from(rate_hz)) as i64,
        })
    }

    /// The stream of the front sensor's depth.
    pub fn front_stream(&self) -> usize {
        self.front_stream
    }

    /// Takes the next frame; returns a moment when one is complete.
    pub fn push(&mut self, frame: SensorFrame) -> Option<DepthMoment> {
        if let Some(sensor) = self
            .colour_sensor_of_stream
            .get(frame.stream)
            .copied()
            .flatten()
        {
            if let FrameImage::Colour(rgb) = frame.image {
                self.colour.push(ColourFrame {
                    sensor,
                    sequence: frame.sequence,
                    host_time_ns: frame.host_time_ns,
                    rgb,
                });
            }
            return None;
        }
        let sensor = self.sensor_of_stream.get(frame.stream).copied().flatten()?;
        let FrameImage::Depth(depth_mm) = frame.image else {
            return None;
        };
        let depth = DepthFrame {
            sensor,
            stream: frame.stream,
            sequence: frame.sequence,
            host_time_ns: frame.host_time_ns,
            depth_mm,
        };
        if frame.stream == self.front_stream {
            let done = self.pending_front.replace(depth);
            return done.map(|front| self.moment(front));
        }
        let recent = &mut self.recent[frame.stream];
        if recent.len() == RECENT_FRAMES {
            recent.remove(0);
        }
        recent.push(depth);
        None
    }

    /// The last moment, once the source has ended.
    pub fn finish(&mut self) -> Option<DepthMoment> {
        self.pending_front.take().map(|front| self.moment(front))
    }

    fn moment(&mut self, front: DepthFrame) -> DepthMoment {
        let mut skew_ns = 0i64;
        let mut frames = Vec::with_capacity(self.recent.len());
        let front_ns = front.host_time_ns;
        frames.push(front);
        for recent in &mut self.recent {
            let nearest = recent
                .iter()
                .enumerate()
                .min_by_key(|(_, f)| (f.host_time_ns - front_ns).abs())
                .map(|(i, f)| (i, (f.host_time_ns - front_ns).abs()));
            if let Some((i, gap_ns)) = nearest
                && gap_ns <= self.window_ns
            {
                skew_ns = skew_ns.max(gap_ns);
                frames.push(recent.remove(i));
            }
        }
        let (colour, later) = std::mem::take(&mut self.colour)
            .into_iter()
            .partition(|f| f.host_time_ns <= front_ns);
        self.colour = later;
        DepthMoment {
            frames,
            skew_s: skew_ns as f64 * 1e-9,
            colour,
        }
    }
}

/// Why a source's moments could not be read.
#[derive(Debug, thiserror::Error)]
pub enum MomentError {
    #[error(transparent)]
    Source(#[from] FrameSourceError),
    #[error(transparent)]
    Sync(#[from] SyncError),
}

/// Reads `source` to its end, calling `each` with every moment of `rig`'s depth sensors (and
/// colour, when `channels` asks for it).
pub fn for_each_moment(
    source: &mut dyn FrameSource,
    rig: &Rig,
    channels: MomentChannels,
    each: &mut dyn FnMut(DepthMoment),
) -> Result<(), MomentError> {
    let mut sync = MomentSync::with_channels(rig, source.streams(), channels)?;
    while let Some(frame) = source.next_frame()? {
        if let Some(moment) = sync.push(frame) {
            each(moment);
        }
    }
    if let Some(moment) = sync.finish() {
        each(moment);
    }
    Ok(())
}
