//! The three virtual stages: set geometry, lights, floor and sky of each.

mod builder;
mod open_air;
mod studio;
mod theatre;

use glam::Vec3;

pub use builder::{Drape, MeshBuilder, Paint};

use super::gpu_types::SpotLight;

/// Which virtual stage surrounds the dancers.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
)]
pub enum StagePreset {
    /// A proscenium theatre: boards, red house curtain, black wings and borders, coloured spots.
    #[default]
    Theatre,
    /// A dance studio: maple floor, a mirror wall with a barre, windows and ceiling strips.
    Studio,
    /// An open-air stage: a raised deck in a park under a truss, afternoon sun.
    OpenAir,
}

impl StagePreset {
    /// All presets, in menu order.
    pub const ALL: [Self; 3] = [Self::Theatre, Self::Studio, Self::OpenAir];

    /// A short display name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Theatre => "Theatre",
            Self::Studio => "Studio",
            Self::OpenAir => "Open air",
        }
    }
}

/// How the floor shader draws the dance floor (`floor_a.w` in `common/frame.wgsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FloorPattern {
    StageBoards = 0,
    MapleStrips = 1,
    Vinyl = 2,
}

/// Lighting, sky and floor of a stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Look {
    /// Unit direction towards the sun (the key light, the only one casting shadows).
    pub sun_direction: Vec3,
    /// Linear sun intensity.
    pub sun_rgb: Vec3,
    /// How dark the sun's shadows are, in [0, 1].
    pub shadow_strength: f32,
    /// Exposure before tone mapping.
    pub exposure: f32,
    /// Ambient light from above and below (hemisphere).
    pub sky_rgb: Vec3,
    pub ground_rgb: Vec3,
    /// Brightness of the sun's disc in the sky (0 indoors).
    pub sun_disc: f32,
    /// Horizon and fog colour, and fog density per metre.
    pub horizon_rgb: Vec3,
    pub fog_per_m: f32,
    pub floor_pattern: FloorPattern,
    pub floor_a: Vec3,
    pub floor_b: Vec3,
    pub board_width_m: f32,
    pub floor_gloss: f32,
    /// Floor rectangle: min x, min z, max x, max z in world (m).
    pub floor_rect_m: [f32; 4],
    pub grid_spacing_m: f32,
    pub grid_opacity: f32,
    /// At most [`super::gpu_types::MAX_SPOT_LIGHTS`].
    pub spots: Vec<SpotLight>,
    /// The studio's mirror: the plane z = this value (m), reflecting towards +Z.
    pub mirror_z_m: Option<f32>,
}

/// A stage's geometry and look.
#[derive(Clone, Debug)]
pub struct Scenery {
    pub look: Look,
    /// Lit, opaque set pieces (back faces culled, so walls vanish when seen from outside).
    pub opaque: MeshBuilder,
    /// The mirror's glass, blended over the reflection.
    pub glass: MeshBuilder,
}

impl Scenery {
    /// Builds the stage's geometry (a few thousand triangles).
    pub fn build(preset: StagePreset) -> Self {
        match preset {
            StagePreset::Theatre => theatre::build(),
            StagePreset::Studio => studio::build(),
            StagePreset::OpenAir => open_air::build(),
        }
    }
}

/// A spot light at `position_m` aimed at `target_m`, with outer/inner half-angles in degrees.
fn spot(position_m: Vec3, target_m: Vec3, rgb: Vec3, half_angles_deg: (f32, f32)) -> SpotLight {
    let direction = (target_m - position_m).normalize_or_zero();
    let range_m = position_m.distance(target_m) * 2.0;
    SpotLight {
        position_range: position_m.extend(range_m).to_array(),
        direction_cos_outer: direction
            .extend(half_angles_deg.0.to_radians().cos())
            .to_array(),
        color_cos_inner: rgb.extend(half_angles_deg.1.to_radians().cos()).to_array(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu_types::MAX_SPOT_LIGHTS;

    #[test]
    fn every_preset_builds_valid_geometry() {
        for preset in StagePreset::ALL {
            let scenery = Scenery::build(preset);
            let n = scenery.opaque.vertices.len() as u32;
            assert!(n > 100, "{preset:?}: {n} vertices");
            assert!(scenery.opaque.indices.iter().all(|&i| i < n), "{preset:?}");
            assert_eq!(scenery.opaque.indices.len() % 3, 0);
            assert!(scenery.look.spots.len() <= MAX_SPOT_LIGHTS);
            assert!((scenery.look.sun_direction.length() - 1.0).abs() < 1e-4);
            for v in &scenery.opaque.vertices {
                let normal = glam::Vec3::from_array(v.normal);
                assert!(
                    (normal.length() - 1.0).abs() < 1e-3,
                    "{preset:?}: normal {normal}"
                );
            }
            assert_eq!(
                scenery.look.mirror_z_m.is_some(),
                !scenery.glass.indices.is_empty()
            );
        }
    }
}
