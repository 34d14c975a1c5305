//! The search's data layout, shared by the window table, its block bounds and the kernels: how
//! many values a window has and how many windows a block holds. A leaf, so those modules agree on
//! it without importing each other.

use crate::motion::features::FEATURE_DIMS;

/// Values per window: the 21 taper-weighted mean features, then `Σ τ Σ w_i |v_i|²`.
pub const WINDOW_DIMS: usize = FEATURE_DIMS + 1;

/// Index of the energy dimension.
pub(crate) const ENERGY_DIM: usize = FEATURE_DIMS;

/// Windows per block (about a second of motion at 30 fps; a multiple of the kernels' lanes).
pub(crate) const BLOCK_WINDOWS: usize = 32;
