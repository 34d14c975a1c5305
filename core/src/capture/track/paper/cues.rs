//! The paper's observation model (eq. 3): colour and depth cues sampled in small circles between
//! linked joints, compared by Bhattacharyya distance.
//!
//! For every capsule of the body (a bone between two linked joints, and the head), circles are
//! placed along its axis and projected into a station's images, each as wide as the capsule
//! there. The pixels under the circles give the capsule's cues:
//! - **colour**: one histogram per channel (R, G, B) of the background-subtracted colour image,
//!   with one more bin for pixels the subtraction calls background;
//! - **depth**: one histogram of the observed depth relative to the capsule's axis at each circle
//!   (a limb in place sees its own surface a radius in front of its axis), with bins for "far in
//!   front" (something occludes it), "far behind" (the body behind it) and background.
//!
//! Eq. 3 is then `p ∝ exp(−Σ_c D_B²/(2σ_c²) − D_B²_d/(2σ_d²))` summed over capsules, with `D_B`
//! the Bhattacharyya distance (Aherne et al. 1997) to the capsule's reference cues. (The paper
//! prints the exponent under a square root, which would be the root of a negative number; a
//! Gaussian in `D_B` is what its σ's and Aherne's metric mean.) Depth is made relative to the
//! axis so that one reference holds wherever the dancer stands.
//!
//! Background subtraction: depth by the stage volume, exactly as Choreo's views
//! ([`crate::capture::track::view`]) do. Colour by a learned empty-room model per colour camera:
//! a running mean of every pixel the depth foreground (projected into the colour camera) leaves
//! far from the dancer. The paper's studio learns its background the same way in effect (its
//! walls are a colour no costume wears); here the room is learned while the dancer moves, and a
//! pixel never yet seen empty falls back to the projected depth foreground.

use glam::{Vec2, Vec3};

use crate::capture::rig::Intrinsics;
use crate::capture::track::body::Capsule;
use crate::capture::track::colour::Camera;
use crate::capture::track::view::{DepthView, chamfer_distance};
use crate::skeleton::JointPositions;

/// Bins per colour channel (32 levels each), then one for background.
pub const COLOUR_BINS: usize = 8 + 1;
const BACKGROUND_BIN: usize = COLOUR_BINS - 1;

/// Depth bins: far in front, 8 of 5 cm around the axis, far behind, background.
pub const DEPTH_BINS: usize = 8 + 3;
const DEPTH_FRONT_M: f32 = -0.25;
const DEPTH_BIN_M: f32 = 0.05;
const DEPTH_MISS_BIN: usize = DEPTH_BINS - 1;

/// Circles per capsule along its axis (a sphere has one).
const CIRCLES: usize = 4;

/// A circle's radius as a share of the capsule's (inside, away from its edges).
const CIRCLE_RADIUS_RATIO: f32 = 0.7;

/// Sample points of a unit circle: the centre and a ring of six.
const PATTERN: [Vec2; 7] = {
    const H: f32 = 0.866_025_4 * RING;
    const RING: f32 = 0.75;
    [
        Vec2::new(0.0, 0.0),
        Vec2::new(RING, 0.0),
        Vec2::new(0.5 * RING, H),
        Vec2::new(-0.5 * RING, H),
        Vec2::new(-RING, 0.0),
        Vec2::new(-0.5 * RING, -H),
        Vec2::new(0.5 * RING, -H),
    ]
};

/// The Bhattacharyya distance between two histograms (each normalised here): 0 for identical
/// distributions, 1 for disjoint ones, and 1 when either is empty (no evidence of a match).
pub fn bhattacharyya_distance(p: &[f32], q: &[f32]) -> f32 {
    let (sum_p, sum_q) = (p.iter().sum::<f32>(), q.iter().sum::<f32>());
    if sum_p <= 0.0 || sum_q <= 0.0 {
        return 1.0;
    }
    let coefficient: f32 =
        p.iter().zip(q).map(|(a, b)| (a * b).sqrt()).sum::<f32>() / (sum_p * sum_q).sqrt();
    (1.0 - coefficient).max(0.0).sqrt()
}

