//! A proscenium theatre: the audience sits on +Z, the stage house opens towards it.

use glam::Vec3;

use super::{Drape, FloorPattern, Look, MeshBuilder, Paint, Scenery, spot};

pub(super) fn build() -> Scenery {
    let v = Vec3::new;
    let mut m = MeshBuilder::default();
    let deck = Paint::srgb(40, 30, 24);
    let black = Paint::srgb(14, 13, 15);
    let red = Paint::srgb(140, 16, 22);
    let gold = Paint::srgb(200, 160, 70);
    let wall = Paint::srgb(60, 24, 28);

    // Deck, apron and the audience floor below it.
    m.cuboid(v(-10.0, -1.1, -7.0), v(10.0, -0.005, 5.0), deck);
    m.cuboid(
        v(-14.0, -1.3, 5.0),
        v(14.0, -1.1, 19.0),
        Paint::srgb(70, 18, 24),
    );
    m.cuboid(
        v(-6.5, -0.14, 5.0),
        v(6.5, -0.06, 5.04),
        Paint::srgb(255, 200, 140).glowing(0.7),
    );

    // Raked rows of seats with a centre aisle.
    for row in 0..8 {
        let z = 7.5 + row as f32 * 1.0;
        let base = -1.1 + row as f32 * 0.15;
        m.cuboid(
            v(-7.0, -1.1, z - 0.5),
            v(7.0, base, z + 0.5),
            Paint::srgb(50, 14, 18),
        );
        let mut x = -6.6_f32;
        while x < 6.7 {
            if x.abs() > 0.8 {
                let seat = Paint::srgb(150, 24, 32).scaled(0.9 + 0.1 * ((row as f32 + x).sin()));
                m.cuboid(
                    v(x - 0.24, base + 0.38, z - 0.25),
                    v(x + 0.24, base + 0.48, z + 0.2),
                    seat,
                );
                m.cuboid(
                    v(x - 0.24, base + 0.38, z + 0.2),
                    v(x + 0.24, base + 0.95, z + 0.3),
                    seat,
                );
            }
            x += 0.56;
        }
    }

    // The cyclorama at the back, glowing faintly blue, and the stage house's side walls.
    m.quad(
        [
            v(-10.0, -0.01, -7.0),
            v(10.0, -0.01, -7.0),
            v(10.0, 10.0, -7.0),
            v(-10.0, 10.0, -7.0),
        ],
        Paint::srgb(30, 44, 84).glowing(0.05),
    );
    m.quad(
        [
            v(10.0, -0.01, -7.0),
            v(10.0, -0.01, 5.3),
            v(10.0, 10.0, 5.3),
            v(10.0, 10.0, -7.0),
        ],
        black,
    );
    m.quad(
        [
            v(-10.0, -0.01, 5.3),
            v(-10.0, -0.01, -7.0),
            v(-10.0, 10.0, -7.0),
            v(-10.0, 10.0, 5.3),
        ],
        black,
    );

    // Wings (legs) and borders in three planes.
    for z in [-4.5_f32, -1.5, 1.5] {
        for side in [-1.0_f32, 1.0] {
            m.drape(
                Drape {
                    from: v(side * 8.6, 0.0, z),
                    to: v(side * 5.9, 0.0, z),
                    height_m: 8.0,
                    folds: 3.0,
                    depth_m: 0.08,
                    front: Vec3::Z,
                },
                black,
            );
        }
        m.cuboid(v(-8.6, 6.2, z - 0.05), v(8.6, 7.6, z + 0.05), black);
    }

    // A lighting batten with three lanterns.
    m.cylinder(v(-7.0, 7.9, 3.0), v(7.0, 7.9, 3.0), 0.03, 8, black);
    for x in [-4.0_f32, 0.0, 4.0] {
        let aim = (v(x * 0.5, 0.0, 0.0) - v(x, 7.8, 3.0)).normalize_or_zero();
        m.frustum(
            v(x, 7.8, 3.0) - aim * 0.3,
            v(x, 7.8, 3.0),
            0.1,
            0.16,
            10,
            black,
        );
        m.cylinder(
            v(x, 7.8, 3.0),
            v(x, 7.8, 3.0) + aim * 0.01,
            0.14,
            10,
            Paint::srgb(255, 230, 190).glowing(1.0),
        );
    }

    // The red house curtain gathered at both sides, its valance and the proscenium arch.
    for side in [-1.0_f32, 1.0] {
        m.drape(
            Drape {
                from: v(side * 8.5, 0.0, 5.3),
                to: v(side * 6.2, 0.0, 5.3),
                height_m: 8.5,
                folds: 6.0,
                depth_m: 0.15,
                front: Vec3::Z,
            },
            red,
        );
        m.cuboid(
            v(side * 11.0 - 1.25, -1.3, 5.45),
            v(side * 11.0 + 1.25, 10.5, 5.9),
            wall,
        );
        m.cylinder(
            v(side * 9.78, -1.1, 5.5),
            v(side * 9.78, 8.6, 5.5),
            0.08,
            12,
            gold,
        );
    }
    m.drape(
        Drape {
            from: v(-9.7, 6.7, 5.35),
            to: v(9.7, 6.7, 5.35),
            height_m: 1.9,
            folds: 22.0,
            depth_m: 0.12,
            front: Vec3::Z,
        },
        red,
    );
    m.cuboid(v(-9.7, 6.62, 5.4), v(9.7, 6.72, 5.5), gold);
    m.cuboid(v(-12.25, 8.6, 5.45), v(12.25, 10.5, 5.9), wall);
    m.cuboid(v(-9.7, 8.55, 5.5), v(9.7, 8.7, 5.95), gold);

    let look = Look {
        sun_direction: v(0.25, 0.75, 0.6).normalize_or_zero(),
        sun_rgb: v(1.3, 1.2, 1.05),
        shadow_strength: 0.85,
        exposure: 1.0,
        sky_rgb: v(0.06, 0.06, 0.08),
        ground_rgb: v(0.025, 0.02, 0.02),
        sun_disc: 0.0,
        horizon_rgb: v(0.01, 0.01, 0.015),
        fog_per_m: 0.0,
        floor_pattern: FloorPattern::StageBoards,
        floor_a: v(0.07, 0.045, 0.03),
        floor_b: v(0.15, 0.1, 0.06),
        board_width_m: 0.14,
        floor_gloss: 0.25,
        floor_rect_m: [-8.6, -7.0, 8.6, 5.0],
        grid_spacing_m: 1.0,
        grid_opacity: 0.07,
        spots: vec![
            spot(
                v(0.0, 7.8, 3.0),
                v(0.0, 0.0, 0.0),
                v(3.2, 2.9, 2.4),
                (26.0, 12.0),
            ),
            spot(
                v(-4.0, 7.8, 3.0),
                v(-2.5, 0.0, -1.0),
                v(2.6, 0.5, 2.0),
                (24.0, 10.0),
            ),
            spot(
                v(4.0, 7.8, 3.0),
                v(2.5, 0.0, -1.0),
                v(0.4, 1.6, 2.8),
                (24.0, 10.0),
            ),
            spot(
                v(0.0, 7.5, -6.0),
                v(0.0, 0.0, 0.5),
                v(1.6, 1.0, 0.4),
                (30.0, 15.0),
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
