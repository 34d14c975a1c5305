//! Retarget map files: a [`RetargetMap`] the user can read, edit and pass to import
//! (`docs/retarget-maps.md`).
//!
//! ```toml
//! name = "my-rig"
//!
//! [joints]
//! SpineBase = "Hips"                  # confidence 1.0
//! SpineShoulder = "LeftArm+RightArm"
//! HandLeft = "LeftHand/end"
//! ```
//!
//! Every one of the 21 canonical joints ([`Joint::name`]) must be given once, as a source point
//! in the map syntax of [`SourcePoint::parse`]. Reading uses the `toml` crate; writing is a few
//! lines by hand, as only strings are written (toml's writer is not in the build).

use std::collections::BTreeMap;

use serde::Deserialize;

use super::joint::{JOINT_COUNT, Joint};
use super::retarget::{RetargetMap, SourcePoint};

/// The file as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    name: Option<String>,
    joints: BTreeMap<String, String>,
}

/// Why a map file cannot be used. Messages name the place: toml's line and column, or the field.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MapFileError {
    #[error("{0}")]
    Toml(String),
    #[error("joints.{0}: not a canonical joint (expected one of SpineBase … FootRight)")]
    UnknownJoint(String),
    #[error("joints.{0}: the source point is empty")]
    EmptyPoint(String),
    #[error("joints: missing {0}")]
    Missing(String),
}

/// Reads a map file's text; `fallback_name` names a map whose file gives no `name`.
pub fn parse_map_file(text: &str, fallback_name: &str) -> Result<RetargetMap, MapFileError> {
    let file: MapFile = toml::from_str(text).map_err(|e| MapFileError::Toml(e.to_string()))?;
    let mut points: [Option<SourcePoint>; JOINT_COUNT] = Default::default();
    for (joint_name, point) in &file.joints {
        let joint = Joint::from_name(joint_name)
            .ok_or_else(|| MapFileError::UnknownJoint(joint_name.clone()))?;
        if point.trim().is_empty() {
            return Err(MapFileError::EmptyPoint(joint_name.clone()));
        }
        points[joint.index()] = Some(SourcePoint::parse(point));
    }
    let missing: Vec<&str> = Joint::ALL
        .into_iter()
        .filter(|j| points[j.index()].is_none())
        .map(Joint::name)
        .collect();
    if !missing.is_empty() {
        return Err(MapFileError::Missing(missing.join(", ")));
    }
    Ok(RetargetMap {
        name: file.name.unwrap_or_else(|| fallback_name.to_owned()),
        points: points.map(|p| p.unwrap_or_else(|| SourcePoint::Joint(String::new()))),
    })
}

/// A TOML basic string: quoted, with `"`, `\` and control characters escaped.
fn quoted(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 2);
    out.push('"');
    for c in text.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", u32::from(c))),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Writes a map file: a header comment, the name, and one line per canonical joint with its
/// confidence as a comment when given.
pub fn write_map_file(
    map: &RetargetMap,
    header: &str,
    confidence_ratio: Option<&[f32; JOINT_COUNT]>,
) -> String {
    let mut out = String::new();
    for line in header.lines() {
        out.push_str(&format!("# {line}\n"));
    }
    out.push_str(&format!("name = {}\n\n[joints]\n", quoted(&map.name)));
    for joint in Joint::ALL {
        let entry = format!(
            "{} = {}",
            joint.name(),
            quoted(&map.point(joint).to_string())
        );
        match confidence_ratio {
            Some(confidence) => out.push_str(&format!(
                "{entry:<44} # confidence {:.1}\n",
                confidence[joint.index()]
            )),
            None => out.push_str(&format!("{entry}\n")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_round_trip_through_their_file() {
        for map in RetargetMap::presets() {
            let mut odd = map.clone();
            odd.points[0] = SourcePoint::Joint("Hips \"main\" \\ 1".to_owned());
            let text = write_map_file(&odd, "made by a test", Some(&[0.5; JOINT_COUNT]));
            assert_eq!(parse_map_file(&text, "x").unwrap(), odd, "{text}");
        }
    }

    #[test]
    fn bad_files_name_the_place() {
        let good = write_map_file(&RetargetMap::kinect(), "", None);
        let err = parse_map_file(&good.replace("HandLeft =", "Paw ="), "x").unwrap_err();
        assert_eq!(err, MapFileError::UnknownJoint("Paw".to_owned()));
        let missing: String = good
            .lines()
            .filter(|l| !l.starts_with("Head ") && !l.starts_with("FootRight "))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(
            parse_map_file(&missing, "x").unwrap_err(),
            MapFileError::Missing("Head, FootRight".to_owned())
        );
        let broken = parse_map_file(&good.replace("Head = \"Head\"", "Head = Head"), "x");
        let Err(MapFileError::Toml(message)) = broken else {
            panic!("{broken:?}")
        };
        assert!(message.contains("line 8"), "{message}");
        assert_eq!(
            parse_map_file(&good.replace("\"Neck\"", "\" \""), "x").unwrap_err(),
            MapFileError::EmptyPoint("Neck".to_owned())
        );
    }
}