/// One capsule's cues in one station's images: sample counts per bin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CapsuleCues {
    /// Per channel R, G, B; `None` when the station has no colour camera.
    pub colour: Option<[[f32; COLOUR_BINS]; 3]>,
    pub depth: [f32; DEPTH_BINS],
}

/// Eq. 3's widths of the Gaussians in Bhattacharyya distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CueSigmas {
    pub colour: f32,
    pub depth: f32,
}

/// A capsule's reference cues, kept as the square roots of the normalised histograms: the
/// likelihood compares thousands of particles' cues with each reference per step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceCues {
    colour: Option<[[f32; COLOUR_BINS]; 3]>,
    depth: [f32; DEPTH_BINS],
}

impl ReferenceCues {
    pub fn new(cues: &CapsuleCues) -> Self {
        Self {
            colour: cues
                .colour
                .map(|channels| channels.map(|h| root_normalised(&h))),
            depth: root_normalised(&cues.depth),
        }
    }
}

fn root_normalised<const N: usize>(counts: &[f32; N]) -> [f32; N] {
    let total: f32 = counts.iter().sum();
    counts.map(|c| if total > 0.0 { (c / total).sqrt() } else { 0.0 })
}

/// Square roots of the counts a histogram bin can hold (every circle samples [`PATTERN`]).
const ROOTS: [f32; PATTERN.len() * CIRCLES + 1] = {
    let mut roots = [0.0; PATTERN.len() * CIRCLES + 1];
    let mut i = 1;
    while i < roots.len() {
        // Newton's iteration: `f32::sqrt` is not const.
        let x = i as f32;
        let mut r = x;
        let mut k = 0;
        while k < 20 {
            r = 0.5 * (r + x / r);
            k += 1;
        }
        roots[i] = r;
        i += 1;
    }
    roots
};

/// [`bhattacharyya_distance`] from counts to a reference kept by [`ReferenceCues`].
#[inline]
fn distance_to<const N: usize>(counts: &[f32; N], reference: &[f32; N]) -> f32 {
    let total: f32 = counts.iter().sum();
    if total <= 0.0 {
        return 1.0;
    }
    let root = |c: f32| ROOTS.get(c as usize).copied().unwrap_or_else(|| c.sqrt());
    let coefficient: f32 = counts
        .iter()
        .zip(reference)
        .map(|(&c, &r)| root(c) * r)
        .sum::<f32>()
        / root(total);
    (1.0 - coefficient).max(0.0).sqrt()
}

impl CapsuleCues {
    /// The Bhattacharyya distances to `reference`: depth, then R, G, B when both have colour.
    fn distances(&self, reference: &ReferenceCues) -> (f32, Option<[f32; 3]>) {
        let depth = distance_to(&self.depth, &reference.depth);
        let colour = match (&self.colour, &reference.colour) {
            (Some(colour), Some(reference)) => Some(std::array::from_fn(|c| {
                distance_to(&colour[c], &reference[c])
            })),
            _ => None,
        };
        (depth, colour)
    }

    /// Eq. 3's exponent for this capsule: `Σ_c D_B²/(2σ_c²) + D_B²_d/(2σ_d²)`.
    pub fn energy(&self, reference: &ReferenceCues, sigmas: CueSigmas) -> f32 {
        let (depth, colour) = self.distances(reference);
        let colour_sq: f32 = colour.map_or(0.0, |d| d.iter().map(|d| d * d).sum());
        depth * depth / (2.0 * sigmas.depth * sigmas.depth)
            + colour_sq / (2.0 * sigmas.colour * sigmas.colour)
    }

