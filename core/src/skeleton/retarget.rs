//! Source-skeleton name → canonical [`Joint`] maps (CMU, bvh_anim's mocapbank, Kinect).
//!
//! A map gives, for each of the 21 canonical joints, the point of the source skeleton that the
//! canonical joint should follow: a source joint's origin, its End Site, or the midpoint of two
//! such points. Source joints the map does not name are folded into their nearest mapped ancestor:
//! their rotations still move the mapped points, but they get no canonical joint of their own.
//!
//! Points are written compactly: `"LeftArm"` (a joint), `"lFoot/end"` (its End Site),
//! `"leftEye+rightEye"` (a midpoint). Names match case-insensitively, ignoring punctuation and any
//! namespace prefix (`mixamorig:Hips` matches `hips`).

use super::joint::{JOINT_COUNT, Joint};

/// A point of a source skeleton.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SourcePoint {
    /// The origin of the named joint.
    Joint(String),
    /// The End Site of the named joint.
    EndSite(String),
    /// Halfway between two points.
    Midpoint(Box<Self>, Box<Self>),
}

impl SourcePoint {
    /// Parses `"Name"`, `"Name/end"` or `"A+B"` (see the module docs).
    pub fn parse(text: &str) -> Self {
        if let Some((a, b)) = text.split_once('+') {
            return Self::Midpoint(Box::new(Self::parse(a)), Box::new(Self::parse(b)));
        }
        match text.trim().strip_suffix("/end") {
            Some(name) => Self::EndSite(name.to_owned()),
            None => Self::Joint(text.trim().to_owned()),
        }
    }

    /// The source joint names this point refers to.
    pub fn names(&self) -> Vec<&str> {
        match self {
            Self::Joint(name) | Self::EndSite(name) => vec![name.as_str()],
            Self::Midpoint(a, b) => {
                let mut names = a.names();
                names.extend(b.names());
                names
            }
        }
    }
}

impl std::fmt::Display for SourcePoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Joint(name) => f.write_str(name),
            Self::EndSite(name) => write!(f, "{name}/end"),
            Self::Midpoint(a, b) => write!(f, "{a}+{b}"),
        }
    }
}

/// Where each canonical joint sits on a source skeleton.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RetargetMap {
    /// A short name for reports ("cmu-cgspeed").
    pub name: String,
    /// The source point of each canonical joint, indexed by [`Joint::index`].
    pub points: [SourcePoint; JOINT_COUNT],
}

impl RetargetMap {
    /// A map from 21 point strings in canonical joint order (see the module docs).
    pub fn from_points(name: &str, points: [&str; JOINT_COUNT]) -> Self {
        Self {
            name: name.to_owned(),
            points: points.map(SourcePoint::parse),
        }
    }

    /// Kinect v2 names, the canonical ones ([`Joint::name`]); also what BVH export writes.
    pub fn kinect() -> Self {
        Self::from_points("kinect", Joint::ALL.map(Joint::name))
    }

    /// The CMU skeleton of Bruce Hahne's (cgspeed) MotionBuilder-friendly BVH conversion, 31 joints
    /// (shared folders cmu-modern, cmu-charleston, cmu-chicken-dance; assimp's CMU 01 clips).
    ///
    /// SpineShoulder is halfway between the shoulder joints, where the canonical skeleton puts it
    /// (its shoulders stick straight out sideways), and the canonical Neck follows the upper neck
    /// (Neck1). Hands follow FingerBase, which sits on the wrist in the 2010 release
    /// and is then skipped for its child HandIndex1 (zero-length bones are skipped on resolution).
    pub fn cmu_cgspeed() -> Self {
        Self::from_points(
            "cmu-cgspeed",
            [
                "Hips",
                "Spine",
                "LeftArm+RightArm",
                "Neck1",
                "Head",
                "LeftArm",
                "LeftForeArm",
                "LeftHand",
                "LeftFingerBase",
                "RightArm",
                "RightForeArm",
                "RightHand",
                "RightFingerBase",
                "LeftUpLeg",
                "LeftLeg",
                "LeftFoot",
                "LeftToeBase",
                "RightUpLeg",
                "RightLeg",
                "RightFoot",
                "RightToeBase",
            ],
        )
    }

