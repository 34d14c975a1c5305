//! The desktop app end to end on the real sample database: each tab opens and looks right, the
//! main compose gestures change the composition (and undo puts it back), and the kiosk tracks a
//! replayed visitor's posture and finds their clip.

mod common;

use std::path::PathBuf;

use common::{Kind, harness};
use egui::{Key, Modifiers, Pos2, vec2};
use egui_kittest::kittest::Queryable as _;

use choreo_app::gui::model::{Edit, EditCommand, MapAction};
use choreo_app::gui::tabs::compose::ComposeTab;
use choreo_app::gui::tabs::library::LibraryTab;
use choreo_app::gui::workers::characters::CharacterState;
use choreo_app::gui::workers::live_sensor::SensorStatus;
use choreo_app::gui::workers::mapping::{MapDraft, TrialState};
use choreo_app::gui::{AppAction, ChoreoApp, Screen};
use choreo_app::live_posture::SensorSpec;
use choreo_core::capture::rig::Rig;
use choreo_core::capture::studio::{Realism, Studio, StudioOptions};
use choreo_core::capture::take::record_simulated_take;
use choreo_core::skeleton::Joint;
use choreo_core::skeleton::map_file::parse_map_file;
use choreo_core::skeleton::retarget::SourcePoint;
use choreo_core::synth::{CharacterChoice, SourceClip};

const SIZE: egui::Vec2 = egui::Vec2::new(1280.0, 800.0);

fn compose(app: &ChoreoApp) -> &ComposeTab {
    app.tab::<ComposeTab>().expect("the Compose tab")
}

