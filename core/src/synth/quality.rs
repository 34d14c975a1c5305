//! Measures of a composed dance, and the naive-concatenation baseline they are compared with.
//!
//! - **Path adherence**: mean (and max) distance of the root's floor track from the drawn path.
//! - **Seam continuity**: at each seam, the largest jump of joint velocity — the second difference
//!   `‖p(f+1) − 2 p(f) + p(f−1)‖` of world joint positions, averaged over the 21 joints — within
//!   two frames of the blend window, divided by the 95th percentile of the same quantity over the
//!   source clips' own frames. 1 means the seam is as smooth as the clips' busiest 5 % of frames.
//! - **Foot skate**: floor distance an ankle slides while its foot is in contact (contacts as
//!   detected in the source clips), in centimetres per contact.

use glam::{Vec2, Vec3};

use super::bake::Bake;
use super::composition::{ComposeError, Composition};
use super::path::{FloorPath, distance_to_polyline_m};
use crate::motion::{ARCHIVE_FPS, Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, JointPositions};

/// Quality figures of one composed motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Quality {
    /// Mean distance of the root's floor track from the drawn path, metres.
    pub path_distance_mean_m: f32,
    /// Largest distance of the root's floor track from the drawn path, metres.
    pub path_distance_max_m: f32,
    /// Joint velocity jump at each seam over the clips' 95th percentile.
    pub seam_jump_ratios: Vec<f32>,
    /// Mean floor sliding of an ankle per contact, centimetres.
    pub skate_cm_per_contact: f32,
    /// Number of contacts measured.
    pub contacts: usize,
}

impl Quality {
    /// The mean of the seam jump ratios (0 without seams).
    pub fn seam_jump_ratio_mean(&self) -> f32 {
        mean(&self.seam_jump_ratios)
    }

    /// The largest seam jump ratio (0 without seams).
    pub fn seam_jump_ratio_max(&self) -> f32 {
        self.seam_jump_ratios.iter().copied().fold(0.0, f32::max)
    }
}

fn mean(values: &[f32]) -> f32 {
    if values.is_empty() {
        0.0
    } else {
        values.iter().sum::<f32>() / values.len() as f32
    }
}

/// A motion to measure: the clip, its contacts and where its seams are.
#[derive(Clone, Debug)]
pub struct Measured {
    pub clip: Clip,
    /// Planted feet per frame, `[left, right]`, from the source clips.
    pub contacts: Vec<[bool; 2]>,
    /// Per seam, the output frames of its blend window (a cut: the first frame of the new clip,
    /// empty range at it).
    pub seam_windows: Vec<std::ops::Range<usize>>,
}

impl Measured {
    /// A bake with the seams of its composition.
    pub fn from_bake(bake: &Bake, composition: &Composition) -> Self {
        let seam_windows = composition
            .seams()
            .iter()
            .map(|s| {
                let start = (s.window_start_frame - bake.first_frame).max(0) as usize;
                let end = (s.window_end_frame - bake.first_frame).max(0) as usize;
                start..end
            })
            .collect();
        Self {
            clip: bake.clip.clone(),
            contacts: bake.contacts.clone(),
            seam_windows,
        }
    }

    /// Measures the motion against a path, with `reference_p95` the source clips' 95th
    /// percentile of joint velocity jumps (see [`velocity_jump_p95`]).
    pub fn quality(&self, path: &FloorPath, reference_p95: f32) -> Quality {
        let positions = self.clip.all_joint_positions();
        let polyline_m = path.polyline_m();
        let distances: Vec<f32> = self
            .clip
            .root_positions_m
            .iter()
            .map(|p| distance_to_polyline_m(Vec2::new(p.x, p.z), &polyline_m))
            .collect();
        let jumps = velocity_jumps(&positions);
        let seam_jump_ratios = self
            .seam_windows
            .iter()
            .map(|w| {
                let from = w.start.saturating_sub(2);
                let to = (w.end + 2).min(jumps.len());
                let worst = jumps[from.min(to)..to].iter().copied().fold(0.0, f32::max);
                if reference_p95 > 0.0 {
                    worst / reference_p95
                } else {
                    0.0
                }
            })
            .collect();
        let (skate_cm_per_contact, contacts) = foot_skate_cm(&positions, &self.contacts);
        Quality {
            path_distance_mean_m: mean(&distances),
            path_distance_max_m: distances.iter().copied().fold(0.0, f32::max),
            seam_jump_ratios,
            skate_cm_per_contact,
            contacts,
        }
    }
}

