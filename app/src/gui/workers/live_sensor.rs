//! The kiosk's depth sensor on a thread: frames → the kiosk's tracker ([`LiveTracker`]) → a held
//! posture refined by database proposals ([`PostureFinder`]). The Compose tab's posture panel
//! reads the latest [`LiveView`] once per frame and searches each new held posture.
//!
//! A replayed take is paced to its timestamps, so a recorded visitor stands in for a live one;
//! at its end the last view stays until [`LiveSensor::replay_again`]. A device that is unplugged
//! is reported and waited for; the thread ends only when the worker is dropped.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use choreo_core::capture::live::{LiveSettings, LiveState, LiveTracker};
use choreo_core::capture::rig::Rig;
use choreo_core::skeleton::{JOINT_COUNT, JointPositions};

use crate::live_posture::{
    OpenedSensor, PostureFinder, SensorSpec, depth_stream, kiosk_depth_frame,
};

/// Whether the sensor delivers.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum SensorStatus {
    #[default]
    Opening,
    Streaming,
    /// Frames stopped (unplugged); the worker waits for the sensor.
    Lost(String),
    /// A replay reached its end.
    Ended,
    /// The sensor could not be opened, or a replay failed.
    Failed(String),
}

/// The latest depth image.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthPicture {
    pub width_px: u32,
    pub height_px: u32,
    pub depth_mm: Arc<Vec<u16>>,
    /// Increases with every new image.
    pub revision: u64,
}

/// What the sensor's thread has to show.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LiveView {
    pub sensor_name: String,
    pub status: SensorStatus,
    pub state: Option<LiveState>,
    pub depth: Option<DepthPicture>,
    /// The tracked joints in depth-image pixels, with their confidence (0 to 1).
    pub joints_px: Option<[Option<[f32; 2]>; JOINT_COUNT]>,
    pub confidence: [f32; JOINT_COUNT],
    pub hold_progress: f32,
    /// The last held posture (refined), numbered so each is searched once.
    pub held: Option<(u64, JointPositions)>,
    /// Frames tracked per second of wall clock, over the last second or so.
    pub fps: f32,
}

