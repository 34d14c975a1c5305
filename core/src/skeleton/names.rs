//! What a joint's name says about the body part it stands for, across rigging conventions.
//!
//! A name is normalised before it is read: the namespace before the last `:` or `|` is dropped
//! (`mixamorig:`), the rest is split into lower-case words at separators (`_ - . space`) and
//! camel-case humps (`LeftUpLeg` → left up leg, `lThigh` → l thigh), and exporter prefixes are
//! dropped (`Bip01`, `DEF`, `CC_Base`, `J_Bip`, `mixamorig`). A word `left`, `l`, `lft` or `lt`
//! (and the same for right) gives the side, also glued on (`leftupleg`, `thighl`); the remaining
//! words, joined, are looked up among the synonyms ([`BodyPart::from_stem`]). Words with digits
//! are kept whole, so a vertebra `L5` is no left side. Twist, roll and `_end` helper bones have no
//! body part.

use super::joint::Joint;

/// The side of the body a name says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// The other side.
    pub const fn opposite(self) -> Self {
        match self {
            Self::Left => Self::Right,
            Self::Right => Self::Left,
        }
    }
}

/// The body part a joint name stands for. `Shoulder` is the one ambiguous word: a clavicle in
/// Mixamo and Unity rigs (`LeftShoulder`, then `LeftArm`), the upper arm in SMPL and Poser
/// (`L_Collar`, then `L_Shoulder`); the hierarchy decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BodyPart {
    Hips,
    /// A spine joint below the chest (`Spine`, `spine_01`, `LowerBack`, `abdomen`, `L5`).
    Spine,
    /// The upper spine (`Chest`, `UpperChest`, `Spine2`–`Spine3`, `spine_03`, `T8`).
    Chest,
    Neck,
    Head,
    Clavicle,
    Shoulder,
    UpperArm,
    ForeArm,
    Hand,
    Finger,
    UpperLeg,
    LowerLeg,
    Foot,
    Toe,
}

impl BodyPart {
    /// The part a normalised stem (words joined, side removed) names, with its trailing number
    /// (`spine2` → Chest). `sided` tells `hip` (a thigh) from `hips` (the pelvis).
    fn from_stem(stem: &str, sided: bool) -> Option<Self> {
        let word = stem.trim_end_matches(|c: char| c.is_ascii_digit());
        let number: u32 = stem[word.len()..].parse().unwrap_or(0);
        if ["twist", "roll", "end", "top", "nub", "eye", "jaw"]
            .iter()
            .any(|helper| stem.contains(helper))
        {
            return None;
        }
        if [
            "thumb", "index", "middle", "ring", "pinky", "little", "finger",
        ]
        .iter()
        .any(|finger| word.contains(finger))
        {
            return Some(Self::Finger);
        }
        // Xsens and anatomical vertebrae: L5 L3 T12 lumbar, T8 thoracic.
        if number > 0 && matches!(word, "l" | "t" | "c") {
            return Some(if word == "t" && number <= 8 {
                Self::Chest
            } else {
                Self::Spine
            });
        }
        Some(match word {
            "hips" | "pelvis" | "hip" if !sided => Self::Hips,
            "spine" | "lowerback" | "abdomen" | "waist" | "back" => {
                if number >= 2 {
                    Self::Chest
                } else {
                    Self::Spine
                }
            }
            "chest" | "upperchest" | "torso" | "upperback" | "thorax" => Self::Chest,
            "neck" | "upperneck" | "lowerneck" => Self::Neck,
            "head" => Self::Head,
            "clavicle" | "collar" | "collarbone" | "clav" => Self::Clavicle,
            "shoulder" => Self::Shoulder,
            "arm" | "upperarm" | "uparm" | "shldr" => Self::UpperArm,
            "forearm" | "lowerarm" | "elbow" => Self::ForeArm,
            "hand" | "wrist" => Self::Hand,
            "upleg" | "upperleg" | "thigh" | "hip" | "femur" => Self::UpperLeg,
            "leg" | "lowerleg" | "shin" | "calf" | "knee" => Self::LowerLeg,
            "foot" | "ankle" => Self::Foot,
            "toe" | "toes" | "toebase" | "ball" => Self::Toe,
            _ => return None,
        })
    }
}

/// What a joint name says: a body part and a side, either of which may be unknown.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct NameMeaning {
    pub part: Option<BodyPart>,
    pub side: Option<Side>,
}

const PREFIX_WORDS: [&str; 9] = [
    "mixamorig",
    "bip01",
    "bip001",
    "bip",
    "def",
    "cc",
    "base",
    "j",
    "b",
];

fn side_word(word: &str) -> Option<Side> {
    match word {
        "left" | "l" | "lft" | "lt" => Some(Side::Left),
        "right" | "r" | "rgt" | "rt" => Some(Side::Right),
        _ => None,
    }
}

/// Lower-case words of a name: split at non-alphanumerics and camel-case humps.
fn words(name: &str) -> Vec<String> {
    let local = name.rsplit([':', '|']).next().unwrap_or(name);
    let chars: Vec<char> = local.chars().collect();
    let mut out: Vec<String> = Vec::new();
    let mut word = String::new();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_ascii_alphanumeric() {
            out.extend((!word.is_empty()).then(|| std::mem::take(&mut word)));
            continue;
        }
        let previous = i.checked_sub(1).and_then(|p| chars.get(p));
        let next = chars.get(i + 1);
        // A hump: aB, or the last capital of a run before a lower-case letter (LHip → L Hip).
        let hump = c.is_ascii_uppercase()
            && previous.is_some_and(|p| {
                p.is_ascii_lowercase()
                    || (p.is_ascii_uppercase() && next.is_some_and(char::is_ascii_lowercase))
            });
        if hump && !word.is_empty() {
            out.push(std::mem::take(&mut word));
        }
        word.push(c.to_ascii_lowercase());
    }
    out.extend((!word.is_empty()).then_some(word));
    out
}

