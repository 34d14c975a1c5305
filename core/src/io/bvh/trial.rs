//! Trying a retarget map on a file before it is imported: what the app's mapping dialog shows.
//!
//! [`propose_points`] is where the user starts (the automatic map with its confidence or, where
//! that fails, the joints whose names say which canonical joint they are); [`point_choices`]
//! lists the points a map may name on the file; [`try_map`] converts a few frames spread over
//! the file with a map, by the same conversion import runs, so the mapped pose can be shown and
//! scored by its retarget residual while the user chooses; [`complete_map`] makes the map once
//! every canonical joint has a point.

use super::automap::{AutoMapError, auto_map};
use super::convert::convert;
use super::error::ConvertError;
use super::options::ImportOptions;
use super::parse::BvhFile;
use crate::motion::ik::IkResidual;
use crate::motion::{Clip, ClipMeta};
use crate::skeleton::names::canonical_joint_for_name;
use crate::skeleton::retarget::{RetargetMap, SourcePoint};
use crate::skeleton::{JOINT_COUNT, Joint};

/// Frames a trial converts, spread evenly over the kept frames.
pub const TRIAL_FRAMES: usize = 12;

/// A starting point for choosing a file's map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapProposal {
    /// The proposed point of each canonical joint, indexed by [`Joint::index`]; `None` where
    /// nothing is known.
    pub points: [Option<SourcePoint>; JOINT_COUNT],
    /// How sure the proposal is of each point, in [0, 1] (0 where the automatic map failed).
    pub confidence_ratio: [f32; JOINT_COUNT],
    /// Why the automatic map failed, when it did.
    pub failure: Option<AutoMapError>,
}

/// The automatic map of `file` measured in `frame` (the first frame import keeps) or, where it
/// fails, the joints whose names say which canonical joint they are
/// ([`canonical_joint_for_name`]; the first such joint in file order wins).
pub fn propose_points(file: &BvhFile, frame: usize) -> MapProposal {
    match auto_map(file, frame) {
        Ok(auto) => MapProposal {
            points: auto.map.points.map(Some),
            confidence_ratio: auto.confidence_ratio,
            failure: None,
        },
        Err(failure) => {
            let mut points: [Option<SourcePoint>; JOINT_COUNT] = Default::default();
            for joint in &file.joints {
                if let Some(canonical) = canonical_joint_for_name(&joint.name) {
                    points[canonical.index()]
                        .get_or_insert_with(|| SourcePoint::Joint(joint.name.clone()));
                }
            }
            MapProposal {
                points,
                confidence_ratio: [0.0; JOINT_COUNT],
                failure: Some(failure),
            }
        }
    }
}

/// Every single point a map may name on `file`, in file order: each joint, followed by its End
/// Site (`Joint/end`) where it has one. Midpoints (`A+B`) are made of two of these.
pub fn point_choices(file: &BvhFile) -> Vec<SourcePoint> {
    file.joints
        .iter()
        .flat_map(|joint| {
            let end = joint
                .end_site
                .map(|_| SourcePoint::EndSite(joint.name.clone()));
            std::iter::once(SourcePoint::Joint(joint.name.clone())).chain(end)
        })
        .collect()
}

/// The map named `name` with these points; the canonical joints still without one when any are.
pub fn complete_map(
    name: &str,
    points: &[Option<SourcePoint>; JOINT_COUNT],
) -> Result<RetargetMap, Vec<Joint>> {
    let missing: Vec<Joint> = Joint::ALL
        .into_iter()
        .filter(|j| points[j.index()].is_none())
        .collect();
    if !missing.is_empty() {
        return Err(missing);
    }
    Ok(RetargetMap {
        name: name.to_owned(),
        points: points
            .clone()
            .map(|p| p.unwrap_or_else(|| SourcePoint::Joint(String::new()))),
    })
}

/// A map tried on a few frames of a file.
#[derive(Clone, Debug, PartialEq)]
pub struct MapTrial {
    /// The canonical clip of the tried frames; frame 0 is the file's first kept frame.
    pub clip: Clip,
    /// How far the canonical joints are from the mapped source points over the tried frames.
    pub residual: IkResidual,
    /// The dancer's standing height, in metres.
    pub standing_height_m: f32,
    /// What import would warn about (an implausible height and its likely cause).
    pub warnings: Vec<String>,
}

