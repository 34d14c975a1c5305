//! Project files (`.choreo`) on the worker threads that read and write them: core's
//! `synth::project::file` with the clips resolved in the open database.

use std::path::Path;

use anyhow::Context as _;

use choreo_core::synth::Project;
use choreo_core::synth::project::file;

use super::dbio::{self, Catalog, DbAccess};

/// Reads a project, resolving its clips in the database (by id, else by content hash).
pub fn load(path: &Path, catalog: &Catalog) -> anyhow::Result<Project> {
    let db = dbio::open(&catalog.db_path, DbAccess::ReadOnly)?;
    file::load(path, &db).with_context(|| format!("opening {}", path.display()))
}

/// Writes a project atomically (temporary file, fsync, rename).
pub fn save(path: &Path, project: &Project) -> anyhow::Result<()> {
    file::save(path, project).with_context(|| format!("saving {}", path.display()))
}
