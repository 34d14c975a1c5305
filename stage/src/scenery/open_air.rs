//! An open-air stage: a raised deck with a black dance floor in a park, under an aluminium truss
//! with a screen at the back, speaker stacks, trees and afternoon sun.

use glam::Vec3;

use super::{Drape, FloorPattern, Look, MeshBuilder, Paint, Scenery, spot};

/// Height of the deck above the lawn (m); the dance floor is at y = 0.
const DECK_HEIGHT_M: f32 = 0.9;

pub(super) fn build() -> Scenery {
    let v = Vec3::new;
    let lawn_y = -DECK_HEIGHT_M;
    let mut m = MeshBuilder::default();
    let alu = Paint::srgb(190, 192, 196);
    let black = Paint::srgb(20, 20, 22);

    m.quad(
        [
            v(-150.0, lawn_y, 150.0),
            v(150.0, lawn_y, 150.0),
            v(150.0, lawn_y, -150.0),
            v(-150.0, lawn_y, -150.0),
        ],
        Paint::srgb(70, 110, 40),
    );
    m.cuboid(
        v(-7.5, lawn_y, -5.9),
        v(7.5, -0.005, 5.0),
        Paint::srgb(45, 45, 48),
    );
    m.drape(
        Drape {
            from: v(-7.5, lawn_y, 5.02),
            to: v(7.5, lawn_y, 5.02),
            height_m: DECK_HEIGHT_M - 0.01,
            folds: 24.0,
            depth_m: 0.03,
            front: Vec3::Z,
        },
        black,
    );
    for step in 0..3 {
        let top = lawn_y + (step + 1) as f32 * 0.3;
        let z0 = 5.0 + (2 - step) as f32 * 0.35;
        m.cuboid(
            v(-6.8, lawn_y, 5.0),
            v(-5.4, top, z0 + 0.35),
            Paint::srgb(60, 60, 64),
        );
    }

    // Truss: four towers and a roof grid.
    let corners = [(-7.4, -5.7), (7.4, -5.7), (-7.4, 4.8), (7.4, 4.8)];
    for (x, z) in corners {
        truss(&mut m, v(x, lawn_y, z), v(x, 6.6, z), alu);
    }
    truss(&mut m, v(-7.4, 6.6, -5.7), v(7.4, 6.6, -5.7), alu);
    truss(&mut m, v(-7.4, 6.6, 4.8), v(7.4, 6.6, 4.8), alu);
    truss(&mut m, v(-7.4, 6.6, -5.7), v(-7.4, 6.6, 4.8), alu);
    truss(&mut m, v(7.4, 6.6, -5.7), v(7.4, 6.6, 4.8), alu);
    for x in [-4.5_f32, -1.5, 1.5, 4.5] {
        let aim = (v(x * 0.4, 0.0, 0.0) - v(x, 6.3, 4.8)).normalize_or_zero();
        m.frustum(
            v(x, 6.3, 4.8) - aim * 0.35,
            v(x, 6.3, 4.8),
            0.1,
            0.17,
            10,
            black,
        );
        m.cylinder(
            v(x, 6.3, 4.8),
            v(x, 6.3, 4.8) + aim * 0.01,
            0.15,
            10,
            Paint::srgb(255, 230, 200).glowing(1.0),
        );
    }

    // Screen at the back and speaker stacks at the front corners.
    m.cuboid(v(-6.2, 0.4, -5.85), v(6.2, 5.6, -5.6), black);
    m.quad(
        [
            v(-6.0, 0.6, -5.59),
            v(6.0, 0.6, -5.59),
            v(6.0, 5.4, -5.59),
            v(-6.0, 5.4, -5.59),
        ],
        Paint::srgb(24, 48, 96).glowing(0.1),
    );
    for side in [-1.0_f32, 1.0] {
        for level in 0..2 {
            let y0 = lawn_y + level as f32 * 1.25;
            let x = side * 8.6;
            m.cuboid(v(x - 0.45, y0, 4.1), v(x + 0.45, y0 + 1.2, 4.9), black);
            m.cylinder(
                v(x, y0 + 0.6, 4.9),
                v(x, y0 + 0.6, 4.91),
                0.3,
                16,
                Paint::srgb(60, 60, 64),
            );
        }
    }

    // Trees on a ring around the park, placed by a fixed pseudo-random sequence.
    let mut seed = 0x9E37_79B9_u32;
    let mut random = move || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed as f32 / u32::MAX as f32
    };
    for i in 0..28 {
        let angle = i as f32 / 28.0 * std::f32::consts::TAU + random() * 0.15;
        let radius = 22.0 + random() * 22.0;
        let base = v(angle.sin() * radius, lawn_y, angle.cos() * radius - 4.0);
        let height = 5.0 + random() * 4.0;
        m.cylinder(
            base,
            base + Vec3::Y * height * 0.4,
            0.25,
            8,
            Paint::srgb(80, 56, 36),
        );
        let green = Paint::srgb(38, 82, 34).scaled(0.8 + random() * 0.4);
        m.frustum(
            base + Vec3::Y * height * 0.3,
            base + Vec3::Y * height * 0.8,
            height * 0.32,
            0.0,
            12,
            green,
        );
        m.frustum(
            base + Vec3::Y * height * 0.6,
            base + Vec3::Y * height,
            height * 0.22,
            0.0,
            12,
            green,
        );
    }

    let look = Look {
        sun_direction: v(-0.45, 0.75, 0.5).normalize_or_zero(),
        sun_rgb: v(2.3, 2.1, 1.8),
        shadow_strength: 0.9,
        exposure: 1.0,
        sky_rgb: v(0.32, 0.42, 0.62),
        ground_rgb: v(0.12, 0.14, 0.08),
        sun_disc: 4.0,
        horizon_rgb: v(0.72, 0.8, 0.9),
        fog_per_m: 0.004,
        floor_pattern: FloorPattern::Vinyl,
        floor_a: v(0.012, 0.012, 0.014),
        floor_b: v(0.022, 0.022, 0.025),
        board_width_m: 1.0,
        floor_gloss: 0.35,
        floor_rect_m: [-7.5, -5.6, 7.5, 5.0],
        grid_spacing_m: 1.0,
        grid_opacity: 0.12,
        spots: vec![
            spot(
                v(-1.5, 6.3, 4.8),
                v(-0.6, 0.0, 0.0),
                v(1.0, 0.8, 0.6),
                (22.0, 10.0),
            ),
            spot(
                v(1.5, 6.3, 4.8),
                v(0.6, 0.0, 0.0),
                v(1.0, 0.8, 0.6),
                (22.0, 10.0),
            ),
        ],
        mirror_z_m: None,
    };
    Scenery {
        look,
        opaque: m,
        glass: MeshBuilder::default(),
    }
}

/// A square box truss (30 cm) from `a` to `b`: four chords and zig-zag braces on each face.
fn truss(m: &mut MeshBuilder, a: Vec3, b: Vec3, paint: Paint) {
    let axis = (b - a).normalize_or_zero();
    let u = axis.any_orthonormal_vector() * 0.15;
    let w = axis.cross(u);
    let chords = [u + w, u - w, -u - w, -u + w];
    for c in chords {
        m.cylinder(a + c, b + c, 0.024, 6, paint);
    }
    let length = a.distance(b);
    let bays = (length / 0.5).round().max(1.0) as u32;
    for bay in 0..bays {
        let t0 = a + (b - a) * (bay as f32 / bays as f32);
        let t1 = a + (b - a) * ((bay + 1) as f32 / bays as f32);
        for face in 0..4 {
            let (p, q) = (chords[face], chords[(face + 1) % 4]);
            let (from, to) = if bay % 2 == 0 { (p, q) } else { (q, p) };
            m.cylinder(t0 + from, t1 + to, 0.012, 4, paint);
        }
    }
}
