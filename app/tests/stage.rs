//! The stage inside a real eframe app, rendered headless with egui_kittest's wgpu renderer
//! (lavapipe on CI): two dancers stand on the studio floor, cast shadows and appear in its mirror.
//! egui_kittest's pass has no depth buffer (the stage renders offscreen and is copied in);
//! `choreo_stage_harness`'s offscreen egui, whose pass can have depth, checks the direct path into
//! it gives the same image.

use choreo_app::stage_bridge::{StageView, add_character, register_stage, stage_sized_ui};
use choreo_core::character::gltf_character;
use choreo_core::skeleton::{Joint, Skeleton};
use choreo_stage::{
    CharacterId, DancerPose, EguiPass, MarkerVertex, Markers, OrbitCamera, StagePreset,
};
use choreo_stage_harness::OffscreenEgui;
use egui_kittest::Harness;
use glam::{Quat, Vec3};

/// A tiny app: the stage filling the window with a posed mannequin and the glTF robot.
struct StageApp {
    view: StageView,
    dancers: Vec<DancerPose>,
    markers: Markers,
    stage_rect: egui::Rect,
}

/// SpineBase height of `skeleton` standing on the floor (ankle joints about 6.5 cm up).
fn standing_root_height_m(skeleton: &Skeleton) -> f32 {
    -skeleton.rest_positions_m()[Joint::AnkleLeft.index()].y + 0.065
}

impl StageApp {
    /// The app for an egui pass with `depth_format` (`None`: the stage renders offscreen).
    fn new(cc: &eframe::CreationContext<'_>, depth_format: Option<wgpu::TextureFormat>) -> Self {
        let render_state = cc.wgpu_render_state.as_ref().expect("wgpu renderer");
        let pass = EguiPass {
            color_format: render_state.target_format,
            depth_format,
            msaa_samples: 1,
        };
        Self::from_render_state(render_state, pass)
    }

    fn from_render_state(render_state: &egui_wgpu::RenderState, pass: EguiPass) -> Self {
        register_stage(render_state, pass).expect("stage renderer");
        let robot_path = choreo_core::shared_data::locate()
            .expect("shared data folder")
            .join("characters/RobotExpressive.glb");
        let robot_character = gltf_character::load(&robot_path).expect("RobotExpressive loads");
        let robot = add_character(render_state, robot_character).expect("stage registered");

        let skeleton = Skeleton::default();
        let height = standing_root_height_m(&skeleton);
        // The mannequin raises both arms in a V; the robot turns a little towards it.
        let mut mannequin = DancerPose::rest(
            CharacterId::MANNEQUIN,
            skeleton.clone(),
            Vec3::new(-0.9, height, 0.0),
            [1.0, 0.18, 0.12],
        );
        mannequin.local_rotations[Joint::ShoulderLeft.index()] = Quat::from_rotation_z(0.9);
        mannequin.local_rotations[Joint::ShoulderRight.index()] = Quat::from_rotation_z(-0.9);
        let mut robot = DancerPose::rest(
            robot,
            skeleton,
            Vec3::new(0.9, height, 0.0),
            [1.0, 1.0, 1.0],
        );
        robot.local_rotations[Joint::SpineBase.index()] = Quat::from_rotation_y(-0.5);
        Self {
            view: StageView {
                preset: StagePreset::Studio,
                ..StageView::default()
            },
            dancers: vec![mannequin, robot],
            markers: Markers::default(),
            stage_rect: egui::Rect::NOTHING,
        }
    }
}

impl StageApp {
    fn show(&mut self, ui: &mut egui::Ui) {
        egui::CentralPanel::default().show(ui, |ui| {
            let size = ui.available_size();
            self.stage_rect = stage_sized_ui(
                ui,
                &mut self.view,
                self.dancers.clone(),
                self.markers.clone(),
                size,
            )
            .rect;
        });
    }
}

impl eframe::App for StageApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
}

/// Where `world_m` lands in the window, in pixels (one pixel per point).
fn window_px(rect: egui::Rect, camera: &OrbitCamera, world_m: Vec3) -> (i32, i32) {
    let projected =
        camera.projection_from_world(rect.width() / rect.height()) * world_m.extend(1.0);
    let ndc = projected.truncate() / projected.w;
    let x = rect.left() + (ndc.x * 0.5 + 0.5) * rect.width();
    let y = rect.top() + (0.5 - ndc.y * 0.5) * rect.height();
    (x as i32, y as i32)
}

