//! The 21 joints of the canonical skeleton (paper Fig. 3, Kinect v2 without hand tips and thumbs).

use serde::{Deserialize, Serialize};

/// Number of joints in the canonical skeleton.
pub const JOINT_COUNT: usize = 21;

/// One joint of the canonical skeleton. The discriminant is the joint's index in every per-joint
/// array; parents always come before their children.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(u8)]
pub enum Joint {
    SpineBase = 0,
    SpineMid,
    SpineShoulder,
    Neck,
    Head,
    ShoulderLeft,
    ElbowLeft,
    WristLeft,
    HandLeft,
    ShoulderRight,
    ElbowRight,
    WristRight,
    HandRight,
    HipLeft,
    KneeLeft,
    AnkleLeft,
    FootLeft,
    HipRight,
    KneeRight,
    AnkleRight,
    FootRight,
}

impl Joint {
    /// All joints in index order (parents first).
    pub const ALL: [Self; JOINT_COUNT] = [
        Self::SpineBase,
        Self::SpineMid,
        Self::SpineShoulder,
        Self::Neck,
        Self::Head,
        Self::ShoulderLeft,
        Self::ElbowLeft,
        Self::WristLeft,
        Self::HandLeft,
        Self::ShoulderRight,
        Self::ElbowRight,
        Self::WristRight,
        Self::HandRight,
        Self::HipLeft,
        Self::KneeLeft,
        Self::AnkleLeft,
        Self::FootLeft,
        Self::HipRight,
        Self::KneeRight,
        Self::AnkleRight,
        Self::FootRight,
    ];

    /// The root of the hierarchy.
    pub const ROOT: Self = Self::SpineBase;

    /// Index into per-joint arrays.
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The joint with this index, if any.
    pub fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }

    /// The parent joint, `None` for the root.
    pub const fn parent(self) -> Option<Self> {
        use Joint::*;
        match self {
            SpineBase => None,
            SpineMid | HipLeft | HipRight => Some(SpineBase),
            SpineShoulder => Some(SpineMid),
            Neck | ShoulderLeft | ShoulderRight => Some(SpineShoulder),
            Head => Some(Neck),
            ElbowLeft => Some(ShoulderLeft),
            WristLeft => Some(ElbowLeft),
            HandLeft => Some(WristLeft),
            ElbowRight => Some(ShoulderRight),
            WristRight => Some(ElbowRight),
            HandRight => Some(WristRight),
            KneeLeft => Some(HipLeft),
            AnkleLeft => Some(KneeLeft),
            FootLeft => Some(AnkleLeft),
            KneeRight => Some(HipRight),
            AnkleRight => Some(KneeRight),
            FootRight => Some(AnkleRight),
        }
    }

    /// Children in index order.
    pub fn children(self) -> impl Iterator<Item = Self> {
        Self::ALL
            .into_iter()
            .filter(move |j| j.parent() == Some(self))
    }

    /// The child that defines this joint's bone direction for IK: the spine or limb continuation.
    /// `None` for end joints (Head, hands, feet).
    pub const fn primary_child(self) -> Option<Self> {
        use Joint::*;
        match self {
            SpineBase => Some(SpineMid),
            SpineMid => Some(SpineShoulder),
            SpineShoulder => Some(Neck),
            Neck => Some(Head),
            ShoulderLeft => Some(ElbowLeft),
            ElbowLeft => Some(WristLeft),
            WristLeft => Some(HandLeft),
            ShoulderRight => Some(ElbowRight),
            ElbowRight => Some(WristRight),
            WristRight => Some(HandRight),
            HipLeft => Some(KneeLeft),
            KneeLeft => Some(AnkleLeft),
            AnkleLeft => Some(FootLeft),
            HipRight => Some(KneeRight),
            KneeRight => Some(AnkleRight),
            AnkleRight => Some(FootRight),
            Head | HandLeft | HandRight | FootLeft | FootRight => None,
        }
    }

    /// The same joint on the other side of the body (itself for spine joints).
    pub const fn mirrored(self) -> Self {
        use Joint::*;
        match self {
            ShoulderLeft => ShoulderRight,
            ElbowLeft => ElbowRight,
            WristLeft => WristRight,
            HandLeft => HandRight,
            ShoulderRight => ShoulderLeft,
            ElbowRight => ElbowLeft,
            WristRight => WristLeft,
            HandRight => HandLeft,
            HipLeft => HipRight,
            KneeLeft => KneeRight,
            AnkleLeft => AnkleRight,
            FootLeft => FootRight,
            HipRight => HipLeft,
            KneeRight => KneeLeft,
            AnkleRight => AnkleLeft,
            FootRight => FootLeft,
            other => other,
        }
    }

    /// The Kinect v2 name of the joint (also used in pose JSON and BVH export).
    pub const fn name(self) -> &'static str {
        use Joint::*;
        match self {
            SpineBase => "SpineBase",
            SpineMid => "SpineMid",
            SpineShoulder => "SpineShoulder",
            Neck => "Neck",
            Head => "Head",
            ShoulderLeft => "ShoulderLeft",
            ElbowLeft => "ElbowLeft",
            WristLeft => "WristLeft",
            HandLeft => "HandLeft",
            ShoulderRight => "ShoulderRight",
            ElbowRight => "ElbowRight",
            WristRight => "WristRight",
            HandRight => "HandRight",
            HipLeft => "HipLeft",
            KneeLeft => "KneeLeft",
            AnkleLeft => "AnkleLeft",
            FootLeft => "FootLeft",
            HipRight => "HipRight",
            KneeRight => "KneeRight",
            AnkleRight => "AnkleRight",
            FootRight => "FootRight",
        }
    }

    /// The joint with this Kinect v2 name (exact match).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|j| j.name() == name)
    }
}

impl std::fmt::Display for Joint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_come_first_and_indices_match() {
        for (i, joint) in Joint::ALL.into_iter().enumerate() {
            assert_eq!(joint.index(), i);
            if let Some(parent) = joint.parent() {
                assert!(parent.index() < i, "{joint} must come after {parent}");
            }
            if let Some(child) = joint.primary_child() {
                assert_eq!(child.parent(), Some(joint));
            }
            assert_eq!(Joint::from_name(joint.name()), Some(joint));
            assert_eq!(joint.mirrored().mirrored(), joint);
        }
        assert_eq!(
            Joint::ALL.iter().filter(|j| j.parent().is_none()).count(),
            1
        );
    }
}
