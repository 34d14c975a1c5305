//! The capture rig: which sensors stand where, what they see, how fast; its TOML file and presets.
//!
//! A sensor is one device of a kind from the paper's Table 1: a high-speed RGB camera (640×480 at
//! 120 fps), a time-of-flight depth sensor (176×144 at 30 fps) or a Kinect v2 (depth 512×424 and
//! colour 1920×1080 at 30 fps, with its depth-to-colour extrinsic). Each camera is a pinhole
//! ([`Intrinsics`]); `world_from_sensor` places the sensor's frame (x right, y down, z forward;
//! for a Kinect the depth camera's) on the stage (Y up, metres). One sensor is the front
//! reference that unification aligns the others to (paper eqs. 4–7). The file format is
//! `docs/rig-format.md`.

use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::sensors::Channel;

/// The `format` field of a rig file.
pub const RIG_FORMAT: &str = "choreo-rig";
/// The newest rig file version this build reads and the one it writes.
pub const RIG_VERSION: u32 = 1;

/// A rigid transform `a_from_b`: rotate, then translate (metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidTransform {
    pub translation_m: Vec3,
    /// Unit quaternion, stored `[x, y, z, w]`.
    #[serde(rename = "rotation_xyzw")]
    pub rotation: Quat,
}

impl RigidTransform {
    pub const IDENTITY: Self = Self {
        translation_m: Vec3::ZERO,
        rotation: Quat::IDENTITY,
    };

    /// A camera at `eye_m` looking at `target_m` with world +Y up: sensor x right, y down, z
    /// forward. `None` when the two points coincide or the view is straight up or down.
    pub fn looking_at(eye_m: Vec3, target_m: Vec3) -> Option<Self> {
        let forward = (target_m - eye_m).try_normalize()?;
        let right = forward.cross(Vec3::Y).try_normalize()?;
        let down = forward.cross(right);
        Some(Self {
            translation_m: eye_m,
            rotation: Quat::from_mat3(&glam::Mat3::from_cols(right, down, forward)),
        })
    }

    /// Applies the transform to a point.
    #[inline]
    pub fn transform_point(&self, point: Vec3) -> Vec3 {
        self.rotation * point + self.translation_m
    }

    /// Applies the rotation only.
    #[inline]
    pub fn transform_vector(&self, vector: Vec3) -> Vec3 {
        self.rotation * vector
    }

    /// `b_from_a` for this `a_from_b`.
    #[must_use]
    pub fn inverse(&self) -> Self {
        let rotation = self.rotation.inverse();
        Self {
            translation_m: -(rotation * self.translation_m),
            rotation,
        }
    }

    /// `a_from_c = self (a_from_b) * b_from_c`.
    #[must_use]
    pub fn then(&self, b_from_c: &Self) -> Self {
        Self {
            translation_m: self.transform_point(b_from_c.translation_m),
            rotation: (self.rotation * b_from_c.rotation).normalize(),
        }
    }
}

/// A pinhole camera: focal lengths and principal point in pixels, image size.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f32,
    pub fy_px: f32,
    pub cx_px: f32,
    pub cy_px: f32,
}

impl Intrinsics {
    /// A centred pinhole with this horizontal field of view.
    pub fn with_horizontal_fov(width_px: u32, height_px: u32, fov_deg: f32) -> Self {
        let f_px = 0.5 * width_px as f32 / (0.5 * fov_deg.to_radians()).tan();
        Self {
            width_px,
            height_px,
            fx_px: f_px,
            fy_px: f_px,
            cx_px: 0.5 * width_px as f32 - 0.5,
            cy_px: 0.5 * height_px as f32 - 0.5,
        }
    }

    /// The pixel (column, row) a point in camera space projects to, when in front of the camera.
    #[inline]
    pub fn project(&self, point_in_camera: Vec3) -> Option<(f32, f32)> {
        (point_in_camera.z > 1e-6).then(|| {
            (
                self.cx_px + self.fx_px * point_in_camera.x / point_in_camera.z,
                self.cy_px + self.fy_px * point_in_camera.y / point_in_camera.z,
            )
        })
    }

    /// The camera-space ray through pixel coordinates (column, row), scaled to z = 1.
    #[inline]
    pub fn ray(&self, column_px: f32, row_px: f32) -> Vec3 {
        Vec3::new(
            (column_px - self.cx_px) / self.fx_px,
            (row_px - self.cy_px) / self.fy_px,
            1.0,
        )
    }

    /// Number of pixels.
    pub fn pixel_count(&self) -> usize {
        self.width_px as usize * self.height_px as usize
    }
}

/// A sensor model from the paper's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorKind {
    /// High-speed RGB camera (CCD, external trigger): 640×480 at 120 fps, colour only.
    Rgb,
    /// Time-of-flight depth sensor (external trigger): 176×144 at 30 fps, depth only.
    Tof,
    /// Kinect v2 (no external trigger): depth 512×424 and colour 1920×1080 at 30 fps.
    KinectV2,
}

