//! The synthetic studio: what every sensor of a rig would deliver while a dancer performs a clip.
//!
//! The dancer is the mannequin's capsules posed by the clip ([`body`]), centred on the stage, in a
//! hexagonal room with blue-green walls ([`scene`]). Each stream (a sensor's depth or colour
//! camera) gets a schedule of capture instants from its frame rate and clock ([`realism`]'s timing
//! model), and each frame is ray cast on the CPU ([`render`]) with the switched-on sensor errors.
//! Everything is a pure function of the rig, the clip, the options and the seed: a frame's random
//! numbers come from a generator seeded by (seed, stream, sequence), so frames render in any order
//! or in parallel and the same seed gives the same take.
//!
//! The studio is honest: [`Studio::render`] returns only what hardware would (a
//! [`SensorFrame`] with device and host timestamps), and the true poses, clocks, capture instants
//! and joint positions go to a separate [`Truth`] that only an accuracy harness reads.

mod body;
pub mod realism;
mod render;
mod scene;
mod source;

use glam::{Quat, Vec3};
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng as _};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

pub use body::Costume;
pub use realism::Realism;
pub use source::StudioFrames;

use self::body::{Body, sample_clip};
use self::render::{CameraView, ColourSettings, DepthSettings, render_colour, render_depth};
use self::scene::Room;
use crate::capture::rig::{Rig, RigidTransform, SensorKind};
use crate::motion::Clip;
use crate::sensors::{Channel, FrameImage, SensorFrame, StreamInfo};
use crate::skeleton::{JOINT_COUNT, Joint, JointPositions, Skeleton};

/// How to simulate a take.
#[derive(Clone, Debug, PartialEq)]
pub struct StudioOptions {
    pub realism: Realism,
    pub seed: u64,
    pub costume: Costume,
    /// Where in the clip the take starts, in seconds.
    pub clip_start_s: f64,
    /// How long the clip part of the take runs (cut to what the clip has left).
    pub duration_s: f64,
    /// Before the clip, the dancer holds a T-pose facing the front sensor this long (the
    /// tracker's registration pose; 0 for none), then moves into the clip's first posture over
    /// [`REGISTRATION_BLEND_S`].
    pub registration_s: f64,
}

/// How long the dancer takes from the registration T-pose into the clip.
pub const REGISTRATION_BLEND_S: f64 = 0.6;

/// Take time at which the clip starts after a registration pose of `registration_s` seconds
/// (and the move into the clip); 0 without one.
pub fn lead_in_s(registration_s: f64) -> f64 {
    if registration_s > 0.0 {
        registration_s + REGISTRATION_BLEND_S
    } else {
        0.0
    }
}

impl Default for StudioOptions {
    fn default() -> Self {
        Self {
            realism: Realism::FULL,
            seed: 1,
            costume: Costume::None,
            clip_start_s: 0.0,
            duration_s: 5.0,
            registration_s: 0.0,
        }
    }
}

/// Why a studio could not be set up.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StudioError {
    #[error("the take must last a positive number of seconds, got {0}")]
    BadDuration(f64),
    #[error("the registration pose must last zero or more seconds, got {0}")]
    BadRegistration(f64),
    #[error("the take starts at {start_s} s but the clip lasts {clip_s} s")]
    StartPastEnd { start_s: f64, clip_s: f64 },
    #[error("the visitor's pose is frame {frame}, but the clip has {frames} frames")]
    PoseFrame { frame: usize, frames: usize },
}

/// How long a simulated kiosk visitor moves through the clip into the pose they then hold.
pub const VISITOR_APPROACH_S: f32 = 1.0;

/// One frame to render: which stream, its counter, and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameJob {
    pub stream: usize,
    pub sequence: u64,
    /// True capture instant in seconds from the take's start (ground truth: not in the frame).
    capture_time_s: f64,
    pub device_time_ns: i64,
    pub host_time_ns: i64,
}

/// The ground truth of a simulated take, for the accuracy harness only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    pub clip: String,
    /// The clip's frame rate and the clip frames the take covers, in world space as the studio
    /// placed them (`joint_positions_m[k]` is clip frame `first_frame + k`).
    pub clip_fps: f32,
    pub first_frame: usize,
    /// Clip time at the take's start.
    pub clip_start_s: f64,
    /// Take time at which the clip starts (after the registration pose and the move into the
    /// clip): take time t shows clip time `clip_start_s + t − lead_in_s`.
    #[serde(default)]
    pub lead_in_s: f64,
    pub joint_positions_m: Vec<JointPositions>,
    /// The true sensor poses and clocks (the take's rig holds the nominal ones).
    pub sensors: Vec<TruthSensor>,
    /// The true capture instants of every frame, per stream, in seconds from the take's start.
    pub streams: Vec<TruthStream>,
}

