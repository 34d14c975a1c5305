//! The Capture tab (the design card's "separate tab drives the capture rig"): the rig on the
//! stage with every sensor's frustum, editable and saved to a rig file ([`rig`]); recording
//! simulated takes of database clips with a progress bar, and the takes in the data folder
//! ([`takes`]); replay of a take's depth and colour images side by side, with the back-projected
//! point cloud on the stage ([`replay`]); the take tracked by Choreo's tracker (one fit over every
//! sensor, and on request one per depth sensor fused by eq. 8), the skeletons chosen drawn on the
//! stage at the playhead, the harness's report and error plot, and archiving the take as a clip
//! ([`analysis`]).

mod analysis;
mod replay;
mod rig;
mod takes;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use choreo_core::capture::rig::Rig;

use super::{Tab, TabContext};
use crate::gui::widgets::panels;
use crate::gui::widgets::transport::Playback;
use crate::gui::workers::capture::{ReplayFrames, ReplayWorker, TakeListing};
use crate::gui::workers::jobs::{Job, Progress};
use crate::stage_bridge::StageView;

/// Capture settings kept between runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CaptureSettings {
    /// The rig preset the tab starts from.
    pub rig_preset: String,
    /// Seconds of a recorded take's clip.
    pub take_s: f64,
    /// Seconds of the registration T-pose before the clip (the tracker needs it).
    pub registration_s: f64,
    /// Full sensor realism (else ideal sensors).
    pub full_realism: bool,
    /// Track a take per depth sensor too (each sensor's skeleton and their eq. 8 fusion); it
    /// about doubles the tracking time, so it is asked for.
    pub per_sensor_skeletons: bool,
    /// Give the tracker the motion database's pose prior (restarts from the nearest database
    /// postures where the fit leaves points unexplained); it about doubles the tracking time.
    pub pose_prior: bool,
    /// Draw the replayed take's point cloud on the stage (it can hide the skeletons).
    pub show_cloud: bool,
    /// Camera of the rig view.
    pub stage: StageView,
}

impl Default for CaptureSettings {
    fn default() -> Self {
        Self {
            rig_preset: String::from("hex6"),
            take_s: 2.0,
            registration_s: 1.0,
            full_realism: true,
            per_sensor_skeletons: false,
            pose_prior: false,
            show_cloud: true,
            stage: StageView::default(),
        }
    }
}

/// Colours of the stations (linear RGB), in the order of the rig's depth sensors.
const STATION_COLOURS: [[f32; 3]; 6] = [
    [1.0, 0.25, 0.2],
    [0.2, 0.6, 1.0],
    [0.3, 0.9, 0.35],
    [1.0, 0.8, 0.2],
    [0.8, 0.35, 1.0],
    [0.2, 0.95, 0.9],
];

/// Each rig sensor's colour (frusta, points, per-sensor skeletons): one per station, so a depth
/// sensor's skeleton matches its frustum and a colour camera takes the colour of the depth
/// sensor nearest it (the camera beside it, in every preset).
fn sensor_colours(rig: &Rig) -> Vec<[f32; 3]> {
    let depth: Vec<usize> = (0..rig.sensors.len())
        .filter(|&i| rig.sensors[i].depth.is_some())
        .collect();
    let at_m = |i: usize| rig.sensors[i].world_from_sensor.translation_m;
    (0..rig.sensors.len())
        .map(|i| {
            let from_m = |station: &usize| at_m(depth[*station]).distance(at_m(i));
            let station = (0..depth.len())
                .min_by(|a, b| from_m(a).total_cmp(&from_m(b)))
                .unwrap_or(i);
            STATION_COLOURS[station % STATION_COLOURS.len()]
        })
        .collect()
}

/// A recording in progress.
struct Recording {
    progress: Progress,
    job: Job<anyhow::Result<PathBuf>>,
}

/// The take being replayed.
struct Replaying {
    dir: PathBuf,
    worker: ReplayWorker,
    /// The newest frames that arrived, and the time last asked for.
    frames: Option<Arc<ReplayFrames>>,
    asked_s: Option<f64>,
    textures: replay::Textures,
    cloud: replay::CloudCache,
}

