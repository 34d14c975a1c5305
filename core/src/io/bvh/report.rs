//! What import did to a file, step by step, for the user and the clip's notes.

use std::ops::Range;

use super::automap::AutoMap;
use super::options::{Units, UpAxis};
use super::parse::BvhFile;
use super::pose::local_transform;
use crate::motion::ik::IkResidual;
use crate::skeleton::retarget::RetargetMap;
use crate::skeleton::{JOINT_COUNT, Joint};

/// Bones whose length varies by more than 2 % of their mean over the clip count as stretching.
const STRETCH_RATIO: f32 = 0.02;

/// The source bone whose length varies most over a clip: position channels below the root are
/// the joints' translations, so they can animate bone lengths.
#[derive(Clone, Debug, PartialEq)]
pub struct BoneStretch {
    /// The source joint at the bone's far end.
    pub joint: String,
    pub shortest_m: f32,
    pub longest_m: f32,
}

impl BoneStretch {
    /// The most stretched of the `bones` (far-end joint indices) over `frames` of a file
    /// (lengths scaled by `metres_per_unit`), if one with position channels varies by more than
    /// 2 %.
    pub fn measure(
        file: &BvhFile,
        bones: impl Iterator<Item = usize>,
        frames: Range<usize>,
        metres_per_unit: f32,
    ) -> Option<Self> {
        bones
            .filter_map(|j| file.joints.get(j))
            .filter(|j| j.channels.iter().any(|c| !c.is_rotation()))
            .map(|joint| {
                let (low, high) = frames
                    .clone()
                    .filter_map(|f| file.frame(f))
                    .map(|values| local_transform(joint, values).0.length())
                    .fold((f32::INFINITY, 0.0f32), |(low, high), l| {
                        (low.min(l), high.max(l))
                    });
                Self {
                    joint: joint.name.clone(),
                    shortest_m: low * metres_per_unit,
                    longest_m: high * metres_per_unit,
                }
            })
            .filter(|s| s.ratio() > STRETCH_RATIO)
            .max_by(|a, b| a.ratio().total_cmp(&b.ratio()))
    }

    /// Length range over the mean of the extremes.
    pub fn ratio(&self) -> f32 {
        2.0 * (self.longest_m - self.shortest_m) / (self.longest_m + self.shortest_m).max(1e-9)
    }

    /// "LowerArm_L from 0.240 m to 0.270 m (12 %)".
    pub fn summary(&self) -> String {
        format!(
            "{} from {:.3} m to {:.3} m ({:.0} %)",
            self.joint,
            self.shortest_m,
            self.longest_m,
            100.0 * self.ratio()
        )
    }
}

/// What import did, for the user and for the clip's `meta.notes`.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportReport {
    /// Joints in the source hierarchy.
    pub source_joint_count: usize,
    /// Frame rate from the header's `Frame Time` (unrounded).
    pub header_fps: f64,
    /// The rate the motion was taken to have (header rate snapped to a whole number when within
    /// 0.01 %, or the override).
    pub source_fps: f32,
    pub fps_overridden: bool,
    /// Frames in the file.
    pub frames_in_file: usize,
    pub frames_skipped: usize,
    /// Frames of the clip at `source_fps`, before resampling.
    pub frames_at_source_fps: usize,
    /// Frames and rate of the returned clip.
    pub frames_out: usize,
    pub fps_out: f32,
    /// The retarget map used.
    pub retarget_map: String,
    /// The source point each canonical joint followed, as resolved (`Joint`, `Joint/end`, `A+B`).
    pub mapped_points: [String; JOINT_COUNT],
    /// The automatic map and its confidence, when no preset or stated map was used.
    pub auto_map: Option<AutoMap>,
    /// The most stretched bone, for files with position channels below the root.
    pub bone_stretch: Option<BoneStretch>,
    /// What the user should look at (an implausible height and its likely cause).
    pub warnings: Vec<String>,
    /// Mapped points that sat on their canonical parent and moved to a child (map point, used).
    pub zero_length_skipped: Vec<(Joint, String)>,
    /// Source joints with no canonical joint of their own, and the canonical joint they fold into.
    pub folded: Vec<(String, Joint)>,
    /// The units used, and whether they were detected.
    pub units: Units,
    pub units_detected: bool,
    pub metres_per_unit: f32,
    pub up_axis: UpAxis,
    /// Standing height after unit conversion and after rescaling, in metres.
    pub standing_height_before_m: f32,
    pub standing_height_after_m: f32,
    /// How far the canonical clip's joints are from the source's mapped points (at the source
    /// rate, after scaling).
    pub retarget_residual: IkResidual,
}

