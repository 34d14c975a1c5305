//! Ray casting one camera's image: depth in millimetres or colour in RGB8, with the realism
//! models of [`super::realism`] applied.
//!
//! Every pixel casts one ray through its centre. The room is cheap (eight planes); the body's
//! capsules are binned into 16-pixel tiles by their projected bounding spheres first, so a pixel
//! tests only the few parts that can cover it. Motion blur casts the body once per sub-frame
//! sample and the room once.

use glam::Vec3;
use rand::Rng as _;
use rand::rngs::StdRng;
use rand_distr::StandardNormal;

use super::body::PosedPart;
use super::realism::{self, Realism};
use super::scene::{Hit, Room, cast_body, cast_room};
use crate::capture::rig::{Intrinsics, RigidTransform};

/// Tile edge for binning parts.
const TILE_PX: u32 = 16;

/// One camera as it truly stands.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CameraView {
    pub intrinsics: Intrinsics,
    pub world_from_camera: RigidTransform,
}

impl CameraView {
    /// The ray through pixel coordinates in world space, scaled so the parameter is camera z.
    #[inline]
    fn ray(&self, column_px: f32, row_px: f32) -> Vec3 {
        self.world_from_camera
            .transform_vector(self.intrinsics.ray(column_px, row_px))
    }
}

/// The body's parts binned into image tiles for one camera.
struct BinnedBody<'a> {
    parts: &'a [PosedPart],
    tiles_x: usize,
    tiles: Vec<Vec<u16>>,
}

impl<'a> BinnedBody<'a> {
    fn new(camera: &CameraView, parts: &'a [PosedPart]) -> Self {
        let i = &camera.intrinsics;
        let tiles_x = i.width_px.div_ceil(TILE_PX) as usize;
        let tiles_y = i.height_px.div_ceil(TILE_PX) as usize;
        let mut tiles = vec![Vec::new(); tiles_x * tiles_y];
        let camera_from_world = camera.world_from_camera.inverse();
        for (index, part) in parts.iter().enumerate() {
            let Ok(index) = u16::try_from(index) else {
                break;
            };
            let c = camera_from_world.transform_point(part.bound_centre_m);
            let r = part.bound_radius_m;
            if c.z + r <= 0.0 {
                continue;
            }
            let (u_range, v_range) = if c.z - r < 0.05 {
                ((0.0, i.width_px as f32), (0.0, i.height_px as f32))
            } else {
                // The projection of the sphere's bounding box bounds the sphere's.
                let bounds = |centre: f32, f: f32, principal: f32| {
                    let values = [
                        (centre - r) / (c.z - r),
                        (centre - r) / (c.z + r),
                        (centre + r) / (c.z - r),
                        (centre + r) / (c.z + r),
                    ];
                    let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
                    let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                    (principal + f * lo, principal + f * hi)
                };
                (bounds(c.x, i.fx_px, i.cx_px), bounds(c.y, i.fy_px, i.cy_px))
            };
            let tile_range = |range: (f32, f32), count: usize| {
                let lo = (range.0 / TILE_PX as f32).floor().max(0.0) as usize;
                let hi =
                    ((range.1 / TILE_PX as f32).floor().max(-1.0) as isize).min(count as isize - 1);
                (lo, hi)
            };
            let (tx0, tx1) = tile_range(u_range, tiles_x);
            let (ty0, ty1) = tile_range(v_range, tiles_y);
            for ty in ty0 as isize..=ty1 {
                for tx in tx0 as isize..=tx1 {
                    tiles[ty as usize * tiles_x + tx as usize].push(index);
                }
            }
        }
        Self {
            parts,
            tiles_x,
            tiles,
        }
    }

    #[inline]
    fn cast(&self, column: u32, row: u32, origin: Vec3, direction: Vec3) -> Option<Hit> {
        let tile = (row / TILE_PX) as usize * self.tiles_x + (column / TILE_PX) as usize;
        let candidates = self.tiles.get(tile)?;
        if candidates.is_empty() {
            return None;
        }
        cast_body(self.parts, candidates, origin, direction)
    }
}

