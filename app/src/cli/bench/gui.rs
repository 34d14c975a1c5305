//! `choreo bench gui`: the whole app's frame with the Compose tab playing the example project,
//! against an empty egui window of the same size, both rendered offscreen through the same egui
//! and wgpu path in the same run (on a software rasteriser, as under Xvfb, most of a frame is
//! pixel fill and read-back that any window pays).
//!
//! Beside the whole app it times the Compose tab's parts drawn alone on the example's data — the
//! path canvas, the timing editor, the plot, the search results' stick figures and the 3D stage
//! view — so the report
//! says which part costs what, and it counts how often the paused app asks to be redrawn while
//! nothing changes (which should be never). Scenes take turns every few frames so load changes
//! on a shared machine hit all of them alike; medians are reported.

use std::collections::HashMap;
use std::io::Write;
use std::sync::Arc;

use anyhow::Context as _;
use choreo_core::db::ClipId;
use choreo_core::synth::{Baker, Project, project};
use choreo_stage::{CharacterId, DancerPose, Markers};
use choreo_stage_harness::{FrameTiming, OffscreenEgui};
use eframe::App as _;

use super::stage::{SceneMedians, measure_in_turns};
use super::{load_average, median};
use crate::gui::model::AppAction;
use crate::gui::tabs::compose::ComposeTab;
use crate::gui::widgets::dance_plot::dance_plot_ui;
use crate::gui::widgets::path_canvas::{PathView, path_canvas_ui};
use crate::gui::widgets::stage;
use crate::gui::widgets::stick_figure::{FigureView, stick_figure_ui};
use crate::gui::widgets::timeline::{TimelineBlock, TimelineView, timeline_ui};
use crate::gui::workers::bake::{Baked, baked_of, sample_curve};
use crate::gui::{ChoreoApp, LaunchOptions, Mode};
use crate::stage_bridge::{StageView, register_stage, stage_sized_ui};
use crate::user_data;

/// Options of `choreo bench gui`.
#[derive(Debug, clap::Args)]
pub struct GuiArgs {
    /// Frames measured per scene and round (after 10 warm-up frames), taken in turns of 4.
    #[arg(long, default_value_t = 40)]
    pub frames: usize,
    /// Rounds, each measuring every scene in turns.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Window width in pixels.
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    /// Window height in pixels.
    #[arg(long, default_value_t = 800)]
    pub height: u32,
}

/// The scenes, in report order.
const SCENES: [&str; 8] = [
    "empty egui window",
    "app: Compose, example playing",
    "app: Compose, example paused",
    "path canvas alone",
    "timing editor alone",
    "plot alone",
    "10 result stick figures alone",
    "stage view alone",
];

