//! The project's own mannequin: a low-poly artist's figure generated from any [`Skeleton`].
//!
//! Every body part is a closed, tapered capsule with an elliptical cross-section (torso, limbs,
//! hands and feet flattened where a body is flat), and ball joints sit at shoulders, elbows,
//! wrists, hips, knees and ankles, so limb segments can be rigid without visible gaps. The trunk
//! and neck blend between neighbouring joints so the spine bends smoothly. The model space is the
//! skeleton's rest T-pose (metres, root at the origin), the 21 joints are [`Joint::ALL`] in order,
//! and a nose marks where the figure faces (+Z).

use glam::Vec3;

use super::{
    CharacterError, CharacterJoint, INFLUENCES_PER_VERTEX, JointTransform, SkinnedCharacter,
    SkinnedMesh,
};
use crate::skeleton::{Joint, Skeleton};

/// Segments around each capsule. Low: software rasterisers pay per triangle, and four dancers
/// plus their shadows are drawn every frame.
const AROUND: usize = 12;
/// Rings in each hemispherical cap.
const CAP_RINGS: usize = 3;

/// Colour of body segments (light, so a dancer tint shows).
const BODY_COLOR: Vec3 = Vec3::new(0.82, 0.80, 0.76);
/// Colour of ball joints, hands, feet and nose.
const ACCENT_COLOR: Vec3 = Vec3::new(0.30, 0.30, 0.33);

/// The mannequin fitted to `skeleton`, posable with [`SkinnedCharacter::pose_joints`]. Fails only for a
/// skeleton whose legs have no length.
pub fn mannequin(skeleton: &Skeleton) -> Result<SkinnedCharacter, CharacterError> {
    let rest = skeleton.rest_positions_m();
    let joints = Joint::ALL
        .iter()
        .map(|&joint| CharacterJoint {
            name: joint.name().to_owned(),
            parent: joint.parent().map(Joint::index),
            model_from_joint_rest: JointTransform {
                translation: rest[joint.index()],
                ..JointTransform::IDENTITY
            },
            canonical: Some(joint),
        })
        .collect();
    // Scaled by the skeleton's own height, so the mannequin reproduces FK exactly on its skeleton.
    SkinnedCharacter::new(
        "Mannequin",
        mannequin_mesh(skeleton),
        joints,
        skeleton.standing_height_m(),
    )
}

/// One capsule of the mannequin: from `start` to `end` with radii tapering from `radius_start` to
/// `radius_end`; the cross-section is scaled by `section` along (`width_hint`, axis × width).
/// Positions are in model space (the rest pose); the capture studio poses the same parts to render
/// a body with volume.
#[derive(Clone, Debug)]
pub(crate) struct Part {
    pub(crate) start: Vec3,
    pub(crate) end: Vec3,
    pub(crate) radius_start: f32,
    pub(crate) radius_end: f32,
    width_hint: Vec3,
    pub(crate) section: (f32, f32),
    pub(crate) owner: Joint,
    /// Blend towards this joint near `start` (half weight at `start`).
    blend_start: Option<Joint>,
    /// Blend towards this joint near `end` (half weight at `end`).
    blend_end: Option<Joint>,
    /// Fraction of the length over which the blends fade.
    blend_ratio: f32,
    color: Vec3,
}

impl Part {
    fn rigid(owner: Joint, start: Vec3, end: Vec3, radii: (f32, f32), width_hint: Vec3) -> Self {
        Self {
            start,
            end,
            radius_start: radii.0,
            radius_end: radii.1,
            width_hint,
            section: (1.0, 1.0),
            owner,
            blend_start: None,
            blend_end: None,
            blend_ratio: 0.0,
            color: BODY_COLOR,
        }
    }

    fn ball(owner: Joint, centre: Vec3, radius: f32) -> Self {
        Self {
            color: ACCENT_COLOR,
            ..Self::rigid(owner, centre, centre, (radius, radius), Vec3::X)
        }
    }

    fn section(self, width: f32, depth: f32) -> Self {
        Self {
            section: (width, depth),
            ..self
        }
    }

