//! Placement on the path.
//!
//! Each clip's root track is split into travel and sway ([`ClipTravel`]). A travelling clip's
//! progress (arc length along its own travel) is laid onto the drawn path from the arc position
//! where the previous clip left off: at each frame the root goes to `Â⁻¹(s₀ + progress)` plus the
//! clip's sway re-expressed in the path's frame, and its yaw turns by the path tangent's heading
//! minus the travel heading — so the dancer travels along the curve, facing as they faced their
//! own travel, while steps, sways and turns stay as recorded. A clip that is in place as a whole
//! is placed rigidly at the path point where the previous clip ended, facing the way the previous
//! clip ended (the first clip faces along the path). Clip root motion is scaled by the ratio of
//! the output skeleton's height (the first clip's) to the clip's.

use std::sync::Arc;

use glam::Vec2;

use super::super::blend::{Timeline, ease_in_out};
use super::super::composition::{Composition, PlacedClip};
use super::super::floor_angle::{rotate_to, wrap_angle};
use super::super::path::{FloorPath, PathCursor, PathSample};
use super::super::travel::ClipTravel;
use super::{ClipAnalysis, SETTLE_S};
use crate::motion::ARCHIVE_FPS;
use crate::skeleton::Skeleton;

/// How one clip is put on the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Placement {
    /// Arc position on the path of the clip's in point (travelling clips).
    origin_arc_m: f32,
    /// Output height over clip height.
    scale: f32,
    /// First played source frame.
    in_frame: usize,
    /// Set for clips placed rigidly.
    in_place: Option<InPlace>,
    /// Root alignment to the previous clip, released over the seam.
    align: Align,
}

impl Placement {
    /// Whether the two place a clip alike but for their root alignments' offsets, yaws and
    /// timing (see [`Self::aligned_alike`]).
    pub(super) fn same_but_alignment(&self, other: &Self) -> bool {
        self.origin_arc_m == other.origin_arc_m
            && self.scale == other.scale
            && self.in_frame == other.in_frame
            && self.in_place == other.in_place
            && self.align.turns_rad == other.align.turns_rad
    }

