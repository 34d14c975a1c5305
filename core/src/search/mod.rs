//! Online motion search by posture (paper eq. 11).

mod features;

pub use features::{END_EFFECTORS, FEATURE_DIMS, NORMAL_COUNT, PostureFeatures, VECTOR_COUNT};