/// Reads a joint name (see the module docs).
pub fn name_meaning(name: &str) -> NameMeaning {
    let mut words = words(name);
    while words.len() > 1 && PREFIX_WORDS.contains(&words[0].as_str()) {
        words.remove(0);
    }
    let mut side = None;
    words.retain(|word| match side_word(word) {
        Some(s) if side.is_none() => {
            side = Some(s);
            false
        }
        _ => true,
    });
    let stem: String = words.concat();
    if side.is_none() {
        // Glued sides: `leftupleg`, `rightarm`, `thighl`, `lshldr`.
        for (affix, s) in [
            ("left", Side::Left),
            ("right", Side::Right),
            ("l", Side::Left),
            ("r", Side::Right),
        ] {
            let rest = stem
                .strip_prefix(affix)
                .or_else(|| stem.strip_suffix(affix))
                .filter(|rest| !rest.is_empty());
            if let Some(part) = rest.and_then(|rest| BodyPart::from_stem(rest, true)) {
                return NameMeaning {
                    part: Some(part),
                    side: Some(s),
                };
            }
        }
    }
    NameMeaning {
        part: BodyPart::from_stem(&stem, side.is_some()),
        side,
    }
}

/// The canonical joint that a character joint with this name stands for.
///
/// Knows the canonical (Kinect) names and everything [`name_meaning`] reads: the project's own
/// names, Quaternius/RobotExpressive (`UpperArmL`, `LowerLeg.R`), Mixamo (`mixamorig:LeftForeArm`)
/// and common Blender rigs (`thigh.L`). Clavicles, the ambiguous `Shoulder`, fingers, toe ends and
/// helper bones are left unmapped on purpose: they keep their rest pose relative to their parent.
pub fn canonical_joint_for_name(name: &str) -> Option<Joint> {
    use Joint::*;
    if let Some(joint) = Joint::from_name(name) {
        return Some(joint);
    }
    let meaning = name_meaning(name);
    let sided = |left: Joint, right: Joint| match meaning.side? {
        Side::Left => Some(left),
        Side::Right => Some(right),
    };
    match meaning.part? {
        BodyPart::Hips => Some(SpineBase),
        BodyPart::Spine => Some(SpineMid),
        BodyPart::Chest => Some(SpineShoulder),
        BodyPart::Neck => Some(Neck),
        BodyPart::Head => Some(Head),
        BodyPart::UpperArm => sided(ShoulderLeft, ShoulderRight),
        BodyPart::ForeArm => sided(ElbowLeft, ElbowRight),
        BodyPart::Hand => sided(WristLeft, WristRight),
        BodyPart::UpperLeg => sided(HipLeft, HipRight),
        BodyPart::LowerLeg => sided(KneeLeft, KneeRight),
        BodyPart::Foot => sided(AnkleLeft, AnkleRight),
        BodyPart::Toe => sided(FootLeft, FootRight),
        BodyPart::Clavicle | BodyPart::Shoulder | BodyPart::Finger => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_across_conventions() {
        use BodyPart::*;
        let l = Some(Side::Left);
        let r = Some(Side::Right);
        for (name, part, side) in [
            ("mixamorig:LeftUpLeg", Some(UpperLeg), l),
            ("Bip01 L Thigh", Some(UpperLeg), l),
            ("DEF-thigh.L", Some(UpperLeg), l),
            ("CC_Base_R_Calf", Some(LowerLeg), r),
            ("J_Bip_L_UpperArm", Some(UpperArm), l),
            ("thigh_l", Some(UpperLeg), l),
            ("UpperLeg_L", Some(UpperLeg), l),
            ("L_Hip", Some(UpperLeg), l),
            ("Hips", Some(Hips), None),
            ("pelvis", Some(Hips), None),
            ("lShldr", Some(UpperArm), l),
            ("rThigh", Some(UpperLeg), r),
            ("LHipJoint", None, l),
            ("RightHandIndex1", Some(Finger), r),
            ("LeftToe_End", None, l),
            ("upperarm_twist_01_l", None, l),
            ("L5", Some(Spine), None),
            ("T8", Some(Chest), None),
            ("spine_03", Some(Chest), None),
            ("Spine1", Some(Spine), None),
            ("LftFoot", Some(Foot), l),
            ("shoulder.R", Some(Shoulder), r),
            ("L_Collar", Some(Clavicle), l),
            ("leftforearm", Some(ForeArm), l),
            ("Leg", Some(LowerLeg), None),
        ] {
            assert_eq!(name_meaning(name), NameMeaning { part, side }, "{name}");
        }
    }

    #[test]
    fn character_names_map_across_conventions() {
        for (name, joint) in [
            ("Hips", Some(Joint::SpineBase)),
            ("Torso_1", Some(Joint::SpineShoulder)),
            ("UpperArmL", Some(Joint::ShoulderLeft)),
            ("LowerArm.R", Some(Joint::ElbowRight)),
            ("mixamorig:LeftForeArm", Some(Joint::ElbowLeft)),
            ("mixamorig:RightUpLeg", Some(Joint::HipRight)),
            ("FootL", Some(Joint::AnkleLeft)),
            ("ShoulderL", None),
            ("Middle1L", None),
            ("HandRight", Some(Joint::HandRight)),
        ] {
            assert_eq!(canonical_joint_for_name(name), joint, "{name}");
        }
    }
}