/// Runs the benchmark and prints its report.
pub fn run(args: &GuiArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let load_before = load_average();
    let size_px = [args.width, args.height];
    let depth = Some(wgpu::TextureFormat::Depth32Float);
    let data = tempfile::tempdir().context("a data folder for the app")?;
    let mut windows = Vec::new();
    for _ in SCENES {
        windows.push(OffscreenEgui::new(size_px, depth)?);
    }
    let mut playing = open_example_app(&mut windows[1], data.path(), true)?;
    let paused_data = tempfile::tempdir().context("a data folder for the app")?;
    let mut paused = open_example_app(&mut windows[2], paused_data.path(), false)?;
    let parts = ExampleParts::load(data.path())?;
    register_stage(windows[7].render_state(), windows[7].egui_pass())?;
    let mut stage_view = StageView {
        preset: stage::parse_preset(&parts.project.stage),
        ..StageView::default()
    };

    writeln!(
        out,
        "choreo bench gui: the app at {}×{} with the Compose tab on the example project ({} clips, \
         {:.1} s), offscreen",
        args.width,
        args.height,
        parts.project.clips.len(),
        parts.baked.duration_s()
    )?;
    writeln!(out, "adapter: {}", windows[0].adapter_description())?;
    writeln!(
        out,
        "machine: {} cores, load average before {}",
        std::thread::available_parallelism().map_or(0, std::num::NonZero::get),
        load_before.as_deref().unwrap_or("unknown")
    )?;

    // Repaints while nothing changes: the paused app, settled, over 60 frames.
    let mut eager = 0;
    for _ in 0..60 {
        let timing = frame_of(&mut windows[2], &mut paused)?;
        if timing.repaint_after_s < 0.5 {
            eager += 1;
        }
    }
    writeln!(
        out,
        "paused and settled: the app asked to be redrawn within 0.5 s on {eager} of 60 frames \
         (target 0)"
    )?;
    writeln!(out)?;

    let mut playing_frame = eframe::Frame::_new_kittest();
    let mut paused_frame = eframe::Frame::_new_kittest();
    // Each part alone plays the dance by its window's own clock.
    let time_of = |ui: &egui::Ui| (ui.input(|i| i.time) as f32) % parts.baked.duration_s();
    let mut rounds: Vec<[SceneMedians; 8]> = Vec::new();
    for _ in 0..args.rounds.max(1) {
        let [w0, w1, w2, w3, w4, w5, w6, w7] = &mut windows[..] else {
            anyhow::bail!("one window per scene");
        };
        let medians = measure_in_turns(
            &mut [
                (w0, &mut |ui: &mut egui::Ui| {
                    egui::CentralPanel::default().show(ui, |ui| {
                        ui.label("empty egui window");
                    });
                }),
                (w1, &mut |ui: &mut egui::Ui| {
                    playing.ui(ui, &mut playing_frame)
                }),
                (w2, &mut |ui: &mut egui::Ui| {
                    paused.ui(ui, &mut paused_frame)
                }),
                (w3, &mut |ui: &mut egui::Ui| {
                    parts.path_canvas_ui(ui, time_of(ui))
                }),
                (w4, &mut |ui: &mut egui::Ui| {
                    parts.timeline_ui(ui, time_of(ui))
                }),
                (w5, &mut |ui: &mut egui::Ui| parts.plot_ui(ui, time_of(ui))),
                (w6, &mut |ui: &mut egui::Ui| {
                    parts.results_ui(ui, time_of(ui))
                }),
                (w7, &mut |ui: &mut egui::Ui| {
                    parts.stage_ui(ui, &mut stage_view, time_of(ui))
                }),
            ],
            args.frames,
        )?;
        rounds.push(medians);
    }
    writeln!(
        out,
        "{:<32} {:>9} {:>7} {:>7} {:>8}",
        "scene", "frame ms", "fps", "× empty", "CPU ms"
    )?;
    for (s, name) in SCENES.iter().enumerate() {
        let pick = |f: &dyn Fn(&SceneMedians) -> f64| {
            median(&mut rounds.iter().map(|r| f(&r[s])).collect::<Vec<_>>())
        };
        let frame_ms = pick(&|m| m.frame_s) * 1e3;
        let ratio = median(
            &mut rounds
                .iter()
                .map(|r| r[s].frame_s / r[0].frame_s)
                .collect::<Vec<_>>(),
        );
        writeln!(
            out,
            "{name:<32} {frame_ms:>9.2} {:>7.1} {ratio:>7.2} {:>8.2}",
            1e3 / frame_ms,
            pick(&|m| m.cpu_s) * 1e3
        )?;
    }
    writeln!(
        out,
        "load average after {}",
        load_average().as_deref().unwrap_or("unknown")
    )?;
    Ok(())
}

/// One frame of the app in `window`.
fn frame_of(window: &mut OffscreenEgui, app: &mut ChoreoApp) -> anyhow::Result<FrameTiming> {
    let mut frame = eframe::Frame::_new_kittest();
    window.frame(&mut |ui| app.ui(ui, &mut frame))
}

