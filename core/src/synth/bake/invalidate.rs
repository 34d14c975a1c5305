//! Which output frames an edit invalidates.
//!
//! The baker keeps the last bake, and after an edit recomputes only the output frames whose
//! inputs changed. An output frame is computed from its [`FrameMix`] (which source frames of
//! which clips, and the blend weight), the placements of those clips as seen at its timeline
//! frame, the drawn path, and the planted feet carried in from the frame before. So a frame is
//! reused when an old frame had the same mix, the same clips placed the same way, and the same
//! pins before it:
//!
//! - the *head*, by output index: frames before the first one an edit reaches (an edit of clip
//!   `k` changes nothing before clip `k`'s first blend window, a control-point edit nothing
//!   before the first frame whose arc position reaches the edited spans);
//! - the *tail*, by timeline frame: frames after the last one an edit reaches, however far the
//!   dance's first frame moved. Moving the first clip shifts every output index but often
//!   changes only a seam and the release of the next clip's alignment: later clips chain from
//!   where the previous one is at each window start, which a move that keeps those source frames
//!   leaves where it was.
//!
//! Between them the frames are recomputed, and on past the tail's start while the feet planted
//! there differ from the old bake's ([`super::composite`]).

use glam::{Quat, Vec3};

use super::super::blend::{FrameMix, Timeline};
use super::super::composition::{Composition, PlacedClip};
use super::super::foot_contact::{FootPin, PinState};
use super::placement::Placement;
use super::{Bake, Baked};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// The last bake laid out for a new composition, with what must be recomputed.
#[derive(Debug)]
pub(super) struct Reuse {
    /// The old frames at their new output indices (the head in place, the tail moved).
    pub(super) bake: Bake,
    /// Output frames to recompute: from the end of the head to the start of the tail.
    pub(super) dirty: std::ops::Range<usize>,
    /// The pins the old bake carried into the tail's first frame: the tail stands as it is once
    /// the recomputed frames end with the same.
    pub(super) tail_pins_before: [PinState; 2],
}

/// One side of the comparison: a timeline, its clips and their placements.
struct Side<'a> {
    mixes: &'a [FrameMix],
    first_frame: i64,
    clips: &'a [PlacedClip],
    placements: &'a [Placement],
}

/// The last bake if it can be reused for `composition` (on the output `skeleton`), laid out for
/// it.
pub(super) fn reusable(
    last: Baked,
    composition: &Composition,
    timeline: &Timeline,
    placements: &[Placement],
    skeleton: &Skeleton,
) -> Option<Reuse> {
    let Baked {
        mut bake,
        composition: previous,
        placements: previous_placements,
        ..
    } = last;
    let frames = timeline.frame_count();
    // A path edit in the same step as a moved start is measured in old arc positions by index,
    // which the move would misalign: recompute everything then.
    let path_changed = previous.path() != composition.path();
    let start_moved = bake.first_frame != timeline.first_frame;
    if previous.path().params() != composition.path().params()
        || (path_changed && start_moved)
        || bake.clip.skeleton != *skeleton
    {
        return None;
    }
    let old = Side {
        mixes: &bake.mixes,
        first_frame: bake.first_frame,
        clips: previous.clips(),
        placements: &previous_placements,
    };
    let new = Side {
        mixes: &timeline.mixes,
        first_frame: timeline.first_frame,
        clips: composition.clips(),
        placements,
    };
    let same_clips: Vec<ClipMatch> = (0..new.clips.len())
        .map(|c| ClipMatch::new(&new, &old, c))
        .collect();
    let agrees =
        |frame: usize, old_frame: usize| frames_agree(&new, frame, &old, old_frame, &same_clips);
    let old_frames = old.mixes.len();
    let mut head = (0..frames.min(old_frames))
        .position(|f| !agrees(f, f))
        .unwrap_or(frames.min(old_frames));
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
        head = head.min(reach);
    }
    // The tail: the longest run of last frames that agree with old frames at the same timeline
    // frame (none across a path edit, which moves every frame after it).
    let shift = timeline.first_frame - bake.first_frame;
    let old_frame = |frame: usize| {
        usize::try_from(frame as i64 + shift)
            .ok()
            .filter(|&f| f < old_frames)
    };
    let tail = if path_changed {
        frames
    } else {
        (head..frames)
            .rev()
            .find(|&f| old_frame(f).is_none_or(|old_f| !agrees(f, old_f)))
            .map_or(head, |f| f + 1)
    };
    let tail_pins_before = match tail.checked_add_signed(shift as isize - 1) {
        Some(before) if tail < frames => bake.pin_states[before],
        _ => [PinState::Free; 2],
    };
    let moved_tail = (tail < frames).then_some((tail, shift as isize));
    relayout(
        &mut bake.clip.root_positions_m,
        1,
        moved_tail,
        frames,
        Vec3::ZERO,
    );
    relayout(
        &mut bake.clip.local_rotations,
        JOINT_COUNT,
        moved_tail,
        frames,
        Quat::IDENTITY,
    );
    relayout(&mut bake.path_arc_m, 1, moved_tail, frames, 0.0);
    relayout(&mut bake.contacts, 1, moved_tail, frames, [false; 2]);
    relayout(&mut bake.pins, 1, moved_tail, frames, [FootPin::Free; 2]);
    relayout(
        &mut bake.pin_states,
        1,
        moved_tail,
        frames,
        [PinState::Free; 2],
    );
    Some(Reuse {
        bake,
        dirty: head..tail,
        tail_pins_before,
    })
}

