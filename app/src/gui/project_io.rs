//! Project files (`.choreo`, synth's versioned format): the document ↔ `synth::project`.

use std::path::Path;

use anyhow::Context as _;
use glam::Vec2;

use choreo_core::synth::project::{
    ClipEntry, DancerEntry, PROJECT_FORMAT, PROJECT_VERSION, PathFile, ProjectFile,
};
use choreo_core::synth::{Character, PathParams};

use super::dbio;
use super::project::{ClipRef, ComposeDoc, Dancer, Mirror, PlacedClip};
use super::services::{Catalog, DbAccess};
use super::synthio;

/// Reads a project, resolving its clips in the database (by id, else by content hash).
pub fn load(path: &Path, catalog: &Catalog) -> anyhow::Result<ComposeDoc> {
    let db = dbio::open(&catalog.db_path, DbAccess::ReadOnly)?;
    let opening = || format!("opening {}", path.display());
    let file = ProjectFile::load(path).with_context(opening)?;
    let composition = file.resolve_in(path, &db).with_context(opening)?;
    let floor = composition.path();
    // glTF characters are stored relative to the project's folder when they can be.
    let folder = path.parent().unwrap_or_else(|| Path::new("."));
    let dancers = file
        .dancers
        .iter()
        .map(|d| Dancer {
            character: match &d.character {
                Character::Gltf { path } => Character::Gltf {
                    path: folder.join(path),
                },
                Character::Mannequin => Character::Mannequin,
            },
            offset_m: Vec2::from_array(d.offset_m),
            mirror: if d.mirror { Mirror::Yes } else { Mirror::No },
            delay_s: d.delay_s,
        })
        .collect();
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
        dancers,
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
        dancers: doc
            .dancers
            .iter()
            .map(|d| DancerEntry {
                character: match &d.character {
                    Character::Gltf { path: file } => Character::Gltf {
                        path: relative_to(file, path.parent()),
                    },
                    Character::Mannequin => Character::Mannequin,
                },
                offset_m: d.offset_m.to_array(),
                mirror: d.mirror == Mirror::Yes,
                delay_s: d.delay_s,
            })
            .collect(),
    };
    file.save(path)
        .with_context(|| format!("saving {}", path.display()))
}

/// `file` relative to `folder` when it lies inside it (a project folder moved with its
/// characters keeps working); otherwise as given.
fn relative_to(file: &Path, folder: Option<&Path>) -> std::path::PathBuf {
    folder
        .filter(|f| !f.as_os_str().is_empty())
        .and_then(|f| file.strip_prefix(f).ok())
        .map_or_else(|| file.to_path_buf(), Path::to_path_buf)
}