impl SensorKind {
    pub const ALL: [Self; 3] = [Self::Rgb, Self::Tof, Self::KinectV2];

    /// The name in rig files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Rgb => "rgb",
            Self::Tof => "tof",
            Self::KinectV2 => "kinect_v2",
        }
    }

    /// The nominal frame rate.
    pub const fn rate_hz(self) -> f32 {
        match self {
            Self::Rgb => 120.0,
            Self::Tof | Self::KinectV2 => 30.0,
        }
    }

    /// The factory depth camera, for kinds with one.
    pub fn depth_intrinsics(self) -> Option<Intrinsics> {
        match self {
            Self::Rgb => None,
            // A wide-angle ToF camera (69° × 56°, as the SR4000's wide option).
            Self::Tof => Some(Intrinsics::with_horizontal_fov(176, 144, 69.0)),
            // Typical factory values of a Kinect v2 depth camera (70.6° × 60°).
            Self::KinectV2 => Some(Intrinsics {
                width_px: 512,
                height_px: 424,
                fx_px: 365.5,
                fy_px: 365.5,
                cx_px: 257.3,
                cy_px: 208.1,
            }),
        }
    }

    /// The factory colour camera, for kinds with one.
    pub fn colour_intrinsics(self) -> Option<Intrinsics> {
        match self {
            Self::Tof => None,
            Self::Rgb => Some(Intrinsics::with_horizontal_fov(640, 480, 60.0)),
            // Typical factory values of a Kinect v2 colour camera (84.1° × 53.8°).
            Self::KinectV2 => Some(Intrinsics {
                width_px: 1920,
                height_px: 1080,
                fx_px: 1064.0,
                fy_px: 1064.0,
                cx_px: 957.8,
                cy_px: 541.2,
            }),
        }
    }

    /// `colour_from_depth` as a Kinect v2 leaves the factory: the colour camera 52 mm beside the
    /// depth camera, turned by a fraction of a degree.
    pub fn factory_colour_from_depth(self) -> Option<RigidTransform> {
        (self == Self::KinectV2).then(|| RigidTransform {
            translation_m: Vec3::new(-0.052, 0.0005, 0.0012),
            rotation: Quat::from_euler(glam::EulerRot::YXZ, 0.0031, -0.0017, 0.0009),
        })
    }

    /// Depth readings the sensor returns at all, in metres (nearer or farther reads 0).
    pub const fn depth_range_m(self) -> (f32, f32) {
        match self {
            Self::Rgb => (0.0, 0.0),
            Self::Tof => (0.3, 7.0),
            Self::KinectV2 => (0.5, 8.0),
        }
    }

    /// Whether an external sync generator can trigger it (Table 1's "Ext. Trigger").
    pub const fn external_trigger(self) -> bool {
        !matches!(self, Self::KinectV2)
    }
}

/// One sensor of a rig.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensor {
    /// Unique within the rig ("tof1").
    pub name: String,
    pub kind: SensorKind,
    /// The sensor frame on the stage (for a Kinect the depth camera's frame).
    pub world_from_sensor: RigidTransform,
    pub rate_hz: f32,
    /// The depth camera, at the sensor frame.
    pub depth: Option<Intrinsics>,
    /// The colour camera, at `colour_from_depth` for a Kinect and at the sensor frame otherwise.
    pub colour: Option<Intrinsics>,
    /// A Kinect's depth-to-colour extrinsic (`colour_from_depth`, depth = sensor frame).
    pub colour_from_depth: Option<RigidTransform>,
}

impl Sensor {
    /// A sensor of `kind` with its factory intrinsics and nominal rate.
    pub fn new(
        name: impl Into<String>,
        kind: SensorKind,
        world_from_sensor: RigidTransform,
    ) -> Self {
        Self {
            name: name.into(),
            kind,
            world_from_sensor,
            rate_hz: kind.rate_hz(),
            depth: kind.depth_intrinsics(),
            colour: kind.colour_intrinsics(),
            colour_from_depth: kind.factory_colour_from_depth(),
        }
    }

    /// The channels this sensor delivers, depth first.
    pub fn channels(&self) -> impl Iterator<Item = (Channel, Intrinsics)> + '_ {
        [
            self.depth.map(|i| (Channel::Depth, i)),
            self.colour.map(|i| (Channel::Colour, i)),
        ]
        .into_iter()
        .flatten()
    }

    /// `sensor_from_camera` for one channel's camera.
    pub fn sensor_from_camera(&self, channel: Channel) -> RigidTransform {
        match (channel, self.colour_from_depth) {
            (Channel::Colour, Some(colour_from_depth)) => colour_from_depth.inverse(),
            _ => RigidTransform::IDENTITY,
        }
    }
}