/// One sensor as it truly was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthSensor {
    pub name: String,
    pub world_from_sensor: RigidTransform,
    pub colour_from_depth: Option<RigidTransform>,
    /// device clock = (take time + offset) × (1 + drift).
    pub clock_offset_s: f64,
    pub clock_drift_ppm: f64,
}

/// One stream's true capture instants.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthStream {
    pub sensor: String,
    pub channel: String,
    pub capture_times_s: Vec<f64>,
}

/// One camera stream of the simulation.
struct Stream {
    sensor: usize,
    channel: Channel,
    camera: CameraView,
    depth_range_m: (f32, f32),
    /// The actual frame rate (a Kinect's colour halves in low light).
    rate_hz: f32,
    emitters_px: Vec<(f32, f32)>,
}

/// A prepared simulation of one take.
pub struct Studio {
    clip: Clip,
    body: Body,
    root_offset_m: Vec3,
    /// Root position and local rotations of the registration T-pose.
    registration_pose: (Vec3, [Quat; JOINT_COUNT]),
    room: Room,
    options: StudioOptions,
    streams: Vec<Stream>,
    infos: Vec<StreamInfo>,
    jobs: Vec<FrameJob>,
    truth: Truth,
}

impl Studio {
    /// Prepares the take: the true rig, the clocks, every frame's schedule and the truth.
    pub fn new(rig: &Rig, clip: &Clip, options: StudioOptions) -> Result<Self, StudioError> {
        if !(options.duration_s.is_finite() && options.duration_s > 0.0) {
            return Err(StudioError::BadDuration(options.duration_s));
        }
        let clip_s = f64::from(clip.duration_s());
        if !(options.clip_start_s >= 0.0 && options.clip_start_s < clip_s) {
            return Err(StudioError::StartPastEnd {
                start_s: options.clip_start_s,
                clip_s,
            });
        }
        if !(options.registration_s.is_finite() && options.registration_s >= 0.0) {
            return Err(StudioError::BadRegistration(options.registration_s));
        }
        let duration_s = options.duration_s.min(clip_s - options.clip_start_s);
        let lead_in_s = lead_in_s(options.registration_s);
        let take_s = lead_in_s + duration_s;
        let options = StudioOptions {
            duration_s,
            ..options
        };
        let realism = options.realism;
        let fps = f64::from(clip.fps);
        let first_frame = (options.clip_start_s * fps).floor() as usize;
        let last_frame = (((options.clip_start_s + duration_s) * fps).ceil() as usize)
            .min(clip.frame_count() - 1);
        // Centre the dancer's path on the stage, where the sensors aim.
        let roots = &clip.root_positions_m[first_frame..=last_frame];
        let mean = roots.iter().sum::<Vec3>() / roots.len() as f32;
        let root_offset_m = Vec3::new(-mean.x, 0.0, -mean.z);

        let mut calibration = StdRng::seed_from_u64(mix(options.seed, 0xca1b, 0));
        let sensors: Vec<TruthSensor> = rig
            .sensors
            .iter()
            .map(|sensor| {
                let (world_from_sensor, colour_from_depth) = if realism.miscalibration {
                    (
                        perturb(&sensor.world_from_sensor, &mut calibration, 1.0),
                        sensor
                            .colour_from_depth
                            .map(|t| perturb(&t, &mut calibration, 0.2)),
                    )
                } else {
                    (sensor.world_from_sensor, sensor.colour_from_depth)
                };
                let (clock_offset_s, clock_drift_ppm) = if realism.timing {
                    (
                        calibration.random_range(1.0..1000.0),
                        realism::CLOCK_DRIFT_PPM * calibration.random_range(-1.0..1.0),
                    )
                } else {
                    (0.0, 0.0)
                };
                TruthSensor {
                    name: sensor.name.clone(),
                    world_from_sensor,
                    colour_from_depth,
                    clock_offset_s,
                    clock_drift_ppm,
                }
            })
            .collect();

        let mut streams = Vec::new();
        let mut infos = Vec::new();
        for (index, sensor) in rig.sensors.iter().enumerate() {
            let truth = &sensors[index];
            for (channel, intrinsics) in sensor.channels() {
                let sensor_from_camera = match (channel, truth.colour_from_depth) {
                    (Channel::Colour, Some(colour_from_depth)) => colour_from_depth.inverse(),
                    _ => RigidTransform::IDENTITY,
                };
                let low_light_colour = realism.low_light
                    && channel == Channel::Colour
                    && sensor.kind == SensorKind::KinectV2;
                streams.push(Stream {
                    sensor: index,
                    channel,
                    camera: CameraView {
                        intrinsics,
                        world_from_camera: truth.world_from_sensor.then(&sensor_from_camera),
                    },
                    depth_range_m: sensor.kind.depth_range_m(),
                    rate_hz: if low_light_colour {
                        0.5 * sensor.rate_hz
                    } else {
                        sensor.rate_hz
                    },
                    emitters_px: Vec::new(),
                });
                infos.push(StreamInfo {
                    sensor: sensor.name.clone(),
                    channel,
                    width_px: intrinsics.width_px,
                    height_px: intrinsics.height_px,
                    rate_hz: sensor.rate_hz,
                });
            }
        }
        if realism.interference {
            let depth_cameras: Vec<(usize, CameraView)> = streams
                .iter()
                .filter(|s| s.channel == Channel::Depth)
                .map(|s| (s.sensor, s.camera))
                .collect();
            for stream in streams.iter_mut().filter(|s| s.channel == Channel::Depth) {
                stream.emitters_px = facing_emitters(stream.sensor, &stream.camera, &depth_cameras);
            }
        }

        let mut jobs = Vec::new();
        let mut truth_streams = Vec::new();
        for (index, stream) in streams.iter().enumerate() {
            let sensor = &rig.sensors[stream.sensor];
            let clock = &sensors[stream.sensor];
            let mut timing = StdRng::seed_from_u64(mix(options.seed, 0x7143, index as u64));
            let period_s = 1.0 / f64::from(stream.rate_hz);
            let triggered = sensor.kind.external_trigger();
            let (phase_s, jitter_s) = match (realism.timing, triggered) {
                (false, _) => (0.0, 0.0),
                (true, true) => (0.0, realism::TRIGGERED_JITTER_S),
                // A Kinect's depth and colour share its free-running clock and phase.
                (true, false) => (
                    StdRng::seed_from_u64(mix(options.seed, 0x9a5e, stream.sensor as u64))
                        .random_range(0.0..period_s.min(1.0 / 30.0)),
                    realism::FREE_RUNNING_JITTER_S,
                ),
            };
            let exposure_s = f64::from(realism::EXPOSURE_RATIO) * period_s;
            let mut capture_times_s = Vec::new();
            for sequence in 0.. {
                let nominal_s = phase_s + sequence as f64 * period_s;
                if nominal_s >= take_s {
                    break;
                }
                let jitter: f64 = timing.sample(StandardNormal);
                let capture_time_s = (nominal_s + jitter_s * jitter).max(0.0);
                let device_s =
                    (capture_time_s + clock.clock_offset_s) * (1.0 + 1e-6 * clock.clock_drift_ppm);
                let host_s = if realism.timing {
                    capture_time_s
                        + exposure_s
                        + realism::TRANSFER_LATENCY_S * (1.0 + timing.random::<f64>())
                } else {
                    capture_time_s
                };
                capture_times_s.push(capture_time_s);
                jobs.push(FrameJob {
                    stream: index,
                    sequence,
                    capture_time_s,
                    device_time_ns: (device_s * 1e9).round() as i64,
                    host_time_ns: (host_s * 1e9).round() as i64,
                });
            }
            truth_streams.push(TruthStream {
                sensor: sensor.name.clone(),
                channel: stream.channel.name().to_owned(),
                capture_times_s,
            });
        }
        jobs.sort_by_key(|job| (job.host_time_ns, job.stream));

        let joint_positions_m = (first_frame..=last_frame)
            .map(|frame| clip.joint_positions(frame).map(|p| p + root_offset_m))
            .collect();
        let truth = Truth {
            clip: clip.meta.name.clone(),
            clip_fps: clip.fps,
            first_frame,
            clip_start_s: options.clip_start_s,
            lead_in_s,
            joint_positions_m,
            sensors,
            streams: truth_streams,
        };
        let registration_pose = registration_pose(rig, &clip.skeleton);
        Ok(Self {
            clip: clip.clone(),
            body: Body::new(clip, options.costume),
            registration_pose,
            root_offset_m,
            room: Room::STUDIO,
            options,
            streams,
            infos,
            jobs,
            truth,
        })
    }

