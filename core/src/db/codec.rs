//! The compact frame encoding of the `clip_frames` table and the column-wise feature encoding of
//! the `clip_features` table.
//!
//! Frames (encoding [`FRAMES_ENCODING`]): all root positions first (`frame_count × 3` f32,
//! little-endian, lossless), then `frame_count × 21` rotations, frame-major, each 6 bytes in the
//! "smallest three" form: the largest-magnitude component is dropped (its sign made positive, which
//! is the same rotation) and the other three, which lie in ±1/√2, are quantised to 15 bits each;
//! the 2-bit index of the dropped component fills the 48-bit word. 138 bytes a frame.
//!
//! Error bound: each kept component is off by at most half a step (`QUANT_STEP / 2` ≈ 2.2e-5), the
//! rebuilt one by at most three times that, so the decoded rotation differs from the original by at
//! most [`ROTATION_ERROR_BOUND_RAD`] (1.5e-4 rad, 0.009°). Joint positions then differ by at most
//! that angle times the chain of bone lengths weighted by depth: under 1 mm for an adult.
//!
//! Features: `FEATURE_DIMS × frame_count` f32, dimension-major (`[dim][frame]`), little-endian, so
//! a search scan reads each dimension as one contiguous run.

use glam::{Quat, Vec3};

use super::StoredClipError;
use crate::motion::features::{FEATURE_DIMS, PostureFeatures};
use crate::motion::{Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Skeleton};

/// Identifier of the frame encoding described in the module docs, stored per clip.
pub const FRAMES_ENCODING: i64 = 1;

/// Bytes of one encoded rotation.
const ROTATION_BYTES: usize = 6;
/// Bytes of one encoded root position.
const ROOT_BYTES: usize = 12;
/// Bytes of one encoded frame: root position plus 21 rotations.
pub const FRAME_BYTES: usize = ROOT_BYTES + JOINT_COUNT * ROTATION_BYTES;

/// Largest magnitude of a component that is not the largest of a unit quaternion.
const COMPONENT_RANGE: f32 = std::f32::consts::FRAC_1_SQRT_2;
/// Largest quantisation code of a kept component (15 bits).
const CODE_MAX: u64 = (1 << 15) - 1;
/// Quantisation step of a kept component.
const QUANT_STEP: f32 = 2.0 * COMPONENT_RANGE / CODE_MAX as f32;

/// Largest rotation angle between a unit quaternion and its decoded form, in radians.
///
/// Kept components err by at most `QUANT_STEP / 2`; the rebuilt largest one (≥ 1/2) by at most
/// three times that; the quaternion distance is then ≤ √12 · `QUANT_STEP / 2` and the rotation angle
/// twice the quaternion distance, ≈ 1.5e-4 rad. The constant rounds that up to cover f32 rounding.
pub const ROTATION_ERROR_BOUND_RAD: f32 = 1.5e-4;

/// Why an encoded blob cannot be decoded.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum CodecError {
    #[error("blob has {actual} bytes, expected {expected}")]
    Size { expected: usize, actual: usize },
    #[error("non-finite value at byte {offset}")]
    NonFinite { offset: usize },
}