/// A set of sensors around the stage, one of them the front reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub name: String,
    pub sensors: Vec<Sensor>,
    /// Index into `sensors` of the front reference.
    pub front: usize,
}

/// The rig presets: (name, what it is).
pub const PRESETS: [(&str, &str); 3] = [
    (
        "hex6",
        "the paper's hexagonal studio: six RGB-D positions (an RGB camera above a ToF sensor) 3 m around the dancer, position 1 in front",
    ),
    (
        "budget4",
        "the paper's scaled-down studio: four RGB-D positions at front, sides and back",
    ),
    (
        "kinect1",
        "one Kinect v2 at 2.5 m in front of the dancer, as at the kiosk",
    ),
];

/// Where sensors aim: the middle of a standing dancer at the stage centre.
pub const AIM_M: Vec3 = Vec3::new(0.0, 1.0, 0.0);

impl Rig {
    /// A preset by name (see [`PRESETS`]).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "hex6" => Some(Self::stations(name, 6)),
            "budget4" => Some(Self::stations(name, 4)),
            "kinect1" => {
                let world_from_sensor =
                    RigidTransform::looking_at(Vec3::new(0.0, 1.0, 2.5), AIM_M)?;
                Some(Self {
                    name: name.to_owned(),
                    sensors: vec![Sensor::new(
                        "kinect",
                        SensorKind::KinectV2,
                        world_from_sensor,
                    )],
                    front: 0,
                })
            }
            _ => None,
        }
    }

    /// `count` RGB-D positions evenly around the stage centre at 3 m, position 1 on +Z (where
    /// the canonical dancer faces): a ToF sensor at 1.2 m and an RGB camera 15 cm above it.
    fn stations(name: &str, count: usize) -> Self {
        let mut sensors = Vec::with_capacity(2 * count);
        for station in 0..count {
            let angle_rad = station as f32 * std::f32::consts::TAU / count as f32;
            let ground = Vec3::new(angle_rad.sin(), 0.0, angle_rad.cos()) * 3.0;
            for (kind, height_m) in [(SensorKind::Tof, 1.2), (SensorKind::Rgb, 1.35)] {
                let eye = ground + Vec3::Y * height_m;
                let world_from_sensor =
                    RigidTransform::looking_at(eye, AIM_M).unwrap_or(RigidTransform::IDENTITY);
                sensors.push(Sensor::new(
                    format!("{}{}", kind.name(), station + 1),
                    kind,
                    world_from_sensor,
                ));
            }
        }
        Self {
            name: name.to_owned(),
            sensors,
            front: 0,
        }
    }

    /// A preset name or a rig file.
    pub fn preset_or_file(name_or_path: &str) -> Result<Self, RigError> {
        match Self::preset(name_or_path) {
            Some(rig) => Ok(rig),
            None => Self::load(Path::new(name_or_path)),
        }
    }

    /// The sensor with this name.
    pub fn sensor(&self, name: &str) -> Option<&Sensor> {
        self.sensors.iter().find(|s| s.name == name)
    }

    /// Reads a rig file.
    pub fn load(path: &Path) -> Result<Self, RigError> {
        let text = std::fs::read_to_string(path).map_err(|source| RigError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml(&text, path)
    }

    /// Parses rig TOML; `path` names the file in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, RigError> {
        let invalid = |field: String, message: String| RigError::Invalid {
            path: path.to_owned(),
            field,
            message,
        };
        // The header first, so a newer file is refused by version before its fields are judged.
        let header: file::Header = toml::from_str(text).map_err(|e| RigError::Parse {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        if header.format != RIG_FORMAT {
            return Err(invalid(
                "format".into(),
                format!("expected {RIG_FORMAT:?}, found {:?}", header.format),
            ));
        }
        if header.version > RIG_VERSION {
            return Err(RigError::NewerVersion {
                path: path.to_owned(),
                found: header.version,
                supported: RIG_VERSION,
            });
        }
        let raw: file::RigFile = toml::from_str(text).map_err(|e| RigError::Parse {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        raw.validate()
            .map_err(|(field, message)| invalid(field, message))
    }

    /// The rig as TOML.
    pub fn to_toml(&self) -> String {
        file::RigFile::from_rig(self).to_toml()
    }

    /// Writes the rig file atomically (a synced temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), RigError> {
        crate::capture::write_atomic(path, self.to_toml().as_bytes()).map_err(|source| {
            RigError::Io {
                path: path.to_owned(),
                source,
            }
        })
    }
}

/// Why a rig could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    #[error("{path}: {source}", path = path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}", path = path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{path}: {field}: {message}", path = path.display())]
    Invalid {
        path: PathBuf,
        /// The field path, e.g. `sensors[2].depth.fx_px`.
        field: String,
        message: String,
    },
    #[error(
        "{path}: rig file version {found} is newer than this Choreo reads (version {supported}); update Choreo",
        path = path.display()
    )]
    NewerVersion {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
}

