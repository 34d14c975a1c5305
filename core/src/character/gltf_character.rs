//! Skinned glTF characters, loaded with the `gltf` crate and mapped onto the canonical skeleton.
//!
//! Everything is brought into one rest-pose model space: skinned primitives are skinned once at
//! the rest pose (so several skins with their own inverse bind matrices share one joint list), and
//! rigid primitives hanging under joint nodes (the usual way low-poly robots are built) become
//! fully weighted to their nearest joint. The model is turned about Y so that its left side is on
//! +X (glTF's convention already has Y up and +Z forward). Joints are the skins' joints plus the
//! mesh-less leaf nodes under them (`Head_end`-style tips), which give end bones their direction.

use std::collections::HashMap;
use std::path::Path;

use glam::{Mat3, Mat4, Quat, Vec3};

use super::{
    CharacterError, CharacterJoint, INFLUENCES_PER_VERTEX, JointTransform, SkinnedCharacter,
    SkinnedMesh,
};
use crate::skeleton::Joint;
use crate::skeleton::names::canonical_joint_for_name;

/// Loads a skinned character from a `.glb` or `.gltf` file.
pub fn load(path: &Path) -> Result<SkinnedCharacter, CharacterError> {
    let shown = path.display().to_string();
    let (document, buffers, _images) =
        gltf::import(path).map_err(|source| CharacterError::Gltf {
            path: shown.clone(),
            source,
        })?;
    let name = path
        .file_stem()
        .map_or_else(|| shown.clone(), |s| s.to_string_lossy().into_owned());
    from_document(&name, &document, &buffers).map_err(|err| match err {
        CharacterError::BadMesh(what) | CharacterError::Invalid { what, .. } => {
            CharacterError::Invalid { path: shown, what }
        }
        other => other,
    })
}

/// A node of the default scene with its global rest transform.
struct SceneNode<'a> {
    node: gltf::Node<'a>,
    parent: Option<usize>,
    scene_from_node: Mat4,
}

