//! Foot contacts and foot planting: detect when a foot is planted from the ankle's height and
//! speed, and pin planted feet with two-bone IK so blends and path bending do not make them skate.

use glam::{Quat, Vec2, Vec3};
use rayon::prelude::*;

use crate::motion::Clip;
use crate::motion::two_bone_ik_job::TwoBoneIkJob;
use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

/// The two leg chains, left then right: hip, knee, ankle.
pub const LEGS: [[Joint; 3]; 2] = [
    [Joint::HipLeft, Joint::KneeLeft, Joint::AnkleLeft],
    [Joint::HipRight, Joint::KneeRight, Joint::AnkleRight],
];

/// Thresholds of contact detection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParams {
    /// A planted ankle is at most this high above the foot's own standing height (the 5th
    /// percentile of its height over the clip), metres.
    pub max_lift_m: f32,
    /// A planted ankle moves slower than this over the floor, metres per second.
    pub max_speed_m_per_s: f32,
    /// Contacts shorter than this many frames are dropped, and gaps shorter than this filled.
    pub min_frames: usize,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            max_lift_m: 0.05,
            max_speed_m_per_s: 0.35,
            min_frames: 3,
        }
    }
}

/// Whether baking pins planted feet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FootPlanting {
    #[default]
    On,
    Off,
}

/// Frames after a contact over which a pinned foot eases back to where the motion puts it.
pub const RELEASE_FRAMES: usize = 6;

/// Per-frame contact flags of the two feet, `[left, right]`.
pub fn detect(clip: &Clip, params: &ContactParams) -> Vec<[bool; 2]> {
    let frames = clip.frame_count();
    let positions = clip.all_joint_positions();
    let mut planted = vec![[false; 2]; frames];
    for (side, leg) in LEGS.iter().enumerate() {
        let ankle = leg[2].index();
        let mut heights: Vec<f32> = positions.iter().map(|p| p[ankle].y).collect();
        heights.sort_by(f32::total_cmp);
        let standing_m = heights.get(frames / 20).copied().unwrap_or(0.0);
        let mut flags: Vec<bool> = (0..frames)
            .map(|f| {
                let here = positions[f][ankle];
                let (a, b) = (f.saturating_sub(1), (f + 1).min(frames - 1));
                let span_s = (b - a).max(1) as f32 / clip.fps;
                let speed = floor(positions[b][ankle] - positions[a][ankle]).length() / span_s;
                here.y - standing_m <= params.max_lift_m && speed <= params.max_speed_m_per_s
            })
            .collect();
        close_short_runs(&mut flags, true, params.min_frames);
        close_short_runs(&mut flags, false, params.min_frames);
        for (slot, flag) in planted.iter_mut().zip(flags) {
            slot[side] = flag;
        }
    }
    planted
}

/// Flips runs of `value` shorter than `min_frames` that have neighbours on both sides (filling
/// gaps inside contacts for `value = false`, dropping blips for `value = true`).
fn close_short_runs(flags: &mut [bool], value: bool, min_frames: usize) {
    let mut f = 0;
    while f < flags.len() {
        if flags[f] != value {
            f += 1;
            continue;
        }
        let start = f;
        while f < flags.len() && flags[f] == value {
            f += 1;
        }
        let inside = start > 0 && f < flags.len();
        let droppable = value || inside;
        if f - start < min_frames && droppable {
            flags[start..f].iter_mut().for_each(|x| *x = !value);
        }
    }
}

fn floor(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.z)
}

/// What foot pinning did to one foot in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FootPin {
    /// Left as the motion has it.
    #[default]
    Free,
    /// Moved by IK to its pinned position (a contact or its release).
    Pinned,
    /// Pinned, but the target was out of the leg's reach; the leg points at it.
    Unreached,
}

/// Counts of what foot pinning did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PinReport {
    /// Foot-frames moved by IK (contacts and releases), including unreached ones.
    pub pinned: usize,
    /// Foot-frames whose target was out of the leg's reach.
    pub unreached: usize,
}

impl PinReport {
    /// Counts per-frame pins.
    pub fn count(pins: &[[FootPin; 2]]) -> Self {
        let mut report = Self::default();
        for pin in pins.iter().flatten() {
            match pin {
                FootPin::Free => {}
                FootPin::Pinned => report.pinned += 1,
                FootPin::Unreached => {
                    report.pinned += 1;
                    report.unreached += 1;
                }
            }
        }
        report
    }
}

