//! The bridge to `choreo_core::search`: posture queries and pose files.

use std::path::Path;

use choreo_core::db::ClipId;
use choreo_core::motion::Category;
use choreo_core::skeleton::JointPositions;

use super::services::Catalog;

/// A single-posture query.
#[derive(Clone, Debug)]
pub struct SearchRequest {
    pub posture_m: JointPositions,
    pub category: Option<Category>,
}

/// One search result as the Compose tab lists it.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchHit {
    pub clip_id: ClipId,
    pub name: String,
    pub category: Category,
    /// First frame of the matched window.
    pub start_frame: usize,
    pub window_frames: usize,
    pub fps: f32,
    /// 0–100 % similarity for display.
    pub similarity_pct: f32,
}

/// Runs a query on the database of `catalog`.
pub fn search(catalog: &Catalog, _request: &SearchRequest) -> anyhow::Result<Vec<SearchHit>> {
    anyhow::bail!(
        "searching {:?}: the search engine is not on main yet",
        catalog.db_path
    )
}

/// Reads a pose JSON file.
pub fn load_pose(path: &Path) -> anyhow::Result<JointPositions> {
    anyhow::bail!("reading pose {path:?}: the pose format is not on main yet")
}
