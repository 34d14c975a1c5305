//! File formats: BVH motion in and out, glTF export.

pub mod bvh;
pub mod gltf;