    fn blend(self, start: Option<Joint>, end: Option<Joint>, ratio: f32) -> Self {
        Self {
            blend_start: start,
            blend_end: end,
            blend_ratio: ratio,
            ..self
        }
    }

    fn color(self, color: Vec3) -> Self {
        Self { color, ..self }
    }

    /// The part's unit axis (start → end; +Y for a ball) and the unit width and depth directions
    /// of its cross-section, all in model space.
    pub(crate) fn axes(&self) -> (Vec3, Vec3, Vec3) {
        let axis = (self.end - self.start).try_normalize().unwrap_or(Vec3::Y);
        let width = (self.width_hint - axis * self.width_hint.dot(axis))
            .try_normalize()
            .unwrap_or_else(|| axis.any_orthonormal_vector());
        (axis, width, axis.cross(width))
    }
}

/// The mannequin's mesh in the skeleton's rest pose.
pub fn mannequin_mesh(skeleton: &Skeleton) -> SkinnedMesh {
    let mut mesh = SkinnedMesh::default();
    for part in &mannequin_parts(skeleton) {
        mesh.append(&capsule(part));
    }
    mesh
}

/// The mannequin's capsules in the skeleton's rest pose (model space).
pub(crate) fn mannequin_parts(skeleton: &Skeleton) -> Vec<Part> {
    use Joint::*;
    let p = skeleton.rest_positions_m();
    let at = |j: Joint| p[j.index()];
    // Radii follow stature so children and giants keep their proportions.
    let k = skeleton.standing_height_m() / 1.75;
    let r = |m: f32| m * k;
    let up = Vec3::Y * k;

    let mut parts = vec![
        // Pelvis between the hip joints, abdomen and chest blended along the spine.
        Part::rigid(
            SpineBase,
            at(HipRight).with_y(-r(0.03)) * Vec3::new(0.55, 1.0, 1.0),
            at(HipLeft).with_y(-r(0.03)) * Vec3::new(0.55, 1.0, 1.0),
            (r(0.105), r(0.105)),
            Vec3::Y,
        )
        .section(1.0, 0.85),
        Part::rigid(
            SpineBase,
            at(SpineBase),
            at(SpineMid),
            (r(0.105), r(0.11)),
            Vec3::X,
        )
        .section(1.25, 0.8)
        .blend(None, Some(SpineMid), 0.5),
        Part::rigid(
            SpineMid,
            at(SpineMid),
            at(SpineShoulder) - up * 0.06,
            (r(0.115), r(0.13)),
            Vec3::X,
        )
        .section(1.3, 0.78)
        .blend(Some(SpineBase), Some(SpineShoulder), 0.4),
        Part::rigid(
            SpineShoulder,
            at(ShoulderRight) - up * 0.02,
            at(ShoulderLeft) - up * 0.02,
            (r(0.06), r(0.06)),
            Vec3::Y,
        )
        .section(1.0, 0.9),
        Part::rigid(
            Neck,
            at(SpineShoulder),
            at(Head) - up * 0.07,
            (r(0.045), r(0.042)),
            Vec3::X,
        )
        .blend(Some(SpineShoulder), None, 0.5),
        // Head: an egg around the Head joint, with a nose showing where the figure faces.
        Part::rigid(
            Head,
            at(Head) - up * 0.035,
            at(Head) + up * 0.035,
            (r(0.088), r(0.082)),
            Vec3::X,
        )
        .section(0.92, 1.05),
        Part::rigid(
            Head,
            at(Head) + Vec3::new(0.0, -0.01, 0.085) * k,
            at(Head) + Vec3::new(0.0, -0.015, 0.105) * k,
            (r(0.018), r(0.014)),
            Vec3::X,
        )
        .color(ACCENT_COLOR),
    ];
    for side in [Side::Left, Side::Right] {
        let [shoulder, elbow, wrist, hand, hip, knee, ankle, foot] = side.joints();
        let out = side.outward();
        parts.extend([
            Part::rigid(
                shoulder,
                at(shoulder),
                at(elbow),
                (r(0.05), r(0.04)),
                Vec3::Y,
            ),
            Part::rigid(elbow, at(elbow), at(wrist), (r(0.04), r(0.031)), Vec3::Y),
            // Hands: flat plates, palm down in the T-pose.
            Part::rigid(
                wrist,
                at(wrist) + out * r(0.01),
                at(hand) + out * r(0.03),
                (r(0.035), r(0.04)),
                Vec3::Z,
            )
            .section(1.0, 0.45)
            .color(ACCENT_COLOR),
            Part::rigid(hip, at(hip), at(knee), (r(0.075), r(0.055)), Vec3::X),
            Part::rigid(knee, at(knee), at(ankle), (r(0.05), r(0.036)), Vec3::X),
            // Feet: flat soles from behind the ankle to past the toe joint, on the floor.
            Part::rigid(
                ankle,
                at(ankle) + Vec3::new(0.0, -0.035, -0.04) * k,
                at(foot).with_y(at(ankle).y - 0.045 * k) + Vec3::Z * r(0.03),
                (r(0.04), r(0.04)),
                Vec3::X,
            )
            .section(0.95, 0.65)
            .color(ACCENT_COLOR),
            Part::ball(shoulder, at(shoulder), r(0.056)),
            Part::ball(elbow, at(elbow), r(0.043)),
            Part::ball(wrist, at(wrist), r(0.034)),
            Part::ball(hip, at(hip), r(0.075)),
            Part::ball(knee, at(knee), r(0.056)),
            Part::ball(ankle, at(ankle), r(0.042)),
        ]);
    }
    parts
}