fn library(app: &ChoreoApp) -> &LibraryTab {
    app.tab::<LibraryTab>().expect("the Library tab")
}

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
    assert_eq!(app.harness.state().state.tab, LibraryTab::NAME);
    let first = app.harness.state().services.clips()[0].clone();
    app.harness
        .get_by_label_contains(&format!("{}   ·", first.name))
        .click();
    app.run_until("the clip to load", |a| {
        library(a).selected() == Some(first.clip_id)
            && a.services.clip_slot(first.clip_id).is_some_and(|s| {
                matches!(s, choreo_app::gui::workers::services::ClipSlot::Ready(_))
            })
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
        choreo_app::gui::AppAction::ShowTab(LibraryTab::NAME),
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
    assert_eq!(app.harness.state().state.tab, ComposeTab::NAME);

    // The default mannequin pose is searched as soon as it holds still.
    app.run_until("search results", |a| {
        !compose(a).results.is_empty() && !compose(a).search_pending()
    });
    let hit = compose(app.harness.state()).results[0].clone();
    assert!(hit.similarity_pct > 0.0 && hit.similarity_pct <= 100.0);

    // Posing the mannequin changes the query and gives new results. Every wait below runs until
    // the worker's answer for the current state arrived, never a fixed number of frames.
    let hand = app
        .harness
        .get_by_label("Front left hand handle")
        .rect()
        .center();
    app.drag(hand, hand + vec2(30.0, -90.0), 8);
    app.run_until("the new search", |a| !compose(a).search_pending());

    // Picking a result adds it to the composition.
    let hit = compose(app.harness.state()).results[0].clone();
    app.click(&format!("Add {}", hit.name));
    let doc = &app.harness.state().project.doc;
    assert_eq!(doc.clips.len(), 1);
    assert_eq!(doc.clips[0].source.clip_ref.clip_id, hit.clip_id);

    // Drawing on the canvas yields a fitted spline with control points.
    let canvas = app.harness.get_by_label("Path canvas").rect();
    let from = canvas.left_center() + vec2(canvas.width() * 0.15, 0.0);
    let via = canvas.center() + vec2(0.0, -canvas.height() * 0.25);
    let to = canvas.right_center() - vec2(canvas.width() * 0.15, -canvas.height() * 0.2);
    stroke(&mut app, &[from, via, to]);
    app.run_until("the bake", |a| {
        compose(a)
            .baked
            .as_ref()
            .is_some_and(|b| b.revision == a.project.revision)
    });
    let doc = &app.harness.state().project.doc;
    assert!(
        doc.drawn_points_m.len() >= 10,
        "raw stroke points: {}",
        doc.drawn_points_m.len()
    );
    assert!(
        doc.control_points_m.len() >= 4,
        "control points: {}",
        doc.control_points_m.len()
    );
    let curve = &compose(app.harness.state())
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
        compose(a)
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
        choreo_app::gui::workers::dbio::DbAccess::ReadOnly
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

/// Adds the first `count` library clips to the composition, one after another.
fn add_clips(app: &mut common::TestApp, count: usize) {
    let clips: Vec<_> = app.harness.state().services.clips()[..count].to_vec();
    let ctx = app.harness.ctx.clone();
    for info in &clips {
        app.harness.state_mut().perform(
            &ctx,
            AppAction::AddToComposition {
                source: SourceClip::from_summary(info),
            },
        );
    }
    app.harness.run_ok();
}

#[test]
fn dancers_in_formation_with_characters_persist_and_undo() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.click("New composition");
    add_clips(&mut app, 1);
    let robot = app
        .harness
        .state()
        .services
        .characters
        .robot()
        .expect("the shared data has RobotExpressive");

    // Three more dancers join in formation; the second becomes the robot through its picker.
    for _ in 0..3 {
        app.click("Add dancer");
    }
    let dancers = app.harness.state().project.doc.formation.dancers();
    assert_eq!(dancers.len(), 4);
    assert!(
        dancers[1..].iter().all(|d| d.offset_m.length() > 0.5),
        "new dancers stand apart from the lead: {dancers:?}"
    );
    app.click("Character of dancer 2");
    app.click("RobotExpressive");
    app.click("Mirror dancer 3");
    let ctx = app.harness.ctx.clone();
    let dancers = app.harness.state().project.doc.formation.dancers().to_vec();
    assert_eq!(dancers[1].character, robot);
    assert!(dancers[2].mirror);

    // Dragging an offset changes it continuously and undoes in one step.
    let before = app.harness.state().project.doc.formation.dancers()[3].offset_m;
    let field = app
        .harness
        .get_by_label("Dancer 4 x offset")
        .rect()
        .center();
    app.drag(field, field + vec2(60.0, 0.0), 6);
    let after = app.harness.state().project.doc.formation.dancers()[3].offset_m;
    assert!(after.x > before.x + 0.3, "x offset {before} → {after}");
    assert!(!app.harness.state().project.undo.gesture_open());
    app.harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    app.harness.run_ok();
    assert_eq!(
        app.harness.state().project.doc.formation.dancers()[3].offset_m,
        before
    );
    app.harness
        .key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    app.harness.run_ok();
    assert_eq!(
        app.harness.state().project.doc.formation.dancers()[3].offset_m,
        after
    );

    // A loaded glTF file goes through the dialog's path; the canon delay holds a dancer back.
    let robot_path = match &robot {
        CharacterChoice::Gltf { path } => path.clone(),
        CharacterChoice::Mannequin => unreachable!("the robot is a glTF file"),
    };
    let copy = app.dir.path().join("Dancer.glb");
    std::fs::copy(&robot_path, &copy).expect("copy the robot");
    app.harness.state_mut().perform(
        &ctx,
        AppAction::SetCharacterFile {
            dancer: 3,
            path: copy.clone(),
        },
    );
    let mut delayed = app.harness.state().project.doc.formation.dancers()[2].clone();
    delayed.delay_s = 0.5;
    app.harness.state_mut().perform(
        &ctx,
        AppAction::Edit(Edit::done(EditCommand::SetDancer {
            index: 2,
            dancer: delayed,
        })),
    );
    app.settle();
    assert_eq!(
        app.harness
            .state()
            .services
            .characters
            .state(&CharacterChoice::Gltf { path: copy.clone() }),
        CharacterState::Ready
    );
    app.snapshot("compose_dancers");

    // Saved and opened again, the formation is the same; removing a dancer undoes.
    let file = app.dir.path().join("formation.choreo");
    app.harness.state_mut().project.file = Some(file.clone());
    app.harness.state_mut().perform(&ctx, AppAction::Save);
    let saved = app.harness.state().project.doc.formation.dancers().to_vec();
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::Open(file.clone()));
    app.run_until("the project to open", |a| {
        a.project.file.as_deref() == Some(file.as_path())
            && !a.project.undo.can_undo()
            && a.project.doc.formation.dancers().len() == 4
    });
    assert_eq!(
        app.harness.state().project.doc.formation.dancers(),
        saved.as_slice()
    );
    let text = std::fs::read_to_string(&file).expect("the project file");
    assert!(
        text.contains("\"path\": \"Dancer.glb\""),
        "a character beside the project is stored relative to it"
    );
    app.click("Remove dancer 2");
    assert_eq!(app.harness.state().project.doc.formation.dancers().len(), 3);
    app.harness.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    app.harness.run_ok();
    assert_eq!(
        app.harness.state().project.doc.formation.dancers(),
        saved.as_slice()
    );
}