/// The Capture tab.
pub struct CaptureTab {
    pub settings: CaptureSettings,
    /// The rig being edited (and recorded with).
    pub rig: Rig,
    /// The database clip recorded.
    record_clip: Option<choreo_core::db::ClipId>,
    recording: Option<Recording>,
    /// The takes in the data folder (refreshed after a recording and on request).
    takes: Option<Vec<TakeListing>>,
    replaying: Option<Replaying>,
    pub playback: Playback,
    /// The last error of a recording or replay.
    error: Option<String>,
    /// Tracking of the replayed take.
    analysis: analysis::Analysis,
}

impl CaptureTab {
    /// The tab's name.
    pub const NAME: &str = "Capture";

    /// The tab with the settings saved in `storage`.
    pub fn new(storage: Option<&dyn eframe::Storage>) -> Self {
        let settings: CaptureSettings = super::load_settings(storage, Self::NAME);
        let rig = Rig::preset(&settings.rig_preset)
            .or_else(|| Rig::preset("hex6"))
            .unwrap_or_else(|| Rig {
                name: String::from("empty"),
                sensors: Vec::new(),
                front: 0,
            });
        Self {
            settings,
            rig,
            record_clip: None,
            recording: None,
            takes: None,
            replaying: None,
            playback: Playback::default(),
            error: None,
            analysis: analysis::Analysis::default(),
        }
    }

    /// Replaces the rig (a loaded rig file).
    pub fn set_rig(&mut self, rig: Rig) {
        self.rig = rig;
    }

    /// Whether a recording runs.
    pub fn is_recording(&self) -> bool {
        self.recording.is_some()
    }

    /// The take shown, if any.
    pub fn replayed_take(&self) -> Option<&Path> {
        self.replaying.as_ref().map(|r| r.dir.as_path())
    }

    /// The frames shown, if any arrived.
    pub fn replayed_frames(&self) -> Option<&ReplayFrames> {
        self.replaying.as_ref().and_then(|r| r.frames.as_deref())
    }

    /// The replayed take as tracked, once tracking has finished.
    pub fn tracking(&self) -> Option<&crate::gui::workers::capture::TakeAnalysis> {
        self.analysis.result.as_ref()
    }

    /// The takes folder of the data folder.
    fn takes_dir(data_dir: &Path) -> PathBuf {
        data_dir.join(crate::gui::workers::capture::TAKES_DIR)
    }
}

impl Tab for CaptureTab {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn ui(&mut self, ui: &mut egui::Ui, ctx: &mut TabContext<'_>) {
        let egui_ctx = ui.ctx().clone();
        self.poll(&egui_ctx);
        if self.analysis.poll() {
            ctx.services.refresh(&egui_ctx);
        }
        egui::Panel::left("capture controls")
            .frame(panels::side_panel_frame(ui.style()))
            .resizable(true)
            .default_size(380.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.rig_ui(ui, ctx);
                    ui.separator();
                    self.record_ui(ui, ctx);
                    ui.separator();
                    self.takes_ui(ui, ctx);
                    ui.separator();
                    self.analysis_ui(ui, ctx);
                });
            });
        egui::CentralPanel::default()
            .frame(panels::central_panel_frame(ui.style()))
            .show(ui, |ui| self.view_ui(ui, ctx));
    }

    fn busy(&self, _project: &crate::gui::model::ProjectSession) -> bool {
        self.recording.is_some()
            || self.analysis.is_busy()
            || self.replaying.as_ref().is_some_and(|r| {
                r.asked_s
                    .is_some_and(|t| r.frames.as_ref().is_none_or(|f| f.time_s != t))
            })
    }

    fn for_kiosk(&self) -> bool {
        // The rig and takes are the operators' (and write to disk); visitors compose.
        false
    }

    fn save(&self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, &super::settings_key(Self::NAME), &self.settings);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_station_has_its_own_colour_shared_by_its_cameras() {
        let rig = Rig::preset("hex6").expect("the hexagonal studio");
        let colours = sensor_colours(&rig);
        let tof: Vec<[f32; 3]> = (0..rig.sensors.len())
            .filter(|&i| rig.sensors[i].depth.is_some())
            .map(|i| colours[i])
            .collect();
        assert_eq!(tof.len(), 6);
        for (i, a) in tof.iter().enumerate() {
            assert!(
                tof[i + 1..].iter().all(|b| b != a),
                "station {i} shares a colour"
            );
        }
        // Each RGB camera (15 cm above its ToF sensor) takes that sensor's colour.
        for (i, sensor) in rig.sensors.iter().enumerate() {
            if sensor.depth.is_none() {
                assert_eq!(colours[i], colours[i - 1], "{}", sensor.name);
            }
        }
    }
}