impl ImportReport {
    /// One line per step, for `ClipMeta::notes`.
    pub fn notes(&self) -> String {
        let mut lines = Vec::new();
        lines.push(format!(
            "BVH: {} joints, {} frames at {:.4} fps (header); retarget map {}",
            self.source_joint_count, self.frames_in_file, self.header_fps, self.retarget_map
        ));
        if self.frames_skipped > 0 {
            lines.push(format!("skipped {} leading frame(s)", self.frames_skipped));
        }
        if self.fps_overridden {
            lines.push(format!(
                "frame rate overridden: {} fps instead of the header's {:.4}",
                self.source_fps, self.header_fps
            ));
        }
        let how = if self.units_detected {
            "detected"
        } else {
            "stated"
        };
        lines.push(match self.units {
            Units::Factor(_) | Units::Auto => format!(
                "units: {} m per unit ({how}); up axis {:?}",
                self.metres_per_unit, self.up_axis
            ),
            named => format!(
                "units: {} ({how}); up axis {:?}",
                named.label(),
                self.up_axis
            ),
        });
        if let Some(auto) = &self.auto_map {
            let (weakest, confidence) = auto.weakest();
            let points: Vec<String> = Joint::ALL
                .into_iter()
                .map(|j| {
                    format!(
                        "{j}={} ({:.1})",
                        self.mapped_points[j.index()],
                        auto.confidence_ratio[j.index()]
                    )
                })
                .collect();
            lines.push(format!(
                "automatic mapping, confidence {confidence:.1} (least sure: {weakest}): {}",
                points.join(", ")
            ));
        }
        let preset = RetargetMap::presets()
            .iter()
            .any(|p| p.name == self.retarget_map);
        if self.auto_map.is_none() && !preset {
            // A map of the user's own: what it said, so the import can be repeated.
            let points: Vec<String> = Joint::ALL
                .into_iter()
                .map(|j| format!("{j}={}", self.mapped_points[j.index()]))
                .collect();
            lines.push(format!("mapping: {}", points.join(", ")));
        }
        for (joint, used) in &self.zero_length_skipped {
            lines.push(format!(
                "{joint}: its mapped joint sits on its parent, so it follows {used}"
            ));
        }
        if (self.standing_height_after_m - self.standing_height_before_m).abs() > 1e-4 {
            lines.push(format!(
                "rescaled from a standing height of {:.3} m to {:.3} m",
                self.standing_height_before_m, self.standing_height_after_m
            ));
        } else {
            lines.push(format!(
                "standing height {:.3} m",
                self.standing_height_after_m
            ));
        }
        if self.fps_out != self.source_fps {
            lines.push(format!(
                "resampled {} frames at {} fps to {} frames at {} fps",
                self.frames_at_source_fps, self.source_fps, self.frames_out, self.fps_out
            ));
        }
        lines.push(format!(
            "retarget residual: {}",
            self.retarget_residual.summary()
        ));
        if let Some(stretch) = &self.bone_stretch {
            lines.push(format!(
                "bones stretch over time (position channels): most {}",
                stretch.summary()
            ));
        }
        lines.extend(self.warnings.iter().map(|w| format!("warning: {w}")));
        if !self.folded.is_empty() {
            let folded: Vec<String> = self
                .folded
                .iter()
                .map(|(name, joint)| format!("{name}→{joint}"))
                .collect();
            lines.push(format!("folded: {}", folded.join(", ")));
        }
        lines.join("\n")
    }
}