/// Pins planted feet of a motion over `frames` (a range of its frames): during each contact the
/// ankle keeps the floor position it had on the contact's first frame (its height follows the
/// motion), and for [`RELEASE_FRAMES`] after it eases back. `local_rotations` (frame-major, 21
/// per frame) are changed in place; `out_pins` says per frame what happened to each foot, and
/// `states` keeps each foot's pin after every frame, so a later call can resume at any frame
/// (from `states[frames.start - 1]`) as long as the frames before it are unchanged.
pub fn pin_feet(
    skeleton: &Skeleton,
    root_positions_m: &[Vec3],
    local_rotations: &mut [Quat],
    contacts: &[[bool; 2]],
    frames: std::ops::Range<usize>,
    out_pins: &mut [[FootPin; 2]],
    states: &mut [[PinState; 2]],
) {
    let first = frames.start;
    let count = frames.len();
    // Both legs as the motion has them, before any IK (the legs do not move each other).
    let legs: Vec<[LegPose; 2]> = frames
        .clone()
        .into_par_iter()
        .with_min_len(64)
        .map(|f| {
            let pose = &local_rotations[f * JOINT_COUNT..(f + 1) * JOINT_COUNT];
            LEGS.map(|leg| LegPose::new(skeleton, root_positions_m[f], pose, leg))
        })
        .collect();
    // Each foot's floor target per frame, from its contacts: a short sequential pass.
    let mut targets: Vec<[Option<Vec2>; 2]> = vec![[None; 2]; count];
    for side in 0..LEGS.len() {
        let mut state = first
            .checked_sub(1)
            .map_or(PinState::Free, |previous| states[previous][side]);
        for k in 0..count {
            let planted = contacts[first + k][side];
            let free = floor(legs[k][side].positions_m[2]);
            let released = |from: Vec2, frame: usize| {
                let x = frame as f32 / (RELEASE_FRAMES + 1) as f32;
                from.lerp(free, super::blend::ease_in_out(x))
            };
            let (next, target) = match (planted, state) {
                (true, PinState::Free) => (PinState::Planted(free), None),
                (true, PinState::Planted(p)) => (PinState::Planted(p), Some(p)),
                // A new contact while easing back: plant where the foot is now.
                (true, PinState::Releasing { from, frame }) => {
                    let here = released(from, frame);
                    (PinState::Planted(here), Some(here))
                }
                (false, PinState::Planted(from)) => (
                    PinState::Releasing { from, frame: 1 },
                    Some(released(from, 1)),
                ),
                (false, PinState::Releasing { from, frame }) if frame < RELEASE_FRAMES => (
                    PinState::Releasing {
                        from,
                        frame: frame + 1,
                    },
                    Some(released(from, frame + 1)),
                ),
                (false, _) => (PinState::Free, None),
            };
            state = next;
            states[first + k][side] = next;
            targets[k][side] = target;
        }
    }
    // IK, frame by frame in parallel.
    local_rotations[first * JOINT_COUNT..frames.end * JOINT_COUNT]
        .par_chunks_mut(JOINT_COUNT)
        .zip(out_pins[frames.clone()].par_iter_mut())
        .zip(targets.par_iter())
        .zip(legs.par_iter())
        .with_min_len(64)
        .for_each(|(((pose, pins), target), legs)| {
            for (side, chain) in legs.iter().enumerate() {
                let Some(target) = target[side] else {
                    pins[side] = FootPin::Free;
                    continue;
                };
                let target_m = Vec3::new(target.x, chain.positions_m[2].y, target.y);
                pins[side] = if chain.reach(target_m, pose) {
                    FootPin::Pinned
                } else {
                    FootPin::Unreached
                };
            }
        });
}

/// Where one foot is held after a frame (what [`pin_feet`] resumes from).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum PinState {
    #[default]
    Free,
    /// Held at this floor position.
    Planted(Vec2),
    /// Easing from a pinned floor position back to the motion's, `frame` of `RELEASE_FRAMES`.
    Releasing { from: Vec2, frame: usize },
}

/// World positions and rotations of one leg chain, and the root's rotation, in one pose.
#[derive(Clone, Copy, Debug)]
struct LegPose {
    leg: [Joint; 3],
    positions_m: [Vec3; 3],
    root_world: Quat,
    chain_world: [Quat; 3],
}

impl LegPose {
    fn new(skeleton: &Skeleton, root_m: Vec3, local: &[Quat], leg: [Joint; 3]) -> Self {
        let root_world = local[Joint::ROOT.index()];
        let mut position = root_m;
        let mut parent_world = root_world;
        let mut positions_m = [Vec3::ZERO; 3];
        let mut chain_world = [Quat::IDENTITY; 3];
        for (k, joint) in leg.into_iter().enumerate() {
            position += parent_world * skeleton.offset_m(joint);
            positions_m[k] = position;
            parent_world *= local[joint.index()];
            chain_world[k] = parent_world;
        }
        Self {
            leg,
            positions_m,
            root_world,
            chain_world,
        }
    }

    /// Moves the ankle to `target_m` by two-bone IK; returns whether it was within reach.
    fn reach(&self, target_m: Vec3, local: &mut [Quat]) -> bool {
        let [start_m, mid_m, end_m] = self.positions_m;
        let job = TwoBoneIkJob {
            start_m,
            mid_m,
            end_m,
            target_m,
            pole_hint: self.root_world * Vec3::Z,
            max_reach_ratio: 1.0,
        };
        let correction = job.run();
        TwoBoneIkJob::apply(
            &correction,
            self.leg,
            self.root_world,
            self.chain_world,
            local,
        );
        correction.reached
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_runs_are_closed() {
        let mut flags = vec![
            true, true, true, false, true, true, true, false, false, false, true, false,
        ];
        close_short_runs(&mut flags, true, 3);
        assert_eq!(
            flags,
            vec![
                true, true, true, false, true, true, true, false, false, false, false, false
            ]
        );
        close_short_runs(&mut flags, false, 3);
        assert_eq!(
            flags,
            vec![
                true, true, true, true, true, true, true, false, false, false, false, false
            ]
        );
    }
}