/// The mean over joints of `‖p(f+1) − 2 p(f) + p(f−1)‖` per frame (0 at the ends), metres.
pub fn velocity_jumps(positions: &[JointPositions]) -> Vec<f32> {
    let mut out = vec![0.0; positions.len()];
    for f in 1..positions.len().saturating_sub(1) {
        let sum: f32 = (0..JOINT_COUNT)
            .map(|j| (positions[f + 1][j] - 2.0 * positions[f][j] + positions[f - 1][j]).length())
            .sum();
        out[f] = sum / JOINT_COUNT as f32;
    }
    out
}

/// The 95th percentile of [`velocity_jumps`] pooled over the frames of these clips.
pub fn velocity_jump_p95<'a>(clips: impl IntoIterator<Item = &'a Clip>) -> f32 {
    let mut all: Vec<f32> = clips
        .into_iter()
        .flat_map(|clip| {
            let jumps = velocity_jumps(&clip.all_joint_positions());
            let inner = jumps.len().saturating_sub(2);
            jumps.into_iter().skip(1).take(inner)
        })
        .collect();
    if all.is_empty() {
        return 0.0;
    }
    all.sort_by(f32::total_cmp);
    all[(all.len() - 1) * 95 / 100]
}

/// Mean ankle floor sliding per contact in centimetres, and the number of contacts.
fn foot_skate_cm(positions: &[JointPositions], contacts: &[[bool; 2]]) -> (f32, usize) {
    let mut total_cm = 0.0;
    let mut count = 0;
    for (side, leg) in super::foot_contact::LEGS.iter().enumerate() {
        let ankle = leg[2].index();
        let floor = |p: Vec3| Vec2::new(p.x, p.z);
        let mut in_contact = false;
        for f in 0..positions.len().min(contacts.len()) {
            let planted = contacts[f][side];
            if planted && !in_contact {
                count += 1;
            }
            if planted && in_contact {
                total_cm +=
                    100.0 * floor(positions[f][ankle]).distance(floor(positions[f - 1][ankle]));
            }
            in_contact = planted;
        }
    }
    if count == 0 {
        (0.0, 0)
    } else {
        (total_cm / count as f32, count)
    }
}

/// The baseline: the composition's clips (their trimmed frames) played back to back in timeline
/// order, each translated on the floor so it starts where the previous one ended, the first at
/// the path's start. No path following, no turning, no blending, no foot planting.
pub fn naive_concatenation(
    composition: &Composition,
    analyses: &[std::sync::Arc<super::ClipAnalysis>],
) -> Result<Measured, ComposeError> {
    composition.validate()?;
    let clips = composition.clips();
    let skeleton = clips[0].clip.skeleton.clone();
    let mut roots = Vec::new();
    let mut rotations = Vec::new();
    let mut contacts = Vec::new();
    let mut seam_windows = Vec::new();
    let mut end = composition.path().sample(0.0).position_m;
    for (index, (placed, analysis)) in clips.iter().zip(analyses).enumerate() {
        let frames = placed.source_frames();
        let first = placed.clip.root_positions_m[frames.start];
        let shift = end - Vec2::new(first.x, first.z);
        if index > 0 {
            seam_windows.push(roots.len()..roots.len());
        }
        for f in frames.clone() {
            let p = placed.clip.root_positions_m[f];
            roots.push(Vec3::new(p.x + shift.x, p.y, p.z + shift.y));
            rotations.extend_from_slice(placed.clip.pose(f));
            contacts.push(analysis.contacts[f]);
        }
        if let Some(last) = roots.last() {
            end = Vec2::new(last.x, last.z);
        }
    }
    let clip = Clip {
        meta: ClipMeta {
            name: format!("{} (naive concatenation)", composition.name),
            ..ClipMeta::default()
        },
        fps: ARCHIVE_FPS,
        skeleton,
        root_positions_m: roots,
        local_rotations: rotations,
    };
    Ok(Measured {
        clip,
        contacts,
        seam_windows,
    })
}
