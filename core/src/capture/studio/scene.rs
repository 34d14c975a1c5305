//! The studio's geometry and ray casting: a hexagonal room (floor, six walls, ceiling) around the
//! posed body's capsules.
//!
//! A body part is a round cone (two spheres joined by their common tangent cone) with an
//! elliptical section. The ray is taken into the part's frame and the section axes are scaled to
//! a circle, where Quílez's closed-form ray/round-cone intersection applies; the distance is
//! mapped back by the scaled ray's length and the normal by the inverse transpose.

use glam::Vec3;

use super::body::PosedPart;

/// A surface's reflectance: linear RGB albedo and the near-infrared reflectance ToF sensors see.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Material {
    Skin,
    Shirt,
    Trousers,
    Shoes,
    Skirt,
    Floor,
    Wall,
    Ceiling,
}

impl Material {
    /// Linear RGB albedo in [0, 1].
    pub fn albedo(self) -> Vec3 {
        match self {
            Self::Skin => Vec3::new(0.72, 0.50, 0.40),
            Self::Shirt => Vec3::new(0.75, 0.18, 0.12),
            Self::Trousers => Vec3::new(0.12, 0.14, 0.26),
            Self::Shoes => Vec3::new(0.04, 0.04, 0.04),
            Self::Skirt => Vec3::new(0.55, 0.10, 0.45),
            Self::Floor => Vec3::new(0.45, 0.40, 0.34),
            // The paper's studio walls are blue-green, a colour no costume wears.
            Self::Wall => Vec3::new(0.10, 0.32, 0.55),
            Self::Ceiling => Vec3::new(0.20, 0.20, 0.22),
        }
    }

    /// Near-infrared reflectance ratio (about 850 nm): black shoes return little light.
    pub fn infrared_ratio(self) -> f32 {
        match self {
            Self::Skin => 0.55,
            Self::Shirt => 0.60,
            Self::Trousers => 0.30,
            Self::Shoes => 0.06,
            Self::Skirt => 0.45,
            Self::Floor => 0.40,
            Self::Wall => 0.45,
            Self::Ceiling => 0.25,
        }
    }
}

/// The room: a hexagon on the floor (walls `apothem_m` from the centre) up to a flat ceiling.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Room {
    pub apothem_m: f32,
    pub ceiling_m: f32,
}

impl Room {
    /// The paper's hexagonal studio, large enough for the hex6 sensors at 3 m.
    pub const STUDIO: Self = Self {
        apothem_m: 4.5,
        ceiling_m: 3.6,
    };
}

/// Where a ray meets a surface.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hit {
    /// Ray parameter: distance in units of the ray direction's length.
    pub t: f32,
    /// Unit normal facing the ray's origin side.
    pub normal: Vec3,
    pub material: Material,
}

/// The room surface a ray from inside the room leaves through; `None` only from outside.
pub(crate) fn cast_room(room: &Room, origin: Vec3, direction: Vec3) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut consider = |t: f32, normal: Vec3, material: Material| {
        if t > 0.0 && best.is_none_or(|b| t < b.t) {
            best = Some(Hit {
                t,
                normal,
                material,
            });
        }
    };
    if direction.y < 0.0 {
        consider(-origin.y / direction.y, Vec3::Y, Material::Floor);
    }
    if direction.y > 0.0 {
        consider(
            (room.ceiling_m - origin.y) / direction.y,
            Vec3::NEG_Y,
            Material::Ceiling,
        );
    }
    for side in 0..6 {
        let angle = side as f32 * std::f32::consts::FRAC_PI_3 + std::f32::consts::FRAC_PI_6;
        let outward = Vec3::new(angle.sin(), 0.0, angle.cos());
        let approach = outward.dot(direction);
        if approach > 0.0 {
            consider(
                (room.apothem_m - outward.dot(origin)) / approach,
                -outward,
                Material::Wall,
            );
        }
    }
    best
}

/// The nearest body part a ray meets among `candidates` (indices into `parts`).
pub(crate) fn cast_body(
    parts: &[PosedPart],
    candidates: &[u16],
    origin: Vec3,
    direction: Vec3,
) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for &index in candidates {
        let Some(part) = parts.get(usize::from(index)) else {
            continue;
        };
        // Cheap rejection against the bounding sphere first.
        let to_centre = part.bound_centre_m - origin;
        let along = to_centre.dot(direction);
        let direction_sq = direction.length_squared();
        let miss_sq = to_centre.length_squared() - along * along / direction_sq;
        if along <= 0.0 || miss_sq > part.bound_radius_m * part.bound_radius_m {
            continue;
        }
        if let Some(hit) = cast_part(part, origin, direction)
            && best.is_none_or(|b| hit.t < b.t)
        {
            best = Some(hit);
        }
    }
    best
}

