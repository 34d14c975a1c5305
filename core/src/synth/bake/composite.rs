//! Composing output frames.
//!
//! The frames an edit reaches ([`super::invalidate`]) do change — later clips continue from where
//! earlier ones end, so their roots move along the path by other than a rigid motion and their
//! pinned feet need new IK — and are recomputed in parallel chunks, each frame re-mapping its
//! root along the path (one arc-length lookup that walks on from the previous frame's) and
//! solving IK against its cached legs.

use std::sync::Arc;

use glam::{Quat, Vec3};
use rayon::prelude::*;

use super::super::blend::{FrameMix, FrameSource};
use super::super::composition::PlacedClip;
use super::super::foot_contact::{
    self, BodyFrame, FootPin, FootPlanting, PinFrames, PinState, Stance,
};
use super::super::path::{FloorPath, PathCursor, PathSample};
use super::cache::{BlendedFrame, ClipBodies};
use super::placement::{Placement, RootPose, SourceClip, root_pose_sampled, travel_arc_m};
use super::{Bake, ClipAnalysis};
use crate::skeleton::JOINT_COUNT;

/// Everything the per-frame composition reads.
pub(super) struct FrameContext<'a> {
    pub(super) path: &'a FloorPath,
    pub(super) clips: &'a [PlacedClip],
    pub(super) analyses: &'a [Arc<ClipAnalysis>],
    pub(super) bodies: &'a [Arc<ClipBodies>],
    /// Per seam in timeline order: its blended frames, and its window's first timeline frame.
    pub(super) seam_blends: &'a [Arc<[BlendedFrame]>],
    pub(super) seam_starts: &'a [i64],
    pub(super) placements: &'a [Placement],
    pub(super) first_frame: i64,
}

impl FrameContext<'_> {
    pub(super) fn source(&self, clip_index: u32) -> SourceClip<'_> {
        let index = clip_index as usize;
        SourceClip {
            placed: &self.clips[index],
            analysis: &self.analyses[index],
        }
    }

    /// [`root_pose_sampled`] of a mixed source frame, seen at timeline frame `t`.
    fn root_pose(
        &self,
        source: FrameSource,
        t: i64,
        sample: impl FnOnce(f32) -> PathSample,
    ) -> RootPose {
        root_pose_sampled(
            &self.source(source.clip_index),
            &self.placements[source.clip_index as usize],
            source.source_frame as usize,
            t,
            sample,
        )
    }

    /// The arc positions at which output frame mixed as `mix` samples the path (see
    /// [`travel_arc_m`]), in the order [`compose_frame`] samples them.
    fn travel_arcs_m(&self, mix: &FrameMix) -> impl Iterator<Item = f32> {
        let sources = if mix.is_blend() {
            [Some(mix.from), Some(mix.to)]
        } else {
            [Some(mix.from), None]
        };
        sources.into_iter().flatten().filter_map(|source| {
            let index = source.clip_index as usize;
            travel_arc_m(
                &self.source(source.clip_index),
                &self.placements[index],
                source.source_frame as usize,
            )
        })
    }

    /// The blended frame at timeline frame `t` of a blend.
    pub(super) fn blended(&self, mix: &FrameMix, t: i64) -> &BlendedFrame {
        let seam = mix.to.clip_index as usize - 1;
        &self.seam_blends[seam][(t - self.seam_starts[seam]) as usize]
    }

    /// The body of output frame `frame`, mixed as `mix`: its source frame's, or the blend's.
    pub(super) fn body(&self, mix: &FrameMix, frame: usize) -> &BodyFrame {
        if mix.is_blend() {
            &self.blended(mix, self.first_frame + frame as i64).body
        } else {
            self.bodies[mix.from.clip_index as usize].at(mix.from.source_frame as usize)
        }
    }
}

/// Output frames per parallel chunk.
const CHUNK_FRAMES: usize = 256;

/// Output frames recomputed at a time past a reused tail's start while the feet planted there
/// differ from the old bake's: about a contact.
const CATCH_UP_FRAMES: usize = 16;

