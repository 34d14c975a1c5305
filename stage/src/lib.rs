//! The 3D stage on wgpu: floor, set, lights, shadows and skinned dancers. No egui types here;
//! `choreo_app::stage_bridge` shows it in egui through a paint callback. A crate of its own so
//! that this stays true: it cannot reach egui, eframe or winit, and `packaging/test.sh` checks
//! its dependency tree for them.
//!
//! [`StageRenderer::prepare`] records the sun's shadow pass. Where egui's pass has a depth
//! buffer (the app's window asks eframe for one), [`StageRenderer::paint`] draws the 3D scene
//! straight into egui's pass inside the callback's viewport. Where it has none (egui's default,
//! as in egui_kittest), `prepare` also draws the scene into an offscreen colour + depth target of
//! the view's size and `paint` copies that image in with one full-screen triangle. Each view
//! (identified by a caller-chosen [`ViewId`]) has its own buffers, so several stages can be on
//! screen in one frame.
//!
//! Dancers are posed and skinned on the CPU (`choreo_core::character`): a view's skinned vertices
//! go up in one vertex buffer per frame, and each dancer is one indexed draw.

pub mod camera;
pub mod gpu_types;
mod pipelines;
mod renderer;
pub mod scenery;
pub mod shaders;

use choreo_core::motion::Clip;
use choreo_core::motion::mirror::{mirror_point, mirror_rotation, mirror_skeleton};
use choreo_core::skeleton::{JOINT_COUNT, Joint, Skeleton};
use glam::{Quat, Vec3};

pub use camera::OrbitCamera;
pub use renderer::{EguiPass, PrepareStats, StageRenderer};
pub use scenery::StagePreset;

/// A character registered with a [`StageRenderer`]; the mannequin is always
/// [`CharacterId::MANNEQUIN`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CharacterId(pub u32);

impl CharacterId {
    /// The built-in mannequin, registered by [`StageRenderer::new`].
    pub const MANNEQUIN: Self = Self(0);
}

/// Identifies one on-screen stage view (its offscreen target and buffers).
pub type ViewId = u64;

/// One dancer in one frame: a canonical pose and how to draw it.
#[derive(Clone, Debug, PartialEq)]
pub struct DancerPose {
    pub character: CharacterId,
    /// The dancer's bone lengths (the character is scaled to its standing height).
    pub skeleton: Skeleton,
    /// SpineBase in world (m).
    pub root_m: Vec3,
    /// Canonical local rotations, indexed by `Joint::index`.
    pub local_rotations: [Quat; JOINT_COUNT],
    /// Linear RGB multiplied into the character's colours.
    pub tint: [f32; 3],
}

impl DancerPose {
    /// The rest T-pose of `skeleton` with its root at `root_m`.
    pub fn rest(character: CharacterId, skeleton: Skeleton, root_m: Vec3, tint: [f32; 3]) -> Self {
        Self {
            character,
            skeleton,
            root_m,
            local_rotations: [Quat::IDENTITY; JOINT_COUNT],
            tint,
        }
    }

    /// Frame `frame` of `clip` (clamped to its last frame), moved by `offset_m` in world.
    pub fn from_clip(
        character: CharacterId,
        clip: &Clip,
        frame: usize,
        offset_m: Vec3,
        tint: [f32; 3],
    ) -> Self {
        let frame = frame.min(clip.frame_count().saturating_sub(1));
        let mut local_rotations = [Quat::IDENTITY; JOINT_COUNT];
        local_rotations.copy_from_slice(clip.pose(frame));
        Self {
            character,
            skeleton: clip.skeleton.clone(),
            root_m: clip.root_positions_m[frame] + offset_m,
            local_rotations,
            tint,
        }
    }

    /// The mirror image across the world plane x = 0: left and right joints swap, rotations are
    /// reflected (a rotation's y and z components change sign) and the root's x flips.
    #[must_use]
    pub fn mirrored_across_x(&self) -> Self {
        let mut mirrored = self.clone();
        for joint in Joint::ALL {
            mirrored.local_rotations[joint.index()] =
                mirror_rotation(self.local_rotations[joint.mirrored().index()]);
        }
        mirrored.skeleton = mirror_skeleton(&self.skeleton);
        mirrored.root_m = mirror_point(self.root_m);
        mirrored
    }
}

/// Whether the floor shows its metre grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FloorGrid {
    #[default]
    Shown,
    Hidden,
}

/// Everything one view draws in one frame (plain data, owned, so a paint callback can carry it).
#[derive(Clone, Debug, PartialEq)]
pub struct StageScene {
    pub camera: OrbitCamera,
    pub preset: StagePreset,
    pub grid: FloorGrid,
    pub dancers: Vec<DancerPose>,
    /// Points and lines drawn among the dancers (capture views: depth point clouds, sensor
    /// frusta); empty on the composition stages.
    pub markers: Markers,
    /// Size of the view in physical pixels.
    pub viewport_px: [u32; 2],
}

/// A coloured point or line end in the world (metres), linear RGB.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MarkerVertex {
    pub position_m: Vec3,
    pub color: [f32; 3],
}

/// Unlit points and lines drawn with depth among the scene: point clouds back-projected from
/// depth images, sensor frusta, skeletons. Plain data, shared (`Arc`) so a big cloud is not
/// copied per frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Markers {
    /// Points, each drawn as a square `point_size_m` wide facing the camera.
    pub points: std::sync::Arc<[MarkerVertex]>,
    pub point_size_m: f32,
    /// Line segments, two vertices each, one pixel wide.
    pub lines: std::sync::Arc<[MarkerVertex]>,
}

impl Markers {
    /// Whether there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty() && self.lines.len() < 2
    }
}

/// Renderer-wide settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StageOptions {
    /// MSAA samples of the 3D pass (1 or 4). Software rasterisers pay per sample; GPUs barely.
    pub msaa_samples: u32,
}

impl Default for StageOptions {
    fn default() -> Self {
        Self { msaa_samples: 1 }
    }
}