    /// A kiosk visitor: after the registration T-pose of `options`, the
    /// [`VISITOR_APPROACH_S`] of `clip` before `frame`, then `frame` held for `hold_s`, facing the
    /// front sensor ([`Clip::held_pose`]). The clip start and duration of `options` are the
    /// visitor's own.
    pub fn visitor(
        rig: &Rig,
        clip: &Clip,
        frame: usize,
        hold_s: f64,
        options: StudioOptions,
    ) -> Result<Self, StudioError> {
        let approach = (VISITOR_APPROACH_S * clip.fps) as usize;
        let hold = (hold_s * f64::from(clip.fps)).round() as usize;
        let visitor = clip
            .held_pose(frame, approach, hold)
            .ok_or(StudioError::PoseFrame {
                frame,
                frames: clip.frame_count(),
            })?;
        let options = StudioOptions {
            clip_start_s: 0.0,
            duration_s: f64::from(visitor.duration_s()),
            ..options
        };
        Self::new(rig, &visitor, options)
    }

    /// The streams, indexed by [`FrameJob::stream`] and [`SensorFrame::stream`].
    pub fn streams(&self) -> &[StreamInfo] {
        &self.infos
    }

    /// Every frame of the take in arrival (host time) order.
    pub fn jobs(&self) -> &[FrameJob] {
        &self.jobs
    }