/// Converts up to [`TRIAL_FRAMES`] frames of `file`, spread evenly over those import keeps, with
/// `map` and otherwise `options` (units, up axis and height as import would use them).
pub fn try_map(
    file: &BvhFile,
    map: &RetargetMap,
    options: &ImportOptions,
) -> Result<MapTrial, ConvertError> {
    let skip = options.skip_leading_frames as usize;
    let kept = file.frame_count.saturating_sub(skip);
    if kept == 0 {
        return Err(ConvertError::SkipTooMany {
            skip: options.skip_leading_frames,
            frames: file.frame_count,
        });
    }
    let count = kept.min(TRIAL_FRAMES);
    let frames = (0..count).map(|i| skip + i * (kept - 1) / (count - 1).max(1));
    let motion: Vec<f32> = frames
        .flat_map(|frame| file.frame(frame).unwrap_or(&[]).iter().copied())
        .collect();
    let sampled = BvhFile {
        joints: file.joints.clone(),
        frame_count: count,
        frame_time_s: file.frame_time_s * kept as f64 / count as f64,
        motion,
    };
    let options = ImportOptions {
        retarget: Some(map.clone()),
        skip_leading_frames: 0,
        resample_to_fps: None,
        ..options.clone()
    };
    let (clip, report) = convert(&sampled, ClipMeta::default(), &options)?;
    Ok(MapTrial {
        clip,
        residual: report.retarget_residual,
        standing_height_m: report.standing_height_after_m,
        warnings: report.warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::bvh::{import_str, parse};

    fn fixture(name: &str) -> String {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/conventions")
            .join(format!("{name}.bvh"));
        std::fs::read_to_string(path).unwrap()
    }

    #[test]
    fn a_tried_map_poses_the_first_frame_as_import_does() {
        let text = fixture("anonymous");
        let file = parse(&text).unwrap();
        let proposal = propose_points(&file, 0);
        assert_eq!(proposal.failure, None);
        let map = complete_map("mine", &proposal.points).unwrap();
        let trial = try_map(&file, &map, &ImportOptions::default()).unwrap();
        assert_eq!(trial.clip.frame_count(), TRIAL_FRAMES);
        let options = ImportOptions {
            retarget: Some(map),
            ..ImportOptions::default()
        };
        let (clip, report) = import_str(&text, "x", "memory", &options).unwrap();
        let (tried, imported) = (trial.clip.joint_positions(0), clip.joint_positions(0));
        for joint in Joint::ALL {
            // IK solves the sampled frames alone, so the poses agree to within its residual.
            let gap_m = tried[joint.index()].distance(imported[joint.index()]);
            assert!(gap_m < 0.02, "{joint}: {gap_m} m");
        }
        assert!(
            (trial.standing_height_m - report.standing_height_after_m).abs() < 0.02,
            "{} vs {}",
            trial.standing_height_m,
            report.standing_height_after_m
        );
        assert!(trial.residual.mean_m < 0.01, "{:?}", trial.residual);
    }

    #[test]
    fn choices_list_joints_and_end_sites_and_a_map_needs_every_joint() {
        let file = parse(&fixture("mixamo")).unwrap();
        let choices = point_choices(&file);
        assert_eq!(
            choices
                .iter()
                .filter(|p| matches!(p, SourcePoint::Joint(_)))
                .count(),
            file.joints.len()
        );
        let head = file
            .joints
            .iter()
            .position(|j| j.end_site.is_some())
            .unwrap();
        let at = choices
            .iter()
            .position(|p| p == &SourcePoint::Joint(file.joints[head].name.clone()))
            .unwrap();
        assert_eq!(
            choices[at + 1],
            SourcePoint::EndSite(file.joints[head].name.clone())
        );
        let mut points = propose_points(&file, 0).points;
        points[Joint::HandLeft.index()] = None;
        points[Joint::Head.index()] = None;
        assert_eq!(
            complete_map("x", &points).unwrap_err(),
            vec![Joint::Head, Joint::HandLeft]
        );
        // A point the file lacks fails the trial as it would fail import.
        points[Joint::HandLeft.index()] = Some(SourcePoint::EndSite("mixamorig:Hips".to_owned()));
        points[Joint::Head.index()] = Some(SourcePoint::Joint("mixamorig:Head".to_owned()));
        let map = complete_map("x", &points).unwrap();
        let err = try_map(&file, &map, &ImportOptions::default()).unwrap_err();
        assert!(matches!(err, ConvertError::MissingEndSite { .. }), "{err}");
    }

    #[test]
    fn where_the_automatic_map_fails_names_propose_what_they_can() {
        let text = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n \
                    JOINT LeftUpLeg\n {\n  OFFSET 0.1 -0.1 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  \
                    End Site\n  {\n   OFFSET 0 -0.4 0\n  }\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n\
                    0 1 0 0 0 0\n";
        let file = parse(text).unwrap();
        let proposal = propose_points(&file, 0);
        assert_eq!(proposal.failure, Some(AutoMapError::NoHips));
        assert_eq!(
            proposal.points[Joint::HipLeft.index()],
            Some(SourcePoint::Joint("LeftUpLeg".to_owned()))
        );
        assert_eq!(
            proposal.points[Joint::SpineBase.index()],
            Some(SourcePoint::Joint("Hips".to_owned()))
        );
        assert_eq!(proposal.points[Joint::Head.index()], None);
        assert_eq!(proposal.confidence_ratio, [0.0; JOINT_COUNT]);
    }
}
