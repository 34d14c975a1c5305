//! Building blocks for set pieces: boxes, cylinders, cones and draped curtains as lit triangles.

use glam::Vec3;

use crate::gpu_types::SceneryVertex;

/// A vertical curtain from `from` to `to` (its bottom corners, at one height), `height_m` tall,
/// with `folds` sinusoidal folds `depth_m` deep, its front facing `front`.
#[derive(Clone, Copy, Debug)]
pub struct Drape {
    pub from: Vec3,
    pub to: Vec3,
    pub height_m: f32,
    pub folds: f32,
    pub depth_m: f32,
    pub front: Vec3,
}

/// A growing triangle list of set pieces in world space.
#[derive(Clone, Debug, Default)]
pub struct MeshBuilder {
    pub vertices: Vec<SceneryVertex>,
    pub indices: Vec<u32>,
}

/// A linear RGB albedo with an emission amount (0 = lit, 1 = glowing) or, for glass, an opacity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Paint {
    pub rgb: Vec3,
    pub emission: f32,
}

impl Paint {
    /// A lit surface; `srgb` is a hex-style display colour, converted to linear.
    pub fn srgb(r: u8, g: u8, b: u8) -> Self {
        let linear = |c: u8| {
            let c = f32::from(c) / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        Self {
            rgb: Vec3::new(linear(r), linear(g), linear(b)),
            emission: 0.0,
        }
    }

    /// The same colour glowing (light strips, screens, windows).
    #[must_use]
    pub fn glowing(self, emission: f32) -> Self {
        Self { emission, ..self }
    }

    /// This colour scaled (darker or brighter variations of one material).
    #[must_use]
    pub fn scaled(self, factor: f32) -> Self {
        Self {
            rgb: self.rgb * factor,
            ..self
        }
    }
}

impl MeshBuilder {
    fn vertex(&mut self, position: Vec3, normal: Vec3, paint: Paint) -> u32 {
        let index = self.vertices.len() as u32;
        self.vertices.push(SceneryVertex {
            position: position.to_array(),
            normal: normal.to_array(),
            color: paint.rgb.extend(paint.emission).to_array(),
        });
        index
    }

    /// A flat quad `a b c d` (counter-clockwise seen from its front), facing `normal`.
    pub fn quad(&mut self, corners: [Vec3; 4], paint: Paint) {
        let normal = (corners[1] - corners[0])
            .cross(corners[2] - corners[0])
            .try_normalize()
            .unwrap_or(Vec3::Y);
        let [a, b, c, d] = corners.map(|p| self.vertex(p, normal, paint));
        self.indices.extend([a, b, c, a, c, d]);
    }

    /// An axis-aligned box, all six faces pointing outwards.
    pub fn cuboid(&mut self, min: Vec3, max: Vec3, paint: Paint) {
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let (l, b, n) = (min.x, min.y, min.z);
        let (r, t, f) = (max.x, max.y, max.z);
        self.quad([p(l, b, f), p(r, b, f), p(r, t, f), p(l, t, f)], paint); // +Z
        self.quad([p(r, b, n), p(l, b, n), p(l, t, n), p(r, t, n)], paint); // −Z
        self.quad([p(r, b, f), p(r, b, n), p(r, t, n), p(r, t, f)], paint); // +X
        self.quad([p(l, b, n), p(l, b, f), p(l, t, f), p(l, t, n)], paint); // −X
        self.quad([p(l, t, f), p(r, t, f), p(r, t, n), p(l, t, n)], paint); // +Y
        self.quad([p(l, b, n), p(r, b, n), p(r, b, f), p(l, b, f)], paint); // −Y
    }

    /// A capped cylinder from `a` to `b` with smooth sides.
    pub fn cylinder(&mut self, a: Vec3, b: Vec3, radius: f32, segments: u32, paint: Paint) {
        self.frustum(a, b, radius, radius, segments, paint);
    }