/// How clip `clip` of the new composition compares with the old one's.
#[derive(Clone, Copy, PartialEq)]
enum ClipMatch {
    /// Another source clip, or placed otherwise.
    Different,
    /// The same source clip placed the same way but for its root alignment.
    AlignedOtherwise,
    /// The same source clip placed identically.
    Same,
}

impl ClipMatch {
    fn new(new: &Side<'_>, old: &Side<'_>, clip: usize) -> Self {
        let (Some(a), Some(b)) = (new.clips.get(clip), old.clips.get(clip)) else {
            return Self::Different;
        };
        let (Some(p), Some(q)) = (new.placements.get(clip), old.placements.get(clip)) else {
            return Self::Different;
        };
        if a.clip_ref != b.clip_ref || !p.same_but_alignment(q) {
            Self::Different
        } else if p == q {
            Self::Same
        } else {
            Self::AlignedOtherwise
        }
    }
}

/// Whether output frame `frame` of `new` computes what `old_frame` of `old` did (given the same
/// pins before it): the same mix, of the same clips, whose alignments leave the same share.
fn frames_agree(
    new: &Side<'_>,
    frame: usize,
    old: &Side<'_>,
    old_frame: usize,
    same_clips: &[ClipMatch],
) -> bool {
    let mix = &new.mixes[frame];
    if *mix != old.mixes[old_frame] {
        return false;
    }
    let (t, old_t) = (
        new.first_frame + frame as i64,
        old.first_frame + old_frame as i64,
    );
    [mix.from.clip_index, mix.to.clip_index].iter().all(|&c| {
        let c = c as usize;
        match same_clips[c] {
            ClipMatch::Different => false,
            ClipMatch::Same if t == old_t => true,
            _ => new.placements[c].aligned_alike(t, &old.placements[c], old_t),
        }
    })
}

/// Lays a per-frame array (`stride` values a frame) out for `frames` output frames: the head
/// stays by index, and with `tail = Some((from, shift))` output frames `from..` take the old
/// frames `from + shift..`. Other new frames get `fill` (they are recomputed).
fn relayout<T: Copy>(
    values: &mut Vec<T>,
    stride: usize,
    tail: Option<(usize, isize)>,
    frames: usize,
    fill: T,
) {
    if let Some((from, shift)) = tail {
        let source = from.saturating_add_signed(shift) * stride;
        let count = (frames - from) * stride;
        values.resize(values.len().max(frames * stride), fill);
        values.copy_within(source..source + count, from * stride);
    }
    values.resize(frames * stride, fill);
}

/// The curve parameter where the first span that control point `index` influences starts.
fn span_start_u(index: usize, control_count: usize) -> f32 {
    let spans = control_count.saturating_sub(3).max(1);
    index.saturating_sub(3) as f32 / spans as f32
}