    /// How well the capsule matches, in [0, 1]: one less the mean Bhattacharyya distance.
    pub fn agreement(&self, reference: &ReferenceCues) -> f32 {
        let (depth, colour) = self.distances(reference);
        let (sum, count) = colour.map_or((depth, 1.0), |d| (depth + d.iter().sum::<f32>(), 4.0));
        (1.0 - sum / count).clamp(0.0, 1.0)
    }
}

/// Where the depth foreground lands in a colour camera: the dancer's pixels for the fallback,
/// and the pixels far enough from the dancer to learn the background from.
pub struct DancerMask {
    /// Colour pixels within a depth pixel's footprint of a foreground point.
    dancer: Vec<bool>,
    /// Per cell of [`CELL_PX`]²: whether no foreground point is within the learning margin.
    far_cells: Vec<bool>,
    cells_x: usize,
}

/// Cell edge of the coarse grid the learning margin is measured on, pixels.
const CELL_PX: usize = 4;
/// How far from the projected depth foreground a pixel must be to be learned as background: the
/// depth frame is held over four colour frames, in which a fast wrist moves about this far.
const LEARN_MARGIN_PX: f32 = 28.0;
/// Radius of a depth point's footprint in the colour image, pixels.
const SPLAT_PX: i32 = 3;

impl DancerMask {
    /// The foreground points of `view` projected into `camera`, the room learned
    /// [`LEARN_MARGIN_PX`] from them.
    pub fn new(view: &DepthView, camera: &Camera) -> Self {
        Self::with_margin(view, camera, LEARN_MARGIN_PX)
    }

    /// [`Self::new`], the room learned `margin_px` from the dancer.
    pub fn with_margin(view: &DepthView, camera: &Camera, margin_px: f32) -> Self {
        let width = camera.intrinsics.width_px as usize;
        let height = camera.intrinsics.height_px as usize;
        let (cells_x, cells_y) = (width.div_ceil(CELL_PX), height.div_ceil(CELL_PX));
        let mut dancer = vec![false; width * height];
        let mut cells = vec![false; cells_x * cells_y];
        for &point in &view.points_m {
            let Some((at, _)) = camera.project(point) else {
                continue;
            };
            let (column, row) = (at.x.round() as i32, at.y.round() as i32);
            for dr in -SPLAT_PX..=SPLAT_PX {
                for dc in -SPLAT_PX..=SPLAT_PX {
                    let (c, r) = (column + dc, row + dr);
                    if dr * dr + dc * dc > SPLAT_PX * SPLAT_PX
                        || c < 0
                        || r < 0
                        || c >= width as i32
                        || r >= height as i32
                    {
                        continue;
                    }
                    dancer[r as usize * width + c as usize] = true;
                }
            }
            if column >= 0 && row >= 0 && (column as usize) < width && (row as usize) < height {
                cells[row as usize / CELL_PX * cells_x + column as usize / CELL_PX] = true;
            }
        }
        let far_cells = chamfer_distance(&cells, cells_x, cells_y)
            .into_iter()
            .map(|d| d * CELL_PX as f32 > margin_px)
            .collect();
        Self {
            dancer,
            far_cells,
            cells_x,
        }
    }

    #[inline]
    fn far(&self, i: usize, width: usize) -> bool {
        let (row, column) = (i / width, i % width);
        self.far_cells[row / CELL_PX * self.cells_x + column / CELL_PX]
    }
}

/// A colour camera's learned empty room: a running mean of every pixel seen away from the dancer.
pub struct ColourBackground {
    width: usize,
    mean: Vec<[f32; 3]>,
    learned: Vec<bool>,
}

/// Weight of a new frame in the background's running mean.
const LEARN_RATE: f32 = 0.2;
/// A pixel is foreground when its colour differs from the background by more than this, summed
/// over the channels in 8-bit steps (about six times the 120 fps read noise in low light).
const FOREGROUND_STEPS: f32 = 36.0;

impl ColourBackground {
    pub fn new(intrinsics: &Intrinsics) -> Self {
        let pixels = intrinsics.pixel_count();
        Self {
            width: intrinsics.width_px as usize,
            mean: vec![[0.0; 3]; pixels],
            learned: vec![false; pixels],
        }
    }

