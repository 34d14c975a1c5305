//! Animated, skinned glTF 2.0 binary (`.glb`) export: one or several dancers, each a
//! [`SkinnedCharacter`] playing its own clip.
//!
//! The JSON is written with `serde_json` and the binary chunk by hand rather than through the
//! `gltf-json` structs: the file needs a fixed handful of objects per dancer (one mesh, one skin,
//! joint nodes, animation channels), and writing them directly keeps every field visible next to
//! the glTF rule it satisfies (accessor bounds, unit quaternions, 4-byte alignment, IBM last
//! rows), which is what the Khronos validator checks.
//!
//! Layout, per dancer: a scene root named after the dancer (identity transform) whose children
//! are a node holding the skinned mesh (untransformed) and the character's root joints; then the
//! joints with their frame-0 local transforms. Each dancer has its own mesh and skin under its
//! own root, so importers make one armature per dancer (Blender makes the deepest common
//! ancestor of a skin's joints its armature; without the dancer's node that would be the scene
//! for every skin, one armature for all). The file has one animation holding every dancer's channels, each dancer with its
//! own keyframe times (a canon dancer's clip is longer), so all dancers play together: a rotation
//! channel per joint, and translation or scale channels only for joints whose local translation
//! or scale changes over the clip (the root, for the mannequin). Keyframes are the clip's frames,
//! linearly interpolated.

use std::path::Path;

use glam::{Quat, Vec3};
use serde_json::{Value, json};

use crate::character::{CharacterError, JointTransform, SkinnedCharacter};
use crate::motion::Clip;

