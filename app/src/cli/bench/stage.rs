//! `choreo bench stage`: the 3D stage with skinned dancers against an empty egui window, both
//! rendered offscreen at the same size in the same run.
//!
//! On a software rasteriser most of a frame is pixel fill and read-back that any window pays, so
//! the stage is reported as a ratio to the empty window (target ≤ 1.3×); the app's own CPU time
//! per frame (egui, posing, uploads, command recording; target ≤ 4 ms) and, on a GPU, the absolute
//! frame time (target ≤ 2 ms) are printed too. Each scene has its own window, and within a round
//! the scenes take turns every few frames, so load changes on a shared machine hit all of them
//! alike; medians are reported.

use std::io::Write;
use std::path::Path;

use anyhow::Context as _;
use choreo_core::character::gltf_character;
use choreo_core::db::sample::shared_file_preset;
use choreo_core::io::bvh::import_file;
use choreo_core::motion::Clip;
use choreo_stage::{CharacterId, DancerPose, StagePreset, StageRenderer};
use choreo_stage_harness::OffscreenEgui;
use glam::Vec3;

use super::{load_average, median};
use crate::stage_bridge::{StageView, add_character, register_stage, stage_ui};

/// Real dances for the dancers, under the shared data's `mocap/`: a salsa couple recorded
/// together, a ballet solo and a Charleston.
const CLIPS: [&str; 4] = [
    "cmu-salsa/60_01_scaled.bvh",
    "cmu-salsa/61_01_scaled.bvh",
    "cmu-modern/05_06.bvh",
    "cmu-charleston/93_08.bvh",
];

/// Options of `choreo bench stage`.
#[derive(Debug, clap::Args)]
pub struct StageArgs {
    /// Frames measured per scene and round (after 10 warm-up frames), taken in turns of 4.
    #[arg(long, default_value_t = 40)]
    pub frames: usize,
    /// Rounds, each measuring the empty window and the stage in turns.
    #[arg(long, default_value_t = 5)]
    pub rounds: usize,
    /// Window width in pixels.
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    /// Window height in pixels.
    #[arg(long, default_value_t = 800)]
    pub height: u32,
    /// Stage set.
    #[arg(long, value_enum, default_value_t = PresetArg::Theatre)]
    pub preset: PresetArg,
}

/// `--preset` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PresetArg {
    Theatre,
    Studio,
    OpenAir,
}

impl From<PresetArg> for StagePreset {
    fn from(preset: PresetArg) -> Self {
        match preset {
            PresetArg::Theatre => Self::Theatre,
            PresetArg::Studio => Self::Studio,
            PresetArg::OpenAir => Self::OpenAir,
        }
    }
}

/// Medians of one scene in one round, in seconds.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SceneMedians {
    pub frame_s: f64,
    /// The 10th percentile: other work on a shared machine only ever adds time, so the fastest
    /// frames show the scene's own cost best.
    pub fast_frame_s: f64,
    pub cpu_s: f64,
    pub prepare_s: f64,
}

