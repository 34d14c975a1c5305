//! Baking a [`Composition`] into one continuous 30 fps motion ([`Bake`]), incrementally.
//!
//! ## Placement on the path
//! Each clip's root track is split into travel and sway ([`ClipTravel`]). A travelling clip's
//! progress (arc length along its own travel) is laid onto the drawn path from the arc position
//! where the previous clip left off: at each frame the root goes to `Â⁻¹(s₀ + progress)` plus the
//! clip's sway re-expressed in the path's frame, and its yaw turns by the path tangent's heading
//! minus the travel heading — so the dancer travels along the curve, facing as they faced their
//! own travel, while steps, sways and turns stay as recorded. A clip that is in place as a whole
//! is placed rigidly at the path point where the previous clip ended, facing the way the previous
//! clip ended (the first clip faces along the path). Clip root motion is scaled by the ratio of
//! the output skeleton's height (the first clip's) to the clip's.
//!
//! ## Seams
//! See [`composition`](super::composition) for gaps, cuts and overlaps. At each window start the
//! next clip's root is aligned to the previous clip's (floor position and yaw) and the alignment
//! released with an ease over the window (at least [`SETTLE_S`]); joint rotations are slerped with
//! the window's ease-in/out weight. Feet planted in the dominant clip are pinned with two-bone IK
//! over the whole dance ([`foot_contact::pin_feet`]), so neither blends nor path bending skate.
//!
//! ## Incremental recomposition
//! [`Baker`] caches by [`ClipRef`] what does not depend on the path or the timing: each clip's
//! analysis (travel fit and foot contacts) and its [`BodyFrame`]s (root tilt and both legs, with
//! their IK set-up, in each played source frame's heading frame, on the output skeleton); per seam, the
//! blended poses and bodies of its window, keyed by the two clips, the source frames they are at
//! and the window's length (a path edit, or an edit elsewhere, reuses them). It keeps the
//! last bake, and after an edit recomputes only output frames from the first frame the edit can
//! reach: an edit of clip `k` (move, trim, replace) changes nothing before clip `k`'s first blend
//! window, and a control-point edit nothing before the first frame whose arc position reaches the
//! edited spans. Everything after such a frame does change — later clips continue from where
//! earlier ones end, so their roots move along the path by other than a rigid motion and their
//! pinned feet need new IK — and is recomputed in parallel chunks, each frame re-mapping its
//! root along the path (one arc-length lookup that walks on from the previous frame's) and
//! solving IK against its cached legs.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{Quat, Vec2, Vec3};
use rayon::prelude::*;

use super::blend::{FrameMix, FrameSource, Timeline, ease_in_out};
use super::composition::{ClipRef, ComposeError, Composition, PlacedClip, Seam};
use super::foot_contact::{
    self, BodyFrame, ContactParams, FootPin, FootPlanting, PinFrames, PinReport, PinState, Stance,
};
use super::path::{FloorPath, PathCursor, PathSample};
use super::travel::{ClipTravel, rotate_to, wrap_angle};
use crate::motion::{ARCHIVE_FPS, Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// Shortest time over which a seam's root alignment is released, seconds (used by cuts and short
/// blends; longer blends release over their window).
pub const SETTLE_S: f32 = 0.5;

/// What baking needs to know about one source clip, computed once per clip.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipAnalysis {
    /// Travel, sway and facing per frame.
    pub travel: ClipTravel,
    /// Foot contacts per frame, `[left, right]`.
    pub contacts: Vec<[bool; 2]>,
}

impl ClipAnalysis {
    /// Analyses a clip.
    pub fn new(clip: &Clip, path: &FloorPath) -> Self {
        Self {
            travel: ClipTravel::analyse(clip, path.params()),
            contacts: foot_contact::detect(clip, &ContactParams::default()),
        }
    }
}

/// The baked dance.
#[derive(Clone, Debug, PartialEq)]
pub struct Bake {
    /// The composed motion at 30 fps on the first clip's skeleton.
    pub clip: Clip,
    /// Timeline frame of output frame 0.
    pub first_frame: i64,
    /// Arc position along the drawn path per frame, metres.
    pub path_arc_m: Vec<f32>,
    /// Which source frames each output frame mixes.
    pub mixes: Vec<FrameMix>,
    /// Planted feet per frame, `[left, right]`.
    pub contacts: Vec<[bool; 2]>,
    /// What foot planting did per frame, `[left, right]`.
    pub pins: Vec<[FootPin; 2]>,
    /// Each foot's pin after every frame, so an incremental bake resumes planting mid-dance.
    pin_states: Vec<[PinState; 2]>,
}

impl Bake {
    /// Bakes a composition from scratch.
    pub fn new(composition: &Composition) -> Result<Self, ComposeError> {
        Baker::default().bake(composition).cloned()
    }

