//! Tracking the replayed take: Choreo's tracker over it (with a progress bar), the tracked
//! skeleton on the stage at the playhead coloured by confidence beside the truth, the harness's
//! report and error plot for simulated takes, and archiving the take as a clip by category.

use choreo_core::capture::eval::{REPORTED, truth_at};
use choreo_core::capture::track::Tracked;
use choreo_core::motion::Category;
use choreo_core::skeleton::{Joint, JointPositions};
use choreo_stage::MarkerVertex;
use egui_plot::{Line, Plot, PlotPoints, VLine};

use super::CaptureTab;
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
}

/// The truth's bones are drawn white, the tracked ones from red (unsure) to green (sure).
const TRUTH_COLOUR: [f32; 3] = [0.9, 0.9, 0.9];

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

    /// The tracked and true skeletons at `time_s` of the take, as bone line segments.
    pub(super) fn skeleton_lines(&self, time_s: f64) -> Vec<MarkerVertex> {
        let Some(result) = &self.result else {
            return Vec::new();
        };
        let mut lines = Vec::new();
        let nearest = result
            .tracked
            .moments
            .iter()
            .min_by(|a, b| (a.0 - time_s).abs().total_cmp(&(b.0 - time_s).abs()));
        if let Some((_, Some(tracked))) = nearest {
            bones(
                &tracked.joints_m,
                |j| confidence_colour(tracked, j),
                &mut lines,
            );
        }
        if let Some(truth) = result.truth.as_ref().and_then(|t| truth_at(t, time_s)) {
            bones(&truth, |_| TRUTH_COLOUR, &mut lines);
        }
        lines
    }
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
    /// The tracking controls and report of the replayed take.
    pub(super) fn analysis_ui(&mut self, ui: &mut egui::Ui, ctx: &TabContext<'_>) {
        let Some(dir) = self.replayed_take().map(std::path::Path::to_path_buf) else {
            return;
        };
        ui.heading("Tracking");
        let analysis = &mut self.analysis;
        match &analysis.running {
            Some((progress, _)) => {
                ui.add(
                    egui::ProgressBar::new(progress.ratio())
                        .text("tracking")
                        .show_percentage(),
                );
            }
            None => {
                if ui
                    .button("Track take")
                    .on_hover_text("Choreo's tracker over every depth frame; scored against the truth of a simulated take")
                    .clicked()
                {
                    let progress = Progress::default();
                    let worker_progress = progress.clone();
                    let job = Job::spawn("track-take", ui.ctx(), move || {
                        analyse_take(&dir, &worker_progress)
                    });
                    analysis.running = Some((progress, job));
                    analysis.result = None;
                }
            }
        }
        if let Some(result) = &analysis.result {
            let tracked = &result.tracked;
            ui.label(format!(
                "Tracked {} of {} moments, {:.0} moments/s",
                tracked.tracked(),
                tracked.moments.len(),
                tracked.moments.len() as f64 / tracked.tracker_s.max(1e-9)
            ));
            if let Some(run) = &result.scores {
                report_ui(ui, run, f64::from(self.playback.time_s));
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

/// The harness's figures for the take and its error curves, with the playhead.
fn report_ui(ui: &mut egui::Ui, run: &choreo_core::capture::eval::VariantRun, time_s: f64) {
    let scores = &run.scores;
    egui::Grid::new("tracking report")
        .striped(true)
        .show(ui, |ui| {
            ui.strong("within");
            for label in ["5 cm", "10 cm", "15 cm"] {
                ui.strong(label);
            }
            ui.end_row();
            for (label, joints) in REPORTED {
                let g = scores.group(joints);
                ui.label(label);
                for i in 0..3 {
                    ui.label(format!("{:.0} %", g.within_pct(i)));
                }
                ui.end_row();
            }
        });
    ui.label(format!(
        "Mean per-joint error {:.1} cm over {} scored moments",
        scores.mpjpe_m() * 100.0,
        run.errors.len()
    ));
    Plot::new("tracking error")
        .height(140.0)
        .allow_scroll(false)
        .y_axis_label("error cm")
        .legend(egui_plot::Legend::default())
        .show(ui, |plot| {
            for (label, joints) in REPORTED {
                let points: PlotPoints<'_> = run
                    .errors
                    .iter()
                    .map(|(t, e)| {
                        let worst = joints.iter().map(|j| e[j.index()]).fold(0.0f32, f32::max);
                        [*t, f64::from(worst.min(0.5)) * 100.0]
                    })
                    .collect();
                plot.line(Line::new(label, points));
            }
            plot.vline(VLine::new("playhead", time_s));
        });
}