/// One rendered frame: the pixels, and where the stage and its camera were.
struct Rendered {
    width: u32,
    rgba: Vec<u8>,
    stage_rect: egui::Rect,
    camera: OrbitCamera,
}

impl Rendered {
    /// Mean sRGB colour of the 7×7 pixels around where `world_m` projects.
    fn colour_at(&self, world_m: Vec3) -> Vec3 {
        let (x, y) = window_px(self.stage_rect, &self.camera, world_m);
        let mut sum = Vec3::ZERO;
        for dy in -3..=3 {
            for dx in -3..=3 {
                let i = 4 * ((y + dy) as usize * self.width as usize + (x + dx) as usize);
                let p = &self.rgba[i..i + 3];
                sum += Vec3::new(f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
            }
        }
        sum / 49.0
    }
}

/// The app on `preset`, rendered by egui_kittest (egui's pass without depth: the stage renders
/// offscreen).
fn render_with_kittest(preset: StagePreset) -> (Harness<'static, StageApp>, Rendered) {
    let mut harness = Harness::builder()
        .with_size(egui::vec2(800.0, 500.0))
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = StageApp::new(cc, None);
            app.view.preset = preset;
            app
        });
    harness.run();
    let image = harness.render().expect("rendered");
    let rendered = Rendered {
        width: image.width(),
        rgba: image.into_raw(),
        stage_rect: harness.state().stage_rect,
        camera: harness.state().view.camera,
    };
    (harness, rendered)
}

/// The same scene through `choreo_stage_harness`'s offscreen egui, whose pass can have depth.
fn render_offscreen(depth_format: Option<wgpu::TextureFormat>) -> Rendered {
    render_offscreen_with(depth_format, Markers::default())
}

/// [`render_offscreen`] with `markers` among the dancers.
fn render_offscreen_with(depth_format: Option<wgpu::TextureFormat>, markers: Markers) -> Rendered {
    let mut offscreen = OffscreenEgui::new([800, 500], depth_format).expect("wgpu device");
    let mut app = StageApp::from_render_state(offscreen.render_state(), offscreen.egui_pass());
    app.markers = markers;
    let mut rgba = Vec::new();
    // Two frames, as kittest's `run` settles layout before rendering.
    for _ in 0..2 {
        offscreen
            .frame_with_pixels(&mut |ui| app.show(ui), Some(&mut rgba))
            .expect("frame");
    }
    Rendered {
        width: 800,
        rgba,
        stage_rect: app.stage_rect,
        camera: app.view.camera,
    }
}

/// World points the tests look at: the dancers' chests, the floor, the mirror image.
fn probes() -> [Vec3; 4] {
    let height = standing_root_height_m(&Skeleton::default());
    [
        Vec3::new(-0.9, height + 0.3, 0.05),
        Vec3::new(0.9, height + 0.3, 0.1),
        Vec3::new(0.0, 0.0, 2.5),
        // The mirror at z = −5 shows the mannequin again at z = −10.
        Vec3::new(-0.9, height + 0.3, -10.05),
    ]
}

fn assert_dancers_floor_and_mirror(rendered: &Rendered) {
    let [mannequin, robot, floor, reflection] = probes().map(|p| rendered.colour_at(p));
    assert!(
        mannequin.x > 1.6 * mannequin.y && mannequin.x > 90.0,
        "red mannequin chest: {mannequin}"
    );
    assert!(robot.x > 1.5 * robot.z, "orange robot: {robot}");
    assert!(
        floor.x > floor.z * 1.2 && floor.x > 70.0,
        "maple floor: {floor}"
    );
    assert!(
        reflection.x > 1.4 * reflection.y,
        "mannequin in the mirror: {reflection}"
    );
}

#[test]
fn stage_shows_two_dancers_on_the_floor_and_in_the_mirror() {
    let (mut harness, rendered) = render_with_kittest(StagePreset::Studio);
    assert_dancers_floor_and_mirror(&rendered);
    harness.snapshot_options("stage_two_dancers", &stage_snapshot_options());
}

/// Lavapipe rasterises on several threads, so a few edge pixels of the dancers may differ between
/// runs; the pixel probes below check what matters.
fn stage_snapshot_options() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::default().max_failed_pixels(64)
}