    /// Timeline time of output frame 0, seconds.
    pub fn start_s(&self) -> f32 {
        self.first_frame as f32 / ARCHIVE_FPS
    }

    /// Counts of pinned and unreached foot-frames.
    pub fn pin_report(&self) -> PinReport {
        PinReport::count(&self.pins)
    }
}

/// Incremental baker: caches clip analyses and the last bake.
#[derive(Debug, Default)]
pub struct Baker {
    analyses: HashMap<ClipRef, Arc<ClipAnalysis>>,
    /// Each clip's body frames on `bodies_skeleton`.
    bodies: HashMap<ClipRef, Arc<ClipBodies>>,
    /// The output skeleton the body frames (and seam blends) were measured on.
    bodies_skeleton: Option<Skeleton>,
    /// The blended frames of the last bake's seams.
    seams: HashMap<SeamKey, Arc<[BlendedFrame]>>,
    planting: FootPlanting,
    last: Option<Baked>,
}

/// The last bake with what it was baked from.
#[derive(Debug)]
struct Baked {
    bake: Bake,
    composition: Composition,
    placements: Vec<Placement>,
}

impl Baker {
    /// A baker with empty caches.
    pub fn new() -> Self {
        Self::default()
    }

    /// A baker that plants feet or not (for measuring what planting does).
    pub fn with_planting(planting: FootPlanting) -> Self {
        Self {
            planting,
            ..Self::default()
        }
    }

    /// The analyses of a composition's clips in timeline order, computing (in parallel) and
    /// caching those not seen before.
    pub fn analyses(&mut self, composition: &Composition) -> Vec<Arc<ClipAnalysis>> {
        let clips = composition.clips();
        let mut missing: Vec<&PlacedClip> = clips
            .iter()
            .filter(|p| !self.analyses.contains_key(&p.clip_ref))
            .collect();
        missing.dedup_by(|a, b| a.clip_ref == b.clip_ref);
        let fresh: Vec<(ClipRef, Arc<ClipAnalysis>)> = missing
            .par_iter()
            .map(|p| {
                let analysis = ClipAnalysis::new(&p.clip, composition.path());
                (p.clip_ref.clone(), Arc::new(analysis))
            })
            .collect();
        self.analyses.extend(fresh);
        clips
            .iter()
            .filter_map(|p| self.analyses.get(&p.clip_ref).cloned())
            .collect()
    }

    /// Each clip's [`BodyFrame`]s on the output `skeleton` in timeline order, over (at least)
    /// the source frames the timeline plays, measuring (in parallel) and caching those not
    /// measured before.
    fn bodies(
        &mut self,
        composition: &Composition,
        timeline: &Timeline,
        analyses: &[Arc<ClipAnalysis>],
        skeleton: &Skeleton,
    ) -> Vec<Arc<ClipBodies>> {
        if self.bodies_skeleton.as_ref() != Some(skeleton) {
            self.bodies.clear();
            self.seams.clear();
            self.bodies_skeleton = Some(skeleton.clone());
        }
        let clips = composition.clips();
        // The played source frames of each clip, merged over the clips it is placed as.
        let mut needed: Vec<(usize, std::ops::Range<usize>)> = Vec::with_capacity(clips.len());
        for (index, frames) in played_frames(clips.len(), &timeline.mixes)
            .into_iter()
            .enumerate()
        {
            let same = needed
                .iter_mut()
                .find(|(other, _)| clips[*other].clip_ref == clips[index].clip_ref);
            match same {
                Some((_, range)) => {
                    *range = range.start.min(frames.start)..range.end.max(frames.end)
                }
                None => needed.push((index, frames)),
            }
        }
        let missing: Vec<(usize, std::ops::Range<usize>)> = needed
            .into_iter()
            .filter_map(
                |(index, frames)| match self.bodies.get(&clips[index].clip_ref) {
                    Some(cached) if cached.covers(&frames) => None,
                    // Keep what was measured, so edits back and forth stay cached.
                    Some(cached) => Some((index, cached.union(&frames))),
                    None => Some((index, frames)),
                },
            )
            .collect();
        let fresh: Vec<(ClipRef, Arc<ClipBodies>)> = missing
            .into_par_iter()
            .map(|(index, frames)| {
                let bodies =
                    ClipBodies::measure(&clips[index].clip, &analyses[index], skeleton, frames);
                (clips[index].clip_ref.clone(), Arc::new(bodies))
            })
            .collect();
        self.bodies.extend(fresh);
        clips
            .iter()
            .filter_map(|p| self.bodies.get(&p.clip_ref).cloned())
            .collect()
    }

