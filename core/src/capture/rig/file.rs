//! The rig file's on-disk shape (docs/rig-format.md), checked into a [`Rig`](super::Rig) with
//! field paths in every message.

use serde::{Deserialize, Serialize};

use super::{Intrinsics, RIG_FORMAT, RIG_VERSION, Rig, RigidTransform, Sensor, SensorKind};

#[derive(Deserialize)]
pub(super) struct Header {
    pub format: String,
    pub version: u32,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RigFile {
    format: String,
    version: u32,
    name: String,
    /// The front reference's sensor name.
    front: String,
    sensors: Vec<SensorEntry>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorEntry {
    name: String,
    kind: SensorKind,
    /// Defaults to the kind's nominal rate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rate_hz: Option<f32>,
    world_from_sensor: RigidTransform,
    /// Default to the kind's factory values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    depth: Option<Intrinsics>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    colour: Option<Intrinsics>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    colour_from_depth: Option<RigidTransform>,
}

type FieldError = (String, String);

impl RigFile {
    pub(super) fn from_rig(rig: &Rig) -> Self {
        Self {
            format: RIG_FORMAT.to_owned(),
            version: RIG_VERSION,
            name: rig.name.clone(),
            front: rig
                .sensors
                .get(rig.front)
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            sensors: rig
                .sensors
                .iter()
                .map(|s| SensorEntry {
                    name: s.name.clone(),
                    kind: s.kind,
                    rate_hz: Some(s.rate_hz),
                    world_from_sensor: s.world_from_sensor,
                    depth: s.depth,
                    colour: s.colour,
                    colour_from_depth: s.colour_from_depth,
                })
                .collect(),
        }
    }

    pub(super) fn to_toml(&self) -> String {
        // Serialising plain structs of numbers and strings cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    pub(super) fn validate(self) -> Result<Rig, FieldError> {
        if self.sensors.is_empty() {
            return Err(("sensors".into(), "a rig needs at least one sensor".into()));
        }
        let mut sensors: Vec<Sensor> = Vec::with_capacity(self.sensors.len());
        for (i, entry) in self.sensors.into_iter().enumerate() {
            let at = |field: &str| format!("sensors[{i}].{field}");
            if entry.name.trim().is_empty() {
                return Err((at("name"), "must not be empty".into()));
            }
            if sensors.iter().any(|s| s.name == entry.name) {
                return Err((at("name"), format!("{:?} is used twice", entry.name)));
            }
            let kind = entry.kind;
            let rate_hz = entry.rate_hz.unwrap_or(kind.rate_hz());
            if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1000.0) {
                return Err((at("rate_hz"), format!("{rate_hz} is not in (0, 1000]")));
            }
            let world_from_sensor =
                check_transform(entry.world_from_sensor, &at("world_from_sensor"))?;
            let depth = check_camera(entry.depth, kind.depth_intrinsics(), kind, &at("depth"))?;
            let colour = check_camera(entry.colour, kind.colour_intrinsics(), kind, &at("colour"))?;
            let colour_from_depth = match (entry.colour_from_depth, kind) {
                (Some(t), SensorKind::KinectV2) => {
                    Some(check_transform(t, &at("colour_from_depth"))?)
                }
                (None, SensorKind::KinectV2) => kind.factory_colour_from_depth(),
                (Some(_), _) => {
                    return Err((
                        at("colour_from_depth"),
                        format!("only a kinect_v2 has one, this is a {}", kind.name()),
                    ));
                }
                (None, _) => None,
            };
            sensors.push(Sensor {
                name: entry.name,
                kind,
                world_from_sensor,
                rate_hz,
                depth,
                colour,
                colour_from_depth,
            });
        }
        let Some(front) = sensors.iter().position(|s| s.name == self.front) else {
            let names: Vec<&str> = sensors.iter().map(|s| s.name.as_str()).collect();
            return Err((
                "front".into(),
                format!(
                    "no sensor is named {:?} (sensors: {})",
                    self.front,
                    names.join(", ")
                ),
            ));
        };
        Ok(Rig {
            name: self.name,
            sensors,
            front,
        })
    }
}

fn check_transform(t: RigidTransform, field: &str) -> Result<RigidTransform, FieldError> {
    if !t.translation_m.is_finite() {
        return Err((format!("{field}.translation_m"), "must be finite".into()));
    }
    let length = t.rotation.length();
    if !(length.is_finite() && (length - 1.0).abs() < 1e-3) {
        return Err((
            format!("{field}.rotation_xyzw"),
            format!("must be a unit quaternion, its length is {length}"),
        ));
    }
    Ok(RigidTransform {
        rotation: t.rotation.normalize(),
        ..t
    })
}

fn check_camera(
    given: Option<Intrinsics>,
    factory: Option<Intrinsics>,
    kind: SensorKind,
    field: &str,
) -> Result<Option<Intrinsics>, FieldError> {
    match (given, factory) {
        (None, factory) => Ok(factory),
        (Some(_), None) => Err((
            field.to_owned(),
            format!("a {} sensor has no such camera", kind.name()),
        )),
        (Some(i), Some(_)) => {
            for (name, size) in [("width_px", i.width_px), ("height_px", i.height_px)] {
                if !(1..=8192).contains(&size) {
                    return Err((
                        format!("{field}.{name}"),
                        format!("{size} is not in 1..=8192"),
                    ));
                }
            }
            for (name, value) in [
                ("fx_px", i.fx_px),
                ("fy_px", i.fy_px),
                ("cx_px", i.cx_px),
                ("cy_px", i.cy_px),
            ] {
                let positive = matches!(name, "fx_px" | "fy_px");
                if !value.is_finite() || (positive && value <= 0.0) {
                    return Err((
                        format!("{field}.{name}"),
                        format!(
                            "{value} must be finite{}",
                            if positive { " and positive" } else { "" }
                        ),
                    ));
                }
            }
            Ok(Some(i))
        }
    }
}