/// Renders `preset`, snapshots it as `name` and checks the dancers and the floor.
fn check_preset(preset: StagePreset, name: &str) {
    let (mut harness, rendered) = render_with_kittest(preset);
    harness.snapshot_options(name, &stage_snapshot_options());
    let [mannequin, robot, floor, _] = probes().map(|p| rendered.colour_at(p));
    assert!(
        mannequin.x > 1.25 * mannequin.y && mannequin.x > 60.0,
        "{name}: red mannequin chest: {mannequin}"
    );
    assert!(robot.x > 1.15 * robot.z, "{name}: warm robot: {robot}");
    // Dark boards or black vinyl, but lit: not the black clear colour.
    assert!(floor.max_element() > 8.0, "{name}: floor {floor}");
}

#[test]
fn theatre_shows_the_dancers_on_a_lit_floor() {
    check_preset(StagePreset::Theatre, "stage_theatre");
}

#[test]
fn open_air_shows_the_dancers_on_a_lit_floor() {
    check_preset(StagePreset::OpenAir, "stage_open_air");
}

#[test]
fn drawing_into_eguis_depth_pass_matches_the_offscreen_path() {
    let offscreen = render_offscreen(None);
    let direct = render_offscreen(Some(wgpu::TextureFormat::Depth32Float));
    assert_dancers_floor_and_mirror(&direct);
    let [.., mirror] = probes();
    for probe in probes() {
        let (a, b) = (offscreen.colour_at(probe), direct.colour_at(probe));
        // The paths differ in where sRGB is encoded (hardware or shader), and so the mirror glass
        // blends in linear or in encoded values.
        let tolerance = if probe == mirror { 24.0 } else { 6.0 };
        assert!(
            (a - b).abs().max_element() < tolerance,
            "{probe}: offscreen {a}, direct {b}"
        );
    }
}

/// A green square of points in front of the dancers, points hidden behind the mannequin, and a
/// band of magenta lines across the floor.
fn test_markers() -> Markers {
    let height = standing_root_height_m(&Skeleton::default());
    let green = [0.1, 0.9, 0.2];
    let mut points = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            let (u, v) = (i as f32 * 0.01 - 0.1, j as f32 * 0.01 - 0.1);
            points.push(MarkerVertex {
                position_m: Vec3::new(u, height + 0.3 + v, 0.5),
                color: green,
            });
            // Behind the mannequin's chest: the depth test must hide these.
            points.push(MarkerVertex {
                position_m: Vec3::new(-0.9 + u, height + 0.3 + v, -0.6),
                color: green,
            });
        }
    }
    let lines = (0..40)
        .flat_map(|k| {
            let z_m = 2.3 + k as f32 * 0.01;
            let magenta = [0.9, 0.1, 0.9];
            [
                MarkerVertex {
                    position_m: Vec3::new(-1.5, 0.01, z_m),
                    color: magenta,
                },
                MarkerVertex {
                    position_m: Vec3::new(1.5, 0.01, z_m),
                    color: magenta,
                },
            ]
        })
        .collect::<Vec<_>>();
    Markers {
        points: points.into(),
        point_size_m: 0.012,
        lines: lines.into(),
    }
}

#[test]
fn marker_points_and_lines_sit_among_the_dancers() {
    let height = standing_root_height_m(&Skeleton::default());
    for depth_format in [None, Some(wgpu::TextureFormat::Depth32Float)] {
        let rendered = render_offscreen_with(depth_format, test_markers());
        let square = rendered.colour_at(Vec3::new(0.0, height + 0.3, 0.5));
        assert!(
            square.y > 1.6 * square.x && square.y > 1.6 * square.z,
            "{depth_format:?}: green points: {square}"
        );
        let band = rendered.colour_at(Vec3::new(0.0, 0.01, 2.5));
        assert!(
            band.x > 1.5 * band.y && band.z > 1.5 * band.y,
            "{depth_format:?}: magenta lines: {band}"
        );
        // The points behind the mannequin stay hidden, and the dancers and floor are as without
        // markers.
        let [mannequin, ..] = probes().map(|p| rendered.colour_at(p));
        assert!(
            mannequin.x > 1.6 * mannequin.y,
            "{depth_format:?}: the mannequin hides the points behind it: {mannequin}"
        );
    }
}