    /// The blended frames of each seam in timeline order (see [`BlendedFrame`]), reusing those
    /// of seams that blend the same source frames of the same clips over the same window.
    fn seam_blends(
        &mut self,
        composition: &Composition,
        timeline: &Timeline,
        bodies: &[Arc<ClipBodies>],
        skeleton: &Skeleton,
    ) -> Vec<Arc<[BlendedFrame]>> {
        let clips = composition.clips();
        let mut previous = std::mem::take(&mut self.seams);
        let seams = composition.seams();
        let reused: Vec<(SeamKey, Option<Arc<[BlendedFrame]>>)> = seams
            .iter()
            .map(|seam| {
                let key = SeamKey::new(clips, seam);
                let blended = previous.remove(&key);
                (key, blended)
            })
            .collect();
        // New seams are blended in parallel, frames within a seam too (and when all are reused,
        // no worker is woken).
        let all_reused = reused.iter().all(|(_, blended)| blended.is_some());
        let blends: Vec<(SeamKey, Arc<[BlendedFrame]>)> = reused
            .into_par_iter()
            .with_min_len(if all_reused { usize::MAX } else { 1 })
            .zip(&seams)
            .map(|((key, blended), seam)| {
                let blended = blended.unwrap_or_else(|| {
                    let window = (seam.window_start_frame - timeline.first_frame) as usize
                        ..(seam.window_end_frame - timeline.first_frame) as usize;
                    timeline.mixes[window]
                        .par_iter()
                        .map(|mix| BlendedFrame::new(clips, bodies, skeleton, mix))
                        .collect::<Vec<_>>()
                        .into()
                });
                (key, blended)
            })
            .collect();
        self.seams = blends.iter().cloned().collect();
        blends.into_iter().map(|(_, blended)| blended).collect()
    }

    /// The last successful bake.
    pub fn last(&self) -> Option<&Bake> {
        self.last.as_ref().map(|b| &b.bake)
    }

    /// Drops the cached bake (clip analyses stay), so the next call recomputes every frame.
    pub fn forget_bake(&mut self) {
        self.last = None;
    }

    /// Bakes a composition, reusing what the last bake computed where the composition is the same.
    pub fn bake(&mut self, composition: &Composition) -> Result<&Bake, ComposeError> {
        let timeline = Timeline::new(composition)?;
        let clips = composition.clips();
        let analyses = self.analyses(composition);
        let skeleton = clips[0].clip.skeleton.clone();
        let bodies = self.bodies(composition, &timeline, &analyses, &skeleton);
        let placements = place_clips(composition, &timeline, &analyses, &skeleton);
        let seam_blends = self.seam_blends(composition, &timeline, &bodies, &skeleton);
        let seam_starts: Vec<i64> = composition
            .seams()
            .iter()
            .map(|seam| seam.window_start_frame)
            .collect();
        let frames = timeline.frame_count();

        let reuse_from = self
            .last
            .take()
            .and_then(|last| reusable(last, composition, &timeline, &placements));
        let (mut bake, dirty_from) = match reuse_from {
            Some((bake, dirty_from)) => (bake, dirty_from),
            None => (
                Bake {
                    clip: Clip {
                        meta: ClipMeta::default(),
                        fps: ARCHIVE_FPS,
                        skeleton: skeleton.clone(),
                        root_positions_m: vec![Vec3::ZERO; frames],
                        local_rotations: vec![Quat::IDENTITY; frames * JOINT_COUNT],
                    },
                    first_frame: timeline.first_frame,
                    path_arc_m: vec![0.0; frames],
                    mixes: Vec::new(),
                    contacts: vec![[false; 2]; frames],
                    pins: vec![[FootPin::Free; 2]; frames],
                    pin_states: vec![[PinState::Free; 2]; frames],
                },
                0,
            ),
        };
        bake.clip.meta = ClipMeta {
            name: composition.name.clone(),
            source: String::from("Choreo composition"),
            notes: composition_notes(composition),
            ..ClipMeta::default()
        };
        bake.clip.skeleton.clone_from(&skeleton);
        bake.first_frame = timeline.first_frame;
        let context = FrameContext {
            path: composition.path(),
            clips,
            analyses: &analyses,
            bodies: &bodies,
            seam_blends: &seam_blends,
            seam_starts: &seam_starts,
            placements: &placements,
            first_frame: timeline.first_frame,
        };
        compose_frames(
            &context,
            &timeline.mixes,
            dirty_from,
            self.planting,
            &mut bake,
        );
        bake.mixes = timeline.mixes;
        let baked = self.last.insert(Baked {
            bake,
            composition: composition.clone(),
            placements,
        });
        Ok(&baked.bake)
    }
}