#[test]
fn autosave_is_recovered_after_a_crash() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.click("New composition");
    add_clips(&mut app, 2);
    app.click("Add dancer");
    let doc = app.harness.state().project.doc.clone();
    let autosave = app.dir.path().join("data/autosave.choreo");
    app.run_until("the autosave", |a| a.is_autosaved());
    assert!(autosave.is_file());
    // The process dies: no clean exit, the autosave stays.
    let common::TestApp {
        harness: crashed,
        dir,
    } = app;
    std::mem::forget(crashed);

    let mut app = common::harness_in(Kind::Desktop, SIZE, dir);
    app.run_until("the clip list", |a| !a.services.is_listing());
    assert!(app.harness.state().has_recovery());
    app.click("Recover unsaved work");
    app.run_until("the recovered project", |a| !a.project.doc.clips.is_empty());
    let recovered = &app.harness.state().project;
    assert_eq!(recovered.doc.clips, doc.clips);
    assert_eq!(recovered.doc.formation, doc.formation);
    assert!(recovered.is_dirty(), "recovered work is unsaved");
    assert_eq!(recovered.file, None, "saving asks where");
}

/// `count` real shared BVH files, plus a shortened variant of the first (new content) and a
/// malformed one, in a fresh folder under `dir`.
fn import_folder(dir: &std::path::Path, count: usize) -> (PathBuf, usize) {
    let data = choreo_core::shared_data::locate().expect("the shared data");
    let mut sources: Vec<PathBuf> = std::fs::read_dir(data.join("mocap/cmu-charleston"))
        .expect("the Charleston folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
        .collect();
    sources.sort();
    assert!(sources.len() >= count, "{} Charleston files", sources.len());
    let folder = dir.join(format!("import-{count}"));
    std::fs::create_dir_all(&folder).expect("the import folder");
    for source in &sources[..count] {
        let name = source.file_name().expect("a file name");
        std::fs::copy(source, folder.join(name)).expect("copy a BVH file");
    }
    // The first file's first half is motion the library does not have yet.
    let text = std::fs::read_to_string(&sources[0]).expect("a BVH file");
    let (head, motion) = text.split_once("MOTION").expect("a MOTION section");
    let lines: Vec<&str> = motion.lines().collect();
    let frames_at = lines
        .iter()
        .position(|l| l.starts_with("Frames:"))
        .expect("a frame count");
    let frames: usize = lines[frames_at]["Frames:".len()..]
        .trim()
        .parse()
        .expect("a number of frames");
    let half = frames / 2;
    let mut short = format!("{head}MOTION\n");
    for (i, line) in lines.iter().enumerate().skip(1) {
        if i == frames_at {
            short.push_str(&format!("Frames: {half}\n"));
        } else if i <= frames_at + 1 + half {
            short.push_str(line);
            short.push('\n');
        }
    }
    std::fs::write(folder.join("a-first-half.bvh"), short).expect("write the short file");
    std::fs::write(
        folder.join("z-broken.bvh"),
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n}\n",
    )
    .expect("write the broken file");
    (folder, count + 2)
}

#[test]
fn bvh_import_reports_per_file_and_can_be_cancelled() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    let before = app.harness.state().services.clips().len();
    let ctx = app.harness.ctx.clone();
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::ShowTab(LibraryTab::NAME));
    let (folder, files) = import_folder(app.dir.path(), 3);

    // What the import dialog picked goes through the same action.
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::Import(vec![folder.clone()]));
    let run = app
        .harness
        .state()
        .services
        .import()
        .expect("an import runs");
    let progress = run.progress.clone();
    app.harness.step();
    assert!(
        app.harness.query_by_label("Cancel import").is_some() || progress.counts().0 == files,
        "the progress bar shows while importing"
    );
    app.run_until("the import", |a| {
        a.services.import().is_none() && !a.services.is_listing()
    });
    assert_eq!(progress.counts(), (files, files));
    let outcomes = app.harness.state().services.last_import.clone();
    assert_eq!(outcomes.len(), files, "{outcomes:?}");
    let failed: Vec<_> = outcomes.iter().filter(|o| o.result.is_err()).collect();
    assert_eq!(failed.len(), 1, "{outcomes:?}");
    assert!(failed[0].path.ends_with("z-broken.bvh"));
    let error = failed[0].result.as_ref().unwrap_err();
    assert!(
        error.contains("line 4"),
        "the error names the line: {error}"
    );
    assert_eq!(
        app.harness.state().services.clips().len(),
        before + 1,
        "the new half clip is listed; the copies were already there"
    );
    assert!(
        app.harness
            .query_by_label_contains("Last import: 4 ok, 1 failed")
            .is_some()
    );

    // A big import stops when cancelled; files stored so far stay.
    let data = choreo_core::shared_data::locate().expect("the shared data");
    let all = vec![data.join("mocap")];
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::Import(all));
    app.harness.state().services.cancel_import();
    app.run_until("the cancelled import", |a| a.services.import().is_none());
    let outcomes = &app.harness.state().services.last_import;
    assert!(
        outcomes.len() < 51,
        "cancelled after {} of 51 files",
        outcomes.len()
    );
}

