//! Which output frames an edit invalidates.
//!
//! The baker keeps the last bake, and after an edit recomputes only output frames from the first
//! frame the edit can reach: an edit of clip `k` (move, trim, replace) changes nothing before clip
//! `k`'s first blend window, and a control-point edit nothing before the first frame whose arc
//! position reaches the edited spans.

use glam::{Quat, Vec3};

use super::super::blend::Timeline;
use super::super::composition::Composition;
use super::super::foot_contact::{FootPin, PinState};
use super::placement::Placement;
use super::{Bake, Baked};
use crate::skeleton::JOINT_COUNT;

/// The last bake if it can be reused for `composition`, with the first output frame that must
/// be recomputed.
pub(super) fn reusable(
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
