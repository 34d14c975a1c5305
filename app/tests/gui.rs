//! The desktop app end to end on the real sample database: each tab opens and looks right, and
//! the main compose gestures change the composition (and undo puts it back).

mod common;

use common::{Kind, harness};
use egui::{Key, Modifiers, Pos2, vec2};
use egui_kittest::kittest::Queryable as _;

use choreo_app::gui::app::Screen;
use choreo_app::gui::tabs::TabId;

const SIZE: egui::Vec2 = egui::Vec2::new(1280.0, 800.0);

#[test]
fn start_screen_then_library_lists_and_previews_a_clip() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    let clip_count = app.harness.state().services.clips().len();
    assert!(
        clip_count >= 40,
        "the sample database has the shared dances, found {clip_count}"
    );
    assert_eq!(
        app.harness.state().options().db_path,
        app.dir.path().join("choreo.sqlite"),
        "tests work on a copy"
    );
    app.snapshot("start");

    app.click(&format!("Browse the library ({clip_count} dances)"));
    assert_eq!(app.harness.state().screen, Screen::Tabs);
    assert_eq!(app.harness.state().state.tab, TabId::Library);
    let first = app.harness.state().services.clips()[0].clone();
    app.harness
        .get_by_label_contains(&format!("{}   ·", first.name))
        .click();
    app.run_until("the clip to load", |a| {
        a.library.selected() == Some(first.clip_id)
            && a.services
                .clip_slot(first.clip_id)
                .is_some_and(|s| matches!(s, choreo_app::gui::services::ClipSlot::Ready(_)))
    });
    assert!(app.harness.query_by_label("Stage").is_some());
    app.snapshot("library");
}

#[test]
fn library_search_filters_by_name() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.harness.state_mut().perform(
        &egui::Context::default(),
        choreo_app::gui::AppAction::ShowTab(TabId::Library),
    );
    app.harness.run_ok();
    let node = app.harness.get_by_role(egui::Role::TextInput);
    node.focus();
    app.harness.run_ok();
    app.harness
        .get_by_role(egui::Role::TextInput)
        .type_text("05_1");
    app.harness.run_ok();
    let shown = app.harness.query_all_by_label_contains("   ·   ").count();
    let expected = app
        .harness
        .state()
        .services
        .clips()
        .iter()
        .filter(|c| c.name.contains("05_1"))
        .count();
    assert!(
        expected > 0 && shown == expected,
        "filter shows {shown}, expected {expected}"
    );
}

#[test]
fn compose_search_pick_draw_path_drag_and_undo() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.click("New composition");
    assert_eq!(app.harness.state().state.tab, TabId::Compose);

    // The default mannequin pose is searched as soon as it holds still.
    app.run_until("search results", |a| {
        !a.compose.results.is_empty() && !a.compose.search_pending()
    });
    let hit = app.harness.state().compose.results[0].clone();
    assert!(hit.similarity_pct > 0.0 && hit.similarity_pct <= 100.0);

    // Posing the mannequin changes the query and gives new results.
    let hand = app
        .harness
        .get_by_label("Front left hand handle")
        .rect()
        .center();
    app.drag(hand, hand + vec2(30.0, -90.0), 8);
    app.run_until("the new search", |a| !a.compose.search_pending());

    // Picking a result adds it to the composition.
    let hit = app.harness.state().compose.results[0].clone();
    app.click(&format!("Add {}", hit.name));
    let doc = &app.harness.state().project.doc;
    assert_eq!(doc.clips.len(), 1);
    assert_eq!(doc.clips[0].clip.clip_id, hit.clip_id);

    // Drawing on the canvas yields a fitted spline with control points.
    let canvas = app.harness.get_by_label("Path canvas").rect();
    let from = canvas.left_center() + vec2(canvas.width() * 0.15, 0.0);
    let via = canvas.center() + vec2(0.0, -canvas.height() * 0.25);
    let to = canvas.right_center() - vec2(canvas.width() * 0.15, -canvas.height() * 0.2);
    stroke(&mut app, &[from, via, to]);
    app.run_until("the bake", |a| {
        a.compose
            .baked
            .as_ref()
            .is_some_and(|b| b.revision == a.project.revision)
    });
    let doc = &app.harness.state().project.doc;
    assert!(
        doc.raw_path_m.len() >= 10,
        "raw stroke points: {}",
        doc.raw_path_m.len()
    );
    assert!(
        doc.control_points_m.len() >= 4,
        "control points: {}",
        doc.control_points_m.len()
    );
    let curve = &app
        .harness
        .state()
        .compose
        .baked
        .as_ref()
        .unwrap()
        .path_curve_m;
    assert!(
        curve.len() > doc.control_points_m.len(),
        "the fitted curve is sampled for drawing"
    );

    // Dragging the clip block moves its start time; undo restores it in one step.
    let before_s = app.harness.state().project.doc.clips[0].start_s;
    let block = app
        .harness
        .get_by_label_contains("Move clip 1: ")
        .rect()
        .center();
    app.drag(block, block + vec2(120.0, 0.0), 6);
    let after_s = app.harness.state().project.doc.clips[0].start_s;
    assert!(
        after_s > before_s + 0.5,
        "start moved from {before_s} to {after_s}"
    );
    app.harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    app.harness.run_ok();
    assert_eq!(app.harness.state().project.doc.clips[0].start_s, before_s);
    app.harness
        .key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    app.harness.run_ok();
    assert_eq!(app.harness.state().project.doc.clips[0].start_s, after_s);

    app.run_until("the bake", |a| {
        a.compose
            .baked
            .as_ref()
            .is_some_and(|b| b.revision == a.project.revision)
    });
    app.snapshot("compose");
}

#[test]
fn kiosk_is_read_only_and_guards_quitting() {
    let mut app = harness(Kind::Kiosk, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    assert_eq!(
        app.harness.state().services.access(),
        choreo_app::gui::services::DbAccess::ReadOnly
    );
    assert!(
        app.harness.query_by_label("Open project…").is_none(),
        "no file dialogs in kiosk mode"
    );
    app.snapshot("kiosk_start");
    app.click("Start dancing");
    app.click("Operator");
    assert!(app.harness.query_by_label("Operator PIN").is_some());
    for digit in ["2", "5", "8", "0"] {
        app.click(digit);
    }
    app.click("OK");
    assert!(
        app.harness
            .state()
            .kiosk
            .as_ref()
            .is_some_and(|k| k.operator_panel)
    );
}

/// Draws a stroke through `points` with many small moves, as a hand would.
fn stroke(app: &mut common::TestApp, points: &[Pos2]) {
    let mut path = Vec::new();
    for pair in points.windows(2) {
        for i in 0..12 {
            path.push(pair[0] + (pair[1] - pair[0]) * (i as f32 / 12.0));
        }
    }
    path.push(*points.last().expect("a stroke has points"));
    app.harness.hover_at(path[0]);
    app.harness.step();
    app.harness.drag_at(path[0]);
    app.harness.step();
    for p in &path[1..] {
        app.harness.hover_at(*p);
        app.harness.step();
    }
    app.harness
        .drop_at(*path.last().expect("a stroke has points"));
    app.harness.step();
    app.harness.run_ok();
}