/// BVH text with every joint renamed `j01`, `j02`, … in file order: names that say nothing, so
/// only the skeleton's shape maps it, too unsure to import unseen.
fn opaque_names(text: &str) -> String {
    let (head, motion) = text.split_once("MOTION").expect("a MOTION section");
    let mut out = String::new();
    let mut joints = 0;
    for line in head.lines() {
        let trimmed = line.trim_start();
        let indent = &line[..line.len() - trimmed.len()];
        match ["ROOT ", "JOINT "]
            .into_iter()
            .find(|k| trimmed.starts_with(k))
        {
            Some(keyword) => {
                joints += 1;
                out.push_str(&format!("{indent}{keyword}j{joints:02}\n"));
            }
            None => out.push_str(&format!("{line}\n")),
        }
    }
    format!("{out}MOTION{motion}")
}

/// The mapping dialog's file and choices, once read.
fn map_draft(app: &ChoreoApp) -> Option<&MapDraft> {
    app.services.map_review().and_then(|r| r.draft())
}

/// Whether the dialog shows `file` with its choices tried.
fn map_tried(app: &ChoreoApp, file: &str) -> bool {
    map_draft(app)
        .is_some_and(|d| d.subject.path.ends_with(file) && matches!(d.trial, TrialState::Done(_)))
}

/// The standing height the dialog's trial gives, in metres.
fn trial_height_m(app: &ChoreoApp) -> f32 {
    match &map_draft(app).expect("a file in the dialog").trial {
        TrialState::Done(trial) => trial.standing_height_m,
        other => panic!("no trial: {other:?}"),
    }
}

/// Picks `point` in the dialog's combo box labelled `combo`, as a user would.
fn choose_in_dialog(app: &mut common::TestApp, combo: &str, point: &str) {
    // The last choice's trial first: until it ends, the preview may still change size.
    app.settle();
    app.click(combo);
    // The list scrolls: bring the entry into view, then click it.
    for scroll in [true, false] {
        let entry = app
            .harness
            .get_all_by_label(point)
            .last()
            .unwrap_or_else(|| panic!("no entry {point:?} in {combo:?}"));
        if scroll {
            entry.scroll_to_me();
        } else {
            entry.click();
        }
        app.harness.run_ok();
    }
}

