//! Path-driven motion synthesis (paper "Motion synthesis", eq. 12): a drawn floor path, clips
//! placed on a timeline, and their composition into one continuous dance.
//!
//! - [`path`]: drawn points → Gaussian smoothing → cubic B-spline with `N_c + 1` control points
//!   (eq. 12) → arc length `Â(u)`; editable control points.
//! - [`composition`]: the editable [`Composition`] (the undo unit) and what gaps, cuts and
//!   overlaps mean.
//! - [`travel`]: a clip's root path `P^R` fitted with a B-spline and split into travel and sway.
//! - [`blend`]: ease-in/out weights, slerp, and the per-frame [`Timeline`].
//! - [`foot_contact`]: contact detection and foot planting with two-bone IK.
//! - [`bake`]: [`Baker`] turns a composition into a [`Bake`] (one 30 fps clip), incrementally.
//! - [`project`]: the [`Project`] users edit (path, placed clip references, formation, stage),
//!   its [`EditCommand`]s and its `.choreo` file; it builds the composition to bake.
//! - [`formation`]: the dancers who perform the dance — character, offset, mirror, canon delay.
//! - [`export`]: a baked project written for other tools — `.glb` with every dancer, or BVH.

pub mod bake;
pub mod blend;
pub mod composition;
pub mod export;
mod floor_angle;
pub mod foot_contact;
pub mod formation;
pub mod path;
pub mod project;
pub mod quality;
#[cfg(test)]
mod real_tests;
mod spline;
#[cfg(test)]
pub(crate) mod test_clips;
pub mod travel;

pub use bake::{Bake, Baker, ClipAnalysis};
pub use blend::{FrameMix, FrameSource, Timeline};
pub use composition::{ClipRef, ComposeError, Composition, PlacedClip, Seam, SeamKind, Trim};
pub use formation::{CharacterChoice, Dancer, Formation, MAX_DANCERS};
pub use path::{FloorPath, PathCursor, PathError, PathParams, PathSample};
pub use project::{ClipPlacement, EditCommand, Project, SourceClip};
pub use spline::FitError;
pub use travel::ClipTravel;