    /// Learns from `rgb` every pixel `mask` leaves far from the dancer.
    pub fn learn(&mut self, rgb: &[u8], mask: &DancerMask) {
        for (i, (mean, learned)) in self.mean.iter_mut().zip(&mut self.learned).enumerate() {
            if !mask.far(i, self.width) {
                continue;
            }
            let Some(pixel) = rgb.get(3 * i..3 * i + 3) else {
                break;
            };
            for (m, &value) in mean.iter_mut().zip(pixel) {
                let value = f32::from(value);
                *m = if *learned {
                    *m + LEARN_RATE * (value - *m)
                } else {
                    value
                };
            }
            *learned = true;
        }
    }

    /// Whether pixel `i` of `rgb` shows the dancer, by the projected depth foreground where the
    /// room there was never seen empty.
    #[inline]
    fn foreground(&self, rgb: &[u8], i: usize, mask: &DancerMask) -> bool {
        self.differs(rgb, i).unwrap_or(mask.dancer[i])
    }

    /// Whether pixel `i` of `rgb` differs from the empty room; `None` where the room was never
    /// seen empty (or `rgb` is short).
    #[inline]
    pub fn differs(&self, rgb: &[u8], i: usize) -> Option<bool> {
        if !*self.learned.get(i)? {
            return None;
        }
        let mean = self.mean[i];
        let pixel = rgb.get(3 * i..3 * i + 3)?;
        let difference: f32 = (0..3).map(|c| (f32::from(pixel[c]) - mean[c]).abs()).sum();
        Some(difference > FOREGROUND_STEPS)
    }
}

/// One colour frame of a station, with its background model.
pub struct ColourImage<'a> {
    pub camera: Camera,
    pub rgb: &'a [u8],
    pub background: &'a ColourBackground,
    pub mask: &'a DancerMask,
}

/// What one filter step observes: the station's depth (held between depth frames) and one colour
/// frame.
pub struct StationImages<'a> {
    pub depth: &'a DepthView,
    pub depth_mm: &'a [u16],
    pub colour: Option<ColourImage<'a>>,
}

impl StationImages<'_> {
    /// The cues of `capsule` with the joints at `positions_m`.
    pub fn cues(&self, positions_m: &JointPositions, capsule: &Capsule) -> CapsuleCues {
        let a = positions_m[capsule.from.index()];
        let b = positions_m[capsule.to.index()];
        let circles = if capsule.from == capsule.to {
            1
        } else {
            CIRCLES
        };
        let radius_m = CIRCLE_RADIUS_RATIO * capsule.radius_m;
        let depth_camera = Camera {
            intrinsics: self.depth.intrinsics,
            camera_from_world: self.depth.camera_from_world,
        };
        let mut depth = [0.0; DEPTH_BINS];
        let mut colour = self.colour.as_ref().map(|_| [[0.0; COLOUR_BINS]; 3]);
        for k in 0..circles {
            let centre_m = a.lerp(b, (k as f32 + 0.5) / circles as f32);
            self.depth_circle(&depth_camera, centre_m, radius_m, &mut depth);
            if let (Some(image), Some(histograms)) = (&self.colour, &mut colour) {
                colour_circle(image, centre_m, radius_m, histograms);
            }
        }
        CapsuleCues { colour, depth }
    }

    fn depth_circle(
        &self,
        camera: &Camera,
        centre_m: Vec3,
        radius_m: f32,
        histogram: &mut [f32; DEPTH_BINS],
    ) {
        let Some((at, axis_z_m)) = camera.project(centre_m) else {
            histogram[DEPTH_MISS_BIN] += PATTERN.len() as f32;
            return;
        };
        let radius_px = camera.intrinsics.fx_px * radius_m / axis_z_m;
        for offset in PATTERN {
            let bin = match camera.pixel(at + offset * radius_px) {
                Some(i) if self.depth.foreground[i] => {
                    let residual_m = f32::from(self.depth_mm[i]) * 1e-3 - axis_z_m;
                    let steps = (residual_m - DEPTH_FRONT_M) / DEPTH_BIN_M;
                    // Below the first bin: far in front (bin 0); past the last: far behind.
                    if steps < 0.0 {
                        0
                    } else {
                        (steps as usize + 1).min(DEPTH_MISS_BIN - 1)
                    }
                }
                _ => DEPTH_MISS_BIN,
            };
            histogram[bin] += 1.0;
        }
    }
}