#[derive(Clone, Copy)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn joints(self) -> [Joint; 8] {
        use Joint::*;
        match self {
            Self::Left => [
                ShoulderLeft,
                ElbowLeft,
                WristLeft,
                HandLeft,
                HipLeft,
                KneeLeft,
                AnkleLeft,
                FootLeft,
            ],
            Self::Right => [
                ShoulderRight,
                ElbowRight,
                WristRight,
                HandRight,
                HipRight,
                KneeRight,
                AnkleRight,
                FootRight,
            ],
        }
    }

    /// Direction away from the body's midline in the rest pose.
    fn outward(self) -> Vec3 {
        match self {
            Self::Left => Vec3::X,
            Self::Right => Vec3::NEG_X,
        }
    }
}

/// A closed capsule mesh: a pole, rings over both hemispherical caps, a pole; smooth normals.
fn capsule(part: &Part) -> SkinnedMesh {
    let length = (part.end - part.start).length();
    let (axis, width, depth) = part.axes();
    let (sx, sy) = part.section;
    let rim = |centre: Vec3, radius: f32, theta: f32| {
        centre + radius * (theta.cos() * sx * width + theta.sin() * sy * depth)
    };

    let mut positions = vec![part.start - axis * part.radius_start];
    let ring_angle = std::f32::consts::FRAC_PI_2 / CAP_RINGS as f32;
    // South cap rings (latitude −90° + step … 0°) around `start`, north cap (0° … 90° − step)
    // around `end`; the two equator rings form the tapered cylinder between them.
    let rings: Vec<(Vec3, f32)> = (1..=CAP_RINGS)
        .map(|i| {
            let phi = -std::f32::consts::FRAC_PI_2 + i as f32 * ring_angle;
            (
                part.start + axis * (part.radius_start * phi.sin()),
                part.radius_start * phi.cos(),
            )
        })
        .chain((0..CAP_RINGS).map(|i| {
            let phi = i as f32 * ring_angle;
            (
                part.end + axis * (part.radius_end * phi.sin()),
                part.radius_end * phi.cos(),
            )
        }))
        .collect();
    for &(centre, radius) in &rings {
        for a in 0..AROUND {
            let theta = a as f32 * std::f32::consts::TAU / AROUND as f32;
            positions.push(rim(centre, radius, theta));
        }
    }
    positions.push(part.end + axis * part.radius_end);

    let ring_vertex = |ring: usize, a: usize| (1 + ring * AROUND + a % AROUND) as u32;
    let north = (positions.len() - 1) as u32;
    let mut indices = Vec::with_capacity(6 * AROUND * rings.len());
    for a in 0..AROUND {
        indices.extend([0, ring_vertex(0, a + 1), ring_vertex(0, a)]);
        let last = rings.len() - 1;
        indices.extend([north, ring_vertex(last, a), ring_vertex(last, a + 1)]);
    }
    for ring in 0..rings.len() - 1 {
        for a in 0..AROUND {
            let (v00, v01) = (ring_vertex(ring, a), ring_vertex(ring, a + 1));
            let (v10, v11) = (ring_vertex(ring + 1, a), ring_vertex(ring + 1, a + 1));
            indices.extend([v00, v01, v11, v00, v11, v10]);
        }
    }
    if signed_volume(&positions, &indices) < 0.0 {
        for triangle in indices.chunks_exact_mut(3) {
            triangle.swap(1, 2);
        }
    }
    let normals = smooth_normals(&positions, &indices);

    let (joint_indices, joint_weights) = positions
        .iter()
        .map(|&position| {
            let t = if length > 0.0 {
                (position - part.start).dot(axis) / length
            } else {
                0.5
            };
            skin_weights(part, t)
        })
        .unzip();
    let colors_linear = vec![part.color; positions.len()];
    SkinnedMesh {
        positions,
        normals,
        colors_linear,
        joint_indices,
        joint_weights,
        indices,
    }
}