/// The worker; dropping it stops the thread.
pub struct LiveSensor {
    view: Arc<Mutex<LiveView>>,
    stop: Arc<AtomicBool>,
    again: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LiveSensor {
    /// Opens `spec` on a thread; postures are refined against the database at `db_path`.
    pub fn spawn(ctx: &egui::Context, spec: SensorSpec, db_path: PathBuf) -> Self {
        let view = Arc::new(Mutex::new(LiveView {
            sensor_name: spec.to_string(),
            ..LiveView::default()
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let again = Arc::new(AtomicBool::new(false));
        let thread = {
            let (view, stop, again, ctx) = (view.clone(), stop.clone(), again.clone(), ctx.clone());
            std::thread::Builder::new()
                .name("live-sensor".to_owned())
                .spawn(move || run(&spec, &db_path, &view, &Flags { stop, again }, &ctx))
                .ok()
        };
        Self {
            view,
            stop,
            again,
            thread,
        }
    }

    /// Starts an ended replay from its beginning.
    pub fn replay_again(&self) {
        self.again.store(true, Ordering::Relaxed);
    }

    /// A copy of what the thread shows now (the depth image is shared, not copied).
    pub fn view(&self) -> LiveView {
        self.view
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }
}

impl Drop for LiveSensor {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// What the UI asks of the thread.
struct Flags {
    stop: Arc<AtomicBool>,
    again: Arc<AtomicBool>,
}

fn run(
    spec: &SensorSpec,
    db_path: &std::path::Path,
    view: &Mutex<LiveView>,
    flags: &Flags,
    ctx: &egui::Context,
) {
    let stop = flags.stop.as_ref();
    let publisher = Publisher { view, ctx };
    let mut finder = match PostureFinder::open(db_path) {
        Ok(finder) => Some(finder),
        Err(error) => {
            // Tracking still works; only the database proposals are missing.
            eprintln!("warning: the kiosk's posture proposals are off: {error:#}");
            None
        }
    };
    let mut held_count = 0;
    while !stop.load(Ordering::Relaxed) {
        let opened = match spec.open() {
            Ok(opened) => opened,
            Err(error) => {
                publisher.publish(|v| v.status = SensorStatus::Failed(format!("{error:#}")));
                return;
            }
        };
        let name = opened.source.name().to_owned();
        publisher.publish(|v| {
            v.sensor_name = name;
            v.status = SensorStatus::Streaming;
        });
        if let Err(error) = replay(opened, &mut finder, &mut held_count, &publisher, stop) {
            publisher.publish(|v| v.status = SensorStatus::Failed(error));
            return;
        }
        publisher.publish(|v| v.status = SensorStatus::Ended);
        while !stop.load(Ordering::Relaxed) && !flags.again.swap(false, Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// Hands changes to the UI thread's view and wakes it.
struct Publisher<'a> {
    view: &'a Mutex<LiveView>,
    ctx: &'a egui::Context,
}

impl Publisher<'_> {
    fn publish(&self, change: impl FnOnce(&mut LiveView)) {
        change(&mut self.view.lock().unwrap_or_else(PoisonError::into_inner));
        self.ctx.request_repaint();
    }
}

/// Tracks the sensor's frames until it ends (a replay) or the worker stops.
fn replay(
    mut opened: OpenedSensor,
    finder: &mut Option<PostureFinder>,
    held_count: &mut u64,
    publisher: &Publisher<'_>,
    stop: &AtomicBool,
) -> Result<(), String> {
    let rig = opened.rig.clone();
    let front = rig.sensors[rig.front].name.clone();
    let stream = depth_stream(opened.source.streams(), &front)
        .ok_or_else(|| format!("the sensor {front:?} delivers no depth"))?;
    let mut live = LiveTracker::new(rig.clone(), LiveSettings::default());
    let started = Instant::now();
    let mut first_frame_ns = None;
    let mut revision = 0;
    let mut rate = (Instant::now(), 0u32);
    while !stop.load(Ordering::Relaxed) {
        let frame = match opened.source.next_frame() {
            Ok(Some(frame)) => frame,
            Ok(None) => return Ok(()),
            Err(error) if opened.live => {
                // The source's error names it; its cause says what happened.
                let message = format!("{:#}", anyhow::Error::from(error));
                // Nobody is known to be there while the sensor is away.
                publisher.publish(|v| {
                    v.status = SensorStatus::Lost(message);
                    v.state = None;
                    v.joints_px = None;
                });
                std::thread::sleep(Duration::from_millis(200));
                continue;
            }
            Err(error) => return Err(format!("{:#}", anyhow::Error::from(error))),
        };
        let (width_px, height_px) = (frame.width_px, frame.height_px);
        let Some(depth) = kiosk_depth_frame(frame, stream, rig.front) else {
            continue;
        };
        if !opened.live {
            // A replay plays at the pace it was recorded.
            let first = *first_frame_ns.get_or_insert(depth.host_time_ns);
            let due = Duration::from_nanos((depth.host_time_ns - first).max(0) as u64);
            if let Some(wait) = due.checked_sub(started.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let time_s = depth.host_time_ns as f64 * 1e-9;
        let depth_mm = Arc::new(depth.depth_mm.clone());
        let update = live.push(depth, time_s);
        let held = update
            .held
            .map(|held| match finder.as_mut() {
                Some(finder) => finder.refine(&mut live, &held).unwrap_or(held),
                None => held,
            })
            .map(|joints| {
                *held_count += 1;
                (*held_count, joints)
            });
        revision += 1;
        rate.1 += 1;
        let fps = rate.1 as f32 / rate.0.elapsed().as_secs_f32().max(1e-3);
        if rate.0.elapsed() > Duration::from_secs(2) {
            rate = (Instant::now(), 0);
        }
        let joints_px = update.tracked.as_ref().map(|t| project(&rig, &t.joints_m));
        let confidence = update
            .tracked
            .as_ref()
            .map_or([0.0; JOINT_COUNT], |t| t.confidence);
        publisher.publish(|v| {
            v.status = SensorStatus::Streaming;
            v.state = Some(update.state);
            v.depth = Some(DepthPicture {
                width_px,
                height_px,
                depth_mm,
                revision,
            });
            v.joints_px = joints_px;
            v.confidence = confidence;
            v.hold_progress = update.hold_progress;
            if held.is_some() {
                v.held = held;
            }
            v.fps = fps;
        });
    }
    Ok(())
}

/// The joints in the front sensor's depth image, in pixels.
fn project(rig: &Rig, joints_m: &JointPositions) -> [Option<[f32; 2]>; JOINT_COUNT] {
    let sensor = &rig.sensors[rig.front];
    let camera_from_world = sensor.world_from_sensor.inverse();
    std::array::from_fn(|j| {
        let intrinsics = sensor.depth?;
        let (x, y) = intrinsics.project(camera_from_world.transform_point(joints_m[j]))?;
        Some([x, y])
    })
}