    /// The options in force (the duration cut to the clip).
    pub fn options(&self) -> &StudioOptions {
        &self.options
    }

    /// The ground truth, for the take's truth file.
    /// Seconds of the whole take: the registration lead-in, then the clip part.
    pub fn take_duration_s(&self) -> f64 {
        self.truth.lead_in_s + self.options.duration_s
    }

    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// Renders one frame: what the sensor delivers, nothing more.
    pub fn render(&self, job: &FrameJob) -> SensorFrame {
        let stream = &self.streams[job.stream];
        let realism = self.options.realism;
        let mut rng =
            StdRng::seed_from_u64(mix(self.options.seed, job.stream as u64 + 1, job.sequence));
        let take_time_s = job.capture_time_s;
        let pose = |time_s: f64| {
            let (root_m, local) = self.dancer_at(time_s);
            self.body.pose(&self.clip, root_m, &local)
        };
        let intrinsics = stream.camera.intrinsics;
        let image = match stream.channel {
            Channel::Depth => {
                let settings = DepthSettings {
                    range_m: stream.depth_range_m,
                    realism,
                    emitters_px: &stream.emitters_px,
                };
                FrameImage::Depth(render_depth(
                    &stream.camera,
                    &pose(take_time_s),
                    &self.room,
                    &settings,
                    &mut rng,
                ))
            }
            Channel::Colour => {
                let low_light = realism.low_light;
                let times: Vec<f64> = if realism.motion_blur {
                    let exposure_s = f64::from(realism::EXPOSURE_RATIO / stream.rate_hz);
                    let last = (realism::BLUR_SAMPLES - 1) as f64;
                    (0..realism::BLUR_SAMPLES)
                        .map(|s| take_time_s + exposure_s * (s as f64 / last - 0.5))
                        .collect()
                } else {
                    vec![take_time_s]
                };
                let blur_parts: Vec<_> = times.into_iter().map(pose).collect();
                let settings = ColourSettings {
                    realism,
                    rate_hz: stream.rate_hz,
                    low_light,
                };
                FrameImage::Colour(render_colour(
                    &stream.camera,
                    &blur_parts,
                    &self.room,
                    &settings,
                    &mut rng,
                ))
            }
        };
        SensorFrame {
            stream: job.stream,
            sequence: job.sequence,
            device_time_ns: job.device_time_ns,
            host_time_ns: job.host_time_ns,
            width_px: intrinsics.width_px,
            height_px: intrinsics.height_px,
            image,
        }
    }
}

