//! The project: the one composition model. The app edits it (every change an [`EditCommand`]
//! applied by [`Project::apply`]), project files save it ([`file`]), and both the app and
//! `choreo compose` bake it through [`Project::composition`], so they give the same dance.
//!
//! A project refers to database clips by [`SourceClip`] (id, content hash, name, length) and
//! holds no motion: the clips load on their own (the app loads them on a worker while the user
//! keeps editing), and [`Project::composition`] pairs the placements with the loaded clips.

pub mod edit;
pub mod file;

use std::collections::HashMap;
use std::sync::Arc;

use glam::Vec2;

use super::composition::{ClipRef, ComposeError, Composition, PlacedClip, Trim};
use super::formation::Formation;
use super::path::{FloorPath, PathError, PathParams};
use crate::db::{ClipId, ClipSummary, DbError, MotionDb};
use crate::motion::Clip;

pub use edit::EditCommand;
pub use file::{PROJECT_FORMAT, PROJECT_VERSION, ProjectError, ProjectFile, load, save};

/// The stage set a new project is shown on (a stage preset key).
pub const DEFAULT_STAGE: &str = "theatre";
/// The blend gap left before a clip added after the last one, seconds.
pub const DEFAULT_GAP_S: f32 = 0.5;
/// The shortest played part of a clip, seconds.
pub const MIN_CLIP_S: f32 = 0.2;
/// The path used while none is drawn: straight across the stage, left to right (floor metres).
pub const DEFAULT_PATH_M: [Vec2; 2] = [Vec2::new(-3.0, 0.0), Vec2::new(3.0, 0.0)];

/// A database clip as a project refers to it.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceClip {
    pub clip_ref: ClipRef,
    /// The clip's name (shown on the timeline and in errors).
    pub name: String,
    /// Length of the whole source clip, seconds.
    pub duration_s: f32,
}

impl SourceClip {
    /// The reference to a listed database clip.
    pub fn from_summary(summary: &ClipSummary) -> Self {
        Self {
            clip_ref: ClipRef {
                clip_id: summary.clip_id,
                content_hash: summary.content_hash_hex(),
            },
            name: summary.name.clone(),
            duration_s: summary.duration_s(),
        }
    }
}

/// One clip on the project's timeline.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipPlacement {
    pub source: SourceClip,
    /// Timeline time of the in point, seconds.
    pub start_s: f32,
    /// The played part of the source clip.
    pub trim: Trim,
}

impl ClipPlacement {
    /// First played source time, seconds.
    pub fn in_s(&self) -> f32 {
        self.trim.in_s
    }

    /// End of the played part in source time, seconds (the clip's end when untrimmed).
    pub fn out_s(&self) -> f32 {
        self.trim
            .out_s
            .unwrap_or(self.source.duration_s)
            .min(self.source.duration_s)
    }

    /// Where the played part ends on the timeline, seconds.
    pub fn end_s(&self) -> f32 {
        self.start_s + self.out_s() - self.in_s()
    }
}

/// The project being composed.
#[derive(Clone, Debug, PartialEq)]
pub struct Project {
    /// Display name (also the exported dance's name).
    pub name: String,
    /// The stage set it is shown on (a stage preset key: `"theatre"`, `"studio"`, `"open-air"`).
    pub stage: String,
    /// The stroke as drawn (floor x–z, metres).
    pub drawn_points_m: Vec<Vec2>,
    /// Control points of the spline fitted to the stroke (editable); empty while none is drawn.
    pub control_points_m: Vec<Vec2>,
    pub path_params: PathParams,
    /// The placed clips, in the order they were added.
    pub clips: Vec<ClipPlacement>,
    pub formation: Formation,
}

impl Default for Project {
    fn default() -> Self {
        Self {
            name: String::from("Choreo dance"),
            stage: String::from(DEFAULT_STAGE),
            drawn_points_m: Vec::new(),
            control_points_m: Vec::new(),
            path_params: PathParams::default(),
            clips: Vec::new(),
            formation: Formation::default(),
        }
    }
}

impl Project {
    /// End of the last clip on the timeline, seconds.
    pub fn duration_s(&self) -> f32 {
        self.clips
            .iter()
            .map(ClipPlacement::end_s)
            .fold(0.0, f32::max)
    }

    /// Where a clip added after the others starts: after the last one, with a blend gap.
    pub fn next_start_s(&self) -> f32 {
        if self.clips.is_empty() {
            0.0
        } else {
            self.duration_s() + DEFAULT_GAP_S
        }
    }

    /// The floor path the dance follows: the fitted control points, or the default straight
    /// line while none is drawn.
    pub fn floor_path(&self) -> Result<FloorPath, PathError> {
        if self.control_points_m.len() >= 4 {
            FloorPath::from_control_points(
                self.drawn_points_m.clone(),
                self.control_points_m.clone(),
                &self.path_params,
            )
        } else {
            FloorPath::fit(&DEFAULT_PATH_M, &self.path_params)
        }
    }

    /// The composition to bake: the floor path and every placement paired with its loaded
    /// clip from `clips` (by id).
    pub fn composition(
        &self,
        clips: &HashMap<ClipId, Arc<Clip>>,
    ) -> Result<Composition, ComposeError> {
        let mut composition = Composition::new(self.name.clone(), self.floor_path()?);
        for (index, placement) in self.clips.iter().enumerate() {
            let source = &placement.source;
            let clip =
                clips
                    .get(&source.clip_ref.clip_id)
                    .ok_or_else(|| ComposeError::ClipNotLoaded {
                        index,
                        name: source.name.clone(),
                    })?;
            let mut placed =
                PlacedClip::new(source.clip_ref.clone(), Arc::clone(clip), placement.start_s);
            placed.trim = placement.trim;
            composition.add_clip(placed);
        }
        Ok(composition)
    }

    /// Loads every clip the project places from `db` (each once).
    pub fn load_clips(&self, db: &MotionDb) -> Result<HashMap<ClipId, Arc<Clip>>, DbError> {
        let mut clips = HashMap::new();
        for placement in &self.clips {
            let clip_id = placement.source.clip_ref.clip_id;
            if let std::collections::hash_map::Entry::Vacant(slot) = clips.entry(clip_id) {
                slot.insert(Arc::new(db.load_clip(clip_id)?));
            }
        }
        Ok(clips)
    }
}
