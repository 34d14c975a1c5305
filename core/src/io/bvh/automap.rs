//! A retarget map for a skeleton no preset knows, from its joint names and its shape.
//!
//! How it works:
//! 1. The hips are where two legs and a spine meet: the shallowest joint with at least three
//!    child chains of two or more bones (a joint named hips or pelvis wins a tie), so an extra
//!    root above them (`joint_Root`, `Reference`, `Bip01`) folds away.
//! 2. Of the hips' chains, the one leading to a head (by name, else the largest) is the spine and
//!    the two with the most leg names (else the largest) are the legs. The spine is followed up to
//!    the first joint where three chains leave (or a named neck or head): there the arms branch off
//!    and the remaining chain (by name, else the smallest) leads to the head.
//! 3. Along each limb the joints are matched, in order, to the slots clavicle, upper arm, forearm,
//!    hand (or thigh, shin, foot, toe) by what their names say ([`name_meaning`]), maximising
//!    the summed match (so Mixamo's `LeftShoulder` before `LeftArm` is a clavicle, SMPL's
//!    `L_Shoulder` after `L_Collar` an upper arm). A limb whose names do not fill its three main
//!    slots is matched by shape instead: its two longest consecutive bones are the upper and
//!    lower limb.
//! 4. Sides come from the names; where both limbs of a pair say nothing (or the same side) the
//!    body's left (up × forward, forward being where the feet point) decides.
//! 5. The canonical points follow the presets' conventions: SpineShoulder halfway between the
//!    upper arms, SpineMid the spine joint halfway up, Neck the joint below the head, hands at
//!    the middle (else index, else first) finger's base or the hand's End Site, feet at the toe or
//!    the ankle's End Site.
//!
//! Each canonical joint gets a confidence in [0, 1]: 1 where a name says it and the shape agrees,
//! less where only the shape says it or the two disagree; a limb that only its shape places is
//! below [`CONFIDENT_RATIO`], so the user sees the map before it is used.

use glam::{Quat, Vec3};

use super::parse::BvhFile;
use super::pose::frame_pose;
use crate::skeleton::names::{BodyPart, NameMeaning, Side, name_meaning};
use crate::skeleton::retarget::{RetargetMap, SourcePoint};
use crate::skeleton::{JOINT_COUNT, Joint};

/// Below this overall confidence a mapping should be shown to the user before it is used.
pub const CONFIDENT_RATIO: f32 = 0.6;

/// The confidence of a limb matched by shape where some of its names say a part (SMPL's
/// `L_Wrist`, `L_Hand`: too many hands for the slots).
const SHAPE_RATIO: f32 = 0.6;

/// The confidence of a limb matched by its bone lengths alone, none of its names saying a part:
/// below [`CONFIDENT_RATIO`], because the two longest consecutive bones can be the wrong two
/// (renamed to opaque names, CMU subject 93's long clavicles take the upper arms' place).
const SHAPE_ONLY_RATIO: f32 = 0.5;

/// The name an automatic map has in reports.
pub const AUTO_MAP_NAME: &str = "auto";

/// An automatic retarget map and how sure it is of each joint.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoMap {
    pub map: RetargetMap,
    /// Confidence of each canonical joint's point, in [0, 1], indexed by [`Joint::index`].
    pub confidence_ratio: [f32; JOINT_COUNT],
}

impl AutoMap {
    /// The least sure joint and its confidence.
    pub fn weakest(&self) -> (Joint, f32) {
        Joint::ALL
            .into_iter()
            .map(|j| (j, self.confidence_ratio[j.index()]))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((Joint::ROOT, 0.0))
    }

    /// Whether the map may be used without showing it to the user: its least sure joint is at
    /// least [`CONFIDENT_RATIO`].
    pub fn is_confident(&self) -> bool {
        self.weakest().1 >= CONFIDENT_RATIO
    }
}

