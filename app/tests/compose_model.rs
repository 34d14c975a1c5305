//! One composition model: the app and `choreo compose` bake a project the same way, bit for
//! bit, and `choreo compose` exports every dancer of a formation the app shows.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Parser as _;

use choreo_app::cli::{Cli, compose::bake_project};
use choreo_app::gui::model::{Edit, EditCommand, ProjectSession};
use choreo_app::gui::workers::bake::{BakeWorker, Baked};
use choreo_app::gui::workers::dbio::{Catalog, DbAccess};
use choreo_app::gui::workers::project_io;
use choreo_app::user_data::{open_read_only, robot_character};
use choreo_core::synth::{CharacterChoice, Dancer};

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn sample_db() -> PathBuf {
    repository().join("sample-db/choreo.sqlite")
}

fn example_project() -> PathBuf {
    repository().join("sample-db/example.choreo")
}

/// The app's bake worker's answer for `session` at its revision.
fn app_bake(worker: &BakeWorker, session: &ProjectSession) -> Baked {
    worker.request(session.revision, &session.doc);
    let started = Instant::now();
    loop {
        if let Some(result) = worker.poll() {
            let baked = result.expect("the app's bake");
            if baked.revision == session.revision {
                return baked;
            }
        }
        assert!(
            started.elapsed() < Duration::from_secs(180),
            "the bake worker did not answer"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn the_app_and_the_command_line_bake_the_same_dance() {
    let db = open_read_only(&sample_db()).unwrap();
    let catalog = Catalog {
        db_path: sample_db(),
        clips: Vec::new(),
    };
    // The project as the app opens it, baked by the app's long-lived (incremental) worker.
    let project = project_io::load(&example_project(), &catalog).unwrap();
    let mut session = ProjectSession::from_doc(project, None);
    let worker =
        BakeWorker::spawn(&egui::Context::default(), sample_db(), DbAccess::ReadOnly).unwrap();
    let in_app = app_bake(&worker, &session);
    let (_, _, _, from_cli) = bake_project(&db, &example_project()).unwrap();
    let in_app_clip = in_app.clip.expect("a dance");
    assert_eq!(in_app_clip.frame_count(), from_cli.clip.frame_count());
    assert!(*in_app_clip == from_cli.clip, "the first bake differs");

    // Edited in the app (re-baked incrementally), saved, then baked afresh by the command line.
    session.apply(Edit::done(EditCommand::MoveClip {
        index: 2,
        start_s: session.doc.clips[2].start_s + 0.4,
    }));
    let moved = session.doc.control_points_m[3] + glam::Vec2::new(0.3, -0.2);
    session.apply(Edit::done(EditCommand::MoveControlPoint {
        index: 3,
        to_m: moved,
    }));
    let edited = app_bake(&worker, &session);
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("edited.choreo");
    project_io::save(&file, &session.doc).unwrap();
    let (reloaded, _, _, from_cli) = bake_project(&db, &file).unwrap();
    assert_eq!(
        reloaded, session.doc,
        "the saved project reads back unchanged"
    );
    assert!(
        *edited.clip.expect("a dance") == from_cli.clip,
        "the edited bake differs"
    );
    assert!(*in_app_clip != from_cli.clip, "the edits changed nothing");
}

#[test]
fn a_formation_of_three_exports_every_dancer() {
    let dir = tempfile::tempdir().unwrap();
    let db = open_read_only(&sample_db()).unwrap();
    // The example with two dancers added, as the app's dancers panel adds them: the robot
    // mirrored on one side, a mannequin in canon on the other.
    let mut project = choreo_core::synth::project::load(&example_project(), &db).unwrap();
    let robot = robot_character(&dir.path().join("data")).unwrap();
    project.apply(EditCommand::AddDancer {
        character: CharacterChoice::Gltf {
            path: robot.clone(),
        },
    });
    project.apply(EditCommand::AddDancer {
        character: CharacterChoice::Mannequin,
    });
    let dancers = project.formation.dancers().to_vec();
    project.apply(EditCommand::SetDancer {
        index: 1,
        dancer: Dancer {
            mirror: true,
            ..dancers[1].clone()
        },
    });
    project.apply(EditCommand::SetDancer {
        index: 2,
        dancer: Dancer {
            delay_s: 1.0,
            ..dancers[2].clone()
        },
    });
    let project_file = dir.path().join("trio.choreo");
    choreo_core::synth::project::save(&project_file, &project).unwrap();

    let compose = |out: &Path| {
        let cli = Cli::parse_from([
            "choreo",
            "--db",
            sample_db().to_str().unwrap(),
            "compose",
            project_file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let mut report = Vec::new();
        choreo_app::cli::run(&cli, &mut report).unwrap();
        String::from_utf8(report).unwrap()
    };
    let glb = dir.path().join("trio.glb");
    let report = compose(&glb);
    assert!(report.contains("3 dancer(s)"), "{report}");
    assert!(report.contains("dancer 2: RobotExpressive"), "{report}");
    let (document, buffers, _) = gltf::import(&glb).unwrap();
    assert_eq!(document.skins().count(), 3);
    let animation = document.animations().next().unwrap();
    // Each armature is animated: every skin's root joint has a rotation track, and the canon
    // dancer's track is a second (30 frames) longer than the lead's.
    let track_frames: Vec<usize> = document
        .skins()
        .map(|skin| {
            let root = skin.joints().next().unwrap().index();
            let channel = animation
                .channels()
                .find(|c| c.target().node().index() == root)
                .expect("a root track");
            channel
                .reader(|b| Some(&buffers[b.index()]))
                .read_inputs()
                .unwrap()
                .count()
        })
        .collect();
    assert_eq!(track_frames[0], track_frames[1]);
    assert_eq!(track_frames[2], track_frames[0] + 30);

    let bvh = dir.path().join("trio.bvh");
    let report = compose(&bvh);
    let heights_m: Vec<f32> = ["trio.bvh", "trio-dancer2.bvh", "trio-dancer3.bvh"]
        .iter()
        .map(|name| {
            let file = dir.path().join(name);
            assert!(report.contains(&file.display().to_string()), "{report}");
            let (clip, _) = choreo_core::io::bvh::import_file(
                &file,
                &choreo_core::io::bvh::ImportOptions::default(),
            )
            .unwrap();
            clip.skeleton.standing_height_m()
        })
        .collect();
    // The same dancer three times: mirroring swaps sides, never the size.
    assert!(heights_m[0] > 1.2, "{heights_m:?}");
    assert!(
        heights_m.iter().all(|h| (h - heights_m[0]).abs() < 1e-3),
        "{heights_m:?}"
    );
    blender_check(&glb);
}

/// Where Blender is installed, it must import the `.glb` with three animated armatures.
fn blender_check(glb: &Path) {
    let Ok(blender) = which("blender") else {
        eprintln!("skipping the Blender import check: blender is not installed");
        return;
    };
    let script = tempfile::NamedTempFile::with_suffix(".py").expect("a script file");
    // Blender 3.4's glTF importer still uses `numpy.bool`, which NumPy 1.24 removed.
    std::fs::write(
        script.path(),
        "import bpy, sys, numpy\n\
         if not hasattr(numpy, 'bool'):\n\
         \x20   numpy.bool = bool\n\
         bpy.ops.wm.read_factory_settings(use_empty=True)\n\
         bpy.ops.import_scene.gltf(filepath=sys.argv[sys.argv.index('--') + 1])\n\
         bpy.context.scene.frame_set(1)\n\
         for o in bpy.data.objects:\n\
         \x20   if o.type == 'ARMATURE':\n\
         \x20       a = o.animation_data.action if o.animation_data else None\n\
         \x20       root = o.matrix_world @ o.pose.bones[0].head\n\
         \x20       print('ARMATURE', root.x, root.y, root.z, 'ANIMATED' if a and len(a.fcurves) > 0 else 'STILL')\n",
    )
    .expect("the Blender script");
    let output = std::process::Command::new(blender)
        .args(["--background", "--factory-startup", "--python"])
        .arg(script.path())
        .arg("--")
        .arg(glb)
        .output()
        .expect("Blender runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let armatures: Vec<(glam::Vec3, bool)> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("ARMATURE "))
        .map(|l| {
            let fields: Vec<&str> = l.split_whitespace().collect();
            let at: Vec<f32> = fields[..3]
                .iter()
                .map(|v| v.parse().expect("a coordinate"))
                .collect();
            (
                glam::Vec3::new(at[0], at[1], at[2]),
                fields[3] == "ANIMATED",
            )
        })
        .collect();
    assert_eq!(armatures.len(), 3, "Blender's import:\n{stdout}");
    assert!(armatures.iter().all(|a| a.1), "Blender's import:\n{stdout}");
    // In place: each dancer stands apart from the others, as in the app's formation.
    for (i, a) in armatures.iter().enumerate() {
        for b in &armatures[i + 1..] {
            assert!(a.0.distance(b.0) > 0.5, "Blender's import:\n{stdout}");
        }
    }
    eprintln!("Blender 3 armatures, roots at frame 1: {armatures:?}");
}

fn which(program: &str) -> Result<PathBuf, ()> {
    std::env::var_os("PATH")
        .iter()
        .flat_map(std::env::split_paths)
        .map(|dir| dir.join(program))
        .find(|p| p.is_file())
        .ok_or(())
}
