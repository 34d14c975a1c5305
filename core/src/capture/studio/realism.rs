//! The sensor realism switches and the error models behind them.
//!
//! Depth (every depth camera; the numbers are the Kinect v2's, measured by Fankhauser et al.,
//! "Kinect v2 for mobile robot navigation: evaluation and modeling", ICAR 2015):
//! - axial noise σ_z(z, θ) = 1.5 − 0.5·z + 0.3·z² + 0.1·z^1.5·θ²/(π/2 − θ)² mm, z in metres, θ the
//!   angle between the ray and the surface normal; lateral noise σ_L ≈ 1.6 mm, which only shows at
//!   depth edges, so only edge pixels are re-cast at a jittered position;
//! - flying pixels: a ToF pixel straddling a silhouette mixes the near and far returns and reads
//!   a depth in between;
//! - missing returns: too little light back from dark (near-infrared) surfaces, or at grazing
//!   angles;
//! - interference: a ToF sensor facing another one's emitter loses returns around where it sees
//!   that emitter, and a few everywhere.
//!
//! Colour: read noise that grows with the frame rate (shorter exposure, more gain), motion blur
//! over the exposure (half the frame period), and low light, in which a Kinect v2 doubles its
//! colour exposure and so drops to 15 fps.
//!
//! Timing and calibration: per-sensor clocks (offset, drift, capture jitter; the Kinect, which has
//! no external trigger, at its own phase) and a rig that is slightly wrong (the true poses differ
//! from the rig file by about 1 cm and 0.5°).

use std::f32::consts::FRAC_PI_2;

/// Which sensor imperfections the studio simulates; each is independent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Realism {
    pub depth_noise: bool,
    pub flying_pixels: bool,
    pub missing_returns: bool,
    pub interference: bool,
    pub low_light: bool,
    pub colour_noise: bool,
    pub motion_blur: bool,
    pub timing: bool,
    pub miscalibration: bool,
}

impl Realism {
    /// Perfect sensors.
    pub const IDEAL: Self = Self {
        depth_noise: false,
        flying_pixels: false,
        missing_returns: false,
        interference: false,
        low_light: false,
        colour_noise: false,
        motion_blur: false,
        timing: false,
        miscalibration: false,
    };

    /// Every imperfection at once.
    pub const FULL: Self = Self {
        depth_noise: true,
        flying_pixels: true,
        missing_returns: true,
        interference: true,
        low_light: true,
        colour_noise: true,
        motion_blur: true,
        timing: true,
        miscalibration: true,
    };

    /// The switch names, in order.
    pub const SWITCHES: [&'static str; 9] = [
        "depth_noise",
        "flying_pixels",
        "missing_returns",
        "interference",
        "low_light",
        "colour_noise",
        "motion_blur",
        "timing",
        "miscalibration",
    ];

    fn switch_mut(&mut self, name: &str) -> Option<&mut bool> {
        Some(match name {
            "depth_noise" => &mut self.depth_noise,
            "flying_pixels" => &mut self.flying_pixels,
            "missing_returns" => &mut self.missing_returns,
            "interference" => &mut self.interference,
            "low_light" => &mut self.low_light,
            "colour_noise" => &mut self.colour_noise,
            "motion_blur" => &mut self.motion_blur,
            "timing" => &mut self.timing,
            "miscalibration" => &mut self.miscalibration,
            _ => return None,
        })
    }

    /// The switches that are on.
    pub fn on(&self) -> Vec<&'static str> {
        let mut copy = *self;
        Self::SWITCHES
            .into_iter()
            .filter(|name| copy.switch_mut(name).is_some_and(|on| *on))
            .collect()
    }

    /// Parses `ideal`, `full`, or either followed by switches to turn on (`name`) or off
    /// (`-name`), comma-separated: `full,-low_light`, `ideal,depth_noise`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut parts = text.split(',').map(str::trim);
        let mut realism = match parts.next() {
            Some("ideal") => Self::IDEAL,
            Some("full") => Self::FULL,
            other => {
                return Err(format!(
                    "{:?}: start with `ideal` or `full`",
                    other.unwrap_or_default()
                ));
            }
        };
        for part in parts {
            let (name, on) = match part.strip_prefix('-') {
                Some(name) => (name, false),
                None => (part, true),
            };
            let Some(switch) = realism.switch_mut(name) else {
                return Err(format!(
                    "{name:?} is not a realism switch (switches: {})",
                    Self::SWITCHES.join(", ")
                ));
            };
            *switch = on;
        }
        Ok(realism)
    }

    /// The canonical text that [`Realism::parse`] reads back.
    pub fn label(&self) -> String {
        match *self {
            Self::IDEAL => "ideal".to_owned(),
            Self::FULL => "full".to_owned(),
            _ => std::iter::once("ideal")
                .chain(self.on())
                .collect::<Vec<_>>()
                .join(","),
        }
    }
}