mod file;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_round_trip_through_toml() {
        for (name, _) in PRESETS {
            let rig = Rig::preset(name).unwrap();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join(format!("{name}.toml"));
            rig.save(&path).unwrap();
            let loaded = Rig::load(&path).unwrap();
            assert_eq!(loaded.sensors.len(), rig.sensors.len());
            assert_eq!(loaded.front, rig.front);
            for (a, b) in loaded.sensors.iter().zip(&rig.sensors) {
                assert_eq!(a.name, b.name);
                assert_eq!(a.kind, b.kind);
                assert_eq!(a.depth, b.depth);
                assert_eq!(a.colour, b.colour);
                assert_eq!(a.rate_hz, b.rate_hz);
                assert!(
                    a.world_from_sensor
                        .translation_m
                        .distance(b.world_from_sensor.translation_m)
                        < 1e-6
                );
                assert!(
                    a.world_from_sensor
                        .rotation
                        .abs_diff_eq(b.world_from_sensor.rotation, 1e-6)
                );
            }
        }
    }

    #[test]
    fn presets_look_at_the_dancer_and_front_is_in_front() {
        let hex6 = Rig::preset("hex6").unwrap();
        assert_eq!(hex6.sensors.len(), 12);
        assert_eq!(
            hex6.sensors
                .iter()
                .filter(|s| s.kind == SensorKind::Tof)
                .count(),
            6
        );
        let front = &hex6.sensors[hex6.front];
        assert_eq!(front.name, "tof1");
        assert!(front.world_from_sensor.translation_m.z > 2.9);
        for sensor in &hex6.sensors {
            // The stage centre projects near the image centre of every camera.
            for (channel, intrinsics) in sensor.channels() {
                let world_from_camera = sensor
                    .world_from_sensor
                    .then(&sensor.sensor_from_camera(channel));
                let centre = world_from_camera.inverse().transform_point(AIM_M);
                let (u, v) = intrinsics.project(centre).unwrap();
                assert!(
                    (u - intrinsics.cx_px).abs() < 2.0 && (v - intrinsics.cy_px).abs() < 2.0,
                    "{} {u} {v}",
                    sensor.name
                );
            }
        }
        let kinect = Rig::preset("kinect1").unwrap();
        let sensor = &kinect.sensors[0];
        assert_eq!(sensor.depth.unwrap().width_px, 512);
        assert_eq!(sensor.colour.unwrap().width_px, 1920);
        assert!(sensor.colour_from_depth.is_some());
        let budget = Rig::preset("budget4").unwrap();
        assert!((6..=8).contains(&budget.sensors.len()));
    }

    #[test]
    fn bad_files_name_the_field() {
        let path = Path::new("studio.toml");
        let good = Rig::preset("kinect1").unwrap().to_toml();
        let bad = good.replace("fx_px = 365.5", "fx_px = -1.0");
        let err = Rig::from_toml(&bad, path).unwrap_err().to_string();
        assert!(err.contains("studio.toml: sensors[0].depth.fx_px"), "{err}");
        let bad = good.replace("front = \"kinect\"", "front = \"tof9\"");
        let err = Rig::from_toml(&bad, path).unwrap_err().to_string();
        assert!(err.contains("front: no sensor is named \"tof9\""), "{err}");
        let bad = good.replace("version = 1", "version = 7");
        let err = Rig::from_toml(&bad, path).unwrap_err().to_string();
        assert!(
            err.contains("version 7 is newer") && err.contains("version 1"),
            "{err}"
        );
        let bad = good.replace("kind = \"kinect_v2\"", "kind = \"tof\"");
        let err = Rig::from_toml(&bad, path).unwrap_err().to_string();
        assert!(
            err.contains("sensors[0].colour: a tof sensor has no such camera"),
            "{err}"
        );
        let err = Rig::from_toml("format = \"choreo-rig\"\nversion = 1\n", path)
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("studio.toml: ") && err.contains("name"),
            "{err}"
        );
        // A minimal hand-written file: factory intrinsics and rate come from the kind.
        let minimal = "format = \"choreo-rig\"\nversion = 1\nname = \"mine\"\nfront = \"a\"\n\
            [[sensors]]\nname = \"a\"\nkind = \"tof\"\n\
            world_from_sensor = { translation_m = [0.0, 1.0, 3.0], rotation_xyzw = [0.0, 1.0, 0.0, 0.0] }\n";
        let rig = Rig::from_toml(minimal, path).unwrap();
        assert_eq!(rig.sensors[0].rate_hz, 30.0);
        assert_eq!(rig.sensors[0].depth, SensorKind::Tof.depth_intrinsics());
    }
}