#[test]
fn an_unsure_mapping_pauses_the_import_for_the_user_to_map_the_joints() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    let before = app.harness.state().services.clips().len();
    let ctx = app.harness.ctx.clone();
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::ShowTab(LibraryTab::NAME));
    // Subject 93's Charleston clips: as named (a preset maps them), and renamed to opaque names,
    // which the automatic mapping places by shape alone. Its long clavicles fool it: the map
    // puts the shoulders on the clavicles, so SpineShoulder sits low and the dancer comes out
    // tall. A fourth renamed file is the first half of 93_04 (new motion).
    let data = choreo_core::shared_data::locate().expect("the shared data");
    let charleston = data.join("mocap/cmu-charleston");
    let folder = app.dir.path().join("to-map");
    std::fs::create_dir_all(&folder).expect("the import folder");
    std::fs::copy(charleston.join("93_04.bvh"), folder.join("93_04.bvh")).expect("copy");
    for name in ["93_04", "93_05", "93_08"] {
        let text = std::fs::read_to_string(charleston.join(format!("{name}.bvh"))).expect("BVH");
        std::fs::write(folder.join(format!("o-{name}.bvh")), opaque_names(&text)).expect("write");
    }
    let text = std::fs::read_to_string(charleston.join("93_04.bvh")).expect("BVH");
    let (head, motion) = text.split_once("Frame Time:").expect("a frame time");
    let half: Vec<&str> = motion.lines().take(250).collect();
    let short =
        format!("{head}Frame Time:{}\n", half.join("\n")).replace("Frames: 506", "Frames: 249");
    std::fs::write(folder.join("o-93_99.bvh"), opaque_names(&short)).expect("write");

    app.harness
        .state_mut()
        .perform(&ctx, AppAction::Import(vec![folder.clone()]));
    app.run_until("the mapping dialog", |a| map_tried(a, "o-93_04.bvh"));
    // The named file imported on its own (it is the sample's clip 93_04): its height is the one
    // to match.
    let outcomes = app.harness.state().services.last_import.clone();
    assert_eq!(outcomes.len(), 1, "{outcomes:?}");
    assert!(outcomes[0].result.is_ok(), "{outcomes:?}");
    app.run_until("the clip list", |a| !a.services.is_listing());
    let height_m = |app: &common::TestApp, name: &str| {
        app.harness
            .state()
            .services
            .clips()
            .iter()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("no clip {name}"))
            .standing_height_m
    };
    let expected_m = height_m(&app, "93_04");

    // Pre-filled by the automatic mapping, with its confidence.
    let draft = map_draft(app.harness.state()).expect("the dialog's file");
    let spine_shoulder = draft.parts[Joint::SpineShoulder.index()].clone();
    assert_eq!(
        spine_shoulder,
        [
            Some(SourcePoint::Joint("j18".to_owned())),
            Some(SourcePoint::Joint("j26".to_owned()))
        ]
    );
    assert_eq!(
        app.harness
            .state()
            .services
            .map_review()
            .map(|r| r.remaining()),
        Some(3)
    );
    let node = app.harness.get_by_label("SpineShoulder point");
    assert_eq!(node.value().as_deref(), Some("j18"));
    assert!(
        app.harness
            .query_by_label("Map the joints of o-93_04.bvh")
            .is_some()
    );
    assert!(
        !app.harness
            .get_all_by_label("0.5")
            .collect::<Vec<_>>()
            .is_empty()
    );
    let unmapped_m = trial_height_m(app.harness.state());
    assert!(
        unmapped_m - expected_m > 0.03,
        "the proposal stands {unmapped_m} m, the named file {expected_m} m"
    );
    app.snapshot("map_dialog");

    // SpineShoulder halfway between the upper arms, as the cgspeed preset has it: the preview
    // follows, and the dancer stands as tall as the named file's.
    choose_in_dialog(&mut app, "SpineShoulder point", "j19");
    choose_in_dialog(&mut app, "SpineShoulder halfway to", "j27");
    app.run_until("the new trial", |a| map_tried(a, "o-93_04.bvh"));
    let mapped_m = trial_height_m(app.harness.state());
    assert!(
        (mapped_m - expected_m).abs() < 0.01,
        "{mapped_m} vs {expected_m}"
    );
    assert!(
        app.harness
            .query_by_label(&format!("Standing height {mapped_m:.2} m"))
            .is_some()
    );
    assert!(
        app.harness.query_by_label("you").is_some(),
        "the changed joint says so"
    );

    // Saving writes the map file that import --map reads (what the save dialog's pick does).
    let map_path = app.dir.path().join("charleston-map.toml");
    app.harness.state_mut().perform(
        &ctx,
        AppAction::Mapping(MapAction::SaveTo(map_path.clone())),
    );
    let saved = parse_map_file(
        &std::fs::read_to_string(&map_path).expect("the map file"),
        "x",
    )
    .expect("a valid map file");
    assert_eq!(saved.name, "charleston-map");
    assert_eq!(saved.point(Joint::SpineShoulder).to_string(), "j19+j27");
    let chosen = map_draft(app.harness.state()).unwrap().map().unwrap();
    assert_eq!(saved.points, chosen.points);

    // Import this one; the next is pre-filled afresh and skipped; the third's map is used for
    // the rest.
    app.click("Import with this map");
    app.run_until("the second file", |a| map_tried(a, "o-93_05.bvh"));
    assert_eq!(
        map_draft(app.harness.state()).unwrap().parts[Joint::SpineShoulder.index()],
        spine_shoulder
    );
    app.click("Skip file");
    app.run_until("the third file", |a| map_tried(a, "o-93_08.bvh"));
    choose_in_dialog(&mut app, "SpineShoulder point", "j19");
    choose_in_dialog(&mut app, "SpineShoulder halfway to", "j27");
    app.run_until("the third trial", |a| map_tried(a, "o-93_08.bvh"));
    app.click("Use for the remaining files");
    app.run_until("the mapped imports", |a| {
        a.services.map_review().is_none()
            && a.services.import().is_none()
            && !a.services.is_listing()
    });

    let outcomes = app.harness.state().services.last_import.clone();
    let result = |file: &str| {
        outcomes
            .iter()
            .find(|o| o.path.ends_with(file))
            .unwrap_or_else(|| panic!("no outcome for {file}: {outcomes:?}"))
            .result
            .clone()
    };
    assert_eq!(outcomes.len(), 5, "{outcomes:?}");
    for file in ["o-93_04.bvh", "o-93_08.bvh", "o-93_99.bvh"] {
        let summary = result(file).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(summary.starts_with("imported as clip"), "{file}: {summary}");
    }
    assert_eq!(
        result("o-93_05.bvh"),
        Err("skipped: no joint map chosen".to_owned())
    );
    assert_eq!(app.harness.state().services.clips().len(), before + 3);
    // The real library has them, standing as tall as the named clips of the same dancer.
    let db = choreo_core::db::MotionDb::open(
        &app.dir.path().join("choreo.sqlite"),
        choreo_core::db::OpenMode::ReadOnly,
    )
    .expect("the library");
    let stored = db.clips().expect("the clips");
    // Each next to the same motion as named (93_99 is the first half of 93_04). With the arms
    // left on the clavicles the solved skeleton differs by millimetres; the proposal's SpineShoulder
    // was 7 cm off.
    for (name, named) in [
        ("o-93_04", "93_04"),
        ("o-93_08", "93_08"),
        ("o-93_99", "93_04"),
    ] {
        let height_m = |name: &str| {
            stored
                .iter()
                .find(|c| c.name == name)
                .unwrap_or_else(|| panic!("{name} is not in the library"))
                .standing_height_m
        };
        let clip = stored.iter().find(|c| c.name == name).expect("the clip");
        assert!(
            (height_m(name) - height_m(named)).abs() < 0.015,
            "{name}: {} m vs {} m",
            height_m(name),
            height_m(named)
        );
        assert!(
            clip.notes.contains("SpineShoulder=j19+j27"),
            "{name}: {}",
            clip.notes
        );
    }
}