/// Fankhauser et al.'s axial noise σ_z in millimetres at depth `z_m` and incidence `theta_rad`.
pub fn axial_sigma_mm(z_m: f32, theta_rad: f32) -> f32 {
    // Beyond ~85° the model diverges; such pixels are dropped as grazing anyway.
    let theta = theta_rad.clamp(0.0, 85_f32.to_radians());
    let grazing = theta * theta / ((FRAC_PI_2 - theta) * (FRAC_PI_2 - theta));
    1.5 - 0.5 * z_m + 0.3 * z_m * z_m + 0.1 * z_m * z_m.sqrt() * grazing
}

/// Lateral noise in metres (Fankhauser et al.: about 1.6 mm, nearly constant with depth).
pub const LATERAL_SIGMA_M: f32 = 0.0016;

/// Neighbouring depths further apart than this mark a silhouette edge.
pub const EDGE_STEP_M: f32 = 0.05;

/// Chance that an edge pixel reads a mixed (flying) depth.
pub const FLYING_PIXEL_RATIO: f32 = 0.5;

/// Below this near-infrared reflectance returns start to go missing.
pub const DARK_INFRARED_RATIO: f32 = 0.15;

/// At incidence steeper than this (degrees from the normal) returns go missing.
pub const GRAZING_DEG: f32 = 80.0;

/// Chance that a dark or grazing pixel has no return.
pub fn missing_return_ratio(infrared_ratio: f32, theta_rad: f32) -> f32 {
    let dark = ((DARK_INFRARED_RATIO - infrared_ratio) / DARK_INFRARED_RATIO).clamp(0.0, 1.0) * 0.9;
    let grazing = if theta_rad.to_degrees() > GRAZING_DEG {
        0.9
    } else {
        0.0
    };
    f32::max(dark, grazing)
}

/// Interference: within this share of the image width around a facing emitter returns go missing,
/// at most with [`INTERFERENCE_PEAK_RATIO`] at the centre.
pub const INTERFERENCE_RADIUS_RATIO: f32 = 0.2;
pub const INTERFERENCE_PEAK_RATIO: f32 = 0.5;
/// Interference holes anywhere in the image, per facing emitter.
pub const INTERFERENCE_SCATTER_RATIO: f32 = 0.005;
/// An emitter "faces" a sensor when the sensor lies within this angle of its optical axis. Around
/// a circle of sensors aimed at its centre, one 120° away sees another 30° off its axis: within 25°
/// only the sensor straight across interferes, as in the paper's hexagon.
pub const INTERFERENCE_CONE_DEG: f32 = 25.0;

/// Colour read noise in 8-bit steps at `rate_hz` (exposure half the frame period): 1.5 at 30 fps,
/// growing as the square root of the gain.
pub fn colour_sigma(rate_hz: f32, low_light: bool) -> f32 {
    let sigma = 1.5 * (rate_hz / 30.0).max(0.25).sqrt();
    if low_light { 2.0 * sigma } else { sigma }
}

/// Light level in the studio: full LED lighting, or dim.
pub fn exposure_gain(low_light: bool) -> f32 {
    if low_light { 0.45 } else { 1.0 }
}

/// Exposure as a share of the frame period.
pub const EXPOSURE_RATIO: f32 = 0.5;
/// Sub-frame samples over the exposure for motion blur.
pub const BLUR_SAMPLES: usize = 3;

/// Clock model limits when timing realism is on.
pub const CLOCK_DRIFT_PPM: f64 = 40.0;
pub const TRIGGERED_JITTER_S: f64 = 0.000_02;
pub const FREE_RUNNING_JITTER_S: f64 = 0.000_5;
/// Transfer latency from capture to the recording machine.
pub const TRANSFER_LATENCY_S: f64 = 0.004;

/// Calibration error when miscalibration is on (standard deviations).
pub const CALIBRATION_SIGMA_M: f32 = 0.01;
pub const CALIBRATION_SIGMA_DEG: f32 = 0.5;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_model_matches_fankhauser() {
        // At 2 m facing the sensor: 1.5 − 1.0 + 1.2 = 1.7 mm.
        assert!((axial_sigma_mm(2.0, 0.0) - 1.7).abs() < 1e-5);
        // At 60° it grows by 0.1·2^1.5·(π/3)²/(π/6)² = 0.1·2.828·4.
        let expected = 1.7 + 0.1 * 2.0_f32.powf(1.5) * 4.0;
        assert!((axial_sigma_mm(2.0, 60_f32.to_radians()) - expected).abs() < 1e-3);
        assert!(axial_sigma_mm(4.0, 0.0) > axial_sigma_mm(2.0, 0.0));
    }

    #[test]
    fn realism_parses_and_labels_round_trip() {
        assert_eq!(Realism::parse("ideal"), Ok(Realism::IDEAL));
        assert_eq!(Realism::parse("full"), Ok(Realism::FULL));
        let some = Realism::parse("full, -low_light,-timing").unwrap();
        assert!(!some.low_light && !some.timing && some.depth_noise);
        assert_eq!(Realism::parse(&some.label()), Ok(some));
        assert_eq!(some.on().len(), 7);
        assert!(Realism::parse("noisy").is_err());
        let err = Realism::parse("ideal,fog").unwrap_err();
        assert!(err.contains("fog") && err.contains("depth_noise"), "{err}");
    }
}