    /// Whether the root alignment at timeline frame `t` moves the root as `other`'s does at
    /// `other_t`: the same share remains, and where some does, of the same offset and yaw.
    pub(super) fn aligned_alike(&self, t: i64, other: &Self, other_t: i64) -> bool {
        let remaining = self.align.remaining(t);
        remaining == other.align.remaining(other_t)
            && (remaining <= 0.0
                || (self.align.offset_m == other.align.offset_m
                    && self.align.yaw_rad == other.align.yaw_rad))
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct InPlace {
    /// Yaw turn applied to the whole clip, radians.
    yaw_rad: f32,
    /// The same as a unit floor direction (`sin`, `cos`), so frames need no trigonometry.
    yaw_direction: Vec2,
    /// Where on the path the clip stands.
    pub(super) at: PathSample,
    /// The clip's own floor position at its in point (clip units).
    anchor_m: Vec2,
}

impl InPlace {
    pub(super) fn new(yaw_rad: f32, at: PathSample, anchor_m: Vec2) -> Self {
        let (sin, cos) = yaw_rad.sin_cos();
        Self {
            yaw_rad,
            yaw_direction: Vec2::new(sin, cos),
            at,
            anchor_m,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Align {
    offset_m: Vec2,
    /// Yaw released over the window, radians (in (−π, π]).
    yaw_rad: f32,
    /// Whole turns (a multiple of 2π) added to the clip's unwrapped facing so it continues the
    /// previous clip's count of turns: blends interpolate unwrapped facings, never across ±π.
    turns_rad: f32,
    pub(super) start_frame: i64,
    pub(super) frames: f32,
}

impl Align {
    const NONE: Self = Self {
        offset_m: Vec2::ZERO,
        yaw_rad: 0.0,
        turns_rad: 0.0,
        start_frame: 0,
        frames: 0.0,
    };

    /// The share of the alignment still applied at timeline frame `t`.
    fn remaining(&self, t: i64) -> f32 {
        if self.frames <= 0.0 {
            return 0.0;
        }
        1.0 - ease_in_out(((t - self.start_frame) as f32 + 0.5) / self.frames)
    }
}

/// A placed root: floor position, height, unwrapped facing and the rest of its rotation, arc
/// position. The root's world rotation is `Ry(facing) · tilt`.
#[derive(Clone, Copy, Debug)]
pub(super) struct RootPose {
    pub(super) ground_m: Vec2,
    pub(super) height_m: f32,
    pub(super) facing_rad: f32,
    pub(super) arc_m: f32,
}

/// One clip of the composition with what baking measured of it.
#[derive(Clone, Copy)]
pub(super) struct SourceClip<'a> {
    pub(super) placed: &'a PlacedClip,
    pub(super) analysis: &'a ClipAnalysis,
}

/// Places a clip's root at one of its source frames, seen at timeline frame `t`.
pub(super) fn root_pose(
    path: &FloorPath,
    source: &SourceClip<'_>,
    placement: &Placement,
    frame: usize,
    t: i64,
    cursor: &mut PathCursor,
) -> RootPose {
    root_pose_sampled(source, placement, frame, t, |arc_m| {
        path.sample_near(arc_m, cursor)
    })
}

/// The arc position of a travelling clip's root at one of its source frames (where [`root_pose`]
/// samples the path); `None` for a clip placed in place, which samples none.
pub(super) fn travel_arc_m(
    source: &SourceClip<'_>,
    placement: &Placement,
    frame: usize,
) -> Option<f32> {
    placement
        .in_place
        .is_none()
        .then(|| progress_arc_m(&source.analysis.travel, placement, frame))
}

fn progress_arc_m(travel: &ClipTravel, placement: &Placement, frame: usize) -> f32 {
    let i = placement.in_frame;
    placement.origin_arc_m + placement.scale * (travel.progress_m[frame] - travel.progress_m[i])
}

/// [`root_pose`] with the path sample at an arc position from `sample` (called at most once, at
/// the root's [`travel_arc_m`]), so a batch of frames can look the path up in one loop.
pub(super) fn root_pose_sampled(
    source: &SourceClip<'_>,
    placement: &Placement,
    frame: usize,
    t: i64,
    sample: impl FnOnce(f32) -> PathSample,
) -> RootPose {
    let SourceClip { placed, analysis } = *source;
    let travel = &analysis.travel;
    let source_root = placed.clip.root_positions_m[frame];
    let source_facing = travel.facing_rad[frame];
    let r = placement.scale;
    let (mut ground_m, mut yaw_rad, arc_m) = match &placement.in_place {
        Some(in_place) => {
            let local = Vec2::new(source_root.x, source_root.z) - in_place.anchor_m;
            (
                in_place.at.position_m + rotate_to(local * r, in_place.yaw_direction),
                in_place.yaw_rad,
                placement.origin_arc_m,
            )
        }
        None => {
            let i = placement.in_frame;
            let arc_m = progress_arc_m(travel, placement, frame);
            let lateral_m = r * (travel.lateral_m[frame] - travel.lateral_m[i]);
            let at = sample(arc_m);
            let left = Vec2::new(at.tangent.y, -at.tangent.x);
            (
                at.position_m
                    + left * lateral_m
                    + rotate_to(travel.sway_local_m[frame] * r, at.tangent),
                at.heading_rad - travel.heading_rad[frame],
                arc_m,
            )
        }
    };
    let remaining = placement.align.remaining(t);
    if remaining > 0.0 {
        ground_m += placement.align.offset_m * remaining;
        yaw_rad += placement.align.yaw_rad * remaining;
    }
    RootPose {
        ground_m,
        height_m: source_root.y * r,
        facing_rad: source_facing + yaw_rad + placement.align.turns_rad,
        arc_m,
    }
}

/// Chains the clips along the path: each starts where the previous one is at its window start.
pub(super) fn place_clips(
    composition: &Composition,
    timeline: &Timeline,
    analyses: &[Arc<ClipAnalysis>],
    skeleton: &Skeleton,
) -> Vec<Placement> {
    let path = composition.path();
    let clips = composition.clips();
    let output_height_m = skeleton.standing_height_m();
    let seams = composition.seams();
    let settle_frames = SETTLE_S * ARCHIVE_FPS;
    let mut placements: Vec<Placement> = Vec::with_capacity(clips.len());
    let source = |index: usize| SourceClip {
        placed: &clips[index],
        analysis: &analyses[index],
    };
    // Clips are placed in order along the path, so one cursor serves them all.
    let mut cursor = PathCursor::default();
    for (index, (placed, analysis)) in clips.iter().zip(analyses).enumerate() {
        let travel = &analysis.travel;
        let clip_height_m = placed.clip.skeleton.standing_height_m();
        let scale = if clip_height_m > 0.0 {
            output_height_m / clip_height_m
        } else {
            1.0
        };
        let in_frame = placed.source_frames().start;
        let source_at = |t: i64| {
            let frame = in_frame as i64 + (t - placed.start_frame());
            frame.clamp(0, placed.clip.frame_count() as i64 - 1) as usize
        };
        let anchor = |frame: usize| {
            let p = placed.clip.root_positions_m[frame];
            Vec2::new(p.x, p.z)
        };
        let mut placement = Placement {
            origin_arc_m: 0.0,
            scale,
            in_frame,
            in_place: None,
            align: Align::NONE,
        };
        let Some(previous_index) = index.checked_sub(1) else {
            if travel.in_place {
                let at = path.sample(0.0);
                placement.in_place = Some(InPlace::new(
                    wrap_angle(at.heading_rad - travel.facing_rad[in_frame]),
                    at,
                    anchor(in_frame),
                ));
            }
            placements.push(placement);
            continue;
        };
        // Where the previous clip is when this one's window starts.
        let seam = &seams[previous_index];
        let t = seam.window_start_frame;
        let previous_placed = &clips[previous_index];
        let previous_frame = {
            let p = previous_placed;
            let frame = p.source_frames().start as i64 + (t - p.start_frame());
            frame.clamp(0, p.clip.frame_count() as i64 - 1) as usize
        };
        let previous = root_pose(
            path,
            &source(previous_index),
            &placements[previous_index],
            previous_frame,
            t,
            &mut cursor,
        );
        let frame = source_at(t);
        if travel.in_place {
            placement.origin_arc_m = previous.arc_m;
            let at = path.sample(previous.arc_m);
            placement.in_place = Some(InPlace::new(
                previous.facing_rad - travel.facing_rad[frame],
                at,
                anchor(frame),
            ));
        } else {
            placement.origin_arc_m =
                previous.arc_m - scale * (travel.progress_m[frame] - travel.progress_m[in_frame]);
        }
        let unaligned = root_pose(path, &source(index), &placement, frame, t, &mut cursor);
        let yaw_rad = wrap_angle(previous.facing_rad - unaligned.facing_rad);
        placement.align = Align {
            offset_m: previous.ground_m - unaligned.ground_m,
            yaw_rad,
            turns_rad: previous.facing_rad - unaligned.facing_rad - yaw_rad,
            start_frame: t,
            frames: ((seam.window_end_frame - t) as f32).max(settle_frames),
        };
        placements.push(placement);
    }
    debug_assert_eq!(timeline.first_frame, clips[0].start_frame());
    placements
}
