//! The bridge to `choreo_core::synth`: baking the composition into per-frame poses.

use std::path::Path;

use glam::Vec2;

use choreo_core::skeleton::{Joint, JointPositions};

use super::project::ComposeDoc;
use super::services::Catalog;

/// What a bake needs, copied off the UI thread.
#[derive(Clone, Debug)]
pub struct BakeRequest {
    doc: ComposeDoc,
}

impl BakeRequest {
    /// A request for the current document.
    pub fn new(doc: &ComposeDoc) -> Self {
        Self { doc: doc.clone() }
    }
}

/// A baked composition: world joint positions per frame at `fps`.
#[derive(Clone, Debug, Default)]
pub struct Baked {
    /// The project revision this bake shows.
    pub revision: u64,
    pub fps: f32,
    pub poses_m: Vec<JointPositions>,
    /// Blend weight towards the next clip per frame (0 inside clips, rising across gaps).
    pub blend_weights: Vec<f32>,
    /// The fitted path spline, sampled for drawing.
    pub path_curve_m: Vec<Vec2>,
}

impl Baked {
    /// Length in seconds.
    pub fn duration_s(&self) -> f32 {
        self.poses_m.len() as f32 / self.fps.max(1.0)
    }

    fn frame_at(&self, time_s: f32) -> Option<usize> {
        (!self.poses_m.is_empty())
            .then(|| ((time_s * self.fps) as usize).min(self.poses_m.len() - 1))
    }

    /// The pose under the playhead.
    pub fn pose_at(&self, time_s: f32) -> Option<JointPositions> {
        self.frame_at(time_s).map(|f| self.poses_m[f])
    }

    /// The root's floor position and facing (unit, floor x–z) under the playhead.
    pub fn root_on_floor(&self, time_s: f32) -> Option<(Vec2, Vec2)> {
        let pose = self.pose_at(time_s)?;
        let root = pose[Joint::SpineBase.index()];
        let across = pose[Joint::HipLeft.index()] - pose[Joint::HipRight.index()];
        // Facing is perpendicular to the hip line, on the floor: left × up points forward.
        let facing = Vec2::new(across.z, -across.x)
            .try_normalize()
            .unwrap_or(Vec2::Y);
        Some((Vec2::new(root.x, root.z), facing))
    }

    /// Root speed (m/s) over time (s), for the plot.
    pub fn root_speed_points(&self) -> Vec<[f64; 2]> {
        self.poses_m
            .windows(2)
            .enumerate()
            .map(|(frame, pair)| {
                let a = pair[0][Joint::SpineBase.index()];
                let b = pair[1][Joint::SpineBase.index()];
                let speed = Vec2::new(b.x - a.x, b.z - a.z).length() * self.fps;
                [f64::from(frame as f32 / self.fps), f64::from(speed)]
            })
            .collect()
    }

    /// Blend weight over time (s), for the plot.
    pub fn blend_weight_points(&self) -> Vec<[f64; 2]> {
        self.blend_weights
            .iter()
            .enumerate()
            .map(|(frame, w)| [f64::from(frame as f32 / self.fps), f64::from(*w)])
            .collect()
    }
}

/// Bakes the composition.
pub fn bake(request: &BakeRequest, catalog: &Catalog, revision: u64) -> anyhow::Result<Baked> {
    if request.doc.clips.is_empty() {
        return Ok(Baked {
            revision,
            fps: 30.0,
            ..Baked::default()
        });
    }
    anyhow::bail!(
        "baking with {:?}: synthesis is not on main yet",
        catalog.db_path
    )
}

/// Bakes and writes the dance as BVH.
pub fn export_bvh(_request: &BakeRequest, path: &Path) -> anyhow::Result<()> {
    anyhow::bail!("exporting {path:?}: synthesis is not on main yet")
}
