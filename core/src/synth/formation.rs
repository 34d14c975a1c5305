//! The formation: who dances the composition and where. Every dancer dances the whole composed
//! dance; the first is the lead (the dance itself), the others stand at an offset on the floor,
//! optionally mirrored (left and right swapped, reflected across the stage's centre line x = 0)
//! and in canon (starting later, holding the first pose until then).
//!
//! The app previews a formation from these definitions and `choreo compose` exports it, so what
//! the stage shows is what the files hold.

use std::path::PathBuf;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::motion::Clip;
use crate::motion::mirror::{mirror_clip, mirror_joints, mirror_point};
use crate::skeleton::JointPositions;

/// Most dancers on stage at once.
pub const MAX_DANCERS: usize = 8;

/// The character a dancer is shown and exported as.
#[derive(Clone, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CharacterChoice {
    /// The project's own skinned mannequin, built for the dance's skeleton.
    #[default]
    Mannequin,
    /// A skinned glTF character file the motion is retargeted onto.
    Gltf { path: PathBuf },
}

/// One dancer of the formation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dancer {
    pub character: CharacterChoice,
    /// Where the dancer stands relative to the composed dance, floor `[x, z]` in metres (world
    /// axes, so the formation keeps its shape as the dance travels).
    #[serde(default)]
    pub offset_m: Vec2,
    /// Dances the mirror image before the offset is added.
    #[serde(default)]
    pub mirror: bool,
    /// Canon: starts this many seconds after the lead.
    #[serde(default)]
    pub delay_s: f32,
}

impl Dancer {
    /// The lead: the composed dance itself.
    pub fn lead(character: CharacterChoice) -> Self {
        Self {
            character,
            offset_m: Vec2::ZERO,
            mirror: false,
            delay_s: 0.0,
        }
    }

    /// Where the `index`-th dancer stands by default: alternating left and right of the lead, a
    /// row further back every two dancers (a V opening towards the audience).
    pub fn in_formation(index: usize, character: CharacterChoice) -> Self {
        let rank = index.div_ceil(2) as f32;
        let side = if index % 2 == 1 { -1.0 } else { 1.0 };
        Self {
            offset_m: Vec2::new(side * 1.2 * rank, -0.9 * rank),
            ..Self::lead(character)
        }
    }

    /// The dance time this dancer shows at dance time `time_s` (earlier by the canon delay; the
    /// caller clamps to the dance, so a delayed dancer holds the first pose).
    pub fn source_time_s(&self, time_s: f32) -> f32 {
        time_s - self.delay_s
    }

    /// The world offset added to every joint (metres).
    pub fn offset_world_m(&self) -> Vec3 {
        Vec3::new(self.offset_m.x, 0.0, self.offset_m.y)
    }

    /// A point of the composed dance where this dancer has it (mirrored, then offset).
    pub fn place_m(&self, point_m: Vec3) -> Vec3 {
        let point_m = if self.mirror {
            mirror_point(point_m)
        } else {
            point_m
        };
        point_m + self.offset_world_m()
    }

    /// A floor point of the composed dance where this dancer has it.
    pub fn place_on_floor_m(&self, point_m: Vec2) -> Vec2 {
        let placed = self.place_m(Vec3::new(point_m.x, 0.0, point_m.y));
        Vec2::new(placed.x, placed.z)
    }

    /// Joint positions of the composed dance as this dancer shows them.
    pub fn place_joints_m(&self, positions_m: &JointPositions) -> JointPositions {
        let source = if self.mirror {
            mirror_joints(positions_m)
        } else {
            *positions_m
        };
        source.map(|p| p + self.offset_world_m())
    }

    /// This dancer's clip of the composed dance: mirrored and offset, with the canon delay as
    /// held copies of the first frame (whole frames at the dance's rate).
    pub fn dance(&self, dance: &Clip) -> Clip {
        let mut clip = if self.mirror {
            mirror_clip(dance)
        } else {
            dance.clone()
        };
        let offset_m = self.offset_world_m();
        for root in &mut clip.root_positions_m {
            *root += offset_m;
        }
        let held = (self.delay_s.max(0.0) * clip.fps).round() as usize;
        if held > 0 && clip.frame_count() > 0 {
            let first_root = clip.root_positions_m[0];
            let first_pose = clip.pose(0).to_vec();
            clip.root_positions_m
                .splice(0..0, std::iter::repeat_n(first_root, held));
            clip.local_rotations
                .splice(0..0, std::iter::repeat_n(first_pose, held).flatten());
        }
        clip
    }
}

/// The formation, lead first; never empty.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<Dancer>", into = "Vec<Dancer>")]
pub struct Formation {
    dancers: Vec<Dancer>,
}

impl Default for Formation {
    fn default() -> Self {
        Self::solo(CharacterChoice::Mannequin)
    }
}

/// Why a list of dancers is not a formation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FormationError {
    #[error("a formation needs at least the lead dancer")]
    Empty,
    #[error("a formation has at most {MAX_DANCERS} dancers, got {0}")]
    TooMany(usize),
    #[error("dancer {0}: an offset or delay is not finite")]
    NonFinite(usize),
}

impl TryFrom<Vec<Dancer>> for Formation {
    type Error = FormationError;