fn colour_circle(
    image: &ColourImage<'_>,
    centre_m: Vec3,
    radius_m: f32,
    histograms: &mut [[f32; COLOUR_BINS]; 3],
) {
    let background = |histograms: &mut [[f32; COLOUR_BINS]; 3]| {
        for h in histograms.iter_mut() {
            h[BACKGROUND_BIN] += 1.0;
        }
    };
    let Some((at, z_m)) = image.camera.project(centre_m) else {
        for _ in PATTERN {
            background(histograms);
        }
        return;
    };
    let radius_px = image.camera.intrinsics.fx_px * radius_m / z_m;
    for offset in PATTERN {
        match image.camera.pixel(at + offset * radius_px) {
            Some(i) if image.background.foreground(image.rgb, i, image.mask) => {
                for (c, h) in histograms.iter_mut().enumerate() {
                    h[usize::from(image.rgb[3 * i + c] / 32)] += 1.0;
                }
            }
            _ => background(histograms),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bhattacharyya_distance_is_zero_for_the_same_shape_and_one_for_disjoint_ones() {
        let p = [1.0, 3.0, 0.0, 4.0];
        // The same distribution at another count.
        let twice = [2.0, 6.0, 0.0, 8.0];
        assert!(bhattacharyya_distance(&p, &twice) < 1e-3);
        let disjoint = [0.0, 0.0, 5.0, 0.0];
        assert!((bhattacharyya_distance(&p, &disjoint) - 1.0).abs() < 1e-6);
        // Half the mass moved: strictly between, and symmetric.
        let half = [1.0, 3.0, 4.0, 0.0];
        let d = bhattacharyya_distance(&p, &half);
        assert!(d > 0.3 && d < 0.9, "{d}");
        assert!((d - bhattacharyya_distance(&half, &p)).abs() < 1e-6);
        assert_eq!(bhattacharyya_distance(&p, &[0.0; 4]), 1.0, "no evidence");
    }

    #[test]
    fn the_likelihoods_distance_matches_the_definition() {
        let counts = [[3.0, 0.0, 9.0, 40.0, 0.0, 0.0, 1.0, 0.0, 52.0]; 3];
        let reference = [[5.0, 1.0, 0.0, 30.0, 2.0, 0.0, 0.0, 0.0, 10.0]; 3];
        let depth = [0.0, 4.0, 20.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 7.0];
        let cues = CapsuleCues {
            colour: Some(counts),
            depth,
        };
        let kept = ReferenceCues::new(&CapsuleCues {
            colour: Some(reference),
            depth: [1.0; DEPTH_BINS],
        });
        let (d, colour) = cues.distances(&kept);
        assert!((d - bhattacharyya_distance(&depth, &[1.0; DEPTH_BINS])).abs() < 1e-5);
        let expected = bhattacharyya_distance(&counts[0], &reference[0]);
        assert!(colour.unwrap().iter().all(|c| (c - expected).abs() < 1e-5));
        // Eq. 3: identical cues cost nothing, and a worse match costs more.
        let same = ReferenceCues::new(&cues);
        let sigmas = CueSigmas {
            colour: 0.3,
            depth: 0.2,
        };
        assert!(cues.energy(&same, sigmas) < 1e-4);
        assert!(cues.energy(&kept, sigmas) > 1.0);
        assert!((cues.agreement(&same) - 1.0).abs() < 1e-3);
    }
}