/// The app in `window` with its data in `data_dir`, the example project open in the Compose tab
/// and baked, playing or paused.
fn open_example_app(
    window: &mut OffscreenEgui,
    data_dir: &std::path::Path,
    play: bool,
) -> anyhow::Result<ChoreoApp> {
    let mut cc = eframe::CreationContext::_new_kittest(window.ctx().clone());
    cc.wgpu_render_state = Some(window.render_state().clone());
    let options = LaunchOptions {
        db_path: user_data::library(data_dir)?,
        mode: Mode::Desktop,
        data_dir: data_dir.to_path_buf(),
        kiosk_config: None,
        example_project: Some(user_data::example_project(data_dir)?),
        robot_character: Some(user_data::robot_character(data_dir)?),
        egui_depth_bits: 32,
        sensor: None,
    };
    let mut app = ChoreoApp::new(&cc, options);
    let ctx = window.ctx().clone();
    // As eframe clears the app's window.
    window.set_clear_color(app.clear_color(&ctx.global_style().visuals));
    app.perform(&ctx, AppAction::OpenExample);
    let ready = |app: &ChoreoApp| {
        !app.project.doc.clips.is_empty()
            && !app.tabs_busy()
            && !app.services.is_loading_clips()
            && app
                .tab::<ComposeTab>()
                .and_then(|t| t.baked.as_ref())
                .is_some_and(|b| b.clip.is_some())
    };
    let started = std::time::Instant::now();
    while !ready(&app) {
        anyhow::ensure!(
            started.elapsed().as_secs() < 120,
            "the example project did not open and bake within 120 s"
        );
        frame_of(window, &mut app)?;
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    if let Some(compose) = app.tab_mut::<ComposeTab>() {
        compose.playback.playing = play;
    }
    // Settle: result previews load, the first frames of playback upload their meshes.
    for _ in 0..30 {
        frame_of(window, &mut app)?;
    }
    Ok(app)
}

/// The example project's data, for drawing the Compose tab's parts alone.
struct ExampleParts {
    project: Project,
    baked: Baked,
    curve_m: Vec<glam::Vec2>,
    blocks: Vec<TimelineBlock>,
    figures: Vec<Arc<choreo_core::motion::Clip>>,
}

impl ExampleParts {
    fn load(data_dir: &std::path::Path) -> anyhow::Result<Self> {
        let db = user_data::open_read_only(&user_data::library(data_dir)?)?;
        let example = user_data::example_project(data_dir)?;
        let project = project::load(&example, &db)
            .with_context(|| format!("opening {}", example.display()))?;
        let clips: HashMap<ClipId, Arc<choreo_core::motion::Clip>> = project.load_clips(&db)?;
        let bake = Baker::new().bake(&project.composition(&clips)?)?.clone();
        let baked = baked_of(0, &bake, sample_curve(&project.floor_path()?));
        let blocks = project
            .clips
            .iter()
            .map(TimelineBlock::from_placement)
            .collect();
        // Ten result previews, as a search lists them: two of each of the example's clips.
        let figures = clips.values().cycle().take(10).cloned().collect();
        Ok(Self {
            curve_m: baked.path_curve_m.clone(),
            project,
            baked,
            blocks,
            figures,
        })
    }

    fn path_canvas_ui(&self, ui: &mut egui::Ui, time_s: f32) {
        egui::CentralPanel::default().show(ui, |ui| {
            let view = PathView {
                drawn_points_m: &self.project.drawn_points_m,
                curve_m: &self.curve_m,
                control_points_m: &self.project.control_points_m,
                dancer: self.baked.root_on_floor(time_s),
                formation_m: &[],
            };
            path_canvas_ui(ui, &view, egui::vec2(600.0, 400.0), &mut Vec::new());
        });
    }

    fn timeline_ui(&self, ui: &mut egui::Ui, time_s: f32) {
        egui::CentralPanel::default().show(ui, |ui| {
            let view = TimelineView {
                blocks: &self.blocks,
                playhead_s: time_s,
                beat_s: None,
                selected: None,
            };
            timeline_ui(ui, &view, &mut Vec::new());
        });
    }

    fn plot_ui(&self, ui: &mut egui::Ui, time_s: f32) {
        egui::CentralPanel::default().show(ui, |ui| dance_plot_ui(ui, &self.baked, time_s, 90.0));
    }

    /// The dance on the 3D stage at the size the Compose tab gives it in this window.
    fn stage_ui(&self, ui: &mut egui::Ui, view: &mut StageView, time_s: f32) {
        egui::CentralPanel::default().show(ui, |ui| {
            let dancers = self
                .baked
                .clip
                .as_ref()
                .zip(self.baked.frame_at(time_s))
                .map(|(clip, frame)| {
                    DancerPose::from_clip(
                        CharacterId::MANNEQUIN,
                        clip,
                        frame,
                        glam::Vec3::ZERO,
                        stage::TINTS[0],
                    )
                })
                .into_iter()
                .collect();
            stage_sized_ui(
                ui,
                view,
                dancers,
                Markers::default(),
                egui::vec2(640.0, 400.0),
            );
        });
    }

    fn results_ui(&self, ui: &mut egui::Ui, time_s: f32) {
        egui::CentralPanel::default().show(ui, |ui| {
            for clip in &self.figures {
                let frame = ((time_s * clip.fps) as usize) % clip.frame_count().max(1);
                stick_figure_ui(
                    ui,
                    &clip.joint_positions(frame),
                    FigureView::default(),
                    egui::vec2(56.0, 72.0),
                    &clip.meta.name,
                );
            }
        });
    }
}
