//! The entry point: a [`Freenect2`] context lists the Kinects by serial and opens them with a
//! packet pipeline and a set of streams.

use std::fmt;
use std::path::Path;

use freenect2_sys::{Context, ffi};

use crate::{Device, Error};

/// Which processor decodes the Kinect's depth packets (and, for some, its JPEG colour).
///
/// The depth decode dominates: libfreenect2's CPU pipeline takes about 74 ms a frame on a
/// laptop CPU (13.5 Hz for one Kinect), the GPU pipelines a few milliseconds; see
/// `packaging/kinect2.md` for the measured costs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pipeline {
    Cpu,
    OpenGl,
    OpenCl,
    Cuda,
}

impl Pipeline {
    /// Fastest first: the order [`PipelineChoice::Fastest`] tries them in.
    pub const BY_SPEED: [Self; 4] = [Self::Cuda, Self::OpenCl, Self::OpenGl, Self::Cpu];

    fn code(self) -> u32 {
        match self {
            Self::Cpu => ffi::PIPELINE_CPU,
            Self::OpenGl => ffi::PIPELINE_OPENGL,
            Self::OpenCl => ffi::PIPELINE_OPENCL,
            Self::Cuda => ffi::PIPELINE_CUDA,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Cpu => "CPU",
            Self::OpenGl => "OpenGL",
            Self::OpenCl => "OpenCL",
            Self::Cuda => "CUDA",
        }
    }
}

impl fmt::Display for Pipeline {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// How to pick the packet pipeline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PipelineChoice {
    /// The fastest one available: CUDA, OpenCL, OpenGL, else the CPU.
    #[default]
    Fastest,
    /// Exactly this one, or [`Error::PipelineUnavailable`].
    Only(Pipeline),
}

/// Which streams to decode. Decoding only what is used saves the most expensive part: a
/// depth-only source skips the colour JPEG decode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Streams {
    /// 1920x1080 colour.
    pub color: bool,
    /// 512x424 depth in mm.
    pub depth: bool,
    /// 512x424 infrared amplitude.
    pub ir: bool,
}

impl Streams {
    pub const ALL: Self = Self {
        color: true,
        depth: true,
        ir: true,
    };
    pub const DEPTH: Self = Self {
        color: false,
        depth: true,
        ir: false,
    };

    pub(crate) fn bits(self) -> u32 {
        (if self.color { ffi::STREAM_COLOR } else { 0 })
            | (if self.depth { ffi::STREAM_DEPTH } else { 0 })
            | (if self.ir { ffi::STREAM_IR } else { 0 })
    }
}

/// How to open a device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpenOptions {
    pub pipeline: PipelineChoice,
    pub streams: Streams,
}

impl Default for OpenOptions {
    fn default() -> Self {
        Self {
            pipeline: PipelineChoice::Fastest,
            streams: Streams::ALL,
        }
    }
}

/// A Kinect v2 context. Cheap to clone; devices opened from it keep it alive.
#[derive(Clone)]
pub struct Freenect2 {
    context: Context,
}

impl Freenect2 {
    /// The system's Kinects through libfreenect2, or, in the playback build, the playback
    /// folder named by `CHOREO_KINECT2_PLAYBACK` ([`Error::LibraryMissing`] without one).
    pub fn new() -> Result<Self, Error> {
        Context::new()
            .map(|context| Self { context })
            .map_err(Error::from_failure)
    }

    /// Replays the playback folder `dir` (see [`crate::playback`]). Only the playback build
    /// can; with libfreenect2 this is an error.
    pub fn playback(dir: &Path) -> Result<Self, Error> {
        Context::playback(dir)
            .map(|context| Self { context })
            .map_err(Error::from_failure)
    }

    /// The backend linked: `"libfreenect2 0.2.0"` or `"playback"`.
    pub fn backend() -> &'static str {
        freenect2_sys::backend()
    }

    /// The packet pipelines this build can decode with, fastest first.
    pub fn pipelines(&self) -> Vec<Pipeline> {
        let mask = self.context.pipelines();
        Pipeline::BY_SPEED
            .into_iter()
            .filter(|p| mask & (1 << p.code()) != 0)
            .collect()
    }

    /// Scans the bus: the serials of the Kinects connected, possibly none.
    pub fn devices(&self) -> Result<Vec<String>, Error> {
        self.context.scan().map_err(Error::from_failure)
    }

    /// Opens and starts the Kinect `serial`. The serial must be in a scan: this scans first.
    pub fn open(&self, serial: &str, options: &OpenOptions) -> Result<Device, Error> {
        let serials = self.devices()?;
        if !serials.iter().any(|s| s == serial) {
            return Err(Error::NoDevice {
                detail: if serials.is_empty() {
                    format!("looked for {serial}")
                } else {
                    format!("looked for {serial}, found {}", serials.join(", "))
                },
            });
        }
        self.open_scanned(serial, options)
    }

    /// Opens every Kinect connected ([`Error::NoDevice`] when there is none).
    pub fn open_all(&self, options: &OpenOptions) -> Result<Vec<Device>, Error> {
        let serials = self.devices()?;
        if serials.is_empty() {
            return Err(Error::NoDevice {
                detail: String::new(),
            });
        }
        serials
            .iter()
            .map(|serial| self.open_scanned(serial, options))
            .collect()
    }

    fn open_scanned(&self, serial: &str, options: &OpenOptions) -> Result<Device, Error> {
        let available = self.pipelines();
        let pipeline = match options.pipeline {
            PipelineChoice::Fastest => available.first().copied().unwrap_or(Pipeline::Cpu),
            PipelineChoice::Only(p) => p,
        };
        let unavailable = || Error::PipelineUnavailable {
            requested: pipeline,
            available: available
                .iter()
                .map(|p| p.name())
                .collect::<Vec<_>>()
                .join(", "),
        };
        if !available.contains(&pipeline) {
            return Err(unavailable());
        }
        let handle = self
            .context
            .open(serial, pipeline.code(), options.streams.bits())
            .map_err(|failure| {
                if failure.status == ffi::PIPELINE_UNAVAILABLE {
                    unavailable()
                } else {
                    Error::from_failure(failure)
                }
            })?;
        Device::start(handle, serial, pipeline)
    }
}