/// Why no automatic map was found.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum AutoMapError {
    #[error("no joint where two legs and a spine meet (the hips)")]
    NoHips,
    #[error("no joint above the hips {hips:?} where two arms and a neck branch off")]
    NoShoulders { hips: String },
    #[error("the {limb} from {start:?} has {joints} joint(s), too few for its bones")]
    ShortLimb {
        limb: &'static str,
        start: String,
        joints: usize,
    },
}

/// The source skeleton as the mapper sees it.
struct Source<'a> {
    file: &'a BvhFile,
    children: Vec<Vec<usize>>,
    /// Bones on the longest chain below each joint (0 for a leaf).
    height: Vec<usize>,
    /// Joints in each joint's subtree, itself included.
    subtree_size: Vec<usize>,
    depth: Vec<usize>,
    meaning: Vec<NameMeaning>,
    positions: Vec<Vec3>,
    rotations: Vec<Quat>,
    /// Largest distance of a joint from the root: the scale for "coincides".
    body_size: f32,
}

impl<'a> Source<'a> {
    fn new(file: &'a BvhFile, frame: usize) -> Self {
        let n = file.joints.len();
        let mut children = vec![Vec::new(); n];
        let mut depth = vec![0; n];
        for (j, joint) in file.joints.iter().enumerate() {
            if let Some(p) = joint.parent {
                children[p].push(j);
                depth[j] = depth[p] + 1;
            }
        }
        let (mut height, mut subtree_size) = (vec![0; n], vec![1; n]);
        // Parents come before children in the file, so a reverse pass sees children first.
        for j in (0..n).rev() {
            if let Some(p) = file.joints[j].parent {
                height[p] = height[p].max(height[j] + 1);
                subtree_size[p] += subtree_size[j];
            }
        }
        let (positions, rotations) = frame_pose(file, frame);
        let body_size = positions
            .iter()
            .map(|p| p.distance(positions[0]))
            .fold(0.0f32, f32::max);
        Self {
            file,
            children,
            height,
            subtree_size,
            depth,
            meaning: file.joints.iter().map(|j| name_meaning(&j.name)).collect(),
            positions,
            rotations,
            body_size,
        }
    }

    fn name(&self, joint: usize) -> String {
        self.file.joints[joint].name.clone()
    }

    fn part(&self, joint: usize) -> Option<BodyPart> {
        self.meaning[joint].part
    }

    fn subtree(&self, joint: usize) -> Vec<usize> {
        let mut out = vec![joint];
        let mut i = 0;
        while let Some(&j) = out.get(i) {
            out.extend(&self.children[j]);
            i += 1;
        }
        out
    }

    fn count_parts(&self, joint: usize, parts: &[BodyPart]) -> usize {
        self.subtree(joint)
            .into_iter()
            .filter(|&j| self.part(j).is_some_and(|p| parts.contains(&p)))
            .count()
    }

    /// From `start` down the child with the longest chain below it, to a leaf.
    fn chain(&self, start: usize) -> Vec<usize> {
        let mut chain = vec![start];
        let mut at = start;
        while let Some(&next) = self.children[at]
            .iter()
            .max_by_key(|&&c| (self.height[c], std::cmp::Reverse(c)))
        {
            chain.push(next);
            at = next;
        }
        chain
    }

    fn end_site(&self, joint: usize) -> Option<Vec3> {
        let end = self.file.joints[joint].end_site?;
        Some(self.positions[joint] + self.rotations[joint] * end)
    }

    fn coincides(&self, a: Vec3, b: Vec3) -> bool {
        a.distance(b) <= 1e-3 * self.body_size
    }
}

/// A limb's joints matched to its slots, with how sure the match is.
struct Limb {
    /// Source joint per slot (clavicle/upper/fore/hand, or thigh/shin/foot/toe).
    slots: [Option<usize>; 4],
    confidence_ratio: f32,
    side: Side,
    side_confidence_ratio: f32,
}