/// Runs the benchmark and prints its report.
pub fn run(args: &StageArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let data = choreo_core::shared_data::locate()
        .context("the shared data folder (../shared/data) was not found")?;
    let clips = CLIPS
        .iter()
        .map(|relative| load_clip(&data.join("mocap").join(relative)))
        .collect::<anyhow::Result<Vec<Clip>>>()?;
    let load_before = load_average();
    let size_px = [args.width, args.height];

    // eframe's default window (no depth buffer): the baseline, and the stage drawn offscreen and
    // copied in. With a depth buffer (`stage_bridge::configure_native_options`): the stage drawn
    // straight into egui's pass.
    // Each scene gets its own window, so taking turns never drops a stage view's textures.
    let mut empty_window = OffscreenEgui::new(size_px, None)?;
    let mut plain = OffscreenEgui::new(size_px, None)?;
    let mut deep = OffscreenEgui::new(size_px, Some(wgpu::TextureFormat::Depth32Float))?;
    // The set alone (no dancers, so an empty shadow pass), drawn into egui's pass: what the set
    // (and its mirror) cost, and by difference what the dancers and their shadows cost.
    let mut set_window = OffscreenEgui::new(size_px, Some(wgpu::TextureFormat::Depth32Float))?;
    let robot_path = data.join("characters/RobotExpressive.glb");
    let robot_joints = register(&plain, &robot_path)?;
    register(&deep, &robot_path)?;
    register(&set_window, &robot_path)?;

    let preset = StagePreset::from(args.preset);
    let mut offscreen_stage = StageFrame::new(&clips, preset);
    let mut direct_stage = StageFrame::new(&clips, preset);
    let mut set_stage = StageFrame::new(&[], preset);
    let mut empty_frame = |ui: &mut egui::Ui| {
        egui::CentralPanel::default().show(ui, |ui| {
            ui.label("empty egui window");
        });
    };

    writeln!(
        out,
        "choreo bench stage: {} skinned dancers (2 mannequins of 21 joints, 2 RobotExpressive of \
         {robot_joints}) dancing real clips on the {} stage at {}×{}, offscreen",
        clips.len(),
        preset.name(),
        args.width,
        args.height
    )?;
    writeln!(out, "adapter: {}", plain.adapter_description())?;
    writeln!(
        out,
        "machine: {} cores, load average before {}",
        std::thread::available_parallelism().map_or(0, std::num::NonZero::get),
        load_before.as_deref().unwrap_or("unknown")
    )?;
    writeln!(
        out,
        "{} rounds × {} frames per scene in turns of {TURN_FRAMES} (after 10 warm-up frames), \
         medians; frame = until the pixels are read back",
        args.rounds, args.frames
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "round  empty ms  direct ms  ratio  offscreen ms  ratio  set alone ms  ratio  direct CPU ms  \
         prepare ms"
    )?;

    let mut rounds: Vec<[SceneMedians; 4]> = Vec::new();
    for round in 1..=args.rounds.max(1) {
        let [empty, direct, offscreen, set] = measure_in_turns(
            &mut [
                (&mut empty_window, &mut empty_frame),
                (&mut deep, &mut |ui| direct_stage.ui(ui)),
                (&mut plain, &mut |ui| offscreen_stage.ui(ui)),
                (&mut set_window, &mut |ui| set_stage.ui(ui)),
            ],
            args.frames,
        )?;
        writeln!(
            out,
            "{round:>5}  {:>8.2}  {:>9.2}  {:>5.2}  {:>12.2}  {:>5.2}  {:>12.2}  {:>5.2}  \
             {:>13.2}  {:>10.2}",
            empty.frame_s * 1e3,
            direct.frame_s * 1e3,
            direct.frame_s / empty.frame_s,
            offscreen.frame_s * 1e3,
            offscreen.frame_s / empty.frame_s,
            set.frame_s * 1e3,
            set.frame_s / empty.frame_s,
            direct.cpu_s * 1e3,
            direct.prepare_s * 1e3,
        )?;
        rounds.push([empty, direct, offscreen, set]);
    }
    let pick = |f: &dyn Fn(&[SceneMedians; 4]) -> f64| {
        median(&mut rounds.iter().map(f).collect::<Vec<_>>())
    };
    let empty_ms = pick(&|r| r[0].frame_s) * 1e3;
    let direct_ms = pick(&|r| r[1].frame_s) * 1e3;
    let offscreen_ms = pick(&|r| r[2].frame_s) * 1e3;
    let direct_ratio = pick(&|r| r[1].frame_s / r[0].frame_s);
    let offscreen_ratio = pick(&|r| r[2].frame_s / r[0].frame_s);
    let set_ms = pick(&|r| r[3].frame_s) * 1e3;
    let set_ratio = pick(&|r| r[3].frame_s / r[0].frame_s);
    let fast_direct_ratio = pick(&|r| r[1].fast_frame_s / r[0].fast_frame_s);
    let fast_offscreen_ratio = pick(&|r| r[2].fast_frame_s / r[0].fast_frame_s);
    let cpu_ms = pick(&|r| r[1].cpu_s) * 1e3;
    let prepare_ms = pick(&|r| r[1].prepare_s) * 1e3;
    writeln!(
        out,
        "median {empty_ms:>8.2}  {direct_ms:>9.2}  {direct_ratio:>5.2}  {offscreen_ms:>12.2}  \
         {offscreen_ratio:>5.2}  {set_ms:>12.2}  {set_ratio:>5.2}  {cpu_ms:>13.2}  \
         {prepare_ms:>10.2}"
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "stage / empty window frame time: {direct_ratio:.2}× drawn into egui's pass, \
         {offscreen_ratio:.2}× offscreen + copy (target ≤ 1.3×)"
    )?;
    writeln!(
        out,
        "  the same from each scene's fastest 10 % of frames: {fast_direct_ratio:.2}× drawn \
         into egui's pass, {fast_offscreen_ratio:.2}× offscreen + copy"
    )?;
    writeln!(
        out,
        "  the set alone (floor, scenery, sky{}, no dancers) {:.2}× the empty window; the \
         dancers and their shadow pass add {:.2}×, the offscreen target and its copy {:.2}×",
        if preset == StagePreset::Studio {
            ", the mirror's reflection"
        } else {
            ""
        },
        set_ratio,
        direct_ratio - set_ratio,
        offscreen_ratio - direct_ratio
    )?;
    writeln!(
        out,
        "app CPU time per stage frame:    {cpu_ms:.2} ms (target ≤ 4 ms), of which stage prepare \
         (posing, uploads, shadow pass) {prepare_ms:.2} ms"
    )?;
    writeln!(
        out,
        "stage frame time:                {direct_ms:.2} ms (target on a GPU ≤ 2 ms)"
    )?;
    writeln!(
        out,
        "load average after {}",
        load_average().as_deref().unwrap_or("unknown")
    )?;
    Ok(())
}

