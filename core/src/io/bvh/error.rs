//! BVH errors: parse errors carry the 1-based line, import errors add the file path.

use std::path::PathBuf;

/// A problem in BVH text, at a 1-based line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("line {line}: {kind}")]
pub struct BvhError {
    /// 1-based line number of the offending token (the last line for a truncated file).
    pub line: u32,
    pub kind: BvhErrorKind,
}

/// What is wrong in a BVH file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BvhErrorKind {
    #[error("unexpected end of file while reading {expected}")]
    UnexpectedEof { expected: &'static str },
    #[error("expected {expected}, found {found:?}")]
    UnexpectedToken {
        expected: &'static str,
        found: String,
    },
    #[error("{what} must be a finite number, found {found:?}")]
    BadNumber { what: &'static str, found: String },
    #[error("unknown channel {0:?}")]
    UnknownChannel(String),
    #[error("joint {joint:?} declares {declared} channels but lists {listed}")]
    ChannelCount {
        joint: String,
        declared: usize,
        listed: usize,
    },
    #[error("joint {0:?} has no name")]
    MissingName(&'static str),
    #[error("joint {0:?} has a second End Site")]
    DuplicateEndSite(String),
    #[error("the hierarchy has no ROOT joint")]
    NoRoot,
    #[error("missing MOTION section")]
    MissingMotion,
    #[error("frame count must be at least 1, found {0}")]
    NoFrames(u64),
    #[error("frame time must be positive and finite, found {0:?}")]
    BadFrameTime(String),
    #[error("expected {expected} values, found {found}")]
    ValueCount { expected: usize, found: usize },
    #[error("expected {expected} frames, found {found}")]
    FrameCount { expected: usize, found: usize },
    #[error("the file is too large: {frames} frames × {channels} channels")]
    TooLarge { frames: u64, channels: usize },
}

/// Why a parsed BVH file cannot become a canonical clip.
#[derive(Debug, PartialEq, thiserror::Error)]
pub enum ConvertError {
    #[error(
        "no retarget map fits the skeleton (closest preset: {preset}, missing source joints \
         {missing:?}) and it cannot be mapped automatically: {reason}; write a map file \
         (docs/retarget-maps.md)"
    )]
    NoRetargetMap {
        preset: String,
        missing: Vec<String>,
        reason: super::automap::AutoMapError,
    },
    #[error("retarget map {map}: source joint {name:?} not found")]
    MissingSourceJoint { map: String, name: String },
    #[error("retarget map {map}: source joint {name:?} has no End Site")]
    MissingEndSite { map: String, name: String },
    #[error("retarget map {map}: {child} lies above its parent {parent} in the source hierarchy")]
    ChildAboveParent {
        map: String,
        child: crate::skeleton::Joint,
        parent: crate::skeleton::Joint,
    },
    #[error("skipping {skip} leading frames leaves none of {frames}")]
    SkipTooMany { skip: u32, frames: usize },
    #[error("frame rate must be positive and finite, got {0}")]
    BadFrameRate(f32),
    #[error("unit factor must be positive and finite, got {0}")]
    BadUnitFactor(f32),
    #[error("target height must be positive and finite, got {0} m")]
    BadTargetHeight(f32),
    #[error("the skeleton has no measurable size")]
    DegenerateSkeleton,
    #[error("inverse kinematics: {0}")]
    Ik(#[from] crate::motion::ik::IkError),
    #[error("resampling: {0}")]
    Clip(#[from] crate::motion::ClipError),
}

impl ConvertError {
    /// Whether the retarget map is what failed (none fits, or the one used names points the file
    /// lacks or puts a child above its parent): another map could import the file.
    pub fn is_map_misfit(&self) -> bool {
        matches!(
            self,
            Self::NoRetargetMap { .. }
                | Self::MissingSourceJoint { .. }
                | Self::MissingEndSite { .. }
                | Self::ChildAboveParent { .. }
        )
    }
}

/// A BVH import failure, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum BvhImportError {
    #[error("reading {path:?}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path:?} is not UTF-8 text (byte {byte_offset})")]
    NotText { path: PathBuf, byte_offset: usize },
    // The inner errors are part of the message rather than a `source`, so a chain printer shows
    // "file.bvh, line 214: expected 69 values, found 68" once.
    #[error("{path:?}, {error}")]
    Parse { path: PathBuf, error: BvhError },
    #[error("{path:?}: {error}")]
    Convert { path: PathBuf, error: ConvertError },
}

impl BvhImportError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Io { path, .. }
            | Self::NotText { path, .. }
            | Self::Parse { path, .. }
            | Self::Convert { path, .. } => path,
        }
    }

    /// The 1-based line for parse errors.
    pub fn line(&self) -> Option<u32> {
        match self {
            Self::Parse { error, .. } => Some(error.line),
            _ => None,
        }
    }
}