/// How well a name's part fits each slot of an arm or leg.
fn slot_score(part: Option<BodyPart>, arm: bool) -> [f32; 4] {
    use BodyPart::*;
    match (part, arm) {
        (Some(Clavicle), true) => [1.0, 0.0, 0.0, 0.0],
        (Some(Shoulder), true) => [0.5, 0.5, 0.0, 0.0],
        (Some(UpperArm), true) => [0.0, 1.0, 0.0, 0.0],
        (Some(ForeArm), true) => [0.0, 0.0, 1.0, 0.0],
        (Some(Hand), true) => [0.0, 0.0, 0.0, 1.0],
        (Some(UpperLeg), false) => [1.0, 0.0, 0.0, 0.0],
        (Some(LowerLeg), false) => [0.0, 1.0, 0.0, 0.0],
        // SMPL's L_Ankle then L_Foot: the second foot word is the toe.
        (Some(Foot), false) => [0.0, 0.0, 1.0, 0.3],
        (Some(Toe), false) => [0.0, 0.0, 0.0, 1.0],
        _ => [0.0; 4],
    }
}

/// The order-keeping assignment of chain joints to slots with the largest summed score.
fn match_slots(scores: &[[f32; 4]]) -> ([Option<usize>; 4], [f32; 4]) {
    let n = scores.len();
    // best[i][s]: the best total using joints i.. and slots s..
    let mut best = vec![[0.0f32; 5]; n + 1];
    for i in (0..n).rev() {
        for s in (0..4).rev() {
            let take = scores[i][s] + best[i + 1][s + 1];
            best[i][s] = take.max(best[i + 1][s]).max(best[i][s + 1]);
        }
    }
    let (mut slots, mut slot_scores) = ([None; 4], [0.0; 4]);
    let (mut i, mut s) = (0, 0);
    while i < n && s < 4 {
        if scores[i][s] > 0.0 && best[i][s] == scores[i][s] + best[i + 1][s + 1] {
            slots[s] = Some(i);
            slot_scores[s] = scores[i][s];
            (i, s) = (i + 1, s + 1);
        } else if best[i][s] == best[i + 1][s] {
            i += 1;
        } else {
            s += 1;
        }
    }
    (slots, slot_scores)
}

impl Source<'_> {
    /// Matches a limb chain to its slots (see the module docs, step 3).
    fn limb(&self, start: usize, arm: bool) -> Result<Limb, AutoMapError> {
        let full = self.chain(start);
        // Joints on top of their parent (cgspeed's LHipJoint) carry no bone of their own.
        let chain: Vec<usize> = full
            .iter()
            .copied()
            .filter(|&j| match self.file.joints[j].parent {
                Some(p) => !self.coincides(self.positions[j], self.positions[p]),
                None => true,
            })
            .collect();
        let scores: Vec<[f32; 4]> = chain
            .iter()
            .map(|&j| slot_score(self.part(j), arm))
            .collect();
        let (by_name, slot_scores) = match_slots(&scores);
        let main = if arm { 1..4 } else { 0..3 };
        let named = main.clone().all(|s| slot_scores[s] >= 0.5);
        let mut slots = [None; 4];
        let confidence_ratio = if named {
            slots = by_name.map(|i| i.map(|i| chain[i]));
            main.map(|s| slot_scores[s]).fold(1.0, f32::min).max(0.9)
        } else {
            // By shape: the two longest consecutive bones are the upper and lower limb.
            let bone = |i: usize| self.positions[chain[i]].distance(self.positions[chain[i + 1]]);
            let first = (0..chain.len().saturating_sub(2))
                .max_by(|&a, &b| (bone(a) + bone(a + 1)).total_cmp(&(bone(b) + bone(b + 1))))
                .ok_or_else(|| AutoMapError::ShortLimb {
                    limb: if arm { "arm" } else { "leg" },
                    start: self.name(start),
                    joints: chain.len(),
                })?;
            let offset = usize::from(arm);
            for (k, slot) in slots.iter_mut().enumerate() {
                let at = (first + k).checked_sub(offset);
                *slot = at.and_then(|i| chain.get(i)).copied();
            }
            if scores.iter().flatten().all(|&score| score == 0.0) {
                SHAPE_ONLY_RATIO
            } else {
                SHAPE_RATIO
            }
        };
        let mut left = 0i32;
        for &j in &full {
            match self.meaning[j].side {
                Some(Side::Left) => left += 1,
                Some(Side::Right) => left -= 1,
                None => {}
            }
        }
        let side = if left >= 0 { Side::Left } else { Side::Right };
        Ok(Limb {
            slots,
            confidence_ratio,
            side,
            side_confidence_ratio: if left == 0 { 0.0 } else { 1.0 },
        })
    }
}

