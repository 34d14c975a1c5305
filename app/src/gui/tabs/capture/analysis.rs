//! Tracking the replayed take: Choreo's tracker over it (with a progress bar) — one fit over every
//! sensor and, when asked, one tracker per depth sensor fused by eq. 8 — and the skeletons the
//! user picks on the stage at the playhead: the one fit coloured by confidence, each sensor's in
//! its station's colour, the fused one, the truth. For simulated takes the harness's report and an
//! error plot under the transport; archiving the take as a clip by category.

use choreo_core::capture::archive::SensorFits;
use choreo_core::capture::eval::{REPORTED, VariantRun, truth_at};
use choreo_core::capture::rig::Rig;
use choreo_core::capture::track::Tracked;
use choreo_core::motion::Category;
use choreo_core::skeleton::{JOINT_COUNT, Joint, JointPositions};
use choreo_stage::MarkerVertex;
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};

use super::{CaptureTab, sensor_colours};
use crate::gui::tabs::TabContext;
use crate::gui::workers::capture::{TakeAnalysis, analyse_take, archive_take};
use crate::gui::workers::dbio::DbAccess;
use crate::gui::workers::jobs::{Job, Progress};

/// Tracking or archiving in progress, or done.
#[derive(Default)]
pub(super) struct Analysis {
    running: Option<(Progress, Job<anyhow::Result<TakeAnalysis>>)>,
    pub(super) result: Option<TakeAnalysis>,
    archiving: Option<Job<anyhow::Result<String>>>,
    category: Option<Category>,
    message: Option<String>,
    shown: Shown,
}

/// Which skeletons the stage draws.
#[derive(Clone, Debug, PartialEq)]
struct Shown {
    one_fit: bool,
    fused: bool,
    truth: bool,
    /// Per tracked sensor, in the order of `PerSensorTake::sensors`.
    sensors: Vec<bool>,
}

impl Default for Shown {
    fn default() -> Self {
        Self {
            one_fit: true,
            fused: true,
            truth: true,
            sensors: Vec::new(),
        }
    }
}

/// The truth's bones are drawn white, the fused ones magenta, the one fit's from red (unsure) to
/// green (sure).
const TRUTH_COLOUR: [f32; 3] = [0.9, 0.9, 0.9];
const FUSED_COLOUR: [f32; 3] = [1.0, 0.3, 0.85];

/// Height of the tracking report (error plot and figures) under the transport, points.
pub(super) const REPORT_H: f32 = 130.0;

/// Width of the figures beside the error plot, points.
const FIGURES_W: f32 = 330.0;

impl Analysis {
    /// Whether tracking or archiving runs.
    pub(super) fn is_busy(&self) -> bool {
        self.running.is_some() || self.archiving.is_some()
    }

    /// Takes finished work; true when a clip was archived (the library lists it then).
    pub(super) fn poll(&mut self) -> bool {
        let mut archived = false;
        if let Some((_, job)) = &mut self.running
            && let Some(result) = job.poll()
        {
            self.running = None;
            match result {
                Ok(analysis) => {
                    self.message = None;
                    let sensors = analysis
                        .tracked
                        .per_sensor
                        .as_ref()
                        .map_or(0, |p| p.sensors.len());
                    self.shown.sensors = vec![true; sensors];
                    self.result = Some(analysis);
                }
                Err(err) => self.message = Some(format!("{err:#}")),
            }
        }
        if let Some(job) = &mut self.archiving
            && let Some(result) = job.poll()
        {
            self.archiving = None;
            archived = result.is_ok();
            self.message = Some(result.unwrap_or_else(|err| format!("{err:#}")));
        }
        archived
    }

    /// Whether the tracking report has anything to show.
    pub(super) fn has_scores(&self) -> bool {
        self.result.as_ref().is_some_and(|r| r.scores.is_some())
    }

    /// The skeletons shown at `time_s` of the take, as bone line segments; `rig` is the take's.
    pub(super) fn skeleton_lines(&self, time_s: f64, rig: &Rig) -> Vec<MarkerVertex> {
        let Some(result) = &self.result else {
            return Vec::new();
        };
        let mut lines = Vec::new();
        let moments = &result.tracked.moments;
        let nearest = (0..moments.len()).min_by(|&a, &b| {
            (moments[a].time_s - time_s)
                .abs()
                .total_cmp(&(moments[b].time_s - time_s).abs())
        });
        if let Some(i) = nearest {
            if self.shown.one_fit
                && let Some(tracked) = &moments[i].tracked
            {
                bones(
                    &tracked.joints_m,
                    |j| confidence_colour(tracked, j),
                    &mut lines,
                );
            }
            if let Some(per_sensor) = &result.tracked.per_sensor
                && let Some(skeletons) = per_sensor.moments.get(i)
            {
                let colours = sensor_colours(rig);
                let seen = per_sensor.sensors.iter().zip(&skeletons.observations);
                for ((&sensor, observation), &shown) in seen.zip(&self.shown.sensors) {
                    if let (true, Some(observation), Some(&colour)) =
                        (shown, observation, colours.get(sensor))
                    {
                        bones(&observation.joints_m, |_| colour, &mut lines);
                    }
                }
                if self.shown.fused
                    && let Some(fused) = &skeletons.fused
                {
                    bones(fused, |_| FUSED_COLOUR, &mut lines);
                }
            }
        }
        if self.shown.truth
            && let Some(truth) = result.truth.as_ref().and_then(|t| truth_at(t, time_s))
        {
            bones(&truth, |_| TRUTH_COLOUR, &mut lines);
        }
        lines
    }

