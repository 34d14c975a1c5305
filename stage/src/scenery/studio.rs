//! A dance studio: a mirror wall on −Z with a barre in front of it, windows on −X, a second barre
//! on +X, ceiling light strips. The room's walls face inwards, so from outside they vanish.

use glam::Vec3;

use super::{FloorPattern, Look, MeshBuilder, Paint, Scenery, spot};

/// Half the room's width (x) and depth (z), and its height, in metres.
const HALF_WIDTH_M: f32 = 6.0;
const HALF_DEPTH_M: f32 = 5.0;
const HEIGHT_M: f32 = 3.4;
/// The mirror glass: x extent and y range on the back wall.
const MIRROR_HALF_WIDTH_M: f32 = 5.6;
const MIRROR_Y_M: (f32, f32) = (0.15, 2.6);

pub(super) fn build() -> Scenery {
    let v = Vec3::new;
    let (w, d, h) = (HALF_WIDTH_M, HALF_DEPTH_M, HEIGHT_M);
    let (mw, (my0, my1)) = (MIRROR_HALF_WIDTH_M, MIRROR_Y_M);
    let mut m = MeshBuilder::default();
    let wall = Paint::srgb(228, 226, 220);
    let trim = Paint::srgb(120, 124, 130);
    let wood = Paint::srgb(176, 128, 80);

    // Back wall around the mirror opening (the glass is drawn separately, over the reflection).
    let back = |m: &mut MeshBuilder, x0: f32, x1: f32, y0: f32, y1: f32| {
        m.quad(
            [v(x0, y0, -d), v(x1, y0, -d), v(x1, y1, -d), v(x0, y1, -d)],
            wall,
        );
    };
    back(&mut m, -w, w, 0.0, my0);
    back(&mut m, -w, w, my1, h);
    back(&mut m, -w, -mw, my0, my1);
    back(&mut m, mw, w, my0, my1);
    // The mirror's aluminium frame.
    m.cuboid(
        v(-mw - 0.03, my0 - 0.03, -d),
        v(mw + 0.03, my0, -d + 0.02),
        trim,
    );
    m.cuboid(
        v(-mw - 0.03, my1, -d),
        v(mw + 0.03, my1 + 0.03, -d + 0.02),
        trim,
    );
    m.cuboid(v(-mw - 0.03, my0, -d), v(-mw, my1, -d + 0.02), trim);
    m.cuboid(v(mw, my0, -d), v(mw + 0.03, my1, -d + 0.02), trim);

    // Side walls, front wall with a door, ceiling.
    m.quad(
        [v(-w, 0.0, d), v(-w, 0.0, -d), v(-w, h, -d), v(-w, h, d)],
        wall,
    );
    m.quad([v(w, 0.0, -d), v(w, 0.0, d), v(w, h, d), v(w, h, -d)], wall);
    m.quad([v(w, 0.0, d), v(-w, 0.0, d), v(-w, h, d), v(w, h, d)], wall);
    m.quad(
        [
            v(3.6, 0.0, d - 0.01),
            v(2.6, 0.0, d - 0.01),
            v(2.6, 2.1, d - 0.01),
            v(3.6, 2.1, d - 0.01),
        ],
        wood.scaled(0.6),
    );
    m.quad(
        [v(-w, h, -d), v(w, h, -d), v(w, h, d), v(-w, h, d)],
        Paint::srgb(240, 240, 236),
    );
    // Skirting boards.
    m.cuboid(v(-w, 0.0, d - 0.02), v(w, 0.1, d), trim);
    m.cuboid(v(-w, 0.0, -d), v(-w + 0.02, 0.1, d), trim);
    m.cuboid(v(w - 0.02, 0.0, -d), v(w, 0.1, d), trim);

    // Windows on −X, daylight glowing through.
    for z in [-3.0_f32, 0.0, 3.0] {
        m.quad(
            [
                v(-w + 0.01, 0.9, z + 0.8),
                v(-w + 0.01, 0.9, z - 0.8),
                v(-w + 0.01, 2.8, z - 0.8),
                v(-w + 0.01, 2.8, z + 0.8),
            ],
            Paint::srgb(200, 225, 255).glowing(0.9),
        );
        m.cuboid(v(-w, 1.83, z - 0.8), v(-w + 0.05, 1.87, z + 0.8), trim);
        m.cuboid(v(-w, 0.9, z - 0.02), v(-w + 0.05, 2.8, z + 0.02), trim);
    }

    // Ceiling light strips.
    for z in [-3.0_f32, 0.0, 3.0] {
        m.cuboid(
            v(-4.5, h - 0.06, z - 0.1),
            v(4.5, h, z + 0.1),
            Paint::srgb(255, 252, 240).glowing(1.0),
        );
    }

    // Barres: one across the mirror on brackets, one along the +X wall.
    m.cylinder(
        v(-5.0, 1.0, -d + 0.3),
        v(5.0, 1.0, -d + 0.3),
        0.025,
        12,
        wood,
    );
    let mut x = -4.5;
    while x <= 4.6 {
        m.cylinder(v(x, 1.0, -d), v(x, 1.0, -d + 0.3), 0.012, 8, trim);
        x += 1.5;
    }
    m.cylinder(
        v(w - 0.25, 1.0, -4.4),
        v(w - 0.25, 1.0, 4.4),
        0.025,
        12,
        wood,
    );
    let mut z = -4.0;
    while z <= 4.1 {
        m.cylinder(v(w, 1.0, z), v(w - 0.25, 1.0, z), 0.012, 8, trim);
        z += 2.0;
    }

    let mut glass = MeshBuilder::default();
    glass.quad(
        [
            v(-mw, my0, -d),
            v(mw, my0, -d),
            v(mw, my1, -d),
            v(-mw, my1, -d),
        ],
        Paint::srgb(150, 170, 180).glowing(0.16),
    );

    let look = Look {
        sun_direction: v(-0.8, 0.55, 0.2).normalize_or_zero(),
        sun_rgb: v(1.7, 1.6, 1.45),
        shadow_strength: 0.7,
        exposure: 1.0,
        sky_rgb: v(0.5, 0.5, 0.55),
        ground_rgb: v(0.28, 0.25, 0.22),
        sun_disc: 0.0,
        horizon_rgb: v(0.8, 0.8, 0.85),
        fog_per_m: 0.0,
        floor_pattern: FloorPattern::MapleStrips,
        floor_a: v(0.42, 0.26, 0.13),
        floor_b: v(0.62, 0.42, 0.24),
        board_width_m: 0.07,
        floor_gloss: 0.5,
        floor_rect_m: [-w, -d, w, d],
        grid_spacing_m: 1.0,
        grid_opacity: 0.08,
        spots: vec![
            spot(
                v(0.0, h - 0.1, -2.0),
                v(0.0, 0.0, -2.0),
                v(0.5, 0.5, 0.47),
                (75.0, 30.0),
            ),
            spot(
                v(0.0, h - 0.1, 2.0),
                v(0.0, 0.0, 2.0),
                v(0.5, 0.5, 0.47),
                (75.0, 30.0),
            ),
        ],
        mirror_z_m: Some(-d),
    };
    Scenery {
        look,
        opaque: m,
        glass,
    }
}
