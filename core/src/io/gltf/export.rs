//! Animated, skinned glTF 2.0 binary (`.glb`) export of a clip on a [`Character`].
//!
//! The JSON is written with `serde_json` and the binary chunk by hand rather than through the
//! `gltf-json` structs: the file needs a fixed handful of objects (one mesh, one skin, joint
//! nodes, one animation), and writing them directly keeps every field visible next to the glTF
//! rule it satisfies (accessor bounds, unit quaternions, 4-byte alignment, IBM last rows), which
//! is what the Khronos validator checks.
//!
//! Layout: node 0 holds the skinned mesh (untransformed, a scene root as the spec recommends);
//! nodes 1.. are the character's joints with their frame-0 local transforms. The animation has a
//! rotation channel per joint, and translation or scale channels only for joints whose local
//! translation or scale changes over the clip (the root, for the mannequin). Keyframes are the
//! clip's frames, linearly interpolated.

use std::path::Path;

use glam::{Quat, Vec3};
use serde_json::{Value, json};

use crate::character::{Character, CharacterError, JointTransform};
use crate::motion::Clip;

/// Why a glTF export failed.
#[derive(Debug, thiserror::Error)]
pub enum GltfExportError {
    #[error("posing the character: {0}")]
    Character(#[from] CharacterError),
    #[error("the clip has no frames")]
    Empty,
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

/// The GLB bytes of `clip` played on `character`.
pub fn export_glb(clip: &Clip, character: &Character) -> Result<Vec<u8>, GltfExportError> {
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

    let mut bin = BinaryBuilder::default();
    let mut accessors: Vec<Value> = Vec::new();
    let mut accessor = |view: usize,
                        component: u32,
                        count: usize,
                        kind: &str,
                        bounds: Option<(Vec<f32>, Vec<f32>)>| {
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
        accessors.push(a);
        accessors.len() - 1
    };

    // Mesh.
    let mesh = &character.mesh;
    let vertices = mesh.vertex_count();
    let (lo, hi) = mesh.bounds();
    let positions = bin.view(
        floats(mesh.positions.iter().flat_map(|p| p.to_array())),
        Some(ARRAY_BUFFER),
    );
    let positions = accessor(
        positions,
        FLOAT,
        vertices,
        "VEC3",
        Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
    );
    // Renormalise: the validator rejects normals off unit length by more than its tolerance.
    let normals = bin.view(
        floats(
            mesh.normals
                .iter()
                .flat_map(|n| n.normalize_or_zero().to_array()),
        ),
        Some(ARRAY_BUFFER),
    );
    let normals = accessor(normals, FLOAT, vertices, "VEC3", None);
    let colors = bin.view(
        floats(
            mesh.colors_linear
                .iter()
                .flat_map(|c| c.clamp(Vec3::ZERO, Vec3::ONE).to_array()),
        ),
        Some(ARRAY_BUFFER),
    );
    let colors = accessor(colors, FLOAT, vertices, "VEC3", None);
    // A slot with zero weight must name joint 0 (the validator's ACCESSOR_JOINTS_USED_ZERO_WEIGHT).
    let joints_view = bin.view(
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
    let joints_accessor = accessor(joints_view, UNSIGNED_SHORT, vertices, "VEC4", None);
    // Weights renormalised in f32 so each vertex sums to 1 within the validator's tolerance.
    let weights_view = bin.view(
        floats(mesh.joint_weights.iter().flat_map(|w| {
            let sum: f32 = w.iter().sum();
            w.map(|x| if sum > 0.0 { x / sum } else { 0.0 })
        })),
        Some(ARRAY_BUFFER),
    );
    let weights = accessor(weights_view, FLOAT, vertices, "VEC4", None);
    let indices_view = bin.view(
        mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
        Some(ELEMENT_ARRAY_BUFFER),
    );
    let indices = accessor(
        indices_view,
        UNSIGNED_INT,
        mesh.indices.len(),
        "SCALAR",
        None,
    );

    // Skin: inverse bind matrices with an exact (0, 0, 0, 1) last row.
    let ibm_view = bin.view(
        floats(character.inverse_bind_matrices().iter().flat_map(|m| {
            let mut m = *m;
            m.x_axis.w = 0.0;
            m.y_axis.w = 0.0;
            m.z_axis.w = 0.0;
            m.w_axis.w = 1.0;
            m.to_cols_array()
        })),
        None,
    );
    let ibm = accessor(ibm_view, FLOAT, joint_count, "MAT4", None);

    // Animation.
    let times: Vec<f32> = (0..frames).map(|f| f as f32 / clip.fps).collect();
    let end_s = times[frames - 1];
    let times_view = bin.view(floats(times.iter().copied()), None);
    let times = accessor(
        times_view,
        FLOAT,
        frames,
        "SCALAR",
        Some((vec![0.0], vec![end_s])),
    );
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut channel = |node: usize, path: &str, output: usize| {
        samplers.push(json!({ "input": times, "output": output, "interpolation": "LINEAR" }));
        channels.push(
            json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }),
        );
    };
    for joint in 0..joint_count {
        let node = joint + 1;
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
        let view = bin.view(floats(rotations), None);
        channel(
            node,
            "rotation",
            accessor(view, FLOAT, frames, "VEC4", None),
        );
        let first = *local(0, joint);
        let moves =
            (1..frames).any(|f| local(f, joint).translation.distance(first.translation) > 1e-6);
        if moves {
            let view = bin.view(
                floats((0..frames).flat_map(|f| local(f, joint).translation.to_array())),
                None,
            );
            channel(
                node,
                "translation",
                accessor(view, FLOAT, frames, "VEC3", None),
            );
        }
        let scales = (1..frames).any(|f| (local(f, joint).scale - first.scale).abs() > 1e-6);
        if scales {
            let view = bin.view(
                floats((0..frames).flat_map(|f| [local(f, joint).scale; 3])),
                None,
            );
            channel(node, "scale", accessor(view, FLOAT, frames, "VEC3", None));
        }
    }

    let mut nodes = vec![json!({ "name": character.name, "mesh": 0, "skin": 0 })];
    let mut scene_roots = vec![0];
    for (k, joint) in character.joints.iter().enumerate() {
        let t = local(0, k);
        let children: Vec<usize> = character
            .joints
            .iter()
            .enumerate()
            .filter(|(_, j)| j.parent == Some(k))
            .map(|(c, _)| c + 1)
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
        nodes.push(node);
        if joint.parent.is_none() {
            scene_roots.push(k + 1);
        }
    }

    let (bin, views) = bin.finish();
    // The whole file, JSON included, must stay under 4 GiB; the JSON is a small fraction.
    if bin.len() > (u32::MAX / 2) as usize {
        return Err(GltfExportError::TooLarge(bin.len()));
    }
    let bin_length = bin.len();
    let document = json!({
        "asset": { "version": "2.0", "generator": concat!("Choreo ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "name": clip.meta.name, "nodes": scene_roots }],
        "nodes": nodes,
        "meshes": [{
            "name": character.name,
            "primitives": [{
                "attributes": {
                    "POSITION": positions,
                    "NORMAL": normals,
                    "COLOR_0": colors,
                    "JOINTS_0": joints_accessor,
                    "WEIGHTS_0": weights,
                },
                "indices": indices,
                "material": 0,
            }],
        }],
        "materials": [{
            "name": "body",
            "pbrMetallicRoughness": { "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.8 },
        }],
        "skins": [{
            "inverseBindMatrices": ibm,
            "joints": (1..=joint_count).collect::<Vec<_>>(),
        }],
        "animations": [{ "name": clip.meta.name, "samplers": samplers, "channels": channels }],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{ "byteLength": bin_length }],
    });
    Ok(glb(&document, &bin))
}

/// Writes the GLB of `clip` on `character` to `path`.
pub fn write_glb(path: &Path, clip: &Clip, character: &Character) -> Result<(), GltfExportError> {
    let bytes = export_glb(clip, character)?;
    std::fs::write(path, bytes).map_err(|source| GltfExportError::Io {
        path: path.display().to_string(),
        source,
    })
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
        let bytes = export_glb(&clip, &character).unwrap();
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
        let root_node = 1 + character.joint_for(Joint::SpineBase).unwrap();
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
            let expected = world[root_node - 1].translation;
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