/// One line per clip for the exported clip's notes.
fn composition_notes(composition: &Composition) -> String {
    composition
        .clips()
        .iter()
        .map(|p| {
            format!(
                "{} (clip {}) at {:.2} s, source {:.2}–{:.2} s",
                p.clip.meta.name,
                p.clip_ref.clip_id,
                p.start_s,
                p.source_frames().start as f32 / ARCHIVE_FPS,
                p.source_frames().end as f32 / ARCHIVE_FPS
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// How one clip is put on the path.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Placement {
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

#[derive(Clone, Copy, Debug, PartialEq)]
struct InPlace {
    /// Yaw turn applied to the whole clip, radians.
    yaw_rad: f32,
    /// The same as a unit floor direction (`sin`, `cos`), so frames need no trigonometry.
    yaw_direction: Vec2,
    /// Where on the path the clip stands.
    at: PathSample,
    /// The clip's own floor position at its in point (clip units).
    anchor_m: Vec2,
}

impl InPlace {
    fn new(yaw_rad: f32, at: PathSample, anchor_m: Vec2) -> Self {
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
    start_frame: i64,
    frames: f32,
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
struct RootPose {
    ground_m: Vec2,
    height_m: f32,
    facing_rad: f32,
    arc_m: f32,
}

/// One clip of the composition with what baking measured of it.
#[derive(Clone, Copy)]
struct SourceClip<'a> {
    placed: &'a PlacedClip,
    analysis: &'a ClipAnalysis,
}

/// A clip's [`BodyFrame`]s over a range of its source frames.
#[derive(Debug)]
struct ClipBodies {
    first_frame: usize,
    frames: Vec<BodyFrame>,
}

impl ClipBodies {
    /// Measures the body frames of `frames` of a clip.
    fn measure(
        clip: &Clip,
        analysis: &ClipAnalysis,
        skeleton: &Skeleton,
        frames: std::ops::Range<usize>,
    ) -> Self {
        let first_frame = frames.start;
        let frames = frames
            .into_par_iter()
            .with_min_len(256)
            .map(|frame| {
                let pose = clip.pose(frame);
                let facing_rad = analysis.travel.facing_rad[frame];
                let tilt = Quat::from_rotation_y(-facing_rad) * pose[0];
                BodyFrame::new(skeleton, tilt, pose)
            })
            .collect();
        Self {
            first_frame,
            frames,
        }
    }

    fn range(&self) -> std::ops::Range<usize> {
        self.first_frame..self.first_frame + self.frames.len()
    }

    fn covers(&self, frames: &std::ops::Range<usize>) -> bool {
        let range = self.range();
        range.start <= frames.start && frames.end <= range.end
    }

    fn union(&self, frames: &std::ops::Range<usize>) -> std::ops::Range<usize> {
        let range = self.range();
        range.start.min(frames.start)..range.end.max(frames.end)
    }

    /// The body of source frame `frame` (inside the measured range).
    fn at(&self, frame: usize) -> &BodyFrame {
        &self.frames[frame - self.first_frame]
    }
}

/// Per clip in timeline order, the range of its source frames that output frames mix.
fn played_frames(clip_count: usize, mixes: &[FrameMix]) -> Vec<std::ops::Range<usize>> {
    let mut ranges: Vec<Option<std::ops::Range<usize>>> = vec![None; clip_count];
    for mix in mixes {
        for source in [mix.from, mix.to] {
            let frame = source.source_frame as usize;
            let range = &mut ranges[source.clip_index as usize];
            *range = Some(match range.take() {
                Some(r) => r.start.min(frame)..r.end.max(frame + 1),
                None => frame..frame + 1,
            });
        }
    }
    ranges.into_iter().map(Option::unwrap_or_default).collect()
}

/// Identifies what a seam blends: the two clips, the source frame each is at when the window
/// starts (before clamping to the clip), and the window's length in frames.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct SeamKey {
    from: (ClipRef, i64),
    to: (ClipRef, i64),
    window_frames: i64,
}

impl SeamKey {
    fn new(clips: &[PlacedClip], seam: &Seam) -> Self {
        let at_window_start = |placed: &PlacedClip| {
            let frame = placed.source_frames().start as i64 + seam.window_start_frame
                - placed.start_frame();
            (placed.clip_ref.clone(), frame)
        };
        Self {
            from: at_window_start(&clips[seam.after - 1]),
            to: at_window_start(&clips[seam.after]),
            window_frames: seam.window_end_frame - seam.window_start_frame,
        }
    }
}

/// One frame of a seam's blend window: the blended pose and its body, which do not depend on the
/// path, so a path edit (or a move elsewhere) reuses them.
#[derive(Clone, Debug)]
struct BlendedFrame {
    /// Joint rotations slerped between the two clips; the root's is the blended tilt.
    pose: [Quat; JOINT_COUNT],
    body: BodyFrame,
}

impl BlendedFrame {
    fn new(
        clips: &[PlacedClip],
        bodies: &[Arc<ClipBodies>],
        skeleton: &Skeleton,
        mix: &FrameMix,
    ) -> Self {
        let source = |s: FrameSource| {
            let (clip, frame) = (s.clip_index as usize, s.source_frame as usize);
            (clips[clip].clip.pose(frame), bodies[clip].at(frame).tilt)
        };
        let ((pose_a, tilt_a), (pose_b, tilt_b)) = (source(mix.from), source(mix.to));
        let mut pose = [Quat::IDENTITY; JOINT_COUNT];
        super::blend::blend_poses(pose_a, pose_b, mix.weight, &mut pose);
        let tilt = tilt_a.slerp(tilt_b, mix.weight);
        pose[0] = tilt;
        Self {
            pose,
            body: BodyFrame::new(skeleton, tilt, &pose),
        }
    }
}

/// Everything the per-frame composition reads.
struct FrameContext<'a> {
    path: &'a FloorPath,
    clips: &'a [PlacedClip],
    analyses: &'a [Arc<ClipAnalysis>],
    bodies: &'a [Arc<ClipBodies>],
    /// Per seam in timeline order: its blended frames, and its window's first timeline frame.
    seam_blends: &'a [Arc<[BlendedFrame]>],
    seam_starts: &'a [i64],
    placements: &'a [Placement],
    first_frame: i64,
}

impl FrameContext<'_> {
    fn source(&self, clip_index: u32) -> SourceClip<'_> {
        let index = clip_index as usize;
        SourceClip {
            placed: &self.clips[index],
            analysis: &self.analyses[index],
        }
    }

    fn root_pose(&self, source: FrameSource, t: i64, cursor: &mut PathCursor) -> RootPose {
        root_pose(
            self.path,
            &self.source(source.clip_index),
            &self.placements[source.clip_index as usize],
            source.source_frame as usize,
            t,
            cursor,
        )
    }

    /// The blended frame at timeline frame `t` of a blend.
    fn blended(&self, mix: &FrameMix, t: i64) -> &BlendedFrame {
        let seam = mix.to.clip_index as usize - 1;
        &self.seam_blends[seam][(t - self.seam_starts[seam]) as usize]
    }

    /// The body of output frame `frame`, mixed as `mix`: its source frame's, or the blend's.
    fn body(&self, mix: &FrameMix, frame: usize) -> &BodyFrame {
        if mix.is_blend() {
            &self.blended(mix, self.first_frame + frame as i64).body
        } else {
            self.bodies[mix.from.clip_index as usize].at(mix.from.source_frame as usize)
        }
    }
}

/// Places a clip's root at one of its source frames, seen at timeline frame `t`.
fn root_pose(
    path: &FloorPath,
    source: &SourceClip<'_>,
    placement: &Placement,
    frame: usize,
    t: i64,
    cursor: &mut PathCursor,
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
            let arc_m =
                placement.origin_arc_m + r * (travel.progress_m[frame] - travel.progress_m[i]);
            let lateral_m = r * (travel.lateral_m[frame] - travel.lateral_m[i]);
            let at = path.sample_near(arc_m, cursor);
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
fn place_clips(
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

/// The last bake if it can be reused for `composition`, with the first output frame that must
/// be recomputed.
fn reusable(
    last: Baked,
    composition: &Composition,
    timeline: &Timeline,
    placements: &[Placement],
) -> Option<(Bake, usize)> {
    let Baked {
        bake,
        composition: previous,
        placements: previous_placements,
    } = last;
    let mut bake = bake;
    let frames = timeline.frame_count();
    // Frames are compared by output index, so a dance whose first clip moved keeps that clip's
    // frames up to its first seam. A path edit in the same step is measured in old arc positions
    // by index, which a moved start would misalign: recompute everything then.
    let path_changed = previous.path() != composition.path();
    let start_moved = bake.first_frame != timeline.first_frame;
    if previous.path().params() != composition.path().params() || (path_changed && start_moved) {
        return None;
    }
    // First frame whose mix or clip placement differs; a longer or shorter dance keeps its start.
    let mut dirty_from = bake
        .mixes
        .iter()
        .zip(&timeline.mixes)
        .position(|(a, b)| a != b)
        .unwrap_or(bake.mixes.len().min(frames));
    bake.clip.root_positions_m.resize(frames, Vec3::ZERO);
    bake.clip
        .local_rotations
        .resize(frames * JOINT_COUNT, Quat::IDENTITY);
    bake.path_arc_m.resize(frames, 0.0);
    bake.contacts.resize(frames, [false; 2]);
    bake.pins.resize(frames, [FootPin::Free; 2]);
    bake.pin_states.resize(frames, [PinState::Free; 2]);
    let clips = composition.clips();
    for (index, placed) in clips.iter().enumerate() {
        let same = previous.clips().get(index) == Some(placed)
            && previous_placements.get(index) == placements.get(index);
        if !same {
            let window_start = composition
                .seams()
                .get(index.wrapping_sub(1))
                .map_or(placed.start_frame(), |s| s.window_start_frame);
            let frame = (window_start - timeline.first_frame).max(0) as usize;
            dirty_from = dirty_from.min(frame);
            break;
        }
    }
    // A path edit: the first frame whose arc position reaches a changed control point's spans.
    let old_points = previous.path().control_points_m();
    let new_points = composition.path().control_points_m();
    if old_points.len() != new_points.len() {
        return None;
    }
    if let Some(changed) = old_points.iter().zip(new_points).position(|(a, b)| a != b) {
        let arc_m = composition
            .path()
            .arc_at_u(span_start_u(changed, new_points.len()));
        // Arc positions decrease by at most the sway of a step; ten centimetres of margin.
        let reach = bake
            .path_arc_m
            .iter()
            .position(|&s| s >= arc_m - 0.1)
            .unwrap_or(frames);
        dirty_from = dirty_from.min(reach);
    }
    Some((bake, dirty_from))
}

/// The curve parameter where the first span that control point `index` influences starts.
fn span_start_u(index: usize, control_count: usize) -> f32 {
    let spans = control_count.saturating_sub(3).max(1);
    index.saturating_sub(3) as f32 / spans as f32
}

/// Output frames per parallel chunk.
const CHUNK_FRAMES: usize = 256;

/// Recomputes output frames `from..`: roots, rotations, contacts, arc positions, then feet.
fn compose_frames(
    context: &FrameContext<'_>,
    mixes: &[FrameMix],
    from: usize,
    planting: FootPlanting,
    bake: &mut Bake,
) {
    let frames = mixes.len();
    let from = from.min(frames);
    let mut stances = vec![Stance::default(); frames - from];
    let roots = &mut bake.clip.root_positions_m[from..];
    let rotations = &mut bake.clip.local_rotations[from * JOINT_COUNT..];
    let arcs = &mut bake.path_arc_m[from..];
    let contacts = &mut bake.contacts[from..];
    roots
        .par_chunks_mut(CHUNK_FRAMES)
        .zip(rotations.par_chunks_mut(CHUNK_FRAMES * JOINT_COUNT))
        .zip(arcs.par_chunks_mut(CHUNK_FRAMES))
        .zip(contacts.par_chunks_mut(CHUNK_FRAMES))
        .zip(stances.par_chunks_mut(CHUNK_FRAMES))
        .enumerate()
        .for_each(
            |(chunk, ((((roots, rotations), arcs), contacts), stances))| {
                let start = from + chunk * CHUNK_FRAMES;
                let mut cursor = PathCursor::default();
                for (k, root) in roots.iter_mut().enumerate() {
                    let i = start + k;
                    let mix = &mixes[i];
                    let pose = &mut rotations[k * JOINT_COUNT..(k + 1) * JOINT_COUNT];
                    let composed = compose_frame(context, mix, i, pose, &mut cursor);
                    *root = composed.root_m;
                    arcs[k] = composed.arc_m;
                    let dominant = mix.dominant();
                    contacts[k] = context.analyses[dominant.clip_index as usize].contacts
                        [dominant.source_frame as usize];
                    if planting == FootPlanting::On {
                        let body = context.body(mix, i);
                        stances[k] = Stance::new(body, composed.root_m, composed.yaw);
                    }
                }
            },
        );
    if planting == FootPlanting::Off {
        bake.pins[from..].fill([FootPin::Free; 2]);
        bake.pin_states[from..].fill([PinState::Free; 2]);
        return;
    }
    let input = PinFrames {
        frames: from..frames,
        root_positions_m: &bake.clip.root_positions_m,
        contacts: &bake.contacts,
        stances: &stances,
    };
    foot_contact::pin_feet(
        &input,
        |frame| context.body(&mixes[frame], frame),
        &mut bake.clip.local_rotations,
        &mut bake.pins,
        &mut bake.pin_states,
    );
}

/// What [`compose_frame`] returns besides the pose.
struct ComposedFrame {
    /// Root position, world, metres.
    root_m: Vec3,
    /// The root's facing rotation (its world rotation is `yaw · tilt`).
    yaw: Quat,
    /// Arc position along the drawn path, metres.
    arc_m: f32,
}

/// One output frame: writes its 21 local rotations.
fn compose_frame(
    context: &FrameContext<'_>,
    mix: &FrameMix,
    frame: usize,
    out: &mut [Quat],
    cursor: &mut PathCursor,
) -> ComposedFrame {
    let t = context.first_frame + frame as i64;
    let a = context.root_pose(mix.from, t, cursor);
    if !mix.is_blend() {
        let yaw = Quat::from_rotation_y(a.facing_rad);
        out.copy_from_slice(
            context.clips[mix.from.clip_index as usize]
                .clip
                .pose(mix.from.source_frame as usize),
        );
        out[0] = yaw * context.body(mix, frame).tilt;
        return ComposedFrame {
            root_m: Vec3::new(a.ground_m.x, a.height_m, a.ground_m.y),
            yaw,
            arc_m: a.arc_m,
        };
    }
    let b = context.root_pose(mix.to, t, cursor);
    let w = mix.weight;
    let blended = context.blended(mix, t);
    let yaw = Quat::from_rotation_y(a.facing_rad + (b.facing_rad - a.facing_rad) * w);
    out.copy_from_slice(&blended.pose);
    out[0] = yaw * blended.body.tilt;
    let ground = a.ground_m.lerp(b.ground_m, w);
    ComposedFrame {
        root_m: Vec3::new(
            ground.x,
            a.height_m + (b.height_m - a.height_m) * w,
            ground.y,
        ),
        yaw,
        arc_m: a.arc_m + (b.arc_m - a.arc_m) * w,
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::synth::test_clips::clip_from_track;
    use crate::synth::travel::facing_rad;
    use crate::synth::{PathParams, Trim};

    /// A quarter circle of radius 5 m, drawn from (0, 0) heading +Z, curving towards +X.
    fn curve() -> FloorPath {
        let points: Vec<Vec2> = (0..=200)
            .map(|k| {
                let a = std::f32::consts::FRAC_PI_2 * k as f32 / 200.0;
                Vec2::new(5.0 - 5.0 * a.cos(), 5.0 * a.sin())
            })
            .collect();
        FloorPath::fit(&points, &PathParams::default()).unwrap()
    }

    /// Walks along world +X at 0.8 m/s facing its travel, swaying ±8 cm sideways.
    fn walk(seconds: f32) -> Arc<Clip> {
        Arc::new(clip_from_track(
            seconds,
            |t| {
                Vec2::new(
                    3.0 + 0.8 * t,
                    -2.0 + 0.08 * (std::f32::consts::TAU * t).sin(),
                )
            },
            |_| std::f32::consts::FRAC_PI_2,
        ))
    }

    fn spin(seconds: f32) -> Arc<Clip> {
        Arc::new(clip_from_track(
            seconds,
            |t| Vec2::new(-1.0 + 0.03 * (4.0 * t).sin(), 0.5),
            |t| 0.3 + 4.0 * t,
        ))
    }

    fn clip_ref(clip_id: i64) -> ClipRef {
        ClipRef {
            clip_id: crate::db::ClipId(clip_id),
            content_hash: format!("{clip_id:016x}"),
        }
    }

    fn ground(p: Vec3) -> Vec2 {
        Vec2::new(p.x, p.z)
    }

    #[test]
    fn a_walk_follows_the_curve_and_faces_along_it() {
        let mut composition = Composition::new("walk", curve());
        composition.add_clip(PlacedClip::new(clip_ref(1), walk(8.0), 0.0));
        let bake = Bake::new(&composition).unwrap();
        let path = composition.path();
        assert_eq!(bake.clip.frame_count(), 240);
        for (f, root) in bake.clip.root_positions_m.iter().enumerate() {
            let distance = path.distance_to_m(ground(*root));
            assert!(distance < 0.1, "frame {f}: {distance} m off the path");
            let arc = bake.path_arc_m[f];
            let heading = path.sample(arc).heading_rad;
            let facing = facing_rad(bake.clip.pose(f)[0]);
            assert!(
                wrap_angle(facing - heading).abs() < 0.05,
                "frame {f}: facing {facing} vs path {heading}"
            );
        }
        // 8 s at 0.8 m/s: 6.4 m along the 7.85 m curve; starts at the curve's start.
        assert!((bake.path_arc_m[239] - 0.8 * 239.0 / 30.0).abs() < 0.1);
        assert!(ground(bake.clip.root_positions_m[0]).length() < 0.1);
        // Height is kept.
        assert!((bake.clip.root_positions_m[100].y - 0.95).abs() < 1e-5);
    }

    #[test]
    fn a_spin_on_the_spot_stays_where_the_walk_ended() {
        let mut composition = Composition::new("walk and spin", curve());
        composition.add_clip(PlacedClip::new(clip_ref(1), walk(4.0), 0.0));
        composition.add_clip(PlacedClip::new(clip_ref(2), spin(3.0), 4.5));
        let bake = Bake::new(&composition).unwrap();
        let seam_end = (4.5 * 30.0) as usize;
        let end_of_walk = ground(bake.clip.root_positions_m[seam_end]);
        for f in seam_end..bake.clip.frame_count() {
            let drift = ground(bake.clip.root_positions_m[f]).distance(end_of_walk);
            assert!(drift < 0.1, "frame {f} drifted {drift} m");
            assert!((bake.path_arc_m[f] - bake.path_arc_m[seam_end]).abs() < 1e-4);
        }
        // The spin keeps spinning: 4 rad/s.
        let turn = wrap_angle(
            facing_rad(bake.clip.pose(seam_end + 10)[0]) - facing_rad(bake.clip.pose(seam_end)[0]),
        );
        assert!((turn - 4.0 / 3.0).abs() < 0.02, "{turn}");
    }

    #[test]
    fn seams_keep_the_root_continuous() {
        let mut composition = Composition::new("three walks", curve());
        composition.add_clip(PlacedClip::new(clip_ref(1), walk(3.0), 0.0));
        let mut trimmed = PlacedClip::new(clip_ref(2), spin(3.0), 3.0); // cut
        trimmed.trim = Trim {
            in_s: 0.5,
            out_s: Some(2.5),
        };
        composition.add_clip(trimmed);
        composition.add_clip(PlacedClip::new(clip_ref(3), walk(3.0), 5.5)); // gap 0.5 s
        composition.add_clip(PlacedClip::new(clip_ref(4), walk(3.0), 8.0)); // overlap 0.5 s
        let bake = Bake::new(&composition).unwrap();
        let roots = &bake.clip.root_positions_m;
        let worst_step = roots
            .windows(2)
            .map(|w| ground(w[1]).distance(ground(w[0])))
            .fold(0.0f32, f32::max);
        // Walking at 0.8 m/s with sway moves under 4 cm a frame; no seam may jump.
        assert!(worst_step < 0.05, "root jumps {worst_step} m in one frame");
        // Spinning at 4 rad/s turns 0.13 rad a frame. Blending the spin into a walk over 0.5 s
        // turns faster (the blend weight's slope times the facing difference), but no frame may
        // snap round.
        let (worst_frame, worst_turn) = (1..bake.clip.frame_count())
            .map(|f| {
                (
                    f,
                    bake.clip.pose(f)[0].angle_between(bake.clip.pose(f - 1)[0]),
                )
            })
            .fold((0, 0.0f32), |a, b| if b.1 > a.1 { b } else { a });
        assert!(
            worst_turn < 0.35,
            "root turns {worst_turn} rad in one frame at {worst_frame}"
        );
    }

    pub(crate) fn assert_same(a: &Bake, b: &Bake, edit: usize) {
        assert_eq!(a.mixes, b.mixes, "edit {edit}: mixes");
        let frames = a.clip.frame_count();
        assert_eq!(frames, b.clip.frame_count(), "edit {edit}: frame count");
        for f in 0..frames {
            assert_eq!(
                (a.clip.root_positions_m[f], a.path_arc_m[f], a.contacts[f]),
                (b.clip.root_positions_m[f], b.path_arc_m[f], b.contacts[f]),
                "edit {edit}: frame {f} of {frames}"
            );
            assert_eq!(a.clip.pose(f), b.clip.pose(f), "edit {edit}: frame {f}");
        }
        assert_eq!(a, b, "edit {edit}");
    }

    #[test]
    fn incremental_bakes_equal_fresh_ones() {
        let mut composition = Composition::new("edits", curve());
        for k in 0..6 {
            let clip = if k % 3 == 1 { spin(2.0) } else { walk(2.0) };
            composition.add_clip(PlacedClip::new(clip_ref(k), clip, 2.3 * k as f32));
        }
        let mut baker = Baker::new();
        baker.bake(&composition).unwrap();
        type Edit = Box<dyn Fn(&mut Composition)>;
        let mut edits: Vec<Edit> = vec![
            Box::new(|c| {
                c.set_start(3, 7.2).unwrap();
            }),
            Box::new(|c| {
                let p = c.path().control_points_m()[2] + Vec2::new(0.5, 0.0);
                c.set_control_point(2, p).unwrap();
            }),
            Box::new(|c| {
                c.set_trim(
                    4,
                    Trim {
                        in_s: 0.2,
                        out_s: None,
                    },
                )
                .unwrap();
            }),
            Box::new(|c| {
                c.set_start(5, 12.0).unwrap();
            }),
            Box::new(|c| {
                c.remove_clip(1).unwrap();
            }),
            Box::new(|c| {
                c.set_start(0, 0.4).unwrap();
            }),
        ];
        for (k, edit) in edits.drain(..).enumerate() {
            edit(&mut composition);
            let incremental = baker.bake(&composition).unwrap().clone();
            let fresh = Bake::new(&composition).unwrap();
            assert_same(&incremental, &fresh, k);
        }
    }
}