impl Studio {
    /// The dancer's root (world) and local rotations at take time `take_time_s`: the
    /// registration T-pose, the move into the clip, then the clip.
    fn dancer_at(&self, take_time_s: f64) -> (Vec3, [Quat; JOINT_COUNT]) {
        let lead_in_s = self.truth.lead_in_s;
        let clip_time_s = self.options.clip_start_s + (take_time_s - lead_in_s).max(0.0);
        let (root_m, local) = sample_clip(&self.clip, clip_time_s);
        let root_m = root_m + self.root_offset_m;
        if take_time_s >= lead_in_s {
            return (root_m, local);
        }
        let (t_root_m, t_local) = &self.registration_pose;
        let x =
            ((take_time_s - self.options.registration_s) / REGISTRATION_BLEND_S).clamp(0.0, 1.0);
        let blend = (x * x * (3.0 - 2.0 * x)) as f32;
        (
            t_root_m.lerp(root_m, blend),
            std::array::from_fn(|j| t_local[j].slerp(local[j], blend)),
        )
    }
}

/// The registration pose: the skeleton's rest T-pose standing at the stage centre, facing the
/// rig's front sensor, ankles a little above the floor.
fn registration_pose(rig: &Rig, skeleton: &Skeleton) -> (Vec3, [Quat; JOINT_COUNT]) {
    let lowest_m = skeleton
        .rest_positions_m()
        .iter()
        .map(|p| p.y)
        .fold(0.0, f32::min);
    let ankle_height_m = 0.08 * skeleton.standing_height_m() / 1.75;
    let front_m = rig
        .sensors
        .get(rig.front)
        .map_or(Vec3::Z, |s| s.world_from_sensor.translation_m);
    let yaw_rad = front_m.x.atan2(front_m.z);
    let mut local = [Quat::IDENTITY; JOINT_COUNT];
    local[Joint::ROOT.index()] = Quat::from_rotation_y(yaw_rad);
    (Vec3::new(0.0, ankle_height_m - lowest_m, 0.0), local)
}

/// Pixel positions in `camera`'s image of other depth sensors' emitters that face it.
fn facing_emitters(
    own_sensor: usize,
    camera: &CameraView,
    depth_cameras: &[(usize, CameraView)],
) -> Vec<(f32, f32)> {
    let camera_from_world = camera.world_from_camera.inverse();
    let own_position = camera.world_from_camera.translation_m;
    let cone_cos = realism::INTERFERENCE_CONE_DEG.to_radians().cos();
    let margin_px = realism::INTERFERENCE_RADIUS_RATIO * camera.intrinsics.width_px as f32;
    depth_cameras
        .iter()
        .filter(|(sensor, _)| *sensor != own_sensor)
        .filter_map(|(_, other)| {
            let position = other.world_from_camera.translation_m;
            let forward = other.world_from_camera.transform_vector(Vec3::Z);
            let towards_us = (own_position - position).try_normalize()?;
            if forward.dot(towards_us) < cone_cos {
                return None;
            }
            let (u, v) = camera
                .intrinsics
                .project(camera_from_world.transform_point(position))?;
            let inside = |x: f32, size: u32| x > -margin_px && x < size as f32 + margin_px;
            (inside(u, camera.intrinsics.width_px) && inside(v, camera.intrinsics.height_px))
                .then_some((u, v))
        })
        .collect()
}

/// A pose off by about [`realism::CALIBRATION_SIGMA_M`] and [`realism::CALIBRATION_SIGMA_DEG`]
/// (times `scale`) in each axis.
fn perturb(nominal: &RigidTransform, rng: &mut StdRng, scale: f32) -> RigidTransform {
    let mut normal = || -> f32 { rng.sample(StandardNormal) };
    let translation =
        Vec3::new(normal(), normal(), normal()) * realism::CALIBRATION_SIGMA_M * scale;
    let rotation_rad = Vec3::new(normal(), normal(), normal())
        * realism::CALIBRATION_SIGMA_DEG.to_radians()
        * scale;
    RigidTransform {
        translation_m: nominal.translation_m + translation,
        rotation: (Quat::from_scaled_axis(rotation_rad) * nominal.rotation).normalize(),
    }
}

/// A 64-bit seed from a seed and two counters (SplitMix64's finaliser over their combination).
fn mix(seed: u64, a: u64, b: u64) -> u64 {
    let mut z = seed
        ^ a.wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ b.wrapping_mul(0xbf58_476d_1ce4_e5b9).rotate_left(31);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