/// Builds a character from a parsed glTF document.
pub fn from_document(
    name: &str,
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Result<SkinnedCharacter, CharacterError> {
    let invalid = |what: String| CharacterError::BadMesh(what);
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| invalid("no scene".to_owned()))?;

    // Depth-first, parents first.
    let mut nodes: Vec<SceneNode<'_>> = Vec::new();
    let mut stack: Vec<(gltf::Node<'_>, Option<usize>, Mat4)> =
        scene.nodes().map(|n| (n, None, Mat4::IDENTITY)).collect();
    stack.reverse();
    while let Some((node, parent, scene_from_parent)) = stack.pop() {
        let scene_from_node =
            scene_from_parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        let index = nodes.len();
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child, Some(index), scene_from_node));
        }
        nodes.push(SceneNode {
            node,
            parent,
            scene_from_node,
        });
        if nodes.len() > 100_000 {
            return Err(invalid("node hierarchy too large or cyclic".to_owned()));
        }
    }
    let by_gltf_index: HashMap<usize, usize> = nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.node.index(), i))
        .collect();

    // Joints: every skin joint, plus mesh-less leaves under joints (tips).
    let mut is_joint = vec![false; nodes.len()];
    for skin in document.skins() {
        for joint in skin.joints() {
            if let Some(&i) = by_gltf_index.get(&joint.index()) {
                is_joint[i] = true;
            }
        }
    }
    if !is_joint.iter().any(|&j| j) {
        return Err(invalid("no skin joints in the default scene".to_owned()));
    }
    for i in 0..nodes.len() {
        if let Some(parent) = nodes[i].parent
            && is_joint[parent]
            && nodes[i].node.mesh().is_none()
            && nodes[i].node.children().len() == 0
        {
            is_joint[i] = true;
        }
    }
    let mut joint_of_node = vec![None; nodes.len()];
    let mut scene_joints: Vec<(String, Option<usize>, Mat4)> = Vec::new();
    for (i, scene_node) in nodes.iter().enumerate() {
        if !is_joint[i] {
            continue;
        }
        let parent = ancestors(&nodes, i).find_map(|a| joint_of_node[a]);
        joint_of_node[i] = Some(scene_joints.len());
        let name = scene_node
            .node
            .name()
            .map_or_else(|| format!("node{}", scene_node.node.index()), str::to_owned);
        scene_joints.push((name, parent, scene_node.scene_from_node));
    }

    let mut mesh = SkinnedMesh::default();
    for (i, scene_node) in nodes.iter().enumerate() {
        let Some(gltf_mesh) = scene_node.node.mesh() else {
            continue;
        };
        let skin = scene_node.node.skin();
        let rigid_joint = std::iter::once(i)
            .chain(ancestors(&nodes, i))
            .find_map(|a| joint_of_node[a])
            .unwrap_or(0);
        let skin_joints: Vec<(usize, Mat4)> = match &skin {
            Some(skin) => {
                let inverse_binds: Vec<Mat4> = skin
                    .reader(|b| buffers.get(b.index()).map(|d| &d.0[..]))
                    .read_inverse_bind_matrices()
                    .map(|m| m.map(|c| Mat4::from_cols_array_2d(&c)).collect())
                    .unwrap_or_default();
                skin.joints()
                    .enumerate()
                    .map(|(s, joint)| {
                        let node = by_gltf_index.get(&joint.index()).copied();
                        let joint_index =
                            node.and_then(|n| joint_of_node[n]).unwrap_or(rigid_joint);
                        let scene_from_joint =
                            node.map_or(Mat4::IDENTITY, |n| nodes[n].scene_from_node);
                        let bind = inverse_binds.get(s).copied().unwrap_or(Mat4::IDENTITY);
                        (joint_index, scene_from_joint * bind)
                    })
                    .collect()
            }
            None => Vec::new(),
        };
        for primitive in gltf_mesh.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let part = read_primitive(
                &primitive,
                buffers,
                &skin_joints,
                rigid_joint,
                scene_node.scene_from_node,
            )
            .map_err(|what| {
                invalid(format!(
                    "mesh {} ({}): {what}",
                    gltf_mesh.index(),
                    gltf_mesh.name().unwrap_or("unnamed")
                ))
            })?;
            mesh.append(&part);
        }
    }
    if mesh.indices.is_empty() {
        return Err(invalid("no triangle meshes".to_owned()));
    }

    let mut joints: Vec<CharacterJoint> = Vec::with_capacity(scene_joints.len());
    let mut claimed = [false; crate::skeleton::JOINT_COUNT];
    for (name, parent, scene_from_joint) in scene_joints {
        let canonical = canonical_joint_for_name(&name)
            .filter(|j| !std::mem::replace(&mut claimed[j.index()], true));
        joints.push(CharacterJoint {
            name,
            parent,
            model_from_joint_rest: JointTransform::from_mat4(scene_from_joint),
            canonical,
        });
    }
    face_left_on_positive_x(&mut joints, &mut mesh);
    let (lo, hi) = mesh.bounds();
    SkinnedCharacter::new(name, mesh, joints, hi.y - lo.y)
}