/// What a depth pixel saw before the sensor's errors.
#[derive(Clone, Copy, Debug, Default)]
struct DepthSample {
    z_m: f32,
    theta_rad: f32,
    infrared_ratio: f32,
}

fn cast_depth(
    camera: &CameraView,
    body: &BinnedBody<'_>,
    room: &Room,
    column_px: f32,
    row_px: f32,
) -> DepthSample {
    let origin = camera.world_from_camera.translation_m;
    let direction = camera.ray(column_px, row_px);
    let (column, row) = (column_px.max(0.0) as u32, row_px.max(0.0) as u32);
    let hit = body
        .cast(column, row, origin, direction)
        .or_else(|| cast_room(room, origin, direction));
    let Some(hit) = hit else {
        return DepthSample::default();
    };
    let cos = (-hit.normal.dot(direction) / direction.length()).clamp(0.0, 1.0);
    DepthSample {
        z_m: hit.t,
        theta_rad: cos.acos(),
        infrared_ratio: hit.material.infrared_ratio(),
    }
}

/// A depth camera's settings for one frame.
pub(crate) struct DepthSettings<'a> {
    pub range_m: (f32, f32),
    pub realism: Realism,
    /// Pixel positions of facing ToF emitters (for interference).
    pub emitters_px: &'a [(f32, f32)],
}

/// The depth image in millimetres (0 = no return), row-major.
pub(crate) fn render_depth(
    camera: &CameraView,
    parts: &[PosedPart],
    room: &Room,
    settings: &DepthSettings<'_>,
    rng: &mut StdRng,
) -> Vec<u16> {
    let (width, height) = (camera.intrinsics.width_px, camera.intrinsics.height_px);
    let body = BinnedBody::new(camera, parts);
    let mut samples: Vec<DepthSample> = Vec::with_capacity(camera.intrinsics.pixel_count());
    for row in 0..height {
        for column in 0..width {
            samples.push(cast_depth(camera, &body, room, column as f32, row as f32));
        }
    }
    let realism = settings.realism;
    // Neighbour depth extremes, for edges (lateral noise and flying pixels).
    let at = |column: u32, row: u32| samples[(row * width + column) as usize].z_m;
    let mut edges: Vec<(usize, f32, f32)> = Vec::new();
    if realism.depth_noise || realism.flying_pixels {
        for row in 0..height {
            for column in 0..width {
                let z = at(column, row);
                let (mut near, mut far) = (z, z);
                for (dc, dr) in [(-1_i32, 0_i32), (1, 0), (0, -1), (0, 1)] {
                    let (c, r) = (column as i32 + dc, row as i32 + dr);
                    if c >= 0 && r >= 0 && (c as u32) < width && (r as u32) < height {
                        let n = at(c as u32, r as u32);
                        near = near.min(n);
                        far = far.max(n);
                    }
                }
                if far - near > realism::EDGE_STEP_M {
                    edges.push(((row * width + column) as usize, near, far));
                }
            }
        }
    }
    if realism.depth_noise {
        for &(index, _, _) in &edges {
            let z = samples[index].z_m.max(0.1);
            let sigma_px = camera.intrinsics.fx_px * realism::LATERAL_SIGMA_M / z;
            let column =
                (index as u32 % width) as f32 + sigma_px * rng.sample::<f32, _>(StandardNormal);
            let row =
                (index as u32 / width) as f32 + sigma_px * rng.sample::<f32, _>(StandardNormal);
            samples[index] = cast_depth(camera, &body, room, column, row);
        }
    }
    if realism.flying_pixels {
        for &(index, near, far) in &edges {
            if rng.random::<f32>() < realism::FLYING_PIXEL_RATIO {
                samples[index].z_m = near + (far - near) * rng.random::<f32>();
            }
        }
    }
    let interference = |column: u32, row: u32, rng: &mut StdRng| {
        settings.emitters_px.iter().any(|&(u, v)| {
            let radius = realism::INTERFERENCE_RADIUS_RATIO * width as f32;
            let distance = (column as f32 - u).hypot(row as f32 - v);
            let ratio = realism::INTERFERENCE_SCATTER_RATIO
                + realism::INTERFERENCE_PEAK_RATIO * (1.0 - distance / radius).max(0.0);
            rng.random::<f32>() < ratio
        })
    };
    let (near_m, far_m) = settings.range_m;
    let mut depth_mm = Vec::with_capacity(samples.len());
    for (index, sample) in samples.iter().enumerate() {
        let mut z_m = sample.z_m;
        if realism.depth_noise {
            z_m += 0.001
                * realism::axial_sigma_mm(z_m, sample.theta_rad)
                * rng.sample::<f32, _>(StandardNormal);
        }
        // Most pixels cannot go missing: draw a number only for those that can.
        let missing = realism.missing_returns && {
            let ratio = realism::missing_return_ratio(sample.infrared_ratio, sample.theta_rad);
            ratio > 0.0 && rng.random::<f32>() < ratio
        };
        let (column, row) = (index as u32 % width, index as u32 / width);
        let jammed = realism.interference && interference(column, row, rng);
        depth_mm.push(if missing || jammed || !(near_m..=far_m).contains(&z_m) {
            0
        } else {
            (z_m * 1000.0).round().clamp(1.0, f32::from(u16::MAX)) as u16
        });
    }
    depth_mm
}

