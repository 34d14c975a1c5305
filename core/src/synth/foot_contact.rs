//! Foot contacts and foot planting: detect when a foot is planted from the ankle's height and
//! speed, and pin planted feet with two-bone IK so blends and path bending do not make them skate.

use glam::{Quat, Vec2, Vec3};
use rayon::prelude::*;

use crate::motion::two_bone_ik_job::{TwoBoneChain, TwoBoneIkCorrection, TwoBoneIkJob};
use crate::motion::{Clip, fk};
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
    let mut planted = vec![[false; 2]; frames];
    for (side, leg) in LEGS.iter().enumerate() {
        let ankle = leg[2];
        let positions: Vec<Vec3> = (0..frames)
            .map(|f| {
                fk::joint_position(
                    &clip.skeleton,
                    clip.root_positions_m[f],
                    clip.pose(f),
                    ankle,
                )
            })
            .collect();
        let mut heights: Vec<f32> = positions.iter().map(|p| p.y).collect();
        // The 5th percentile: selecting it gives the value a full sort would.
        let standing_m = if heights.is_empty() {
            0.0
        } else {
            *heights
                .select_nth_unstable_by(frames / 20, f32::total_cmp)
                .1
        };
        let mut flags: Vec<bool> = (0..frames)
            .map(|f| {
                let here = positions[f];
                let (a, b) = (f.saturating_sub(1), (f + 1).min(frames - 1));
                let span_s = (b - a).max(1) as f32 / clip.fps;
                let speed = floor(positions[b] - positions[a]).length() / span_s;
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

/// Where one frame of a motion stands, as far as planting its feet is concerned.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stance {
    /// The root's facing, a rotation about +Y: the root's world rotation is `yaw · tilt`
    /// ([`BodyFrame::tilt`]).
    pub yaw: Quat,
    /// Floor positions of the ankles as the motion has them (before pinning), `[left, right]`.
    pub free_ankles_m: [Vec2; 2],
}

impl Stance {
    /// The stance of a body whose root is at `root_m`, facing `yaw`.
    pub fn new(body: &BodyFrame, root_m: Vec3, yaw: Quat) -> Self {
        Self {
            yaw,
            free_ankles_m: body
                .legs
                .map(|leg| floor(root_m + yaw * leg.chain_world_m[2])),
        }
    }
}

/// The frames of a motion to plant the feet of, and what planting reads of the whole motion.
#[derive(Clone, Debug)]
pub struct PinFrames<'a> {
    /// Frames to plant (later calls resume where earlier ones left off).
    pub frames: std::ops::Range<usize>,
    /// Root positions of every frame of the motion, world, metres.
    pub root_positions_m: &'a [Vec3],
    /// Planted feet of every frame, `[left, right]`.
    pub contacts: &'a [[bool; 2]],
    /// One per frame of `frames`.
    pub stances: &'a [Stance],
}

/// Pins planted feet over `input.frames`: during each contact the ankle keeps the floor position
/// it had on the contact's first frame (its height follows the motion), and for
/// [`RELEASE_FRAMES`] after it eases back. `body_at(frame)` gives a frame's [`BodyFrame`] (of
/// its pose before pinning). `local_rotations` (frame-major, 21 per frame) are
/// changed in place; `out_pins` says per frame what happened to each foot, and `states` keeps
/// each foot's pin after every frame, so a later call can resume at any frame (from
/// `states[frames.start - 1]`) as long as the frames before it are unchanged.
pub fn pin_feet<'b>(
    input: &PinFrames<'_>,
    body_at: impl Fn(usize) -> &'b BodyFrame + Sync,
    local_rotations: &mut [Quat],
    out_pins: &mut [[FootPin; 2]],
    states: &mut [[PinState; 2]],
) {
    let frames = input.frames.clone();
    let first = frames.start;
    debug_assert_eq!(input.stances.len(), frames.len());
    // Each foot's floor target per frame, from its contacts: a short sequential pass.
    let mut targets: Vec<[Option<Vec2>; 2]> = vec![[None; 2]; frames.len()];
    for side in 0..LEGS.len() {
        let mut state = first
            .checked_sub(1)
            .map_or(PinState::Free, |previous| states[previous][side]);
        for (k, stance) in input.stances.iter().enumerate() {
            let planted = input.contacts[first + k][side];
            let free = stance.free_ankles_m[side];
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
    // IK in parallel batches: each batch gathers its planted legs, then solves them in one tight
    // loop of independent solves (whose square roots and divisions the processor overlaps,
    // where solving frame by frame waits on each in turn), then applies them.
    local_rotations[first * JOINT_COUNT..frames.end * JOINT_COUNT]
        .par_chunks_mut(IK_BATCH_FRAMES * JOINT_COUNT)
        .zip(out_pins[frames.clone()].par_chunks_mut(IK_BATCH_FRAMES))
        .zip(targets.par_chunks(IK_BATCH_FRAMES))
        .zip(input.stances.par_chunks(IK_BATCH_FRAMES))
        .enumerate()
        .for_each_init(
            || (Vec::new(), Vec::new()),
            |(legs, corrections), (batch, (((poses, pins), targets), stances))| {
                let batch_first = first + batch * IK_BATCH_FRAMES;
                legs.clear();
                for (k, ((pins, target), stance)) in
                    pins.iter_mut().zip(targets).zip(stances).enumerate()
                {
                    *pins = [FootPin::Free; 2];
                    if target.iter().all(Option::is_none) {
                        continue;
                    }
                    let frame = batch_first + k;
                    let body = body_at(frame);
                    for (side, target) in target.iter().enumerate() {
                        let Some(target_m) = target else { continue };
                        let root_m = input.root_positions_m[frame];
                        match body.leg_to_pin(side, *target_m, root_m, stance.yaw) {
                            Some(leg) => legs.push((k, leg)),
                            None => pins[side] = FootPin::Unreached,
                        }
                    }
                }
                corrections.clear();
                corrections.extend(legs.iter().map(|(_, leg)| leg.solve()));
                for ((k, leg), correction) in legs.iter().zip(corrections.iter()) {
                    let pose = &mut poses[k * JOINT_COUNT..(k + 1) * JOINT_COUNT];
                    pins[*k][leg.side] = leg.apply(correction, pose);
                }
            },
        );
}

/// Output frames per batch of IK solves.
const IK_BATCH_FRAMES: usize = 64;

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

/// Both legs of one pose in its *heading frame* — the root at the origin and its facing turned
/// to zero, so what is left of its rotation is its tilt. Nothing here depends on where a dance
/// puts the pose, so a clip's body frames are measured once per source frame and reused by every
/// bake, whatever the path and timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyFrame {
    /// The root's rotation in the heading frame (its world rotation without the facing yaw).
    pub tilt: Quat,
    legs: [LegChain; 2],
}

/// One leg chain (hip, knee, ankle) of a [`BodyFrame`], in its heading frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LegChain {
    /// `None` when a bone has zero length (the foot is then never moved).
    ik: Option<TwoBoneChain>,
    chain_world_m: [Vec3; 3],
    /// Rotations of the three joints in the heading frame.
    chain_world: [Quat; 3],
}