#[test]
fn composition_exports_as_glb() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.click("New composition");
    add_clips(&mut app, 2);
    let out = app.dir.path().join("dance.glb");
    let ctx = app.harness.ctx.clone();
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::ExportDanceTo(out.clone()));
    app.run_until("the export", |a| a.services.last_export.is_some());
    let result = app.harness.state().services.last_export.clone();
    assert_eq!(result, Some(Ok(vec![out.clone()])));
    let bytes = std::fs::read(&out).expect("the glb file");
    let gltf = gltf::Gltf::from_slice(&bytes).expect("a valid glb");
    let animation = gltf.animations().next().expect("an animation");
    assert!(animation.channels().count() > 20, "joint channels");
    assert!(gltf.skins().next().is_some(), "a skinned character");
}

#[test]
fn compose_playback_follows_the_clock_not_the_frame_rate() {
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.click("Open example project");
    app.run_until("the example's bake", |a| {
        !a.project.doc.clips.is_empty()
            && compose(a)
                .baked
                .as_ref()
                .is_some_and(|b| b.revision == a.project.revision && b.clip.is_some())
    });
    // The example opens untitled: saving must not write over the installed file.
    assert_eq!(app.harness.state().project.file, None);
    app.click("Play");
    // A slow machine: the app draws 4 frames a second (kittest's step) while the clock moves
    // 0.5 s between frames. The playhead follows the clock.
    let start_s = app.harness.ctx.input(|i| i.time);
    let before_s = compose(app.harness.state()).playback.time_s;
    for step in 1..=8 {
        app.harness.input_mut().time = Some(start_s + 0.5 * f64::from(step));
        app.harness.step();
    }
    let moved_s = compose(app.harness.state()).playback.time_s - before_s;
    assert!(
        (moved_s - 4.0).abs() < 0.02,
        "the playhead moved {moved_s} s in 4 s of clock"
    );
}

