//! Project files (`.choreo`): the bridge to synth's versioned, atomic save and load.

use std::path::Path;

use super::project::ComposeDoc;
use super::services::Catalog;

/// Reads a project, resolving its clips against the database.
pub fn load(path: &Path, _catalog: &Catalog) -> anyhow::Result<ComposeDoc> {
    anyhow::bail!("opening {path:?}: project files are not on main yet")
}

/// Writes a project atomically.
pub fn save(path: &Path, _doc: &ComposeDoc, _catalog: &Catalog) -> anyhow::Result<()> {
    anyhow::bail!("saving {path:?}: project files are not on main yet")
}
