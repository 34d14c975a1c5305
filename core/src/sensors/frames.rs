//! Raw sensor input: anything that delivers per-sensor depth and colour images as hardware does.
//!
//! A [`FrameSource`] hands out [`SensorFrame`]s one at a time in arrival order: a 16-bit depth
//! image in millimetres (0 = no return) or an 8-bit RGB image, stamped with the sensor's own
//! clock, the recording machine's arrival clock and a per-stream sequence number. Take replay
//! implements it today (`capture::take::TakeReplay`), a live Kinect v2 later. A source delivers
//! only what a sensor would: no ground truth passes through this seam.

/// Which image a stream carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// 16-bit depth along the optical axis (the z of sensor space) in millimetres; 0 = no return.
    Depth,
    /// 8-bit RGB, row-major, 3 bytes a pixel.
    Colour,
}

impl Channel {
    /// The name in files and reports: "depth" or "colour".
    pub const fn name(self) -> &'static str {
        match self {
            Self::Depth => "depth",
            Self::Colour => "colour",
        }
    }

    /// The channel with this name.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Depth, Self::Colour]
            .into_iter()
            .find(|c| c.name() == name)
    }
}

/// What one stream of a source delivers.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamInfo {
    /// The sensor's name in its rig ("tof1", "kinect").
    pub sensor: String,
    pub channel: Channel,
    pub width_px: u32,
    pub height_px: u32,
    /// The nominal frame rate; a stream may deliver fewer (a Kinect in low light).
    pub rate_hz: f32,
}

/// The pixels of one frame.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameImage {
    /// Row-major depth in millimetres, 0 where the sensor had no return.
    Depth(Vec<u16>),
    /// Row-major RGB8.
    Colour(Vec<u8>),
}

impl FrameImage {
    /// The channel this image belongs to.
    pub const fn channel(&self) -> Channel {
        match self {
            Self::Depth(_) => Channel::Depth,
            Self::Colour(_) => Channel::Colour,
        }
    }
}

/// One frame of one stream.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorFrame {
    /// Index into [`FrameSource::streams`].
    pub stream: usize,
    /// The stream's frame counter; gaps mean dropped frames.
    pub sequence: u64,
    /// When the sensor captured the frame, on the sensor's own clock (nanoseconds).
    pub device_time_ns: i64,
    /// When the frame reached the recording machine, on its clock (nanoseconds); sources deliver
    /// frames in this order.
    pub host_time_ns: i64,
    pub width_px: u32,
    pub height_px: u32,
    pub image: FrameImage,
}

/// Why a source could not deliver its next frame.
#[derive(Debug, thiserror::Error)]
#[error("{source_name}")]
pub struct FrameSourceError {
    /// The source's name (a take folder, a device).
    pub source_name: String,
    #[source]
    pub cause: Box<dyn std::error::Error + Send + Sync>,
}

/// A source of sensor frames, pulled by the consumer.
pub trait FrameSource: Send {
    /// Short human-readable name ("take 05_06-hex6", "Kinect v2").
    fn name(&self) -> &str;

    /// The streams this source delivers, indexed by [`SensorFrame::stream`].
    fn streams(&self) -> &[StreamInfo];

    /// The next frame in arrival order, or `None` when the source has ended.
    fn next_frame(&mut self) -> Result<Option<SensorFrame>, FrameSourceError>;
}
