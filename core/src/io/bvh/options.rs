//! What to tell import about a BVH file that its header does not say: units, up axis, frame rate,
//! leading frames to drop, target height, retarget map; and named presets of those.

use crate::motion::ARCHIVE_FPS;
use crate::skeleton::retarget::RetargetMap;

/// The standing height that unit detection aims for, in metres (and salsa is rescaled to).
pub const TYPICAL_HEIGHT_M: f32 = 1.7;

/// Length units of a BVH file's offsets and position channels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Units {
    /// Pick metres, centimetres, millimetres or inches, whichever gives the body a standing
    /// height closest to 1.7 m.
    Auto,
    Metres,
    Centimetres,
    Millimetres,
    Inches,
    /// Metres per file unit.
    Factor(f32),
}

impl Units {
    /// Metres per file unit; `None` for [`Units::Auto`].
    pub fn metres_per_unit(self) -> Option<f32> {
        match self {
            Self::Auto => None,
            Self::Metres => Some(1.0),
            Self::Centimetres => Some(0.01),
            Self::Millimetres => Some(0.001),
            Self::Inches => Some(0.0254),
            Self::Factor(factor) => Some(factor),
        }
    }

    /// A name for reports.
    pub fn label(self) -> String {
        match self {
            Self::Auto => "auto".to_owned(),
            Self::Metres => "metres".to_owned(),
            Self::Centimetres => "centimetres".to_owned(),
            Self::Millimetres => "millimetres".to_owned(),
            Self::Inches => "inches".to_owned(),
            Self::Factor(factor) => format!("{factor} m per unit"),
        }
    }
}

/// Which source axis points up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpAxis {
    /// Y if the rest pose's head is above its feet along Y, else Z if along Z.
    Auto,
    Y,
    Z,
}

/// How to turn a BVH file into a canonical clip. `Default` suits a well-formed file: units and
/// up axis detected, header frame rate trusted, resampled to the archive's 30 fps.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportOptions {
    /// The true frame rate when the header's `Frame Time` is wrong.
    pub fps_override: Option<f32>,
    pub units: Units,
    pub up_axis: UpAxis,
    /// Rescale the body (and its root path) to this standing height
    /// ([`Skeleton::standing_height_m`]), in metres.
    pub target_height_m: Option<f32>,
    /// Frames to drop from the start (a prepended T-pose).
    pub skip_leading_frames: u32,
    /// Resample to this rate; `None` keeps the source rate.
    pub resample_to_fps: Option<f32>,
    /// The retarget map; `None` picks the first of [`RetargetMap::presets`] that fits, else the
    /// automatic map ([`super::auto_map`]).
    pub retarget: Option<RetargetMap>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            fps_override: None,
            units: Units::Auto,
            up_axis: UpAxis::Auto,
            target_height_m: None,
            skip_leading_frames: 0,
            resample_to_fps: Some(ARCHIVE_FPS),
            retarget: None,
        }
    }
}

/// Metres per CMU ASF length unit (the ASF files' `length 0.45` in inches).
pub const CMU_ASF_METRES_PER_UNIT: f32 = 0.0254 / 0.45;

/// A named set of import options, for files whose header alone says too little. The names are
/// what `choreo db import --preset` takes; `docs/import-presets.md` says when to use which.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ImportPreset {
    /// A well-formed file: units and up axis detected, header frame rate trusted
    /// ([`ImportOptions::default`]).
    #[default]
    Standard,
    /// cgspeed's BVH conversion of CMU's ASF files: frame 0 is a prepended T-pose and lengths
    /// are in ASF units ([`CMU_ASF_METRES_PER_UNIT`]).
    CmuAsfUnits,
    /// CMU captures at 60 fps whose header says 120, in metres, with bodies about 0.7× adult
    /// size: rescaled to the typical standing height ([`TYPICAL_HEIGHT_M`]).
    Cmu60Fps,
}

impl ImportPreset {
    /// Every preset, in the order help texts list them.
    pub const ALL: [Self; 3] = [Self::Standard, Self::CmuAsfUnits, Self::Cmu60Fps];

    /// The preset's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Standard => "standard",
            Self::CmuAsfUnits => "cmu-asf-units",
            Self::Cmu60Fps => "cmu-60fps",
        }
    }

    /// The import options this preset stands for.
    pub fn options(self) -> ImportOptions {
        match self {
            Self::Standard => ImportOptions::default(),
            Self::CmuAsfUnits => ImportOptions {
                skip_leading_frames: 1,
                units: Units::Factor(CMU_ASF_METRES_PER_UNIT),
                ..ImportOptions::default()
            },
            Self::Cmu60Fps => ImportOptions {
                fps_override: Some(60.0),
                units: Units::Metres,
                target_height_m: Some(TYPICAL_HEIGHT_M),
                ..ImportOptions::default()
            },
        }
    }
}

impl std::fmt::Display for ImportPreset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A preset name that [`ImportPreset::from_str`](std::str::FromStr::from_str) does not know.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown import preset {0:?}; expected standard, cmu-asf-units or cmu-60fps")]
pub struct UnknownPreset(pub String);

impl std::str::FromStr for ImportPreset {
    type Err = UnknownPreset;

    fn from_str(name: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|preset| preset.name() == name)
            .ok_or_else(|| UnknownPreset(name.to_owned()))
    }
}