/// Indices of the ancestors of node `i`, nearest first.
fn ancestors<'n>(nodes: &'n [SceneNode<'_>], i: usize) -> impl Iterator<Item = usize> + 'n {
    std::iter::successors(nodes[i].parent, |&p| nodes[p].parent)
}

/// One triangle primitive in scene space at rest, with joint indices into the character.
fn read_primitive(
    primitive: &gltf::Primitive<'_>,
    buffers: &[gltf::buffer::Data],
    skin_joints: &[(usize, Mat4)],
    rigid_joint: usize,
    scene_from_node: Mat4,
) -> Result<SkinnedMesh, String> {
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let local_positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or("no POSITION attribute")?
        .map(Vec3::from_array)
        .collect();
    let n = local_positions.len();
    let indices: Vec<u32> = match reader.read_indices() {
        Some(indices) => indices.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {bad} past {n} vertices"));
    }
    let local_normals: Option<Vec<Vec3>> = reader
        .read_normals()
        .map(|it| it.map(Vec3::from_array).collect());
    let color = Vec3::from_slice(
        &primitive
            .material()
            .pbr_metallic_roughness()
            .base_color_factor()[..3],
    );

    let skinned = !skin_joints.is_empty();
    let joints: Option<Vec<[u16; 4]>> = reader.read_joints(0).map(|j| j.into_u16().collect());
    let weights: Option<Vec<[f32; 4]>> = reader.read_weights(0).map(|w| w.into_f32().collect());
    let mut part = SkinnedMesh::default();
    for (v, &local_position) in local_positions.iter().enumerate() {
        let (mut joint_indices, mut joint_weights) =
            ([rigid_joint as u16, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]);
        let mut scene_from_vertex = scene_from_node;
        if skinned && let (Some(joints), Some(weights)) = (&joints, &weights) {
            let (Some(js), Some(ws)) = (joints.get(v), weights.get(v)) else {
                return Err(format!("vertex {v}: missing JOINTS_0/WEIGHTS_0"));
            };
            let sum: f32 = ws.iter().sum();
            if sum > 0.0 && sum.is_finite() {
                let mut blended = Mat4::ZERO;
                for slot in 0..INFLUENCES_PER_VERTEX {
                    let &(joint, scene_from_bind) =
                        skin_joints.get(js[slot] as usize).ok_or_else(|| {
                            format!(
                                "vertex {v}: joint {} past the skin's {}",
                                js[slot],
                                skin_joints.len()
                            )
                        })?;
                    let w = ws[slot] / sum;
                    joint_indices[slot] = joint as u16;
                    joint_weights[slot] = w;
                    blended += scene_from_bind * w;
                }
                scene_from_vertex = blended;
            }
        }
        let position = scene_from_vertex.transform_point3(local_position);
        if !position.is_finite() {
            return Err(format!("vertex {v}: non-finite position"));
        }
        let normal_matrix = Mat3::from_mat4(scene_from_vertex).inverse().transpose();
        part.positions.push(position);
        part.normals.push(
            local_normals
                .as_ref()
                .and_then(|normals| normals.get(v))
                .and_then(|&normal| (normal_matrix * normal).try_normalize())
                .unwrap_or(Vec3::ZERO),
        );
        part.colors_linear.push(color);
        part.joint_indices.push(joint_indices);
        part.joint_weights.push(joint_weights);
    }
    // A mirroring node transform turns the winding inside out: flip it back so front faces
    // stay counter-clockwise (renderers cull back faces).
    if Mat3::from_mat4(scene_from_node).determinant() < 0.0 {
        part.indices = indices
            .chunks_exact(3)
            .flat_map(|t| [t[0], t[2], t[1]])
            .collect();
    } else {
        part.indices = indices;
    }
    if local_normals.is_none() || part.normals.contains(&Vec3::ZERO) {
        let computed = super::mannequin::smooth_normals(&part.positions, &part.indices);
        for (normal, computed) in part.normals.iter_mut().zip(computed) {
            if *normal == Vec3::ZERO {
                *normal = computed;
            }
        }
    }
    Ok(part)
}

/// Turns the model about Y so that the mapped left shoulder (or hip) lies on +X of the right one.
fn face_left_on_positive_x(joints: &mut [CharacterJoint], mesh: &mut SkinnedMesh) {
    let position = |canonical: Joint| {
        joints
            .iter()
            .find(|j| j.canonical == Some(canonical))
            .map(|j| j.model_from_joint_rest.translation)
    };
    let across = [
        (Joint::ShoulderLeft, Joint::ShoulderRight),
        (Joint::HipLeft, Joint::HipRight),
    ]
    .into_iter()
    .find_map(|(l, r)| Some(position(l)? - position(r)?))
    .map(|v| v.with_y(0.0));
    let Some(across) = across.and_then(Vec3::try_normalize) else {
        return;
    };
    let model_from_scene = Quat::from_rotation_arc(across, Vec3::X);
    let turn = JointTransform {
        rotation: model_from_scene,
        ..JointTransform::IDENTITY
    };
    for joint in joints {
        joint.model_from_joint_rest = turn * joint.model_from_joint_rest;
    }
    for p in &mut mesh.positions {
        *p = model_from_scene * *p;
    }
    for n in &mut mesh.normals {
        *n = model_from_scene * *n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{JOINT_COUNT, Skeleton};

    fn robot() -> SkinnedCharacter {
        let dir = crate::shared_data::locate().expect("shared data folder");
        load(&dir.join("characters/RobotExpressive.glb")).unwrap()
    }

    #[test]
    fn robot_loads_with_its_joints_and_a_valid_mesh() {
        let robot = robot();
        robot.mesh.validate(robot.joint_count()).unwrap();
        assert!(robot.joint_count() >= 43, "{} joints", robot.joint_count());
        for name in [
            "Hips",
            "Abdomen",
            "Torso_1",
            "Neck",
            "Head",
            "UpperArmL",
            "LowerLegR",
            "Middle1L",
        ] {
            assert!(robot.joint_named(name).is_some(), "joint {name}");
        }
        let mapped: Vec<Joint> = robot.joints.iter().filter_map(|j| j.canonical).collect();
        assert!(mapped.len() >= 15, "mapped {mapped:?}");
        assert!(
            robot.mesh.vertex_count() > 5000,
            "{} vertices",
            robot.mesh.vertex_count()
        );
        // Upright at rest: the head above the hips above the feet.
        let y = |name: &str| {
            robot.joints[robot.joint_named(name).unwrap()]
                .model_from_joint_rest
                .translation
                .y
        };
        assert!(y("Head") > y("Hips") && y("Hips") > y("FootL"));
    }

    #[test]
    fn canonical_pose_drives_the_robot_hand_to_the_right_place() {
        let robot = robot();
        let skeleton = Skeleton::default();
        let root = Vec3::new(1.0, 0.95, 2.0);
        let mut world = vec![JointTransform::IDENTITY; robot.joint_count()];
        let mut local = [Quat::IDENTITY; JOINT_COUNT];
        let at = |world: &[JointTransform], name: &str| {
            world[robot.joint_named(name).unwrap()].translation
        };

        // T-pose: the left hand out on +X at shoulder height, the right one on −X; feet near the floor.
        robot
            .pose_joints(&skeleton, root, &local, &mut world)
            .unwrap();
        let (hand_left, hand_right, shoulder) = (
            at(&world, "Middle1L"),
            at(&world, "Middle1R"),
            at(&world, "UpperArmL"),
        );
        assert!(hand_left.x - root.x > 0.4, "left hand {hand_left}");
        assert!(root.x - hand_right.x > 0.4, "right hand {hand_right}");
        assert!(
            (hand_left.y - shoulder.y).abs() < 0.12,
            "T-pose hand {hand_left} vs shoulder {shoulder}"
        );
        let foot = at(&world, "FootL");
        assert!(foot.y < 0.25 && foot.y > -0.05, "foot {foot}");

        // The left arm raised (90° about +Z at the shoulder): the hand goes above the head.
        local[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        robot
            .pose_joints(&skeleton, root, &local, &mut world)
            .unwrap();
        let (hand, head) = (at(&world, "Middle1L"), at(&world, "Head"));
        assert!(hand.y > head.y, "raised hand {hand} below head {head}");
        assert!(
            (hand.x - shoulder.x).abs() < 0.15,
            "raised hand {hand} over the shoulder"
        );

        // Turned to face +X (yaw 90° at the root): the left hand points to −Z.
        local = [Quat::IDENTITY; JOINT_COUNT];
        local[Joint::SpineBase.index()] = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        robot
            .pose_joints(&skeleton, root, &local, &mut world)
            .unwrap();
        let hand = at(&world, "Middle1L");
        assert!(
            root.z - hand.z > 0.4 && (hand.x - root.x).abs() < 0.2,
            "turned hand {hand}"
        );

        // Skinned hand vertices follow their joints.
        let mut matrices = vec![Mat4::IDENTITY; robot.joint_count()];
        robot.skinning_matrices(&world, &mut matrices).unwrap();
        let (lo, hi) = (0..robot.mesh.vertex_count())
            .map(|v| robot.skin_vertex(v, &matrices))
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p), hi.max(p))
            });
        let height = hi.y - lo.y;
        assert!(
            (height - skeleton.standing_height_m()).abs() < 0.1,
            "posed bounds {lo} {hi}"
        );
        assert!(lo.y.abs() < 0.08, "feet on the floor: {lo}");
    }
}