/// Registers the stage for `offscreen`'s egui pass and uploads the robot; returns its joint count.
fn register(offscreen: &OffscreenEgui, robot_path: &Path) -> anyhow::Result<usize> {
    register_stage(offscreen.render_state(), offscreen.egui_pass())?;
    let robot = gltf_character::load(robot_path)
        .with_context(|| format!("loading {}", robot_path.display()))?;
    let joints = robot.joint_count();
    let id = add_character(offscreen.render_state(), robot).context("stage not registered")?;
    anyhow::ensure!(id == ROBOT, "the robot got id {id:?}, expected {ROBOT:?}");
    Ok(joints)
}

/// The robot's id: the first character after the built-in mannequin.
const ROBOT: CharacterId = CharacterId(1);

/// A window showing the stage with the four dancers, advancing the clips each frame.
struct StageFrame<'a> {
    clips: &'a [Clip],
    view: StageView,
    frame: usize,
}

impl<'a> StageFrame<'a> {
    fn new(clips: &'a [Clip], preset: StagePreset) -> Self {
        Self {
            clips,
            view: StageView {
                preset,
                ..StageView::default()
            },
            frame: 0,
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui) {
        const CHARACTERS: [CharacterId; 4] =
            [CharacterId::MANNEQUIN, CharacterId::MANNEQUIN, ROBOT, ROBOT];
        const TINTS: [[f32; 3]; 4] = [
            [1.0, 0.35, 0.3],
            [0.35, 0.55, 1.0],
            [1.0, 1.0, 1.0],
            [0.8, 1.0, 0.8],
        ];
        let offsets_m = [
            Vec3::ZERO,
            Vec3::ZERO,
            Vec3::new(-2.5, 0.0, -1.0),
            Vec3::new(2.5, 0.0, -1.0),
        ];
        // Play at 30 fps: each frame advances every clip by 1/30 s.
        let dancers = self
            .clips
            .iter()
            .enumerate()
            .map(|(d, clip)| {
                let step = (clip.fps / 30.0).max(1.0) as usize;
                let f = (self.frame * step) % clip.frame_count();
                DancerPose::from_clip(CHARACTERS[d], clip, f, offsets_m[d], TINTS[d])
            })
            .collect();
        self.frame += 1;
        // The stage covers the window: no panel fill underneath it.
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                stage_ui(ui, &mut self.view, dancers);
            });
    }
}

fn load_clip(path: &Path) -> anyhow::Result<Clip> {
    let (clip, _report) = import_file(path, &shared_file_preset(path).options())
        .with_context(|| format!("importing {}", path.display()))?;
    Ok(clip)
}

/// Frames each scene renders before the next takes its turn.
const TURN_FRAMES: usize = 4;

/// One scene: its window and its UI.
pub(super) type Scene<'a> = (&'a mut OffscreenEgui, &'a mut dyn FnMut(&mut egui::Ui));

/// Medians over `frames` frames of each scene after a warm-up, the scenes taking turns every
/// [`TURN_FRAMES`] frames.
pub(super) fn measure_in_turns<const N: usize>(
    scenes: &mut [Scene<'_>; N],
    frames: usize,
) -> anyhow::Result<[SceneMedians; N]> {
    for (offscreen, ui) in scenes.iter_mut() {
        for _ in 0..10 {
            offscreen.frame(*ui)?;
        }
    }
    let mut samples: [[Vec<f64>; 3]; N] = std::array::from_fn(|_| Default::default());
    let frames = frames.max(1);
    while samples[0][0].len() < frames {
        for ((offscreen, ui), [frame_s, cpu_s, prepare_s]) in scenes.iter_mut().zip(&mut samples) {
            for _ in 0..TURN_FRAMES.min(frames - frame_s.len()) {
                let timing = offscreen.frame(*ui)?;
                frame_s.push(timing.total_s);
                cpu_s.push(timing.cpu_s);
                let stats = offscreen
                    .render_state()
                    .renderer
                    .read()
                    .callback_resources
                    .get::<StageRenderer>()
                    .map(StageRenderer::last_prepare)
                    .unwrap_or_default();
                prepare_s.push(stats.cpu_s);
            }
        }
    }
    Ok(
        samples.map(|[mut frame_s, mut cpu_s, mut prepare_s]| SceneMedians {
            frame_s: median(&mut frame_s),
            // `median` sorted the samples.
            fast_frame_s: frame_s[frame_s.len() / 10],
            cpu_s: median(&mut cpu_s),
            prepare_s: median(&mut prepare_s),
        }),
    )
}