    /// The toggles of the skeletons drawn, each in its colour (the stage's legend); `rig` is
    /// the take's.
    pub(super) fn skeleton_toggles_ui(&mut self, ui: &mut egui::Ui, rig: &Rig) {
        let Some(result) = &self.result else {
            return;
        };
        let shown = &mut self.shown;
        ui.separator();
        ui.checkbox(&mut shown.one_fit, "one fit")
            .on_hover_text("Choreo's tracker, one fit over every sensor: red unsure, green sure");
        if result.truth.is_some() {
            ui.checkbox(&mut shown.truth, coloured("truth", TRUTH_COLOUR));
        }
        let Some(per_sensor) = &result.tracked.per_sensor else {
            return;
        };
        ui.checkbox(&mut shown.fused, coloured("fused (eq. 8)", FUSED_COLOUR))
            .on_hover_text(
                "The per-sensor skeletons fused by eq. 8: jumps rejected, weighted by confidence",
            );
        ui.separator();
        let colours = sensor_colours(rig);
        for (&sensor, shown) in per_sensor.sensors.iter().zip(&mut shown.sensors) {
            let (Some(about), Some(&colour)) = (rig.sensors.get(sensor), colours.get(sensor))
            else {
                continue;
            };
            ui.checkbox(shown, coloured(&about.name, colour))
                .on_hover_text(format!("The skeleton tracked from {} alone", about.name));
        }
    }

    /// The harness's report of a simulated take: the error curves with the playhead at
    /// `time_s`, the figures beside them.
    pub(super) fn report_ui(&self, ui: &mut egui::Ui, time_s: f64) {
        let Some(result) = &self.result else {
            return;
        };
        let Some(run) = &result.scores else {
            return;
        };
        let fused = result.fused_scores.as_ref();
        ui.horizontal(|ui| {
            let plot_w = (ui.available_width() - FIGURES_W).max(200.0);
            Plot::new("tracking error")
                .width(plot_w)
                .height(REPORT_H)
                .allow_scroll(false)
                .y_axis_label("error cm")
                .include_y(0.0)
                .legend(
                    egui_plot::Legend::default()
                        .position(egui_plot::Corner::LeftTop)
                        .text_style(egui::TextStyle::Small)
                        .follow_insertion_order(true),
                )
                .show(ui, |plot| {
                    for (label, joints) in REPORTED {
                        let worst = |e: &[f32; JOINT_COUNT]| {
                            joints.iter().map(|j| e[j.index()]).fold(0.0f32, f32::max)
                        };
                        plot.line(Line::new(label, error_curve_cm(run, worst)));
                    }
                    if let Some(fused) = fused {
                        let mean =
                            |e: &[f32; JOINT_COUNT]| e.iter().sum::<f32>() / JOINT_COUNT as f32;
                        plot.line(
                            Line::new("fused (eq. 8), mean", error_curve_cm(fused, mean))
                                .style(LineStyle::dashed_dense()),
                        );
                    }
                    // Unnamed: the playhead needs no legend entry.
                    plot.vline(VLine::new("", time_s));
                });
            ui.vertical(|ui| figures_ui(ui, run, fused));
        });
    }
}

/// Per scored moment: `per_moment` of its joint errors, centimetres (capped at 50 cm).
fn error_curve_cm(
    run: &VariantRun,
    per_moment: impl Fn(&[f32; JOINT_COUNT]) -> f32,
) -> PlotPoints<'static> {
    run.errors
        .iter()
        .map(|(t, e)| [*t, f64::from(per_moment(e).min(0.5)) * 100.0])
        .collect()
}

fn coloured(text: &str, colour: [f32; 3]) -> egui::RichText {
    let [r, g, b] = colour;
    egui::RichText::new(text).color(egui::Rgba::from_rgb(r, g, b))
}

fn confidence_colour(tracked: &Tracked, joint: Joint) -> [f32; 3] {
    let c = tracked.confidence[joint.index()].clamp(0.0, 1.0);
    [1.0 - c, 0.3 + 0.7 * c, 0.2]
}

fn bones(
    joints_m: &JointPositions,
    colour: impl Fn(Joint) -> [f32; 3],
    lines: &mut Vec<MarkerVertex>,
) {
    for joint in Joint::ALL {
        if let Some(parent) = joint.parent() {
            let color = colour(joint);
            lines.push(MarkerVertex {
                position_m: joints_m[parent.index()],
                color,
            });
            lines.push(MarkerVertex {
                position_m: joints_m[joint.index()],
                color,
            });
        }
    }
}

