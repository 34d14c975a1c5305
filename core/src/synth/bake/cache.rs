//! What [`Baker`] caches for incremental recomposition.
//!
//! [`Baker`] caches by [`ClipRef`] what does not depend on the path or the timing: each clip's
//! analysis (travel fit and foot contacts) and its [`BodyFrame`]s (root tilt and both legs, with
//! their IK set-up, in each played source frame's heading frame, on the output skeleton); per seam, the
//! blended poses and bodies of its window, keyed by the two clips, the source frames they are at
//! and the window's length (a path edit, or an edit elsewhere, reuses them).

use std::sync::Arc;

use glam::Quat;
use rayon::prelude::*;

use super::super::blend::{FrameMix, FrameSource, Timeline};
use super::super::composition::{ClipRef, Composition, PlacedClip, Seam};
use super::super::foot_contact::BodyFrame;
use super::{Baker, ClipAnalysis};
use crate::motion::Clip;
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// A clip's [`BodyFrame`]s over a range of its source frames.
#[derive(Debug)]
pub(super) struct ClipBodies {
    pub(super) first_frame: usize,
    pub(super) frames: Vec<BodyFrame>,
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
    pub(super) fn at(&self, frame: usize) -> &BodyFrame {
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
pub(super) struct SeamKey {
    pub(super) from: (ClipRef, i64),
    pub(super) to: (ClipRef, i64),
    window_frames: i64,
}

impl SeamKey {
    pub(super) fn new(clips: &[PlacedClip], seam: &Seam) -> Self {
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
pub(super) struct BlendedFrame {
    /// Joint rotations slerped between the two clips; the root's is the blended tilt.
    pub(super) pose: [Quat; JOINT_COUNT],
    pub(super) body: BodyFrame,
}

impl BlendedFrame {
    pub(super) fn new(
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
        super::super::blend::blend_poses(pose_a, pose_b, mix.weight, &mut pose);
        let tilt = tilt_a.slerp(tilt_b, mix.weight);
        pose[0] = tilt;
        Self {
            pose,
            body: BodyFrame::new(skeleton, tilt, &pose),
        }
    }
}

impl Baker {
    /// Each clip's [`BodyFrame`]s on the output `skeleton` in timeline order, over (at least)
    /// the source frames the timeline plays, measuring (in parallel) and caching those not
    /// measured before.
    pub(super) fn bodies(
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
    pub(super) fn seam_blends(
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
}