/// Orders a pair of limbs (left first) from their names and the body's left direction
/// (`left_of` takes a limb to how far it lies towards the body's left; zero for both when the
/// pose cannot tell).
fn sides(mut a: Limb, mut b: Limb, left_of: impl Fn(&Limb) -> f32) -> (Limb, Limb) {
    let gap = left_of(&a) - left_of(&b);
    let shape = (gap.abs() > 1e-3).then_some(if gap > 0.0 { Side::Left } else { Side::Right });
    let named = a.side_confidence_ratio > 0.0 && b.side_confidence_ratio > 0.0 && a.side != b.side;
    let (side_a, confidence_ratio) = match (named, shape) {
        (true, Some(s)) if s == a.side => (a.side, 1.0),
        // Names win (a mirrored capture is still named for the dancer), with less trust.
        (true, Some(_)) => (a.side, 0.5),
        (true, None) => (a.side, 0.9),
        (false, Some(s)) => (s, 0.7),
        (false, None) => (Side::Left, 0.2),
    };
    a.side = side_a;
    b.side = side_a.opposite();
    a.side_confidence_ratio = confidence_ratio;
    b.side_confidence_ratio = confidence_ratio;
    if side_a == Side::Left { (a, b) } else { (b, a) }
}

/// Maps a parsed file, measuring its shape in frame `frame` (the first frame import keeps).
pub fn auto_map(file: &BvhFile, frame: usize) -> Result<AutoMap, AutoMapError> {
    let source = Source::new(file, frame);
    let n = file.joints.len();
    let branches = |j: usize| -> Vec<usize> {
        source.children[j]
            .iter()
            .copied()
            .filter(|&c| source.height[c] >= 2)
            .collect()
    };

    // 1. Hips.
    let hips = (0..n)
        .filter(|&j| branches(j).len() >= 3)
        .min_by_key(|&j| (source.depth[j], source.part(j) != Some(BodyPart::Hips), j))
        .ok_or(AutoMapError::NoHips)?;

    // 2. Spine and legs.
    let mut hip_branches = branches(hips);
    let head_parts = [BodyPart::Head, BodyPart::Neck, BodyPart::UpperArm];
    let spine_index = (0..hip_branches.len())
        .max_by_key(|&i| {
            let c = hip_branches[i];
            (source.count_parts(c, &head_parts), source.subtree_size[c])
        })
        .ok_or(AutoMapError::NoHips)?;
    let spine_start = hip_branches.remove(spine_index);
    let leg_parts = [
        BodyPart::UpperLeg,
        BodyPart::LowerLeg,
        BodyPart::Foot,
        BodyPart::Toe,
    ];
    hip_branches.sort_by_key(|&c| {
        std::cmp::Reverse((source.count_parts(c, &leg_parts), source.subtree_size[c]))
    });
    let [leg_a, leg_b, ..] = hip_branches[..] else {
        return Err(AutoMapError::NoHips);
    };

    // The spine up to the fork.
    let mut spine_path = vec![];
    let mut at = spine_start;
    let fork = loop {
        let kids: Vec<usize> = source.children[at]
            .iter()
            .copied()
            .filter(|&c| {
                source.height[c] >= 1
                    || matches!(source.part(c), Some(BodyPart::Head | BodyPart::Neck))
            })
            .collect();
        if kids.len() >= 3 {
            break at;
        }
        spine_path.push(at);
        at = *source.children[at]
            .iter()
            .max_by_key(|&&c| (source.height[c], std::cmp::Reverse(c)))
            .ok_or_else(|| AutoMapError::NoShoulders {
                hips: source.name(hips),
            })?;
    };
    let mut fork_kids: Vec<usize> = source.children[fork]
        .iter()
        .copied()
        .filter(|&c| {
            source.height[c] >= 1 || matches!(source.part(c), Some(BodyPart::Head | BodyPart::Neck))
        })
        .collect();
    let head_index = (0..fork_kids.len())
        .max_by_key(|&i| {
            let c = fork_kids[i];
            (
                source.count_parts(c, &[BodyPart::Head, BodyPart::Neck]),
                std::cmp::Reverse(source.subtree_size[c]),
            )
        })
        .ok_or_else(|| AutoMapError::NoShoulders {
            hips: source.name(hips),
        })?;
    let head_start = fork_kids.remove(head_index);
    let arm_parts = [
        BodyPart::Clavicle,
        BodyPart::Shoulder,
        BodyPart::UpperArm,
        BodyPart::ForeArm,
        BodyPart::Hand,
    ];
    fork_kids.sort_by_key(|&c| {
        std::cmp::Reverse((source.count_parts(c, &arm_parts), source.subtree_size[c]))
    });
    let [arm_a, arm_b, ..] = fork_kids[..] else {
        return Err(AutoMapError::NoShoulders {
            hips: source.name(hips),
        });
    };

    // 3–4. Limbs and sides.
    let legs = (source.limb(leg_a, false)?, source.limb(leg_b, false)?);
    let arms = (source.limb(arm_a, true)?, source.limb(arm_b, true)?);
    let key = |limb: &Limb, slot: usize| limb.slots[slot].or(limb.slots[slot + 1]).unwrap_or(0);
    let up = (source.positions[fork] - source.positions[hips]).normalize_or_zero();
    let foot_tip = |limb: &Limb| {
        let ankle = key(limb, 2);
        let tip = match limb.slots[3] {
            Some(toe) => source.positions[toe],
            None => source.end_site(ankle).unwrap_or(source.positions[ankle]),
        };
        tip - source.positions[ankle]
    };
    let flat = |v: Vec3| v - up * v.dot(up);
    let (foot_a, foot_b) = (flat(foot_tip(&legs.0)), flat(foot_tip(&legs.1)));
    // Feet that point far apart (beyond about 150°: a running stride, a foot on its toes) say
    // nothing about forward: then only names decide the sides (`left` zero makes every gap zero).
    let feet_agree = (foot_a + foot_b).length() > 0.25 * (foot_a.length() + foot_b.length());
    let left = if feet_agree {
        up.cross((foot_a + foot_b).normalize_or_zero())
    } else {
        Vec3::ZERO
    };
    let (leg_left, leg_right) = sides(legs.0, legs.1, |l| source.positions[key(l, 0)].dot(left));
    let (arm_left, arm_right) = sides(arms.0, arms.1, |l| source.positions[key(l, 1)].dot(left));

    // 5. Canonical points.
    let mut points: [Option<SourcePoint>; JOINT_COUNT] = Default::default();
    let mut confidence_ratio = [1.0f32; JOINT_COUNT];
    let joint = |j: usize| SourcePoint::Joint(source.name(j));
    let mut set = |canonical: Joint, point: SourcePoint, confidence: f32| {
        points[canonical.index()] = Some(point);
        confidence_ratio[canonical.index()] = confidence;
    };
    let named = |j: usize, part: BodyPart| -> f32 {
        if source.part(j) == Some(part) {
            1.0
        } else {
            0.7
        }
    };
    set(
        Joint::SpineBase,
        joint(hips),
        named(hips, BodyPart::Hips).max(0.8),
    );
    let spine_length: Vec<f32> = spine_path
        .iter()
        .scan(source.positions[hips], |at, &j| {
            let step = at.distance(source.positions[j]);
            *at = source.positions[j];
            Some(step)
        })
        .scan(0.0, |total, step| {
            *total += step;
            Some(*total)
        })
        .collect();
    let half_m = 0.5
        * (spine_length.last().copied().unwrap_or(0.0)
            + spine_path.last().map_or(0.0, |&j| {
                source.positions[j].distance(source.positions[fork])
            }));
    match (0..spine_path.len()).min_by(|&a, &b| {
        (spine_length[a] - half_m)
            .abs()
            .total_cmp(&(spine_length[b] - half_m).abs())
    }) {
        Some(i) => {
            let j = spine_path[i];
            let confidence = match source.part(j) {
                Some(BodyPart::Spine | BodyPart::Chest) => 1.0,
                _ => 0.7,
            };
            set(Joint::SpineMid, joint(j), confidence);
        }
        None => set(
            Joint::SpineMid,
            SourcePoint::Midpoint(Box::new(joint(hips)), Box::new(joint(fork))),
            0.7,
        ),
    }
    let head_chain = source.chain(head_start);
    let head_at = head_chain
        .iter()
        .position(|&j| source.part(j) == Some(BodyPart::Head));
    let (neck_point, head_point, head_confidence) = match head_at {
        Some(0) => (joint(fork), joint(head_chain[0]), 0.8),
        Some(i) => (joint(head_chain[i - 1]), joint(head_chain[i]), 1.0),
        None if head_chain.len() >= 2 => {
            let last = head_chain.len() - 1;
            (joint(head_chain[last - 1]), joint(head_chain[last]), 0.6)
        }
        None if source.file.joints[head_start].end_site.is_some() => (
            joint(head_start),
            SourcePoint::EndSite(source.name(head_start)),
            0.6,
        ),
        None => {
            return Err(AutoMapError::ShortLimb {
                limb: "neck",
                start: source.name(head_start),
                joints: head_chain.len(),
            });
        }
    };
    set(Joint::Neck, neck_point, head_confidence);
    set(Joint::Head, head_point, head_confidence);

    let upper = |limb: &Limb| key(limb, 1);
    set(
        Joint::SpineShoulder,
        SourcePoint::Midpoint(
            Box::new(joint(upper(&arm_left))),
            Box::new(joint(upper(&arm_right))),
        ),
        arm_left.side_confidence_ratio.max(0.6),
    );
    use Joint::*;
    for (limb, arm, canonical) in [
        (
            &arm_left,
            true,
            [ShoulderLeft, ElbowLeft, WristLeft, HandLeft],
        ),
        (
            &arm_right,
            true,
            [ShoulderRight, ElbowRight, WristRight, HandRight],
        ),
        (&leg_left, false, [HipLeft, KneeLeft, AnkleLeft, FootLeft]),
        (
            &leg_right,
            false,
            [HipRight, KneeRight, AnkleRight, FootRight],
        ),
    ] {
        let confidence = limb.confidence_ratio.min(limb.side_confidence_ratio);
        let short = || AutoMapError::ShortLimb {
            limb: if arm { "arm" } else { "leg" },
            start: source.name(key(limb, 0)),
            joints: 3,
        };
        // Arms skip their clavicle slot.
        let first = usize::from(arm);
        for (k, &target) in canonical[..3].iter().enumerate() {
            set(
                target,
                joint(limb.slots[first + k].ok_or_else(short)?),
                confidence,
            );
        }
        let last = limb.slots[first + 2].ok_or_else(short)?;
        let tip = if arm {
            hand_tip(&source, last)
        } else {
            toe_point(&source, limb.slots[3], last)
        };
        let (tip, tip_confidence) = tip.ok_or_else(short)?;
        set(canonical[3], tip, confidence.min(tip_confidence));
    }
    let points = points.map(|p| p.unwrap_or_else(|| SourcePoint::Joint(String::new())));
    Ok(AutoMap {
        map: RetargetMap {
            name: AUTO_MAP_NAME.to_owned(),
            points,
        },
        confidence_ratio,
    })
}