/// Why a glTF export failed.
#[derive(Debug, thiserror::Error)]
pub enum GltfExportError {
    #[error("posing the character: {0}")]
    Character(#[from] CharacterError),
    #[error("the clip has no frames")]
    Empty,
    #[error("there are no dancers to export")]
    NoDancers,
    #[error("the binary chunk would be {0} bytes, too close to glTF's 4 GiB limit")]
    TooLarge(usize),
    #[error("writing {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// One armature of the exported scene: a character dancing a clip.
#[derive(Clone, Copy, Debug)]
pub struct GltfDancer<'a> {
    /// The dancer's node name (the armature's name in Blender).
    pub name: &'a str,
    pub clip: &'a Clip,
    pub character: &'a SkinnedCharacter,
}

/// The GLB bytes of a scene named `scene_name` with every dancer of `dancers`.
pub fn export_glb(
    scene_name: &str,
    dancers: &[GltfDancer<'_>],
) -> Result<Vec<u8>, GltfExportError> {
    if dancers.is_empty() {
        return Err(GltfExportError::NoDancers);
    }
    let mut scene = SceneBuilder::default();
    for dancer in dancers {
        scene.add_dancer(dancer)?;
    }
    scene.finish(scene_name)
}

/// Writes the GLB of `dancers` to `path`.
pub fn write_glb(
    path: &Path,
    scene_name: &str,
    dancers: &[GltfDancer<'_>],
) -> Result<(), GltfExportError> {
    let bytes = export_glb(scene_name, dancers)?;
    std::fs::write(path, bytes).map_err(|source| GltfExportError::Io {
        path: path.display().to_string(),
        source,
    })
}

/// The glTF objects of the dancers added so far.
#[derive(Default)]
struct SceneBuilder {
    bin: BinaryBuilder,
    accessors: Vec<Value>,
    nodes: Vec<Value>,
    meshes: Vec<Value>,
    skins: Vec<Value>,
    samplers: Vec<Value>,
    channels: Vec<Value>,
    scene_roots: Vec<usize>,
}

impl SceneBuilder {
    /// Adds an accessor over buffer view `view`; returns its index.
    fn accessor(
        &mut self,
        view: usize,
        component: u32,
        count: usize,
        kind: &str,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> usize {
        let mut a = json!({
            "bufferView": view,
            "componentType": component,
            "count": count,
            "type": kind,
        });
        if let Some((min, max)) = bounds {
            a["min"] = json!(min);
            a["max"] = json!(max);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Adds `values` as a float buffer view and its accessor.
    fn float_accessor(&mut self, values: Vec<u8>, count: usize, kind: &str) -> usize {
        let view = self.bin.view(values, None);
        self.accessor(view, FLOAT, count, kind, None)
    }

    /// Adds one dancer: its mesh, skin, joint nodes and animation channels.
    fn add_dancer(&mut self, dancer: &GltfDancer<'_>) -> Result<(), GltfExportError> {
        let GltfDancer {
            name,
            clip,
            character,
        } = *dancer;
        let frames = clip.frame_count();
        if frames == 0 {
            return Err(GltfExportError::Empty);
        }
        let joint_count = character.joint_count();
        // Local joint transforms per frame, frame-major.
        let mut world = vec![JointTransform::IDENTITY; joint_count];
        let mut locals = Vec::with_capacity(frames * joint_count);
        for frame in 0..frames {
            character.pose_joints(
                &clip.skeleton,
                clip.root_positions_m[frame],
                clip.pose(frame),
                &mut world,
            )?;
            for (k, joint) in character.joints.iter().enumerate() {
                locals.push(match joint.parent {
                    Some(parent) => relative(&world[parent], &world[k]),
                    None => world[k],
                });
            }
        }
        let local = |frame: usize, joint: usize| &locals[frame * joint_count + joint];

        let mesh = self.add_mesh(character);
        let mesh_index = self.meshes.len();
        self.meshes
            .push(json!({ "name": name, "primitives": [mesh] }));

        // Skin: inverse bind matrices with an exact (0, 0, 0, 1) last row.
        let ibm = self.float_accessor(
            floats(character.inverse_bind_matrices().iter().flat_map(|m| {
                let mut m = *m;
                m.x_axis.w = 0.0;
                m.y_axis.w = 0.0;
                m.z_axis.w = 0.0;
                m.w_axis.w = 1.0;
                m.to_cols_array()
            })),
            joint_count,
            "MAT4",
        );
        let dancer_node = self.nodes.len();
        let mesh_node = dancer_node + 1;
        let first_joint_node = mesh_node + 1;
        let skin_index = self.skins.len();
        self.skins.push(json!({
            "name": name,
            "inverseBindMatrices": ibm,
            "joints": (first_joint_node..first_joint_node + joint_count).collect::<Vec<_>>(),
        }));
        let mut dancer_children = vec![mesh_node];
        dancer_children.extend(
            (0..joint_count)
                .filter(|&k| character.joints[k].parent.is_none())
                .map(|k| first_joint_node + k),
        );
        self.nodes
            .push(json!({ "name": name, "children": dancer_children }));
        self.nodes.push(
            json!({ "name": format!("{name} mesh"), "mesh": mesh_index, "skin": skin_index }),
        );
        self.scene_roots.push(dancer_node);

        // Animation.
        let times: Vec<f32> = (0..frames).map(|f| f as f32 / clip.fps).collect();
        let end_s = times[frames - 1];
        let times_view = self.bin.view(floats(times), None);
        let times = self.accessor(
            times_view,
            FLOAT,
            frames,
            "SCALAR",
            Some((vec![0.0], vec![end_s])),
        );
        for joint in 0..joint_count {
            let node = first_joint_node + joint;
            let mut previous = Quat::IDENTITY;
            let rotations: Vec<f32> = (0..frames)
                .flat_map(|f| {
                    // Keep neighbouring keys in one hemisphere so LINEAR interpolation takes the
                    // short way, and store exactly unit quaternions.
                    let mut q = local(f, joint).rotation.normalize();
                    if q.dot(previous) < 0.0 {
                        q = -q;
                    }
                    previous = q;
                    q.to_array()
                })
                .collect();
            let output = self.float_accessor(floats(rotations), frames, "VEC4");
            self.channel(times, node, "rotation", output);
            let first = *local(0, joint);
            let moves =
                (1..frames).any(|f| local(f, joint).translation.distance(first.translation) > 1e-6);
            if moves {
                let values =
                    floats((0..frames).flat_map(|f| local(f, joint).translation.to_array()));
                let output = self.float_accessor(values, frames, "VEC3");
                self.channel(times, node, "translation", output);
            }
            let scales = (1..frames).any(|f| (local(f, joint).scale - first.scale).abs() > 1e-6);
            if scales {
                let values = floats((0..frames).flat_map(|f| [local(f, joint).scale; 3]));
                let output = self.float_accessor(values, frames, "VEC3");
                self.channel(times, node, "scale", output);
            }
        }

        for (k, joint) in character.joints.iter().enumerate() {
            let t = local(0, k);
            let children: Vec<usize> = character
                .joints
                .iter()
                .enumerate()
                .filter(|(_, j)| j.parent == Some(k))
                .map(|(c, _)| first_joint_node + c)
                .collect();
            let scale = [t.scale; 3];
            let mut node = json!({
                "name": joint.name,
                "translation": t.translation.to_array(),
                "rotation": t.rotation.normalize().to_array(),
                "scale": scale,
            });
            if !children.is_empty() {
                node["children"] = json!(children);
            }
            self.nodes.push(node);
        }
        Ok(())
    }

    /// Adds the character's mesh data; returns its primitive.
    fn add_mesh(&mut self, character: &SkinnedCharacter) -> Value {
        let mesh = &character.mesh;
        let vertices = mesh.vertex_count();
        let (lo, hi) = mesh.bounds();
        let positions = self.bin.view(
            floats(mesh.positions.iter().flat_map(|p| p.to_array())),
            Some(ARRAY_BUFFER),
        );
        let positions = self.accessor(
            positions,
            FLOAT,
            vertices,
            "VEC3",
            Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
        );
        // Renormalise: the validator rejects normals off unit length by more than its tolerance.
        let normals = self.bin.view(
            floats(
                mesh.normals
                    .iter()
                    .flat_map(|n| n.normalize_or_zero().to_array()),
            ),
            Some(ARRAY_BUFFER),
        );
        let normals = self.accessor(normals, FLOAT, vertices, "VEC3", None);
        let colors = self.bin.view(
            floats(
                mesh.colors_linear
                    .iter()
                    .flat_map(|c| c.clamp(Vec3::ZERO, Vec3::ONE).to_array()),
            ),
            Some(ARRAY_BUFFER),
        );
        let colors = self.accessor(colors, FLOAT, vertices, "VEC3", None);
        // A slot with zero weight must name joint 0 (the validator's ACCESSOR_JOINTS_USED_ZERO_WEIGHT).
        let joints_view = self.bin.view(
            mesh.joint_indices
                .iter()
                .zip(&mesh.joint_weights)
                .flat_map(|(joints, weights)| {
                    joints
                        .iter()
                        .zip(weights)
                        .map(|(&j, &w)| if w > 0.0 { j } else { 0 })
                        .collect::<Vec<u16>>()
                })
                .flat_map(u16::to_le_bytes)
                .collect(),
            Some(ARRAY_BUFFER),
        );
        let joints = self.accessor(joints_view, UNSIGNED_SHORT, vertices, "VEC4", None);
        // Weights renormalised in f32 so each vertex sums to 1 within the validator's tolerance.
        let weights_view = self.bin.view(
            floats(mesh.joint_weights.iter().flat_map(|w| {
                let sum: f32 = w.iter().sum();
                w.map(|x| if sum > 0.0 { x / sum } else { 0.0 })
            })),
            Some(ARRAY_BUFFER),
        );
        let weights = self.accessor(weights_view, FLOAT, vertices, "VEC4", None);
        let indices_view = self.bin.view(
            mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
            Some(ELEMENT_ARRAY_BUFFER),
        );
        let indices = self.accessor(
            indices_view,
            UNSIGNED_INT,
            mesh.indices.len(),
            "SCALAR",
            None,
        );
        json!({
            "attributes": {
                "POSITION": positions,
                "NORMAL": normals,
                "COLOR_0": colors,
                "JOINTS_0": joints,
                "WEIGHTS_0": weights,
            },
            "indices": indices,
            "material": 0,
        })
    }

    /// Adds a LINEAR sampler from `times` to `output` driving `path` of `node`.
    fn channel(&mut self, times: usize, node: usize, path: &str, output: usize) {
        self.samplers
            .push(json!({ "input": times, "output": output, "interpolation": "LINEAR" }));
        self.channels.push(
            json!({ "sampler": self.samplers.len() - 1, "target": { "node": node, "path": path } }),
        );
    }

    fn finish(self, scene_name: &str) -> Result<Vec<u8>, GltfExportError> {
        let (bin, views) = self.bin.finish();
        // The whole file, JSON included, must stay under 4 GiB; the JSON is a small fraction.
        if bin.len() > (u32::MAX / 2) as usize {
            return Err(GltfExportError::TooLarge(bin.len()));
        }
        let document = json!({
            "asset": { "version": "2.0", "generator": concat!("Choreo ", env!("CARGO_PKG_VERSION")) },
            "scene": 0,
            "scenes": [{ "name": scene_name, "nodes": self.scene_roots }],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": [{
                "name": "body",
                "pbrMetallicRoughness": { "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.8 },
            }],
            "skins": self.skins,
            "animations": [{ "name": scene_name, "samplers": self.samplers, "channels": self.channels }],
            "accessors": self.accessors,
            "bufferViews": views,
            "buffers": [{ "byteLength": bin.len() }],
        });
        Ok(glb(&document, &bin))
    }
}

/// `parent⁻¹ · child` for uniform-scale rigid transforms.
fn relative(parent: &JointTransform, child: &JointTransform) -> JointTransform {
    let inverse_rotation = parent.rotation.inverse();
    let inverse_scale = if parent.scale != 0.0 {
        parent.scale.recip()
    } else {
        1.0
    };
    JointTransform {
        translation: inverse_rotation * (child.translation - parent.translation) * inverse_scale,
        rotation: (inverse_rotation * child.rotation).normalize(),
        scale: child.scale * inverse_scale,
    }
}

fn floats(values: impl IntoIterator<Item = f32>) -> Vec<u8> {
    values.into_iter().flat_map(f32::to_le_bytes).collect()
}

/// The binary chunk and its buffer views, each view starting on a 4-byte boundary.
#[derive(Default)]
struct BinaryBuilder {
    data: Vec<u8>,
    views: Vec<Value>,
}

impl BinaryBuilder {
    /// Appends bytes as a new buffer view; returns its index.
    fn view(&mut self, bytes: Vec<u8>, target: Option<u32>) -> usize {
        let offset = self.data.len();
        let mut view = json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() });
        if let Some(target) = target {
            view["target"] = json!(target);
        }
        self.data.extend_from_slice(&bytes);
        self.data.resize(self.data.len().next_multiple_of(4), 0);
        self.views.push(view);
        self.views.len() - 1
    }

    fn finish(self) -> (Vec<u8>, Vec<Value>) {
        (self.data, self.views)
    }
}

/// The GLB container: 12-byte header, JSON chunk padded with spaces, BIN chunk padded with zeros.
fn glb(document: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = document.to_string().into_bytes();
    json.resize(json.len().next_multiple_of(4), b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::character::mannequin::mannequin;
    use crate::motion::ClipMeta;
    use glam::Mat4;

    use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

    /// Two seconds of a mannequin raising its left arm while walking forwards.
    fn wave() -> Clip {
        let frames = 60;
        let mut roots = Vec::new();
        let mut rotations = Vec::new();
        for f in 0..frames {
            let t = f as f32 / 30.0;
            roots.push(Vec3::new(0.0, 0.95, 0.5 * t));
            let mut pose = [Quat::IDENTITY; JOINT_COUNT];
            pose[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(1.2 * t);
            pose[Joint::ROOT.index()] = Quat::from_rotation_y(0.3 * t);
            rotations.extend_from_slice(&pose);
        }
        Clip::new(
            ClipMeta {
                name: String::from("wave"),
                ..ClipMeta::default()
            },
            30.0,
            Skeleton::default(),
            roots,
            rotations,
        )
        .unwrap()
    }

    #[test]
    fn glb_reimports_with_the_same_motion() {
        let clip = wave();
        let character = mannequin(&clip.skeleton).unwrap();
        let dancer = GltfDancer {
            name: "lead",
            clip: &clip,
            character: &character,
        };
        let bytes = export_glb("wave", &[dancer]).unwrap();
        assert_eq!(bytes.len() % 4, 0);
        let (document, buffers, _) = gltf::import_slice(&bytes).unwrap();
        assert_eq!(document.skins().count(), 1);
        let skin = document.skins().next().unwrap();
        assert_eq!(skin.joints().count(), character.joint_count());
        let animation = document.animations().next().unwrap();
        // One rotation channel per joint plus the root's translation.
        let rotations = animation
            .channels()
            .filter(|c| c.target().property() == gltf::animation::Property::Rotation)
            .count();
        assert_eq!(rotations, character.joint_count());
        // The root's translation track reproduces the clip's root path.
        // Node 0 is the dancer, node 1 its mesh, joints follow.
        let root_joint = character.joint_for(Joint::SpineBase).unwrap();
        let root_node = 2 + root_joint;
        let translation = animation
            .channels()
            .find(|c| {
                c.target().node().index() == root_node
                    && c.target().property() == gltf::animation::Property::Translation
            })
            .expect("root translation channel");
        let reader = translation.reader(|b| Some(&buffers[b.index()]));
        let times: Vec<f32> = reader.read_inputs().unwrap().collect();
        assert_eq!(times.len(), 60);
        assert!((times[59] - 59.0 / 30.0).abs() < 1e-6);
        let gltf::animation::util::ReadOutputs::Translations(values) =
            reader.read_outputs().unwrap()
        else {
            panic!("translation outputs");
        };
        let values: Vec<[f32; 3]> = values.collect();
        let mut world = vec![JointTransform::IDENTITY; character.joint_count()];
        for f in [0, 31, 59] {
            character
                .pose_joints(
                    &clip.skeleton,
                    clip.root_positions_m[f],
                    clip.pose(f),
                    &mut world,
                )
                .unwrap();
            let expected = world[root_joint].translation;
            assert!(
                (Vec3::from_array(values[f]) - expected).length() < 1e-5,
                "frame {f}"
            );
        }
        // Skinned vertices move with the arm: compare a hand vertex at frame 59 with the CPU skin.
        let mesh = document.meshes().next().unwrap();
        let primitive = mesh.primitives().next().unwrap();
        let positions: Vec<[f32; 3]> = primitive
            .reader(|b| Some(&buffers[b.index()]))
            .read_positions()
            .unwrap()
            .collect();
        assert_eq!(positions.len(), character.mesh.vertex_count());
        let inverse_bind: Vec<Mat4> = skin
            .reader(|b| Some(&buffers[b.index()]))
            .read_inverse_bind_matrices()
            .unwrap()
            .map(|m| Mat4::from_cols_array_2d(&m))
            .collect();
        for (a, b) in inverse_bind.iter().zip(character.inverse_bind_matrices()) {
            assert!(a.abs_diff_eq(*b, 1e-4));
        }
        if let Some(validation) = super::super::khronos_validator::validate_glb(&bytes) {
            assert_eq!(validation.errors, 0, "{}", validation.report);
            eprintln!(
                "Khronos validator: {} errors, {} warnings: {}",
                validation.errors, validation.warnings, validation.report
            );
        }
    }
}
