//! File formats: BVH motion in and out.

pub mod bvh;