impl BodyFrame {
    /// Measures a pose on `skeleton` whose root's rotation without its facing is `tilt` (the
    /// pose's own root rotation, `local[0]`, is not read).
    pub fn new(skeleton: &Skeleton, tilt: Quat, local: &[Quat]) -> Self {
        let legs = LEGS.map(|leg| {
            let mut position = Vec3::ZERO;
            let mut parent_world = tilt;
            let mut chain_world_m = [Vec3::ZERO; 3];
            let mut chain_world = [Quat::IDENTITY; 3];
            for (k, joint) in leg.into_iter().enumerate() {
                position += parent_world * skeleton.offset_m(joint);
                chain_world_m[k] = position;
                parent_world *= local[joint.index()];
                chain_world[k] = parent_world;
            }
            let [start_m, mid_m, end_m] = chain_world_m;
            LegChain {
                ik: TwoBoneChain::new(start_m, mid_m, end_m, tilt * Vec3::Z),
                chain_world_m,
                chain_world,
            }
        });
        Self { tilt, legs }
    }

    /// The IK problem of moving foot `side`'s ankle to the floor position `target_m` (world), at
    /// the height the motion gives it, for a root at `root_m` facing `yaw`; `None` when the leg
    /// has a zero-length bone (the foot cannot be moved).
    fn leg_to_pin(
        &self,
        side: usize,
        target_m: Vec2,
        root_m: Vec3,
        yaw: Quat,
    ) -> Option<LegToPin<'_>> {
        let leg = &self.legs[side];
        let ik = leg.ik.as_ref()?;
        let mut target_in_heading_m =
            yaw.inverse() * Vec3::new(target_m.x - root_m.x, 0.0, target_m.y - root_m.z);
        target_in_heading_m.y = ik.end_m().y;
        Some(LegToPin {
            side,
            body: self,
            ik,
            target_in_heading_m,
        })
    }
}

/// One leg of a [`BodyFrame`] to move by IK to a target in the body's heading frame.
struct LegToPin<'b> {
    side: usize,
    body: &'b BodyFrame,
    ik: &'b TwoBoneChain,
    target_in_heading_m: Vec3,
}

impl LegToPin<'_> {
    fn solve(&self) -> TwoBoneIkCorrection {
        self.ik.solve(self.target_in_heading_m, 1.0)
    }

    /// Turns the leg's joints in the pose's local rotations by a correction from
    /// [`Self::solve`]; returns what happened to the foot.
    fn apply(&self, correction: &TwoBoneIkCorrection, local: &mut [Quat]) -> FootPin {
        let leg = &self.body.legs[self.side];
        TwoBoneIkJob::apply(
            correction,
            LEGS[self.side],
            self.body.tilt,
            leg.chain_world,
            local,
        );
        if correction.reached {
            FootPin::Pinned
        } else {
            FootPin::Unreached
        }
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