#[test]
fn a_paused_compose_tab_asks_for_no_redraws() {
    let mut app = harness(Kind::Desktop, SIZE);
    // As a user has it: previews play (the harness holds them still for snapshots).
    app.harness.state_mut().state.reduce_motion = false;
    app.run_until("the clip list", |a| !a.services.is_listing());
    app.click("Open example project");
    app.run_until("the example's bake and the search results", |a| {
        common::settled(a) && !a.project.doc.clips.is_empty() && !compose(a).results.is_empty()
    });
    // The results' previews ask for their clips only once drawn; wait for those loads too.
    app.run_until("the results' clips", |a| {
        compose(a).results.iter().all(|hit| {
            matches!(
                a.services.clip_slot(hit.clip_id),
                Some(choreo_app::gui::workers::services::ClipSlot::Ready(_))
            )
        })
    });
    let repaint_after_s = |app: &common::TestApp| {
        app.harness
            .output()
            .viewport_output
            .get(&egui::ViewportId::ROOT)
            .map_or(f64::INFINITY, |v| v.repaint_delay.as_secs_f64())
    };
    // The pointer over a result plays its preview (redraws at 30 fps) …
    let preview = app
        .harness
        .query_all_by_label_contains("Preview of")
        .next()
        .expect("a result preview")
        .rect()
        .center();
    app.harness.hover_at(preview);
    app.harness.step();
    app.harness.step();
    assert!(repaint_after_s(&app) < 0.1, "the hovered preview plays");
    // … and away from the results, with the dance paused, nothing asks to be drawn again.
    app.harness.hover_at(Pos2::new(1270.0, 790.0));
    for _ in 0..3 {
        app.harness.step();
    }
    let idle_s = repaint_after_s(&app);
    assert!(
        idle_s > 1.0,
        "redraw requested after {idle_s} s while nothing changes"
    );
}

#[test]
fn capture_tab_records_a_simulated_take_and_replays_it() {
    use choreo_app::gui::tabs::capture::CaptureTab;
    let mut app = harness(Kind::Desktop, SIZE);
    app.run_until("the clip list", |a| !a.services.is_listing());
    let ctx = app.harness.ctx.clone();
    app.harness
        .state_mut()
        .perform(&ctx, AppAction::ShowTab(CaptureTab::NAME));
    app.harness
        .state_mut()
        .tab_mut::<CaptureTab>()
        .expect("the Capture tab")
        .settings
        .take_s = 0.5;
    app.harness.run_ok();
    assert_eq!(
        app.harness
            .state()
            .tab::<CaptureTab>()
            .unwrap()
            .rig
            .sensors
            .len(),
        12,
        "the hexagonal studio: an RGB camera above a ToF sensor at six positions"
    );
    app.click("Record take");
    app.run_until("the take to record and replay", |a| {
        let capture = a.tab::<CaptureTab>().unwrap();
        !capture.is_recording()
            && capture
                .replayed_frames()
                .is_some_and(|f| f.frames.iter().all(Option::is_some))
    });
    let capture = app.harness.state().tab::<CaptureTab>().unwrap();
    let take = capture.replayed_take().unwrap().to_path_buf();
    assert_eq!(
        take,
        app.dir.path().join("data/takes/05_05-hex6-1"),
        "the first take of the clip on the rig"
    );
    let frames = capture.replayed_frames().unwrap();
    // Six RGB-D positions: a colour and a depth stream each, every one with a frame.
    assert_eq!(frames.streams.len(), 12);
    assert_eq!(
        frames
            .streams
            .iter()
            .filter(|s| s.channel == choreo_core::sensors::Channel::Depth)
            .count(),
        6
    );
    let depth_returns: usize = frames
        .frames
        .iter()
        .flatten()
        .filter_map(|f| match &f.image {
            choreo_core::sensors::FrameImage::Depth(d) => {
                Some(d.iter().filter(|&&v| v > 0).count())
            }
            choreo_core::sensors::FrameImage::Colour(_) => None,
        })
        .sum();
    assert!(depth_returns > 10_000, "{depth_returns} depth returns");
    // The take is listed, and each sensor's images are shown.
    assert!(app.harness.query_by_label_contains("hex6").is_some());
    assert!(
        app.harness
            .query_all_by_label_contains(" depth image")
            .count()
            >= 6
    );
    app.snapshot("capture");

    // Tracked by Choreo's tracker with the library's pose prior (the take's own clip left out),
    // and per sensor too, and scored against the simulation's truth.
    app.click_in_view("Per-sensor skeletons");
    app.click_in_view("Database pose prior");
    app.click_in_view("Track take");
    app.run_until("the take to be tracked", |a| {
        a.tab::<CaptureTab>().unwrap().tracking().is_some()
    });
    let analysis = app
        .harness
        .state()
        .tab::<CaptureTab>()
        .unwrap()
        .tracking()
        .unwrap();
    assert_eq!(
        analysis.tracked.tracked(),
        analysis.tracked.moments.len(),
        "registered from the T-pose and never lost"
    );
    let scores = &analysis
        .scores
        .as_ref()
        .expect("a simulated take is scored")
        .scores;
    let head = scores.group(&[choreo_core::skeleton::Joint::Head]);
    assert!(
        (14..=16).contains(&head.frames),
        "0.5 s of clip: {} frames",
        head.frames
    );
    assert!(
        head.within_pct(1) >= 80.0,
        "head within 10 cm: {} %",
        head.within_pct(1)
    );
    assert!(
        app.harness
            .query_by_label_contains("Mean per-joint error")
            .is_some()
    );
    // Each ToF sensor tracked on its own, fused by eq. 8 and scored beside the one fit.
    let per_sensor = analysis
        .tracked
        .per_sensor
        .as_ref()
        .expect("tracked per sensor");
    assert_eq!(
        per_sensor.sensors,
        [0, 2, 4, 6, 8, 10],
        "the six ToF sensors"
    );
    let fused = &analysis
        .fused_scores
        .as_ref()
        .expect("the fusion scored")
        .scores;
    assert!(
        fused.mpjpe_m() < 0.3,
        "fused per-joint error {} m",
        fused.mpjpe_m()
    );
    let hips_m = analysis
        .truth
        .as_ref()
        .and_then(|t| choreo_core::capture::eval::truth_at(t, 1.9))
        .expect("the truth mid-clip")[choreo_core::skeleton::Joint::SpineBase.index()];
    // The error plot is in view under the transport at 1280×800, without scrolling.
    let legend = app.harness.get_by_label("fused (eq. 8), mean").rect();
    assert!(
        legend.max.y <= SIZE.y && legend.min.x >= 0.0,
        "the error plot's legend at {legend:?}"
    );
    // Mid-clip, close up and without the point cloud: the one fit (by confidence), each
    // sensor's skeleton in its station's colour and their fusion stand beside the true one.
    app.click("point cloud");
    let capture = app.harness.state_mut().tab_mut::<CaptureTab>().unwrap();
    capture.playback.time_s = 1.9;
    capture.settings.stage.camera.target_m = hips_m;
    capture.settings.stage.camera.distance_m = 2.5;
    app.snapshot("capture-tracked");

    // Archived as a Ballet clip in the real library.
    app.click_in_view("category");
    app.click("Ballet");
    app.click_in_view("Archive as clip");
    app.run_until("the archived clip to be listed", |a| {
        a.services
            .clips()
            .iter()
            .any(|c| c.name == "05_05-hex6-1" && c.category.label() == "Ballet")
    });
}