/// A colour camera's settings for one frame.
pub(crate) struct ColourSettings {
    pub realism: Realism,
    pub rate_hz: f32,
    pub low_light: bool,
}

/// Direction towards the studio's main light (overhead LEDs, slightly in front).
const LIGHT_DIRECTION: Vec3 = Vec3::new(0.24, 0.94, 0.24);
const AMBIENT: f32 = 0.35;
const DIFFUSE: f32 = 0.75;

fn shade(hit: &Hit) -> Vec3 {
    hit.material.albedo() * (AMBIENT + DIFFUSE * hit.normal.dot(LIGHT_DIRECTION).max(0.0))
}

/// The colour image in RGB8 (sRGB-like gamma), averaging the body over `blur_parts` (one posed
/// body per sub-frame sample; one for no blur).
pub(crate) fn render_colour(
    camera: &CameraView,
    blur_parts: &[Vec<PosedPart>],
    room: &Room,
    settings: &ColourSettings,
    rng: &mut StdRng,
) -> Vec<u8> {
    let (width, height) = (camera.intrinsics.width_px, camera.intrinsics.height_px);
    let bodies: Vec<BinnedBody<'_>> = blur_parts
        .iter()
        .map(|parts| BinnedBody::new(camera, parts))
        .collect();
    let samples = bodies.len().max(1) as f32;
    let gain = realism::exposure_gain(settings.low_light) / samples;
    let sigma = if settings.realism.colour_noise {
        realism::colour_sigma(settings.rate_hz, settings.low_light)
    } else {
        0.0
    };
    // Gamma through a table: a power per channel would dominate the cost of a 1080p frame.
    const LEVELS: usize = 4096;
    let to_srgb: Vec<f32> = (0..=LEVELS)
        .map(|i| 255.0 * (i as f32 / LEVELS as f32).powf(1.0 / 2.2))
        .collect();
    let origin = camera.world_from_camera.translation_m;
    let mut rgb = Vec::with_capacity(3 * camera.intrinsics.pixel_count());
    for row in 0..height {
        for column in 0..width {
            let direction = camera.ray(column as f32, row as f32);
            let mut room_colour: Option<Vec3> = None;
            let mut linear = Vec3::ZERO;
            for body in &bodies {
                linear += match body.cast(column, row, origin, direction) {
                    Some(hit) => shade(&hit),
                    None => *room_colour.get_or_insert_with(|| {
                        cast_room(room, origin, direction).map_or(Vec3::ZERO, |hit| shade(&hit))
                    }),
                };
            }
            for channel in (linear * gain).to_array() {
                let level = (channel.clamp(0.0, 1.0) * LEVELS as f32) as usize;
                let mut value = to_srgb.get(level).copied().unwrap_or(255.0);
                if sigma > 0.0 {
                    value += sigma * rng.sample::<f32, _>(StandardNormal);
                }
                rgb.push(value.round().clamp(0.0, 255.0) as u8);
            }
        }
    }
    rgb
}