/// Joint indices and weights at fraction `t` along a part (outside [0, 1] in the caps).
fn skin_weights(
    part: &Part,
    t: f32,
) -> ([u16; INFLUENCES_PER_VERTEX], [f32; INFLUENCES_PER_VERTEX]) {
    let fade = |x: f32| {
        if part.blend_ratio <= 0.0 {
            0.0
        } else {
            let s = (x / part.blend_ratio).clamp(0.0, 1.0);
            0.5 * (1.0 - s * s * (3.0 - 2.0 * s))
        }
    };
    let start = part.blend_start.map_or(0.0, |_| fade(t));
    let end = part.blend_end.map_or(0.0, |_| fade(1.0 - t));
    let joint = |j: Option<Joint>| j.unwrap_or(part.owner).index() as u16;
    (
        [
            part.owner.index() as u16,
            joint(part.blend_start),
            joint(part.blend_end),
            0,
        ],
        [1.0 - start - end, start, end, 0.0],
    )
}

/// Six times the signed volume enclosed by a triangle list (positive when wound outward).
fn signed_volume(positions: &[Vec3], indices: &[u32]) -> f32 {
    let centre = positions.iter().sum::<Vec3>() / positions.len().max(1) as f32;
    indices
        .chunks_exact(3)
        .map(|t| {
            let [a, b, c] = [0, 1, 2].map(|i| positions[t[i] as usize] - centre);
            a.dot(b.cross(c))
        })
        .sum()
}