    /// A capped cone frustum from `a` (radius `radius_a`) to `b` (radius `radius_b`).
    pub fn frustum(
        &mut self,
        a: Vec3,
        b: Vec3,
        radius_a: f32,
        radius_b: f32,
        segments: u32,
        paint: Paint,
    ) {
        let axis = (b - a).try_normalize().unwrap_or(Vec3::Y);
        let u = axis.any_orthonormal_vector();
        let v = axis.cross(u);
        let slope = (radius_a - radius_b) / a.distance(b).max(1e-6);
        let around = |i: u32| {
            let angle = i as f32 * std::f32::consts::TAU / segments as f32;
            u * angle.cos() + v * angle.sin()
        };
        let start = self.vertices.len() as u32;
        for i in 0..segments {
            let radial = around(i);
            let normal = (radial + axis * slope).try_normalize().unwrap_or(radial);
            self.vertex(a + radial * radius_a, normal, paint);
            self.vertex(b + radial * radius_b, normal, paint);
        }
        for i in 0..segments {
            let j = (i + 1) % segments;
            let (a0, b0, a1, b1) = (
                start + 2 * i,
                start + 2 * i + 1,
                start + 2 * j,
                start + 2 * j + 1,
            );
            self.indices.extend([a0, a1, b1, a0, b1, b0]);
        }
        for (centre, radius, normal) in [(a, radius_a, -axis), (b, radius_b, axis)] {
            if radius <= 0.0 {
                continue;
            }
            let hub = self.vertex(centre, normal, paint);
            let rim: Vec<u32> = (0..segments)
                .map(|i| self.vertex(centre + around(i) * radius, normal, paint))
                .collect();
            for i in 0..segments as usize {
                let (p, q) = (rim[i], rim[(i + 1) % segments as usize]);
                if normal == axis {
                    self.indices.extend([hub, p, q]);
                } else {
                    self.indices.extend([hub, q, p]);
                }
            }
        }
    }

    /// A hanging curtain; both sides are emitted so it reads from behind too.
    pub fn drape(&mut self, drape: Drape, paint: Paint) {
        let Drape {
            from,
            to,
            height_m,
            folds,
            depth_m,
            front,
        } = drape;
        let columns = (folds * 8.0).ceil().max(2.0) as u32;
        let along = to - from;
        let out = (front - along * front.dot(along) / along.length_squared().max(1e-9))
            .try_normalize()
            .unwrap_or(Vec3::Z);
        // Wind each side's triangles so they face the way its normals point.
        let faces_out = along.cross(Vec3::Y).dot(out) > 0.0;
        for side in [1.0_f32, -1.0] {
            let start = self.vertices.len() as u32;
            for i in 0..=columns {
                let t = i as f32 / columns as f32;
                let phase = t * folds * std::f32::consts::TAU;
                let offset = out * (phase.sin() * depth_m);
                // Normal of the wavy surface: tilt `out` against the slope of the folds.
                let slope = phase.cos() * depth_m * folds * std::f32::consts::TAU
                    / along.length().max(1e-6);
                let normal = (out - along.normalize_or_zero() * slope).normalize_or_zero() * side;
                let base = from + along * t + offset;
                // Folds are a little deeper at the hem, lit a little darker in the valleys.
                let shade = paint.scaled(0.8 + 0.2 * phase.sin());
                self.vertex(base, normal, shade);
                self.vertex(base + Vec3::Y * height_m, normal, shade);
            }
            for i in 0..columns {
                let (b0, t0, b1, t1) = (
                    start + 2 * i,
                    start + 2 * i + 1,
                    start + 2 * i + 2,
                    start + 2 * i + 3,
                );
                if (side > 0.0) == faces_out {
                    self.indices.extend([b0, b1, t1, b0, t1, t0]);
                } else {
                    self.indices.extend([b0, t1, b1, b0, t0, t1]);
                }
            }
        }
    }
}
