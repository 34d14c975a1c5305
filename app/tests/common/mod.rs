//! The one harness factory for GUI tests: the real app on a copy of the real sample database,
//! rendered headless with wgpu (Mesa's software Vulkan in CI).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use choreo_app::gui::{ChoreoApp, LaunchOptions, Mode};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable as _;

/// Which app to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Desktop,
    Kiosk,
}

/// A running app and the temporary folder holding its database copy and data files.
pub struct TestApp {
    pub harness: Harness<'static, ChoreoApp>,
    pub dir: tempfile::TempDir,
}

/// The repository's `sample-db/` folder.
pub fn sample_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db")
}

/// Snapshot comparison for pictures holding the 3D stage: lavapipe rasterises on several threads
/// and a handful of edge pixels of the skinned dancers can differ between runs (seen: 1 pixel of
/// 1280×800), so up to 64 pixels may exceed egui's default per-pixel threshold.
pub fn snapshot_options() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::default().max_failed_pixels(64)
}

/// Builds the app at `size` (points) on a fresh copy of the sample database.
pub fn harness(kind: Kind, size: egui::Vec2) -> TestApp {
    harness_with_sensor(kind, size, None)
}

/// Builds the app at `size` on a fresh copy of the sample database, started with `sensor`
/// (`choreo --sensor …`).
pub fn harness_with_sensor(
    kind: Kind,
    size: egui::Vec2,
    sensor: Option<choreo_app::live_posture::SensorSpec>,
) -> TestApp {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::copy(
        sample_dir().join("choreo.sqlite"),
        dir.path().join("choreo.sqlite"),
    )
    .expect("copy the sample database");
    harness_on(kind, size, dir, sensor)
}

/// Builds the app at `size` on the database and data folder already in `dir` (a second run of
/// the app on the same files, as after a crash).
pub fn harness_in(kind: Kind, size: egui::Vec2, dir: tempfile::TempDir) -> TestApp {
    harness_on(kind, size, dir, None)
}

fn harness_on(
    kind: Kind,
    size: egui::Vec2,
    dir: tempfile::TempDir,
    sensor: Option<choreo_app::live_posture::SensorSpec>,
) -> TestApp {
    let db_path = dir.path().join("choreo.sqlite");
    let example = sample_dir().join("example.choreo");
    let example_project = example.is_file().then(|| {
        let copy = dir.path().join("example.choreo");
        std::fs::copy(&example, &copy).expect("copy the example project");
        copy
    });
    let data_dir = dir.path().join("data");
    // The robot is installed into the data folder from the binary, as the app does.
    let robot_character =
        Some(choreo_app::user_data::robot_character(&data_dir).expect("install the robot"));
    let options = LaunchOptions {
        db_path,
        mode: match kind {
            Kind::Desktop => Mode::Desktop,
            Kind::Kiosk => Mode::Kiosk,
        },
        data_dir,
        kiosk_config: None,
        example_project,
        robot_character,
        // kittest's pass has no depth: the stage renders offscreen and is copied in.
        egui_depth_bits: 0,
        sensor,
    };
    let harness = Harness::builder()
        .with_size(size)
        .with_max_steps(64)
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = ChoreoApp::new(cc, options);
            // Still previews make snapshots independent of how fast worker threads answer.
            app.state.reduce_motion = true;
            app
        });
    TestApp { harness, dir }
}

/// Whether no background work the screen depends on is outstanding (a mapping dialog may be
/// open, but not reading its file or trying a map).
pub fn settled(app: &ChoreoApp) -> bool {
    !app.services.is_listing()
        && !app.services.is_loading_clips()
        && !app.services.characters.is_loading()
        && app.services.import().is_none()
        && !app
            .services
            .map_review()
            .is_some_and(choreo_app::gui::workers::mapping::MapReview::is_busy)
        && !app.tabs_busy()
}

impl TestApp {
    /// Steps the app until `done` holds (worker threads answer asynchronously, after however many
    /// frames a loaded machine needs); panics after a generous 180 s.
    pub fn run_until(&mut self, what: &str, mut done: impl FnMut(&ChoreoApp) -> bool) {
        let start = Instant::now();
        loop {
            self.harness.step();
            if done(self.harness.state()) {
                break;
            }
            assert!(
                start.elapsed() < Duration::from_secs(180),
                "timed out waiting for {what}"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        self.harness.run_ok();
    }

    /// Steps until every worker has answered: no search, bake, clip or character load or import
    /// outstanding. Screens depend on all of them, so snapshots wait for this.
    pub fn settle(&mut self) {
        self.run_until("the workers to settle", settled);
    }

    /// Hides the pointer, settles and compares with `tests/snapshots/<name>.png`: the frame as
    /// the app's window shows it, over the app's clear colour (the harness clears to
    /// transparent; the app's panels leave the clear colour to show through).
    pub fn snapshot(&mut self, name: &str) {
        self.harness.remove_cursor();
        self.settle();
        let mut image = self.harness.render().expect("rendering the snapshot");
        let visuals = self.harness.ctx.global_style().visuals.clone();
        let clear = eframe::App::clear_color(self.harness.state(), &visuals);
        over_clear_color(&mut image, clear);
        egui_kittest::image_snapshot_options(&image, name, &snapshot_options());
    }

    /// Clicks the (first) widget with this accessibility label and lets the app settle. Search
    /// results may hold two windows of one clip, so a label can repeat.
    pub fn click(&mut self, label: &str) {
        self.harness
            .get_all_by_label(label)
            .next()
            .unwrap_or_else(|| panic!("no widget labelled {label:?}"))
            .click();
        self.harness.run_ok();
    }

    /// Scrolls the widget labelled `label` into view, then clicks it (controls further down a
    /// scrolled panel than the window shows).
    pub fn click_in_view(&mut self, label: &str) {
        self.harness
            .get_all_by_label(label)
            .next()
            .unwrap_or_else(|| panic!("no widget labelled {label:?}"))
            .scroll_to_me();
        self.harness.run_ok();
        self.click(label);
    }

    /// Drags with the primary button from `from` to `to` in `steps` moves.
    pub fn drag(&mut self, from: egui::Pos2, to: egui::Pos2, steps: usize) {
        self.harness.hover_at(from);
        self.harness.step();
        self.harness.drag_at(from);
        self.harness.step();
        for i in 1..=steps {
            let t = i as f32 / steps as f32;
            self.harness.hover_at(from + (to - from) * t);
            self.harness.step();
        }
        self.harness.drop_at(to);
        self.harness.step();
        self.harness.run_ok();
    }
}

/// Composites `image` (premultiplied alpha, as the harness renders it) over an opaque `clear`
/// colour (gamma-encoded RGBA in [0, 1], eframe's `clear_color`), as a window cleared to it
/// blends the same frame.
fn over_clear_color(rgba: &mut [u8], clear: [f32; 4]) {
    let [r, g, b, _] = clear.map(|c| c * 255.0);
    for pixel in rgba.chunks_exact_mut(4) {
        let uncovered = 1.0 - f32::from(pixel[3]) / 255.0;
        let blend = |p: u8, c: f32| (f32::from(p) + c * uncovered).round().min(255.0) as u8;
        let covered = [
            blend(pixel[0], r),
            blend(pixel[1], g),
            blend(pixel[2], b),
            255,
        ];
        pixel.copy_from_slice(&covered);
    }
}