/// Area-weighted vertex normals.
pub(super) fn smooth_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|i| positions[t[i] as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            normals[i as usize] += n;
        }
    }
    normals
        .into_iter()
        .map(|n| n.try_normalize().unwrap_or(Vec3::Y))
        .collect()
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use glam::Quat;

    use super::*;
    use crate::motion::fk;
    use crate::skeleton::JOINT_COUNT;

    #[test]
    fn mesh_is_closed_valid_and_person_sized() {
        let skeleton = Skeleton::default();
        let character = mannequin(&skeleton).unwrap();
        let mesh = &character.mesh;
        mesh.validate(JOINT_COUNT).unwrap();
        assert_eq!(character.joint_count(), JOINT_COUNT);
        assert!(
            mesh.vertex_count() > 1500,
            "{} vertices",
            mesh.vertex_count()
        );
        // Few triangles: software rasterisers pay per triangle.
        let triangles = mesh.indices.len() / 3;
        assert!(triangles < 6000, "{triangles} triangles");

        // Closed and consistently wound: every directed edge has exactly one opposite twin.
        let mut edges: BTreeMap<(u32, u32), i32> = BTreeMap::new();
        for t in mesh.indices.chunks_exact(3) {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a, b)).or_default() += 1;
            }
        }
        for (&(a, b), &count) in &edges {
            assert_eq!(count, 1, "edge {a}->{b} used {count} times");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge {a}->{b} has no twin");
        }
        for n in &mesh.normals {
            assert!((n.length() - 1.0).abs() < 1e-4, "normal {n}");
        }

        // Stature: from the soles to the crown, about the skeleton's standing height.
        let (lo, hi) = mesh.bounds();
        let height = hi.y - lo.y;
        let expected = skeleton.standing_height_m();
        assert!(
            (height - expected).abs() < 0.08,
            "height {height} vs {expected}"
        );
        // Facing +Z: the nose is the frontmost point of the head.
        assert!(hi.z > 0.1 && lo.z > -0.2, "z range {lo} {hi}");
    }

    #[test]
    fn skinning_follows_forward_kinematics() {
        let skeleton = Skeleton::default().scaled(0.9);
        let character = mannequin(&skeleton).unwrap();
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        local[Joint::SpineBase.index()] = Quat::from_rotation_y(0.8);
        local[Joint::SpineMid.index()] = Quat::from_rotation_x(0.4);
        local[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(1.2);
        local[Joint::ElbowRight.index()] = Quat::from_rotation_y(-1.0);
        local[Joint::KneeLeft.index()] = Quat::from_rotation_x(0.9);
        let root = Vec3::new(0.5, 0.95, -1.0);

        let mut world = vec![JointTransform::IDENTITY; character.joint_count()];
        character
            .pose_joints(&skeleton, root, &local, &mut world)
            .unwrap();
        let mut positions = [Vec3::ZERO; JOINT_COUNT];
        fk::positions(&skeleton, root, &local, &mut positions);
        for joint in Joint::ALL {
            let got = world[joint.index()].translation;
            let want = positions[joint.index()];
            assert!(got.distance(want) < 1e-4, "{joint}: {got} vs {want}");
        }

        // Skinned vertices owned by the left hand's wrist stay next to the FK hand.
        let mut matrices = vec![glam::Mat4::IDENTITY; character.joint_count()];
        character.skinning_matrices(&world, &mut matrices).unwrap();
        let hand = positions[Joint::HandLeft.index()];
        let wrist = Joint::WristLeft.index() as u16;
        let near = (0..character.mesh.vertex_count())
            .filter(|&v| character.mesh.joint_indices[v][0] == wrist)
            .map(|v| character.skin_vertex(v, &matrices).distance(hand))
            .fold(0.0_f32, f32::max);
        assert!(near < 0.15, "hand vertices {near} m from the hand joint");
        assert!(hand.y > positions[Joint::Head.index()].y, "raised arm");

        // The whole mesh skinned at once agrees vertex by vertex, and the normals of vertices
        // owned by the wrist alone turn with it.
        let wrist_rotation = Quat::from_mat4(&matrices[wrist as usize]);
        let mut visited = 0;
        let mut turned = 0;
        character.skin_mesh(&matrices, |v, position, normal| {
            assert_eq!(v, visited);
            visited += 1;
            let single = character.skin_vertex(v, &matrices);
            assert!(
                position.distance(single) < 1e-5,
                "vertex {v}: {position} vs {single}"
            );
            if character.mesh.joint_indices[v][0] == wrist
                && character.mesh.joint_weights[v][0] == 1.0
            {
                let want = wrist_rotation * character.mesh.normals[v];
                assert!(
                    normal.distance(want) < 1e-4,
                    "vertex {v}: normal {normal} vs {want}"
                );
                turned += 1;
            }
        });
        assert_eq!(visited, character.mesh.vertex_count());
        assert!(turned > 10, "{turned} vertices owned by the wrist alone");
    }
}