/// Recomputes the `dirty` output frames, and on past them until the feet are planted as the
/// reused frames after them had them (`pins_after`: the old pins before the first reused frame).
/// Returns the frames recomputed.
pub(super) fn compose_dirty_frames(
    context: &FrameContext<'_>,
    mixes: &[FrameMix],
    dirty: std::ops::Range<usize>,
    pins_after: [PinState; 2],
    planting: FootPlanting,
    bake: &mut Bake,
) -> std::ops::Range<usize> {
    let frames = mixes.len();
    let start = dirty.start;
    let (mut frames_to_compose, mut expected) = (dirty, pins_after);
    loop {
        compose_frames(context, mixes, frames_to_compose.clone(), planting, bake);
        let end = frames_to_compose.end;
        if end >= frames || pins_before(&bake.pin_states, end) == expected {
            return start..end;
        }
        // A foot planted elsewhere than before carries on into the reused frames: recompute them
        // until its contact and release are over.
        frames_to_compose = end..(end + CATCH_UP_FRAMES).min(frames);
        expected = pins_before(&bake.pin_states, frames_to_compose.end);
    }
}

/// The pins carried into output frame `frame`.
fn pins_before(states: &[[PinState; 2]], frame: usize) -> [PinState; 2] {
    frame
        .checked_sub(1)
        .map_or([PinState::Free; 2], |before| states[before])
}

/// Recomputes output frames `frames`: roots, rotations, contacts, arc positions, then feet.
fn compose_frames(
    context: &FrameContext<'_>,
    mixes: &[FrameMix],
    frames: std::ops::Range<usize>,
    planting: FootPlanting,
    bake: &mut Bake,
) {
    let from = frames.start;
    let mut stances = vec![Stance::default(); frames.len()];
    let roots = &mut bake.clip.root_positions_m[frames.clone()];
    let rotations = &mut bake.clip.local_rotations[from * JOINT_COUNT..frames.end * JOINT_COUNT];
    let arcs = &mut bake.path_arc_m[frames.clone()];
    let contacts = &mut bake.contacts[frames.clone()];
    roots
        .par_chunks_mut(CHUNK_FRAMES)
        .zip(rotations.par_chunks_mut(CHUNK_FRAMES * JOINT_COUNT))
        .zip(arcs.par_chunks_mut(CHUNK_FRAMES))
        .zip(contacts.par_chunks_mut(CHUNK_FRAMES))
        .zip(stances.par_chunks_mut(CHUNK_FRAMES))
        .enumerate()
        .for_each_init(
            Vec::new,
            |path_samples, (chunk, ((((roots, rotations), arcs), contacts), stances))| {
                let start = from + chunk * CHUNK_FRAMES;
                // The chunk's path lookups first, in one loop of independent lookups (which the
                // processor overlaps, where between the rest of each frame it waits on each).
                let mut cursor = PathCursor::default();
                path_samples.clear();
                path_samples.extend(
                    mixes[start..start + roots.len()]
                        .iter()
                        .flat_map(|mix| context.travel_arcs_m(mix))
                        .map(|arc_m| context.path.sample_near(arc_m, &mut cursor)),
                );
                let mut path_samples = path_samples.iter();
                // One sample was taken per lookup the frames make, so the batch never runs short;
                // if it did, sampling afresh gives the same sample.
                let mut sample = |arc_m| {
                    path_samples
                        .next()
                        .copied()
                        .unwrap_or_else(|| context.path.sample(arc_m))
                };
                for (k, root) in roots.iter_mut().enumerate() {
                    let i = start + k;
                    let mix = &mixes[i];
                    let pose = &mut rotations[k * JOINT_COUNT..(k + 1) * JOINT_COUNT];
                    let composed = compose_frame(context, mix, i, pose, &mut sample);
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
        bake.pins[frames.clone()].fill([FootPin::Free; 2]);
        bake.pin_states[frames].fill([PinState::Free; 2]);
        return;
    }
    let input = PinFrames {
        frames,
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
    pub(super) yaw: Quat,
    /// Arc position along the drawn path, metres.
    pub(super) arc_m: f32,
}

/// One output frame: writes its 21 local rotations. `sample` gives the path samples at the
/// frame's [`FrameContext::travel_arcs_m`], in order.
fn compose_frame(
    context: &FrameContext<'_>,
    mix: &FrameMix,
    frame: usize,
    out: &mut [Quat],
    sample: &mut impl FnMut(f32) -> PathSample,
) -> ComposedFrame {
    let t = context.first_frame + frame as i64;
    let a = context.root_pose(mix.from, t, &mut *sample);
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
    let b = context.root_pose(mix.to, t, sample);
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