impl CaptureTab {
    /// The tracking controls of the replayed take, its tracking rates and archiving (the report
    /// sits under the transport).
    pub(super) fn analysis_ui(&mut self, ui: &mut egui::Ui, ctx: &TabContext<'_>) {
        let Some(dir) = self.replayed_take().map(std::path::Path::to_path_buf) else {
            return;
        };
        ui.heading("Tracking");
        let analysis = &mut self.analysis;
        let per_sensor = &mut self.settings.per_sensor_skeletons;
        let pose_prior = &mut self.settings.pose_prior;
        match &analysis.running {
            Some((progress, _)) => {
                ui.add(
                    egui::ProgressBar::new(progress.ratio())
                        .text("tracking")
                        .show_percentage(),
                );
            }
            None => {
                ui.checkbox(per_sensor, "Per-sensor skeletons").on_hover_text(
                    "Also track with one tracker per depth sensor and fuse their skeletons by eq. 8 \
                     (the paper's structure): about twice the tracking time",
                );
                ui.checkbox(pose_prior, "Database pose prior")
                    .on_hover_text(
                        "Where the fit leaves the dancer's points unexplained, restart it from the \
                     motion database's nearest postures (a simulated take's own clip left out): \
                     about twice the tracking time",
                    );
                if ui
                    .button("Track take")
                    .on_hover_text("Choreo's tracker over every depth frame; scored against the truth of a simulated take")
                    .clicked()
                {
                    let progress = Progress::default();
                    let worker_progress = progress.clone();
                    let fits = if *per_sensor {
                        SensorFits::AlsoPerSensor
                    } else {
                        SensorFits::OneFit
                    };
                    let prior_db = pose_prior.then(|| ctx.services.catalog().db_path.clone());
                    let job = Job::spawn("track-take", ui.ctx(), move || {
                        analyse_take(&dir, fits, prior_db.as_deref(), &worker_progress)
                    });
                    analysis.running = Some((progress, job));
                    analysis.result = None;
                }
            }
        }
        if let Some(result) = &analysis.result {
            let tracked = &result.tracked;
            let rate = |tracker_s: f64| tracked.moments.len() as f64 / tracker_s.max(1e-9);
            // The rates depend on the machine, so they are on hover (snapshots stay stable).
            ui.label(format!(
                "Tracked {} of {} moments",
                tracked.tracked(),
                tracked.moments.len(),
            ))
            .on_hover_text(format!("{:.0} moments/s", rate(tracked.tracker_s)));
            if let Some(per_sensor) = &tracked.per_sensor {
                ui.label(format!("Per sensor: {} trackers", per_sensor.sensors.len()))
                    .on_hover_text(format!("{:.0} moments/s", rate(per_sensor.tracker_s)));
            }
            ui.horizontal(|ui| {
                let category = analysis
                    .category
                    .get_or_insert_with(|| Category::parse("other"));
                egui::ComboBox::from_label("category")
                    .selected_text(category.label().to_owned())
                    .show_ui(ui, |ui| {
                        for c in Category::BUILT_IN {
                            let label = c.label().to_owned();
                            ui.selectable_value(category, c, label);
                        }
                    });
                let writable = ctx.services.access() != DbAccess::ReadOnly;
                if analysis.archiving.is_some() {
                    ui.spinner();
                } else if ui
                    .add_enabled(writable, egui::Button::new("Archive as clip"))
                    .clicked()
                {
                    let tracked = result.tracked.clone();
                    let db_path = ctx.services.catalog().db_path.clone();
                    let category = category.clone();
                    let dir = self
                        .replaying
                        .as_ref()
                        .map(|r| r.dir.clone())
                        .unwrap_or_default();
                    analysis.archiving = Some(Job::spawn("archive-take", ui.ctx(), move || {
                        archive_take(&dir, &tracked, &db_path, &category)
                    }));
                }
            });
        }
        if let Some(message) = &analysis.message {
            ui.label(message);
        }
    }
}

/// The harness's figures for the one fit, and the fused skeleton's beside them.
fn figures_ui(ui: &mut egui::Ui, run: &VariantRun, fused: Option<&VariantRun>) {
    let scores = &run.scores;
    egui::Grid::new("tracking report")
        .striped(true)
        .show(ui, |ui| {
            ui.strong("within");
            for label in ["5 cm", "10 cm", "15 cm"] {
                ui.strong(label);
            }
            if fused.is_some() {
                ui.strong("fused, 10 cm");
            }
            ui.end_row();
            for (label, joints) in REPORTED {
                let g = scores.group(joints);
                ui.label(label);
                for i in 0..3 {
                    ui.label(format!("{:.0} %", g.within_pct(i)));
                }
                if let Some(fused) = fused {
                    ui.label(format!("{:.0} %", fused.scores.group(joints).within_pct(1)));
                }
                ui.end_row();
            }
        });
    ui.label(format!(
        "Mean per-joint error {:.1} cm over {} scored moments",
        scores.mpjpe_m() * 100.0,
        run.errors.len()
    ));
    if let Some(fused) = fused {
        ui.label(format!(
            "Fused (eq. 8): mean per-joint error {:.1} cm",
            fused.scores.mpjpe_m() * 100.0
        ));
    }
}