/// Encodes a clip's root positions and rotations as described in the module docs.
pub fn encode_frames(clip: &Clip) -> Vec<u8> {
    let mut out = Vec::with_capacity(clip.frame_count() * FRAME_BYTES);
    for root_m in &clip.root_positions_m {
        for c in root_m.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for &rotation in &clip.local_rotations {
        out.extend_from_slice(&encode_rotation(rotation));
    }
    out
}

/// Decodes [`encode_frames`] output of `frame_count` frames into root positions and rotations.
pub fn decode_frames(
    blob: &[u8],
    frame_count: usize,
) -> Result<(Vec<Vec3>, Vec<Quat>), CodecError> {
    let expected = frame_count * FRAME_BYTES;
    if blob.len() != expected {
        return Err(CodecError::Size {
            expected,
            actual: blob.len(),
        });
    }
    let (roots, rotations) = blob.split_at(frame_count * ROOT_BYTES);
    let root_positions_m = roots
        .chunks_exact(ROOT_BYTES)
        .enumerate()
        .map(|(frame, bytes)| {
            let f =
                |i: usize| f32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
            let root = Vec3::new(f(0), f(4), f(8));
            if root.is_finite() {
                Ok(root)
            } else {
                Err(CodecError::NonFinite {
                    offset: frame * ROOT_BYTES,
                })
            }
        })
        .collect::<Result<Vec<_>, _>>()?;
    let local_rotations = rotations
        .chunks_exact(ROTATION_BYTES)
        .map(decode_rotation)
        .collect();
    Ok((root_positions_m, local_rotations))
}

/// Builds the clip a stored row describes: decodes the frames and checks the arrays.
pub fn decode_clip(
    meta: ClipMeta,
    fps: f32,
    skeleton: Skeleton,
    blob: &[u8],
    frame_count: usize,
) -> Result<Clip, StoredClipError> {
    let (roots, rotations) = decode_frames(blob, frame_count)?;
    Ok(Clip::new(meta, fps, skeleton, roots, rotations)?)
}

/// The smallest-three encoding of one rotation.
fn encode_rotation(rotation: Quat) -> [u8; ROTATION_BYTES] {
    let components = rotation.to_array();
    let mut largest = 0;
    for i in 1..4 {
        if components[i].abs() > components[largest].abs() {
            largest = i;
        }
    }
    // q and -q are the same rotation: make the dropped component positive.
    let sign = if components[largest] < 0.0 { -1.0 } else { 1.0 };
    let mut word = (largest as u64) << 45;
    let mut shift = 30;
    for (i, &c) in components.iter().enumerate() {
        if i == largest {
            continue;
        }
        let unit = ((sign * c + COMPONENT_RANGE) / QUANT_STEP).round();
        let code = unit.clamp(0.0, CODE_MAX as f32) as u64;
        word |= code << shift;
        shift -= 15;
    }
    let bytes = word.to_le_bytes();
    [bytes[0], bytes[1], bytes[2], bytes[3], bytes[4], bytes[5]]
}

/// Inverse of [`encode_rotation`]; every 48-bit word decodes to a unit quaternion.
fn decode_rotation(bytes: &[u8]) -> Quat {
    let mut word_bytes = [0; 8];
    word_bytes[..ROTATION_BYTES].copy_from_slice(bytes);
    let word = u64::from_le_bytes(word_bytes);
    let largest = ((word >> 45) & 0b11) as usize;
    let mut components = [0.0_f32; 4];
    let mut shift = 30;
    let mut sum_sq = 0.0;
    for (i, component) in components.iter_mut().enumerate() {
        if i == largest {
            continue;
        }
        let code = (word >> shift) & CODE_MAX;
        *component = code as f32 * QUANT_STEP - COMPONENT_RANGE;
        sum_sq += *component * *component;
        shift -= 15;
    }
    components[largest] = (1.0 - sum_sq).max(0.0).sqrt();
    let rotation = Quat::from_array(components);
    if sum_sq > 1.0 {
        // Only a corrupt word can get here (valid kept components sum to at most 3/4).
        rotation.normalize()
    } else {
        rotation
    }
}

/// Per-frame search features of a clip, dimension-major (`columns[dim * frame_count + frame]`).
pub fn feature_columns(clip: &Clip) -> Vec<f32> {
    let frame_count = clip.frame_count();
    let height_m = clip.skeleton.standing_height_m();
    let mut columns = vec![0.0; FEATURE_DIMS * frame_count];
    for frame in 0..frame_count {
        let features = PostureFeatures::from_positions(&clip.joint_positions(frame), height_m);
        for (dim, value) in features.to_array().into_iter().enumerate() {
            columns[dim * frame_count + frame] = value;
        }
    }
    columns
}

/// Little-endian bytes of f32 values.
pub fn f32s_to_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Inverse of [`f32s_to_bytes`] for a blob that must hold exactly `count` values.
pub fn bytes_to_f32s(blob: &[u8], count: usize) -> Result<Vec<f32>, CodecError> {
    if blob.len() != count * 4 {
        return Err(CodecError::Size {
            expected: count * 4,
            actual: blob.len(),
        });
    }
    Ok(blob
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// The content hash of a clip's motion: BLAKE3 over the encoding identifier, frame rate, frame
/// count, bone lengths and encoded frames. Metadata (name, category, notes) is not part of it, so
/// the same motion imported twice under different names is recognised.
pub fn content_hash(
    fps: f32,
    bone_lengths_m: &[f32],
    frame_count: usize,
    frames: &[u8],
) -> [u8; 32] {
    let mut hasher = blake3::Hasher::new();
    hasher.update(b"choreo clip frames v");
    hasher.update(&FRAMES_ENCODING.to_le_bytes());
    hasher.update(&fps.to_le_bytes());
    hasher.update(&(frame_count as u64).to_le_bytes());
    hasher.update(&f32s_to_bytes(bone_lengths_m));
    hasher.update(frames);
    *hasher.finalize().as_bytes()
}

#[cfg(test)]
mod tests {
    use rand::{Rng as _, SeedableRng as _};

    use super::*;

    use crate::db::tests::angle_between;

    #[test]
    fn rotations_decode_within_the_stated_bound() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut worst_rad = 0.0_f32;
        let mut samples: Vec<Quat> = (0..200_000)
            .map(|_| {
                let v = glam::Vec4::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                Quat::from_vec4(v).normalize()
            })
            .collect();
        // Edge cases: identity, axis-aligned half turns, ties between components, negative w.
        samples.extend([
            Quat::IDENTITY,
            -Quat::IDENTITY,
            Quat::from_xyzw(1.0, 0.0, 0.0, 0.0),
            Quat::from_xyzw(0.0, 0.0, -1.0, 0.0),
            Quat::from_xyzw(0.5, 0.5, 0.5, 0.5),
            Quat::from_xyzw(-0.5, 0.5, -0.5, 0.5),
            Quat::from_xyzw(COMPONENT_RANGE, 0.0, 0.0, -COMPONENT_RANGE),
        ]);
        for q in samples {
            let decoded = decode_rotation(&encode_rotation(q));
            assert!((decoded.length() - 1.0).abs() < 1e-6, "{decoded}");
            worst_rad = worst_rad.max(angle_between(q, decoded));
        }
        assert!(
            worst_rad <= ROTATION_ERROR_BOUND_RAD,
            "worst error {worst_rad} rad exceeds the bound"
        );
        // The bound is tight enough to mean something.
        assert!(worst_rad > 0.3 * ROTATION_ERROR_BOUND_RAD, "{worst_rad}");
    }

    #[test]
    fn every_word_decodes_to_a_unit_quaternion() {
        for word in [0_u64, u64::MAX, 0x7fff_7fff_7fff, 0x3fff_ffff_ffff] {
            let q = decode_rotation(&word.to_le_bytes()[..6]);
            assert!((q.length() - 1.0).abs() < 1e-5, "{word:x}: {q}");
        }
    }

    #[test]
    fn wrong_sizes_are_reported() {
        assert_eq!(
            decode_frames(&[0; 10], 1).unwrap_err(),
            CodecError::Size {
                expected: FRAME_BYTES,
                actual: 10
            }
        );
        assert_eq!(
            bytes_to_f32s(&[0; 6], 2).unwrap_err(),
            CodecError::Size {
                expected: 8,
                actual: 6
            }
        );
    }
}
