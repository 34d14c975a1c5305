//! The stage inside a real eframe app, rendered headless with egui_kittest's wgpu renderer
//! (lavapipe on CI): two dancers stand on the studio floor, cast shadows and appear in its mirror.

use choreo_app::stage::{CharacterId, DancerPose, StagePreset};
use choreo_app::stage_bridge::{StageView, add_character, register_stage, stage_ui};
use choreo_core::character::gltf_character;
use choreo_core::skeleton::{Joint, Skeleton};
use egui_kittest::Harness;
use glam::{Quat, Vec3};

/// A tiny app: the stage filling the window with a posed mannequin and the glTF robot.
struct StageApp {
    view: StageView,
    dancers: Vec<DancerPose>,
    stage_rect: egui::Rect,
}

/// SpineBase height of `skeleton` standing on the floor (ankle joints about 6.5 cm up).
fn standing_root_height_m(skeleton: &Skeleton) -> f32 {
    -skeleton.rest_positions_m()[Joint::AnkleLeft.index()].y + 0.065
}

impl StageApp {
    fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let render_state = cc.wgpu_render_state.as_ref().expect("wgpu renderer");
        register_stage(render_state).expect("stage renderer");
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
            stage_rect: egui::Rect::NOTHING,
        }
    }
}

impl eframe::App for StageApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        egui::CentralPanel::default().show(ui, |ui| {
            self.stage_rect = stage_ui(ui, &mut self.view, self.dancers.clone()).rect;
        });
    }
}

/// Where `world_m` lands in the window, in pixels (one pixel per point).
fn window_px(app: &StageApp, world_m: Vec3) -> (i32, i32) {
    let rect = app.stage_rect;
    let clip = app
        .view
        .camera
        .clip_from_world(rect.width() / rect.height())
        * world_m.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let x = rect.left() + (ndc.x * 0.5 + 0.5) * rect.width();
    let y = rect.top() + (0.5 - ndc.y * 0.5) * rect.height();
    (x as i32, y as i32)
}

#[test]
fn stage_shows_two_dancers_on_the_floor_and_in_the_mirror() {
    let mut harness = Harness::builder()
        .with_size(egui::vec2(800.0, 500.0))
        .wgpu()
        .build_eframe(|cc| StageApp::new(cc));
    harness.run();
    let image = harness.render().unwrap();
    harness.snapshot("stage_two_dancers");
    let height = standing_root_height_m(&Skeleton::default());
    // Mean sRGB colour of the 7×7 pixels around where a world point projects.
    let colour_at = |world_m: Vec3| {
        let (x, y) = window_px(harness.state(), world_m);
        let mut sum = Vec3::ZERO;
        for dy in -3..=3 {
            for dx in -3..=3 {
                let p = image.get_pixel((x + dx) as u32, (y + dy) as u32);
                sum += Vec3::new(f32::from(p[0]), f32::from(p[1]), f32::from(p[2]));
            }
        }
        sum / 49.0
    };

    let mannequin_chest = colour_at(Vec3::new(-0.9, height + 0.3, 0.05));
    assert!(
        mannequin_chest.x > 1.6 * mannequin_chest.y && mannequin_chest.x > 90.0,
        "red mannequin chest: {mannequin_chest}"
    );
    let robot_body = colour_at(Vec3::new(0.9, height + 0.3, 0.1));
    assert!(
        robot_body.x > 1.5 * robot_body.z,
        "orange robot: {robot_body}"
    );
    let floor = colour_at(Vec3::new(0.0, 0.0, 2.5));
    assert!(
        floor.x > floor.z * 1.2 && floor.x > 70.0,
        "maple floor: {floor}"
    );
    // The mirror at z = −5 shows the mannequin again at z = −10.
    let reflection = colour_at(Vec3::new(-0.9, height + 0.3, -10.05));
    assert!(
        reflection.x > 1.4 * reflection.y,
        "mannequin in the mirror: {reflection}"
    );

    harness.snapshot("stage_two_dancers");
}
