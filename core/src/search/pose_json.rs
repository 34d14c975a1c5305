//! Pose files: one posture as 21 joint positions in metres, the search's query format.
//!
//! ```json
//! {
//!   "format": "choreo-pose",
//!   "version": 1,
//!   "source": "clip 05_06 frame 120",
//!   "height_m": 1.62,
//!   "joints": {
//!     "SpineBase": [0.012, 0.935, -0.021],
//!     "SpineMid": [0.015, 1.152, -0.030],
//!     "...": "all 21 Kinect v2 joint names, each [x, y, z]"
//!   }
//! }
//! ```
//!
//! - `format` (required): the string `"choreo-pose"`. `version` (required): 1.
//! - `joints` (required): an object with exactly the 21 joints of the canonical skeleton under
//!   their Kinect v2 names (`SpineBase`, `SpineMid`, `SpineShoulder`, `Neck`, `Head`,
//!   `ShoulderLeft`, `ElbowLeft`, `WristLeft`, `HandLeft`, `ShoulderRight`, `ElbowRight`,
//!   `WristRight`, `HandRight`, `HipLeft`, `KneeLeft`, `AnkleLeft`, `FootLeft`, `HipRight`,
//!   `KneeRight`, `AnkleRight`, `FootRight`), each `[x, y, z]` in metres, finite, in any
//!   right-handed frame with +Y up (a Kinect v2 camera-space skeleton as is, or Choreo's world).
//!   Facing and position on the floor do not matter to an aligned search.
//! - `height_m` (optional): the person's standing height; without it the height is estimated
//!   from the bone lengths of the pose itself.
//! - `source`, `note` (optional strings): where the pose came from; ignored by the search.
//! - Unknown top-level keys are rejected, so a misspelt optional field is not silently ignored.
//!
//! Errors name the field (`joints.HandLeft[2]`) or, for malformed JSON, the line and column.

use std::path::Path;

use glam::Vec3;

use crate::motion::Clip;
use crate::motion::features::PostureFeatures;
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions};

/// The value of the `format` field.
pub const POSE_FORMAT: &str = "choreo-pose";
/// The format version this build reads and writes.
pub const POSE_VERSION: u64 = 1;

/// One posture read from or written to a pose file.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseFile {
    /// Joint positions in metres, indexed by [`Joint::index`].
    pub joints_m: JointPositions,
    /// Standing height in metres, if known.
    pub height_m: Option<f32>,
    pub source: Option<String>,
    pub note: Option<String>,
}

/// Why a pose file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PoseJsonError {
    #[error("{path:?}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("line {line}, column {column}: {message}")]
    Syntax {
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{field}: {message}")]
    Field { field: String, message: String },
}

fn field_error(field: impl Into<String>, message: impl Into<String>) -> PoseJsonError {
    PoseJsonError::Field {
        field: field.into(),
        message: message.into(),
    }
}

impl PoseFile {
    /// Reads a pose file.
    pub fn read(path: &Path) -> Result<Self, PoseJsonError> {
        let text = std::fs::read_to_string(path).map_err(|source| PoseJsonError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text)
    }

