//! A view's frame uniform (`FrameUniform` in `shaders/common/frame.wgsl`): camera and sun
//! matrices, the preset's look and the floor's lighting cells. Kept apart from the passes because
//! it is plain CPU math, written once per view and once more for the mirror's reflected camera.

use glam::{Mat4, Vec3};

use super::Encoding;
use crate::gpu_types::{FrameUniform, MAX_SPOT_LIGHTS, SpotLight};
use crate::scenery::Look;
use crate::{FloorGrid, OrbitCamera};

/// Edge of the floor's lighting cells (lit per vertex), in metres.
const FLOOR_CELL_M: f32 = 0.25;

/// What a view's frame uniform is made of.
pub(super) struct FrameInputs<'a> {
    pub camera: &'a OrbitCamera,
    /// Viewport width / height.
    pub aspect: f32,
    pub look: &'a Look,
    pub grid: FloorGrid,
    pub light_projection_from_world: Mat4,
    pub encoding: Encoding,
    /// Width of marker points (m).
    pub marker_point_width_m: f32,
}

impl FrameInputs<'_> {
    /// The frame uniform; `mirror_z_m` reflects the camera through the plane z = value.
    pub fn uniform(&self, mirror_z_m: Option<f32>) -> FrameUniform {
        let Self {
            camera,
            aspect,
            look,
            grid,
            light_projection_from_world,
            encoding,
            marker_point_width_m,
        } = self;
        let reflection = mirror_z_m.map_or(Mat4::IDENTITY, |z| {
            Mat4::from_translation(Vec3::new(0.0, 0.0, 2.0 * z))
                * Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0))
        });
        let projection_from_world = camera.projection_from_world(*aspect) * reflection;
        // Seen in the mirror, objects are viewed from the reflected eye (highlights, fog).
        let eye = reflection.transform_point3(camera.eye_m());
        let mut spots = [SpotLight::default(); MAX_SPOT_LIGHTS];
        let spot_count = look.spots.len().min(MAX_SPOT_LIGHTS);
        spots[..spot_count].copy_from_slice(&look.spots[..spot_count]);
        let [cells_x, cells_z] = floor_cells(look);
        let grid_opacity = match grid {
            FloorGrid::Shown => look.grid_opacity,
            FloorGrid::Hidden => 0.0,
        };
        // The reflection image is sRGB: the hardware encodes there.
        let encoding = if mirror_z_m.is_some() {
            Encoding::Hardware
        } else {
            *encoding
        };
        let encode_in_shader = match encoding {
            Encoding::Hardware => 0.0,
            Encoding::Shader => 1.0,
        };
        FrameUniform {
            projection_from_world: projection_from_world.to_cols_array_2d(),
            world_from_projection: projection_from_world.inverse().to_cols_array_2d(),
            light_projection_from_world: light_projection_from_world.to_cols_array_2d(),
            eye_world: eye.extend(1.0).to_array(),
            sun_direction: look.sun_direction.extend(look.shadow_strength).to_array(),
            sun_color: look.sun_rgb.extend(look.exposure).to_array(),
            sky_color: look.sky_rgb.extend(0.0).to_array(),
            ground_color: look.ground_rgb.extend(0.0).to_array(),
            horizon_color: look.horizon_rgb.extend(look.fog_per_m).to_array(),
            floor_a: look
                .floor_a
                .extend(look.floor_pattern as u32 as f32)
                .to_array(),
            floor_b: look.floor_b.extend(look.board_width_m).to_array(),
            floor_rect: look.floor_rect_m,
            grid: [
                look.grid_spacing_m,
                grid_opacity,
                look.floor_gloss,
                spot_count as f32,
            ],
            params: [
                look.sun_disc,
                encode_in_shader,
                cells_x as f32,
                cells_z as f32,
            ],
            markers: [*marker_point_width_m, 0.0, 0.0, 0.0],
            spots,
        }
    }
}

/// Lighting cells of the floor along x and z.
pub(super) fn floor_cells(look: &Look) -> [u32; 2] {
    let [min_x, min_z, max_x, max_z] = look.floor_rect_m;
    [max_x - min_x, max_z - min_z]
        .map(|extent_m| (extent_m / FLOOR_CELL_M).ceil().clamp(1.0, 512.0) as u32)
}

/// The sun's orthographic `projection_from_world`, fitted around the dancers' joints (they are
/// the only shadow casters) so the map's texels are spent where shadows are.
pub(super) fn sun_projection_from_world(look: &Look, joints_m: &[Vec3]) -> Mat4 {
    let (lo, hi) = if joints_m.is_empty() {
        (Vec3::splat(-1.0), Vec3::splat(1.0))
    } else {
        joints_m
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    };
    let centre = 0.5 * (lo + hi);
    // Joints sit inside the body: pad by a limb's thickness and a hand's reach.
    let radius_m = 0.5 * lo.distance(hi) + 0.6;
    let sun = look.sun_direction;
    let up = if sun.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let distance_m = 60.0;
    let light_from_world =
        glam::camera::rh::view::look_at_mat4(centre + sun * distance_m, centre, up);
    let projection_from_light = glam::camera::rh::proj::directx::orthographic(
        -radius_m,
        radius_m,
        -radius_m,
        radius_m,
        distance_m - radius_m - 1.0,
        // Far enough to reach receivers (the floor) well below and behind the dancers.
        distance_m + radius_m + 40.0,
    );
    projection_from_light * light_from_world
}