    /// The 43-joint CMU skeleton of the salsa clips (Poser-style names: hip abdomen chest neck
    /// head, rCollar rShldr rForeArm rHand, rButtock rThigh rShin rFoot, fingers, eyes).
    ///
    /// The thigh joints sit level with `hip`, where the canonical hips hang 53° below SpineBase,
    /// so SpineBase is raised halfway to `abdomen`. SpineShoulder is halfway between the shoulder
    /// joints; `head` sits at the top of the neck, so it is the canonical Neck, and the canonical
    /// Head (the centre of the head) is between the eyes. Hands follow the middle-finger knuckle, feet the foot's End Site.
    pub fn cmu_poser() -> Self {
        Self::from_points(
            "cmu-poser",
            [
                "hip+abdomen",
                "chest",
                "lShldr+rShldr",
                "head",
                "leftEye+rightEye",
                "lShldr",
                "lForeArm",
                "lHand",
                "lMid1",
                "rShldr",
                "rForeArm",
                "rHand",
                "rMid1",
                "lThigh",
                "lShin",
                "lFoot",
                "lFoot/end",
                "rThigh",
                "rShin",
                "rFoot",
                "rFoot/end",
            ],
        )
    }

    /// bvh_anim's 19-joint mocapbank skeleton (Hips Chest Chest2, Left/Right Collar Shoulder
    /// Elbow Wrist, Neck Head, Left/Right Hip Knee Ankle; hands and feet are End Sites).
    ///
    /// The hip joints sit level with `Hips`, so SpineBase is raised halfway to `Chest` (as for
    /// [`Self::cmu_poser`]). SpineShoulder is halfway between the shoulder joints; the canonical
    /// Neck follows the Head joint (top of the neck) and the canonical Head is halfway to the
    /// head's End Site.
    pub fn mocapbank() -> Self {
        Self::from_points(
            "mocapbank",
            [
                "Hips+Chest",
                "Chest2",
                "LeftShoulder+RightShoulder",
                "Head",
                "Head+Head/end",
                "LeftShoulder",
                "LeftElbow",
                "LeftWrist",
                "LeftWrist/end",
                "RightShoulder",
                "RightElbow",
                "RightWrist",
                "RightWrist/end",
                "LeftHip",
                "LeftKnee",
                "LeftAnkle",
                "LeftAnkle/end",
                "RightHip",
                "RightKnee",
                "RightAnkle",
                "RightAnkle/end",
            ],
        )
    }

    /// The built-in maps, in the order import tries them.
    pub fn presets() -> [Self; 4] {
        [
            Self::kinect(),
            Self::cmu_cgspeed(),
            Self::cmu_poser(),
            Self::mocapbank(),
        ]
    }

    /// The point of one canonical joint.
    pub fn point(&self, joint: Joint) -> &SourcePoint {
        &self.points[joint.index()]
    }

    /// Every source joint name the map refers to (with repeats).
    pub fn source_names(&self) -> Vec<&str> {
        self.points.iter().flat_map(SourcePoint::names).collect()
    }
}

/// The key names are compared by: lower case ASCII letters and digits only, after the last `:`
/// (so `mixamorig:LeftArm`, `Left_Arm` and `leftarm` all become `leftarm`).
pub fn name_key(name: &str) -> String {
    let local = name.rsplit(':').next().unwrap_or(name);
    local
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_lowercase())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_parse_and_print() {
        for text in ["Hips", "lFoot/end", "leftEye+rightEye", "Head+Head/end"] {
            assert_eq!(SourcePoint::parse(text).to_string(), text);
        }
        assert_eq!(
            SourcePoint::parse("Head+Head/end").names(),
            vec!["Head", "Head"]
        );
        assert_eq!(name_key("mixamorig:Left_Up-Leg"), "leftupleg");
    }

    #[test]
    fn presets_name_distinct_joints_and_kinect_is_canonical() {
        for map in RetargetMap::presets() {
            let mut keys: Vec<String> = map
                .points
                .iter()
                .map(|p| name_key(&p.to_string()))
                .collect();
            keys.sort();
            keys.dedup();
            assert_eq!(keys.len(), JOINT_COUNT, "{}: repeated points", map.name);
        }
        let kinect = RetargetMap::kinect();
        for joint in Joint::ALL {
            assert_eq!(
                kinect.point(joint),
                &SourcePoint::Joint(joint.name().to_owned())
            );
        }
    }
}