    /// Parses pose JSON.
    pub fn parse(text: &str) -> Result<Self, PoseJsonError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| PoseJsonError::Syntax {
                line: e.line(),
                column: e.column(),
                message: e.to_string(),
            })?;
        let serde_json::Value::Object(top) = value else {
            return Err(field_error("(top level)", "expected an object"));
        };
        for key in top.keys() {
            if !["format", "version", "joints", "height_m", "source", "note"]
                .contains(&key.as_str())
            {
                return Err(field_error(key.as_str(), "unknown field"));
            }
        }
        match top.get("format") {
            Some(serde_json::Value::String(s)) if s == POSE_FORMAT => {}
            Some(other) => {
                return Err(field_error(
                    "format",
                    format!("expected \"{POSE_FORMAT}\", found {other}"),
                ));
            }
            None => return Err(field_error("format", "missing")),
        }
        match top.get("version").map(serde_json::Value::as_u64) {
            Some(Some(POSE_VERSION)) => {}
            Some(Some(v)) if v > POSE_VERSION => {
                return Err(field_error(
                    "version",
                    format!("version {v} is newer than this build reads ({POSE_VERSION})"),
                ));
            }
            Some(_) => return Err(field_error("version", "expected 1")),
            None => return Err(field_error("version", "missing")),
        }
        let Some(joints) = top.get("joints") else {
            return Err(field_error("joints", "missing"));
        };
        let serde_json::Value::Object(joints) = joints else {
            return Err(field_error(
                "joints",
                "expected an object of joint positions",
            ));
        };
        for key in joints.keys() {
            if Joint::from_name(key).is_none() {
                return Err(field_error(
                    format!("joints.{key}"),
                    "not one of the 21 Kinect v2 joint names",
                ));
            }
        }
        let mut joints_m = [Vec3::ZERO; JOINT_COUNT];
        for joint in Joint::ALL {
            let field = format!("joints.{}", joint.name());
            let Some(position) = joints.get(joint.name()) else {
                return Err(field_error(field, "missing"));
            };
            let serde_json::Value::Array(xyz) = position else {
                return Err(field_error(field, "expected [x, y, z] in metres"));
            };
            if xyz.len() != 3 {
                return Err(field_error(
                    field,
                    format!("expected 3 coordinates, found {}", xyz.len()),
                ));
            }
            let mut p = [0.0f32; 3];
            for (axis, (out, v)) in p.iter_mut().zip(xyz).enumerate() {
                let x = v.as_f64().filter(|x| x.is_finite() && x.abs() < 1e6);
                let Some(x) = x else {
                    return Err(field_error(
                        format!("{field}[{axis}]"),
                        format!("expected a finite number of metres, found {v}"),
                    ));
                };
                *out = x as f32;
            }
            joints_m[joint.index()] = Vec3::from_array(p);
        }
        let height_m = match top.get("height_m") {
            None | Some(serde_json::Value::Null) => None,
            Some(v) => match v.as_f64() {
                Some(h) if h.is_finite() && h > 0.0 => Some(h as f32),
                _ => {
                    return Err(field_error(
                        "height_m",
                        format!("expected a positive number, found {v}"),
                    ));
                }
            },
        };
        let text_field = |key: &str| -> Result<Option<String>, PoseJsonError> {
            match top.get(key) {
                None | Some(serde_json::Value::Null) => Ok(None),
                Some(serde_json::Value::String(s)) => Ok(Some(s.clone())),
                Some(other) => Err(field_error(
                    key,
                    format!("expected a string, found {other}"),
                )),
            }
        };
        Ok(Self {
            joints_m,
            height_m,
            source: text_field("source")?,
            note: text_field("note")?,
        })
    }

    /// The pose of one frame of a clip (world positions, the clip's standing height).
    pub fn from_clip_frame(clip: &Clip, frame: usize) -> Self {
        Self {
            joints_m: clip.joint_positions(frame),
            height_m: Some(clip.skeleton.standing_height_m()),
            source: Some(format!("clip {} frame {frame}", clip.meta.name)),
            note: None,
        }
    }

    /// The search features of the pose.
    pub fn features(&self) -> PostureFeatures {
        match self.height_m {
            Some(h) => PostureFeatures::from_positions(&self.joints_m, h),
            None => PostureFeatures::from_positions_measured(&self.joints_m),
        }
    }

    /// Pose JSON, joints in skeleton order, positions to 0.1 mm.
    pub fn to_json_string(&self) -> String {
        let quote = |s: &str| serde_json::Value::String(s.to_owned()).to_string();
        let mut out = String::from("{\n");
        out += &format!("  \"format\": \"{POSE_FORMAT}\",\n  \"version\": {POSE_VERSION},\n");
        if let Some(source) = &self.source {
            out += &format!("  \"source\": {},\n", quote(source));
        }
        if let Some(note) = &self.note {
            out += &format!("  \"note\": {},\n", quote(note));
        }
        if let Some(h) = self.height_m {
            out += &format!("  \"height_m\": {h:.4},\n");
        }
        out += "  \"joints\": {\n";
        for joint in Joint::ALL {
            let p = self.joints_m[joint.index()];
            let comma = if joint.index() + 1 < JOINT_COUNT {
                ","
            } else {
                ""
            };
            out += &format!(
                "    \"{}\": [{:.4}, {:.4}, {:.4}]{comma}\n",
                joint.name(),
                p.x,
                p.y,
                p.z
            );
        }
        out += "  }\n}\n";
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::Skeleton;

    fn rest_pose() -> PoseFile {
        let skeleton = Skeleton::default();
        PoseFile {
            joints_m: skeleton.rest_positions_m(),
            height_m: Some(skeleton.standing_height_m()),
            source: Some("rest \"T\" pose".to_owned()),
            note: None,
        }
    }

    #[test]
    fn round_trips_to_a_tenth_of_a_millimetre() {
        let pose = rest_pose();
        let back = PoseFile::parse(&pose.to_json_string()).unwrap();
        assert_eq!(back.source, pose.source);
        for (a, b) in pose.joints_m.iter().zip(back.joints_m) {
            assert!((*a - b).length() < 1e-4);
        }
        assert!((back.height_m.unwrap() - pose.height_m.unwrap()).abs() < 1e-4);
    }

    #[test]
    fn errors_name_the_field() {
        let good = rest_pose().to_json_string();
        let cases = [
            (
                good.replace("\"HandLeft\"", "\"HandLeftt\""),
                "joints.HandLeftt",
            ),
            (
                good.replace("\"HandLeft\": [", "\"HandLeft\": [\"x\", "),
                "joints.HandLeft",
            ),
            (good.replace("\"version\": 1", "\"version\": 2"), "version"),
            (good.replace("\"height_m\"", "\"height\""), "height"),
            (good.replace("choreo-pose", "pose"), "format"),
        ];
        for (text, field) in cases {
            match PoseFile::parse(&text) {
                Err(PoseJsonError::Field { field: got, .. }) => {
                    assert_eq!(got, field, "for {text}");
                }
                other => panic!("expected a field error naming {field}, got {other:?}"),
            }
        }
        let truncated = &good[..good.len() / 2];
        assert!(matches!(
            PoseFile::parse(truncated),
            Err(PoseJsonError::Syntax { .. })
        ));
        let three_coords = good.replace("\"Head\": [", "\"Head\": [1.0, ");
        let err = PoseFile::parse(&three_coords).unwrap_err().to_string();
        assert_eq!(err, "joints.Head: expected 3 coordinates, found 4");
    }
}