/// The point a canonical foot follows beyond the ankle: the toe joint, else the ankle's End Site,
/// else its first child.
fn toe_point(source: &Source<'_>, toe: Option<usize>, ankle: usize) -> Option<(SourcePoint, f32)> {
    if let Some(toe) = toe {
        return Some((SourcePoint::Joint(source.name(toe)), 1.0));
    }
    if source.file.joints[ankle].end_site.is_some() {
        return Some((SourcePoint::EndSite(source.name(ankle)), 1.0));
    }
    source.children[ankle]
        .first()
        .map(|&c| (SourcePoint::Joint(source.name(c)), 0.6))
}

/// The point a canonical hand follows beyond the wrist joint: the middle finger's base, else the
/// index finger's, else another finger's (not the thumb), else the child with the longest chain,
/// else the End Site.
fn hand_tip(source: &Source<'_>, wrist: usize) -> Option<(SourcePoint, f32)> {
    let kids = &source.children[wrist];
    let lower = |c: usize| source.file.joints[c].name.to_ascii_lowercase();
    // `mid` also finds Poser's `lMid1`.
    for (word, confidence) in [("mid", 1.0), ("index", 1.0), ("finger", 0.9)] {
        if let Some(&c) = kids.iter().find(|&&c| lower(c).contains(word)) {
            return Some((SourcePoint::Joint(source.name(c)), confidence));
        }
    }
    if let Some(&c) = kids
        .iter()
        .filter(|&&c| !lower(c).contains("thumb"))
        .max_by_key(|&&c| source.height[c])
    {
        return Some((SourcePoint::Joint(source.name(c)), 0.8));
    }
    if source.file.joints[wrist].end_site.is_some() {
        return Some((SourcePoint::EndSite(source.name(wrist)), 0.9));
    }
    kids.first()
        .map(|&c| (SourcePoint::Joint(source.name(c)), 0.6))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_keep_order_and_prefer_the_full_match() {
        // Mixamo: LeftShoulder LeftArm LeftForeArm LeftHand.
        let mixamo = [
            slot_score(Some(BodyPart::Shoulder), true),
            slot_score(Some(BodyPart::UpperArm), true),
            slot_score(Some(BodyPart::ForeArm), true),
            slot_score(Some(BodyPart::Hand), true),
        ];
        assert_eq!(match_slots(&mixamo).0, [Some(0), Some(1), Some(2), Some(3)]);
        // SMPL: L_Collar L_Shoulder L_Elbow L_Wrist.
        let smpl = [
            slot_score(Some(BodyPart::Clavicle), true),
            slot_score(Some(BodyPart::Shoulder), true),
            slot_score(Some(BodyPart::ForeArm), true),
            slot_score(Some(BodyPart::Hand), true),
        ];
        assert_eq!(match_slots(&smpl).0, [Some(0), Some(1), Some(2), Some(3)]);
        // Xsens: RightShoulder RightUpperArm RightForeArm RightHand, with no clavicle word.
        let no_clavicle = [
            slot_score(Some(BodyPart::UpperArm), true),
            slot_score(Some(BodyPart::ForeArm), true),
            slot_score(Some(BodyPart::Hand), true),
        ];
        assert_eq!(
            match_slots(&no_clavicle).0,
            [None, Some(0), Some(1), Some(2)]
        );
        // SMPL legs: L_Hip L_Knee L_Ankle L_Foot.
        let leg = [
            slot_score(Some(BodyPart::UpperLeg), false),
            slot_score(Some(BodyPart::LowerLeg), false),
            slot_score(Some(BodyPart::Foot), false),
            slot_score(Some(BodyPart::Foot), false),
        ];
        assert_eq!(match_slots(&leg).0, [Some(0), Some(1), Some(2), Some(3)]);
    }
}
