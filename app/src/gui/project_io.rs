//! Project files (`.choreo`, synth's versioned format): the document ↔ `synth::project`.

use std::path::Path;

use anyhow::Context as _;
use glam::Vec2;

use choreo_core::synth::project::{
    self, ClipEntry, PROJECT_FORMAT, PROJECT_VERSION, PathFile, ProjectFile,
};
use choreo_core::synth::{Character, PathParams};

use super::dbio;
use super::project::{ClipRef, ComposeDoc, PlacedClip};
use super::services::{Catalog, DbAccess};
use super::synthio;

/// Reads a project, resolving its clips in the database (by id, else by content hash).
pub fn load(path: &Path, catalog: &Catalog) -> anyhow::Result<ComposeDoc> {
    let db = dbio::open(&catalog.db_path, DbAccess::ReadOnly)?;
    let composition =
        project::load(path, &db).with_context(|| format!("opening {}", path.display()))?;
    let floor = composition.path();
    Ok(ComposeDoc {
        name: composition.name.clone(),
        stage: composition.stage.clone(),
        raw_path_m: floor.drawn_points_m().to_vec(),
        control_points_m: floor.control_points_m().to_vec(),
        clips: composition
            .clips()
            .iter()
            .map(|p| {
                let duration_s = p.clip.duration_s();
                PlacedClip {
                    clip: ClipRef {
                        clip_id: p.clip_ref.clip_id,
                        content_hash: p.clip_ref.content_hash.clone(),
                        name: p.clip.meta.name.clone(),
                        duration_s,
                    },
                    start_s: p.start_s,
                    in_s: p.trim.in_s,
                    out_s: p.trim.out_s.unwrap_or(duration_s).min(duration_s),
                }
            })
            .collect(),
    })
}

/// Writes a project atomically (temporary file, fsync, rename). A composition without a drawn
/// path is saved with the default straight path it is shown on.
pub fn save(path: &Path, doc: &ComposeDoc, _catalog: &Catalog) -> anyhow::Result<()> {
    let floor = synthio::floor_path(doc)?;
    let points = |list: &[Vec2]| list.iter().map(|p| p.to_array()).collect();
    let file = ProjectFile {
        format: PROJECT_FORMAT.to_owned(),
        version: PROJECT_VERSION,
        name: doc.name.clone(),
        path: PathFile {
            drawn_points_m: points(floor.drawn_points_m()),
            control_points_m: points(floor.control_points_m()),
            params: PathParams::default(),
        },
        clips: doc
            .clips
            .iter()
            .map(|p| ClipEntry {
                clip_id: p.clip.clip_id.0,
                content_hash: p.clip.content_hash.clone(),
                name: p.clip.name.clone(),
                start_s: p.start_s,
                trim_in_s: p.in_s,
                trim_out_s: Some(p.out_s),
            })
            .collect(),
        stage: doc.stage.clone(),
        character: Character::Mannequin,
    };
    file.save(path)
        .with_context(|| format!("saving {}", path.display()))
}
