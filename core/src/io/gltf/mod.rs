//! glTF 2.0: export of animated, skinned characters (`.glb`).

pub mod export;
#[cfg(test)]
pub(crate) mod khronos_validator;

pub use export::{GltfDancer, GltfExportError, export_glb, write_glb};
