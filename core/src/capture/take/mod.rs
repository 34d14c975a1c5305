//! Takes: a recording of every sensor of a rig, as a folder (`docs/take-format.md`).
//!
//! ```text
//! TAKE/take.toml                 format, version, where it came from, the streams
//! TAKE/rig.toml                  the rig as the recording knew it
//! TAKE/streams/<sensor>.<channel>.frames   one append-only stream per camera
//! TAKE/truth.json                simulated takes only: the ground truth, for the harness
//! ```
//!
//! The small files are written atomically before the first frame; the streams only grow, one
//! whole checksummed record at a time ([`stream`]), so a recorder killed at any instant leaves a
//! take that opens and replays up to the last complete frame of each stream. Depth is RVL and
//! colour QOI ([`codec`]), both lossless. [`TakeReplay`] plays a take back through
//! [`crate::sensors::FrameSource`]; it never opens the truth file, which [`read_truth`] reads for
//! an accuracy harness.

mod check;
pub mod codec;
mod record;
mod replay;
pub mod stream;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use check::{CheckDepth, StreamCheck, StreamRepair, TakeCheck, check_take, repair_take};
pub use record::{RecordStats, TakeRecorder, encode, record_simulated_take};
pub use replay::TakeReplay;

use crate::capture::rig::RigError;
use crate::capture::studio::Truth;
use crate::sensors::{Channel, StreamInfo};

/// The `format` field of `take.toml`.
pub const TAKE_FORMAT: &str = "choreo-take";
/// The take folder version this build writes and the newest it reads.
pub const TAKE_VERSION: u32 = 1;
/// File names inside a take folder.
pub const META_FILE: &str = "take.toml";
pub const RIG_FILE: &str = "rig.toml";
pub const TRUTH_FILE: &str = "truth.json";
pub const STREAMS_DIR: &str = "streams";

/// Why a take could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum TakeError {
    #[error("{path}: {source}", path = path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}", path = path.display())]
    Meta { path: PathBuf, message: String },
    #[error(
        "{path}: take version {found} is newer than this Choreo reads (version {supported}); update Choreo",
        path = path.display()
    )]
    NewerVersion {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error(transparent)]
    Rig(#[from] RigError),
    #[error("{path}: {place}byte {offset}: {message}", path = path.display(), place = frame.map(|f| format!("frame {f} at ")).unwrap_or_default())]
    Stream {
        path: PathBuf,
        frame: Option<u64>,
        offset: u64,
        message: String,
    },
    #[error("{path}: frame {frame} at byte {offset}: {source}", path = path.display())]
    Decode {
        path: PathBuf,
        frame: u64,
        offset: u64,
        source: codec::CodecError,
    },
    #[error("{path}: encoding frame {frame}: {source}", path = path.display())]
    Encode {
        path: PathBuf,
        frame: u64,
        source: codec::CodecError,
    },
    #[error("{path} already exists; pick a new take folder", path = path.display())]
    Exists { path: PathBuf },
}

/// Where a take came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TakeSource {
    /// "simulated" (the studio) or "live".
    pub kind: String,
    /// The performed clip, for simulated takes.
    #[serde(default)]
    pub clip: String,
    #[serde(default)]
    pub clip_start_s: f64,
    /// The whole take, registration pose included.
    #[serde(default)]
    pub duration_s: f64,
    /// Seconds of the registration T-pose at the start (simulated takes).
    #[serde(default)]
    pub registration_s: f64,
    /// The studio's realism switches (`Realism::label`), costume and seed.
    #[serde(default)]
    pub realism: String,
    #[serde(default)]
    pub costume: String,
    #[serde(default)]
    pub seed: u64,
}

impl TakeSource {
    /// Take time at which the performance starts, after the registration pose (0 without one).
    pub fn lead_in_s(&self) -> f64 {
        crate::capture::studio::lead_in_s(self.registration_s)
    }
}

/// One stream as `take.toml` lists it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamEntry {
    pub sensor: String,
    pub channel: String,
    /// Relative to the take folder.
    pub file: String,
    pub codec: String,
    pub width_px: u32,
    pub height_px: u32,
    pub rate_hz: f32,
}

impl StreamEntry {
    fn from_info(info: &StreamInfo) -> Self {
        let channel = info.channel.name();
        Self {
            sensor: info.sensor.clone(),
            channel: channel.to_owned(),
            file: format!("{STREAMS_DIR}/{}.{channel}.frames", info.sensor),
            codec: stream::Codec::for_channel(info.channel).name().to_owned(),
            width_px: info.width_px,
            height_px: info.height_px,
            rate_hz: info.rate_hz,
        }
    }
}

/// `take.toml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TakeMeta {
    pub format: String,
    pub version: u32,
    pub created_unix_s: i64,
    pub source: TakeSource,
    pub streams: Vec<StreamEntry>,
}

impl TakeMeta {
    /// Reads and checks `take.toml` of the take in `dir`.
    pub fn load(dir: &Path) -> Result<Self, TakeError> {
        let path = dir.join(META_FILE);
        let text = std::fs::read_to_string(&path).map_err(|source| TakeError::Io {
            path: path.clone(),
            source,
        })?;
        let meta_error = |message: String| TakeError::Meta {
            path: path.clone(),
            message,
        };
        #[derive(Deserialize)]
        struct Header {
            format: String,
            version: u32,
        }
        let header: Header = toml::from_str(&text).map_err(|e| meta_error(e.to_string()))?;
        if header.format != TAKE_FORMAT {
            return Err(meta_error(format!(
                "format: expected {TAKE_FORMAT:?}, found {:?}",
                header.format
            )));
        }
        if header.version > TAKE_VERSION {
            return Err(TakeError::NewerVersion {
                path,
                found: header.version,
                supported: TAKE_VERSION,
            });
        }
        let meta: Self = toml::from_str(&text).map_err(|e| meta_error(e.to_string()))?;
        for (i, entry) in meta.streams.iter().enumerate() {
            if Channel::from_name(&entry.channel).is_none() {
                return Err(meta_error(format!(
                    "streams[{i}].channel: {:?} is neither \"depth\" nor \"colour\"",
                    entry.channel
                )));
            }
            let file = Path::new(&entry.file);
            if file.is_absolute()
                || file
                    .components()
                    .any(|c| matches!(c, std::path::Component::ParentDir))
            {
                return Err(meta_error(format!(
                    "streams[{i}].file: {:?} must stay inside the take folder",
                    entry.file
                )));
            }
        }
        Ok(meta)
    }

    /// The streams as a frame source describes them.
    pub fn stream_infos(&self) -> Vec<StreamInfo> {
        self.streams
            .iter()
            .map(|e| StreamInfo {
                sensor: e.sensor.clone(),
                channel: Channel::from_name(&e.channel).unwrap_or(Channel::Depth),
                width_px: e.width_px,
                height_px: e.height_px,
                rate_hz: e.rate_hz,
            })
            .collect()
    }
}

/// Reads a simulated take's ground truth. For accuracy harnesses only: nothing a tracker uses may
/// call this.
pub fn read_truth(dir: &Path) -> Result<Truth, TakeError> {
    let path = dir.join(TRUTH_FILE);
    let bytes = std::fs::read(&path).map_err(|source| TakeError::Io {
        path: path.clone(),
        source,
    })?;
    serde_json::from_slice(&bytes).map_err(|e| TakeError::Meta {
        path,
        message: e.to_string(),
    })
}