/// Ray against one part (see the module doc).
fn cast_part(part: &PosedPart, origin: Vec3, direction: Vec3) -> Option<Hit> {
    let (sx, sy) = part.section;
    let o = origin - part.start_m;
    let local = |v: Vec3| {
        Vec3::new(
            v.dot(part.width) / sx,
            v.dot(part.axis),
            v.dot(part.depth) / sy,
        )
    };
    let origin_local = local(o);
    let direction_local = local(direction);
    let scale = direction_local.length();
    if scale <= 0.0 {
        return None;
    }
    let unit = direction_local / scale;
    let (t_local, normal_local) = round_cone(
        origin_local,
        unit,
        part.length_m,
        part.radius_start_m,
        part.radius_end_m,
    )?;
    if t_local <= 0.0 {
        return None;
    }
    let normal = (part.width * (normal_local.x / sx)
        + part.axis * normal_local.y
        + part.depth * (normal_local.z / sy))
        .try_normalize()?;
    Some(Hit {
        t: t_local / scale,
        normal,
        material: part.material,
    })
}

/// Unit ray `o + t·d` against the round cone from the origin (radius `ra`) to `length`·Y (radius
/// `rb`): the nearest `t` and the outward unit normal (after Quílez, "ray-rounded cone").
fn round_cone(o: Vec3, d: Vec3, length: f32, ra: f32, rb: f32) -> Option<(f32, Vec3)> {
    let rr = ra - rb;
    let d2 = length * length - rr * rr;
    if d2 <= 1e-8 {
        // One sphere holds the other (or a ball): the larger sphere is the part.
        let (centre, radius) = if ra >= rb {
            (Vec3::ZERO, ra)
        } else {
            (Vec3::Y * length, rb)
        };
        return sphere(o - centre, d, radius);
    }
    let ba = Vec3::Y * length;
    let ob = o - ba;
    let m0 = length * length;
    let m1 = ba.dot(o);
    let m2 = ba.dot(d);
    let m3 = d.dot(o);
    let m5 = o.dot(o);
    let m6 = ob.dot(d);
    let m7 = ob.dot(ob);
    let k2 = d2 - m2 * m2;
    let k1 = d2 * m3 - m1 * m2 + m2 * rr * ra;
    let k0 = d2 * m5 - m1 * m1 + m1 * rr * ra * 2.0 - m0 * ra * ra;
    let h = k1 * k1 - k0 * k2;
    if h < 0.0 {
        return None;
    }
    if k2.abs() > 1e-9 {
        let t = (-h.sqrt() - k1) / k2;
        let y = m1 - ra * rr + t * m2;
        if y > 0.0 && y < d2 {
            let normal = (d2 * (o + t * d) - ba * y).try_normalize()?;
            return Some((t, normal));
        }
    }
    // The caps.
    let h1 = m3 * m3 - m5 + ra * ra;
    let h2 = m6 * m6 - m7 + rb * rb;
    let mut best: Option<(f32, Vec3)> = None;
    if h1 > 0.0 {
        let t = -m3 - h1.sqrt();
        best = Some((t, (o + t * d) / ra));
    }
    if h2 > 0.0 {
        let t = -m6 - h2.sqrt();
        if best.is_none_or(|(b, _)| t < b) {
            best = Some((t, (ob + t * d) / rb));
        }
    }
    best
}

fn sphere(o: Vec3, d: Vec3, radius: f32) -> Option<(f32, Vec3)> {
    let b = o.dot(d);
    let h = b * b - (o.dot(o) - radius * radius);
    if h < 0.0 {
        return None;
    }
    let t = -b - h.sqrt();
    Some((t, (o + t * d) / radius))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_cone_hits_body_and_caps_where_geometry_says() {
        // A capsule of radius 0.1 along Y from 0 to 1, seen from z = -2.
        let d = Vec3::Z;
        let (t, n) = round_cone(Vec3::new(0.0, 0.5, -2.0), d, 1.0, 0.1, 0.1).unwrap();
        assert!(
            (t - 1.9).abs() < 1e-5 && n.abs_diff_eq(Vec3::NEG_Z, 1e-5),
            "{t} {n}"
        );
        // Above the end: the cap sphere at y = 1.
        let (t, _) = round_cone(Vec3::new(0.0, 1.05, -2.0), d, 1.0, 0.1, 0.1).unwrap();
        let expected = 2.0 - (0.1_f32 * 0.1 - 0.05 * 0.05).sqrt();
        assert!((t - expected).abs() < 1e-4, "{t} vs {expected}");
        assert!(round_cone(Vec3::new(0.0, 1.2, -2.0), d, 1.0, 0.1, 0.1).is_none());
        // Tapered: wider at the start.
        let (t_wide, _) = round_cone(Vec3::new(0.0, 0.1, -2.0), d, 1.0, 0.2, 0.05).unwrap();
        let (t_thin, _) = round_cone(Vec3::new(0.0, 0.9, -2.0), d, 1.0, 0.2, 0.05).unwrap();
        assert!(t_wide < t_thin);
    }

    #[test]
    fn the_room_encloses_the_stage() {
        let room = Room::STUDIO;
        let origin = Vec3::new(0.0, 1.2, 3.0);
        let floor = cast_room(&room, origin, Vec3::new(0.0, -1.0, -1.0)).unwrap();
        assert_eq!(floor.material, Material::Floor);
        assert!((floor.t - 1.2).abs() < 1e-5);
        let wall = cast_room(&room, origin, Vec3::new(0.0, 0.0, -1.0)).unwrap();
        assert_eq!(wall.material, Material::Wall);
        // The hexagon's corners lie farther than its apothem.
        assert!(wall.t >= room.apothem_m + 3.0 - 1e-3);
    }
}
