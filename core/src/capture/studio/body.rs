//! The dancer's body in the studio: the mannequin's capsules posed by a clip, dressed.
//!
//! The parts are [`crate::character::mannequin`]'s (tapered capsules with elliptical sections,
//! sized by the clip's skeleton), posed rigidly with their owner joint by forward kinematics. The
//! clothes are colour regions by owner joint: shirt on the chest and upper arms, skin on the head,
//! forearms and hands, trousers on the pelvis and legs, dark shoes (which a ToF sensor barely sees,
//! so feet are noisy as the paper reports). An optional long skirt (a cone from the waist to just
//! above the floor) hides the legs, like the Latin costume of the paper's Fig. 10.

use glam::{Quat, Vec3};

use super::scene::Material;
use crate::character::mannequin::{Part, mannequin_parts};
use crate::motion::{Clip, fk};
use crate::skeleton::{JOINT_COUNT, Joint};

/// What the dancer wears over the clothes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Costume {
    #[default]
    None,
    /// A long skirt hiding the legs down to 12 cm above the floor.
    LongSkirt,
}

impl Costume {
    pub const ALL: [Self; 2] = [Self::None, Self::LongSkirt];

    /// The name on the command line and in take metadata.
    pub const fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::LongSkirt => "skirt",
        }
    }

    /// The costume with this name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// One posed capsule in world space, ready to be ray-cast.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PosedPart {
    pub start_m: Vec3,
    /// Unit axis from start to end, and the unit width and depth directions of the section.
    pub axis: Vec3,
    pub width: Vec3,
    pub depth: Vec3,
    pub length_m: f32,
    pub radius_start_m: f32,
    pub radius_end_m: f32,
    /// Section scale along `width` and `depth`.
    pub section: (f32, f32),
    pub material: Material,
    /// A sphere holding the whole part.
    pub bound_centre_m: Vec3,
    pub bound_radius_m: f32,
}

impl PosedPart {
    fn new(
        start_m: Vec3,
        end_m: Vec3,
        radii_m: (f32, f32),
        axes: (Vec3, Vec3, Vec3),
        section: (f32, f32),
        material: Material,
    ) -> Self {
        let (axis, width, depth) = axes;
        let length_m = start_m.distance(end_m);
        let widest = section.0.max(section.1).max(1.0);
        Self {
            start_m,
            axis,
            width,
            depth,
            length_m,
            radius_start_m: radii_m.0,
            radius_end_m: radii_m.1,
            section,
            material,
            bound_centre_m: 0.5 * (start_m + end_m),
            bound_radius_m: 0.5 * length_m + radii_m.0.max(radii_m.1) * widest,
        }
    }
}

/// The mannequin's parts for one dancer, posed frame by frame.
pub(crate) struct Body {
    parts: Vec<(Part, Material)>,
    rest_positions_m: [Vec3; JOINT_COUNT],
    costume: Costume,
}

impl Body {
    pub fn new(clip: &Clip, costume: Costume) -> Self {
        let parts = mannequin_parts(&clip.skeleton)
            .into_iter()
            .map(|part| {
                let material = clothing(part.owner);
                (part, material)
            })
            .collect();
        Self {
            parts,
            rest_positions_m: clip.skeleton.rest_positions_m(),
            costume,
        }
    }

    /// The posed parts with the root at `root_m` (world) and these local rotations.
    pub fn pose(&self, clip: &Clip, root_m: Vec3, local: &[Quat; JOINT_COUNT]) -> Vec<PosedPart> {
        let mut positions_m = [Vec3::ZERO; JOINT_COUNT];
        let mut world = [Quat::IDENTITY; JOINT_COUNT];
        fk::positions_and_rotations(&clip.skeleton, root_m, local, &mut positions_m, &mut world);
        let mut posed: Vec<PosedPart> = self
            .parts
            .iter()
            .map(|(part, material)| {
                let j = part.owner.index();
                let place = |p: Vec3| positions_m[j] + world[j] * (p - self.rest_positions_m[j]);
                let (axis, width, depth) = part.axes();
                PosedPart::new(
                    place(part.start),
                    place(part.end),
                    (part.radius_start, part.radius_end),
                    (world[j] * axis, world[j] * width, world[j] * depth),
                    part.section,
                    *material,
                )
            })
            .collect();
        if self.costume == Costume::LongSkirt {
            let waist = positions_m[Joint::SpineBase.index()];
            let hem = Vec3::new(waist.x, 0.12, waist.z);
            if waist.y > hem.y + 0.2 {
                let axis = Vec3::NEG_Y;
                posed.push(PosedPart::new(
                    waist,
                    hem,
                    (0.17, 0.42),
                    (axis, Vec3::X, axis.cross(Vec3::X)),
                    (1.0, 1.0),
                    Material::Skirt,
                ));
            }
        }
        posed
    }
}

/// The clothing colour region of a part by its owner joint.
fn clothing(owner: Joint) -> Material {
    use Joint::*;
    match owner {
        SpineMid | SpineShoulder | ShoulderLeft | ShoulderRight => Material::Shirt,
        Head | Neck | ElbowLeft | ElbowRight | WristLeft | WristRight | HandLeft | HandRight => {
            Material::Skin
        }
        SpineBase | HipLeft | HipRight | KneeLeft | KneeRight => Material::Trousers,
        AnkleLeft | AnkleRight | FootLeft | FootRight => Material::Shoes,
    }
}

/// Root position and local rotations at `time_s`, interpolated between the clip's frames (lerp
/// and slerp) and clamped to its ends.
pub(crate) fn sample_clip(clip: &Clip, time_s: f64) -> (Vec3, [Quat; JOINT_COUNT]) {
    let last = clip.frame_count().saturating_sub(1);
    let at = (time_s * f64::from(clip.fps)).clamp(0.0, last as f64);
    let i0 = at.floor() as usize;
    let i1 = (i0 + 1).min(last);
    let blend = (at - i0 as f64) as f32;
    let root = clip.root_positions_m[i0].lerp(clip.root_positions_m[i1], blend);
    let (a, b) = (clip.pose(i0), clip.pose(i1));
    let local = std::array::from_fn(|j| a[j].slerp(b[j], blend));
    (root, local)
}