/// The visitor: 60_01 (Latin) frame 763, approached over 1 s and held for 2.5 s, seen by one
/// Kinect with depth only (the kiosk opens no colour stream).
fn record_visitor(dir: &std::path::Path) -> std::path::PathBuf {
    let db = choreo_app::user_data::open_read_only(&common::sample_dir().join("choreo.sqlite"))
        .expect("the sample database");
    let summary = db.find_clip("60_01").expect("a sample clip");
    let clip = db.load_clip(summary.clip_id).expect("its frames");
    let mut rig = Rig::preset("kinect1").expect("the kiosk rig");
    rig.sensors[rig.front].colour = None;
    rig.sensors[rig.front].colour_from_depth = None;
    let options = StudioOptions {
        realism: Realism::IDEAL,
        registration_s: 1.0,
        ..StudioOptions::default()
    };
    let studio = Studio::visitor(&rig, &clip, 763, 2.5, options).expect("a studio");
    let take = dir.join("visitor");
    record_simulated_take(&studio, &rig, &take, &mut |_, _| {}).expect("the recorded visitor");
    take
}

#[test]
fn the_kiosk_tracks_a_replayed_visitor_and_finds_their_clip() {
    let dir = tempfile::tempdir().expect("temp dir");
    let take = record_visitor(dir.path());
    let mut app = common::harness_with_sensor(Kind::Kiosk, SIZE, Some(SensorSpec::Take(take)));
    // Stepping up to the sensor starts the session, as touching the screen would.
    app.run_until("the visitor to start a session", |a| {
        a.screen == Screen::Tabs
    });
    app.run_until("the replay to end", |a| {
        compose(a)
            .sensor_view()
            .is_some_and(|v| v.status == SensorStatus::Ended)
    });
    let tab = compose(app.harness.state());
    assert_eq!(tab.sensor_postures(), 1, "one held pose, searched once");
    app.run_until("the search", |a| !compose(a).search_pending());
    let results = &compose(app.harness.state()).results;
    let names: Vec<&str> = results.iter().map(|r| r.name.as_str()).collect();
    assert!(
        names.iter().take(5).any(|n| *n == "60_01"),
        "the visitor's clip among the first five: {names:?}"
    );
    let kiosk = app.harness.state().kiosk.as_ref().expect("kiosk mode");
    assert!(!kiosk.attract, "no attract loop while a visitor is in view");
    app.snapshot("kiosk-sensor");
}