    fn try_from(dancers: Vec<Dancer>) -> Result<Self, Self::Error> {
        if dancers.is_empty() {
            return Err(FormationError::Empty);
        }
        if dancers.len() > MAX_DANCERS {
            return Err(FormationError::TooMany(dancers.len()));
        }
        if let Some(index) = dancers
            .iter()
            .position(|d| !(d.offset_m.is_finite() && d.delay_s.is_finite()))
        {
            return Err(FormationError::NonFinite(index));
        }
        Ok(Self { dancers })
    }
}

impl From<Formation> for Vec<Dancer> {
    fn from(formation: Formation) -> Self {
        formation.dancers
    }
}

impl Formation {
    /// One dancer, the lead.
    pub fn solo(character: CharacterChoice) -> Self {
        Self {
            dancers: vec![Dancer::lead(character)],
        }
    }

    /// The dancers, lead first.
    pub fn dancers(&self) -> &[Dancer] {
        &self.dancers
    }

    /// The lead dancer.
    pub fn lead(&self) -> &Dancer {
        &self.dancers[0]
    }

    /// Adds a dancer in the next formation place; false when the stage is full.
    pub fn add(&mut self, character: CharacterChoice) -> bool {
        if self.dancers.len() >= MAX_DANCERS {
            return false;
        }
        let dancer = Dancer::in_formation(self.dancers.len(), character);
        self.dancers.push(dancer);
        true
    }

    /// Takes a dancer off stage; the lead stays (a composition always has someone dancing it).
    pub fn remove(&mut self, index: usize) -> bool {
        let removable = index > 0 && index < self.dancers.len();
        if removable {
            self.dancers.remove(index);
        }
        removable
    }

    /// Replaces a dancer; refused (false) for a missing index or non-finite numbers. A negative
    /// delay becomes zero: nobody dances before the lead.
    pub fn set(&mut self, index: usize, dancer: Dancer) -> bool {
        let finite = dancer.offset_m.is_finite() && dancer.delay_s.is_finite();
        match self.dancers.get_mut(index) {
            Some(slot) if finite => {
                *slot = Dancer {
                    delay_s: dancer.delay_s.max(0.0),
                    ..dancer
                };
                true
            }
            _ => false,
        }
    }

    /// The lead's character replaced (an export override).
    pub fn with_lead_character(mut self, character: CharacterChoice) -> Self {
        self.dancers[0].character = character;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::test_clips::shared_clip;

    fn real_clip() -> Clip {
        shared_clip("cmu-modern/05_06.bvh").1.as_ref().clone()
    }

    use crate::skeleton::Joint;

    #[test]
    fn a_mirrored_clip_is_the_mirror_image_of_the_dance() {
        let clip = real_clip();
        let dancer = Dancer {
            mirror: true,
            offset_m: Vec2::new(1.2, -0.9),
            ..Dancer::lead(CharacterChoice::Mannequin)
        };
        let danced = dancer.dance(&clip);
        assert_eq!(danced.frame_count(), clip.frame_count());
        for frame in [0, clip.frame_count() / 2, clip.frame_count() - 1] {
            let expected = dancer.place_joints_m(&clip.joint_positions(frame));
            let got = danced.joint_positions(frame);
            for joint in Joint::ALL {
                let error_m = (expected[joint.index()] - got[joint.index()]).length();
                assert!(error_m < 1e-4, "frame {frame} {joint:?}: {error_m} m");
            }
        }
        // The mirror image of the left wrist is on the right.
        let original = clip.joint_positions(0);
        let mirrored = mirror_joints(&original);
        assert_eq!(
            mirrored[Joint::WristRight.index()].x,
            -original[Joint::WristLeft.index()].x
        );
    }

    #[test]
    fn a_canon_dancer_holds_the_first_pose_for_its_delay() {
        let clip = real_clip();
        let dancer = Dancer {
            delay_s: 0.5,
            ..Dancer::lead(CharacterChoice::Mannequin)
        };
        let danced = dancer.dance(&clip);
        assert_eq!(danced.frame_count(), clip.frame_count() + 15);
        assert_eq!(danced.joint_positions(14), clip.joint_positions(0));
        assert_eq!(danced.joint_positions(15 + 40), clip.joint_positions(40));
        danced.validate().unwrap();
    }

    #[test]
    fn formations_keep_the_lead_and_refuse_bad_numbers() {
        let mut formation = Formation::default();
        assert!(!formation.remove(0));
        for _ in 1..MAX_DANCERS {
            assert!(formation.add(CharacterChoice::Mannequin));
        }
        assert!(!formation.add(CharacterChoice::Mannequin));
        assert_eq!(formation.dancers()[1].offset_m, Vec2::new(-1.2, -0.9));
        assert_eq!(formation.dancers()[2].offset_m, Vec2::new(1.2, -0.9));
        let bad = Dancer {
            delay_s: f32::NAN,
            ..formation.dancers()[1].clone()
        };
        assert!(!formation.set(1, bad));
        let early = Dancer {
            delay_s: -2.0,
            ..formation.dancers()[1].clone()
        };
        assert!(formation.set(1, early));
        assert_eq!(formation.dancers()[1].delay_s, 0.0);
        assert!(formation.remove(1));
        assert_eq!(formation.dancers().len(), MAX_DANCERS - 1);
        assert_eq!(
            Formation::try_from(Vec::new()).unwrap_err(),
            FormationError::Empty
        );
    }
}
