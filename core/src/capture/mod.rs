//! The acquisition half's data: the capture rig, the synthetic studio and recorded takes.
//!
//! - [`rig`]: the sensors, their intrinsics and poses on the stage (a TOML file, presets after the
//!   paper's studio).
//! - [`studio`]: renders what each sensor of a rig would see of a dancer performing a clip — depth
//!   and colour with the sensors' noise, edges, holes, timing and calibration errors — with the
//!   ground truth kept apart.
//! - [`take`]: a recording on disk: crash-safe, checksummed per-sensor streams that replay
//!   through [`crate::sensors::FrameSource`].
//! - [`unify`]: unification (eqs. 4–7): voxel clouds, the head-and-hands pre-alignment, ICP, and
//!   the static calibration of every sensor's `front_from_sensor`.
//! - [`track`]: Choreo's tracker (registration, one model fit over every view per moment) and
//!   the paper's (a particle filter per RGB-D station on colour and depth cues, eqs. 1–3);
//!   [`fusion`]: eq. 8 over per-sensor skeletons; [`archive`]: a tracked take as a 30 fps clip
//!   (eqs. 9–10); [`eval`]: the accuracy harness against the studio's truth.
//! - [`live`]: the kiosk's posture from one depth sensor: a visitor registered from a T-pose,
//!   tracked, and their held poses offered for search.

pub mod archive;
pub mod eval;
pub mod fusion;
pub mod geometry;
pub mod live;
pub mod rig;
pub mod studio;
pub mod take;
pub mod track;
pub mod unify;

use std::io::Write as _;
use std::path::Path;

/// Writes a small file so a crash leaves either the old or the new content: a synced temporary
/// file beside it, renamed into place.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(dir)?;
    file.write_all(bytes)?;
    file.as_file().sync_all()?;
    file.persist(path).map_err(|e| e.error)?;
    Ok(())
}
