//! `choreo capture …` and `choreo take …` as real processes on real clips: a simulated take of a
//! database clip, and a recording of a shared BVH file killed mid-take that still replays.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use choreo_core::capture::take::{CheckDepth, TakeReplay, check_take};

fn sample_db() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite")
}

fn choreo(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_choreo"))
        .arg("--db")
        .arg(sample_db())
        .args(args)
        .env_remove("CHOREO_DB")
        .output()
        .expect("the choreo binary runs")
}

fn text(output: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        output.status,
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}

fn path_str(path: &Path) -> &str {
    path.to_str().expect("UTF-8 temp path")
}

fn replayed_frames(take: &Path) -> usize {
    let mut replay = TakeReplay::open(take).expect("the take opens");
    let mut frames = 0;
    while replay.next_take_frame().expect("frames replay").is_some() {
        frames += 1;
    }
    frames
}

#[test]
fn simulate_a_database_clip_then_inspect_and_check_the_take() {
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take");
    let output = choreo(&[
        "capture",
        "simulate",
        "--clip",
        "93_04",
        "--rig",
        "kinect1",
        "--seconds",
        "0.2",
        "--registration",
        "0",
        "--realism",
        "full,-low_light",
        "--costume",
        "skirt",
        "--out",
        path_str(&take),
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let report = text(&output);
    assert!(
        report.contains("depth 512×424") && report.contains("frames/s per core"),
        "{report}"
    );
    assert!(
        report.contains("realism ideal,depth_noise,flying_pixels"),
        "{report}"
    );

    let output = choreo(&["take", "info", path_str(&take)]);
    assert!(output.status.success(), "{}", text(&output));
    let info = text(&output);
    for expected in [
        "clip 93_04",
        "costume skirt",
        "rig kinect1",
        "kinect   depth",
        "kinect   colour",
        "truth.json",
    ] {
        assert!(info.contains(expected), "{expected:?} in {info}");
    }
    let output = choreo(&["take", "check", path_str(&take)]);
    assert!(
        output.status.success() && text(&output).contains("all 2 streams whole"),
        "{}",
        text(&output)
    );
    assert_eq!(replayed_frames(&take), 12);

    // Bad input is named, not panicked on.
    let output = choreo(&[
        "capture",
        "simulate",
        "--clip",
        "93_04",
        "--rig",
        "hex7",
        "--out",
        path_str(&take),
    ]);
    assert!(
        !output.status.success()
            && text(&output).contains("\"hex7\" is neither a rig preset (hex6, budget4, kinect1)"),
        "{}",
        text(&output)
    );
    let output = choreo(&[
        "capture",
        "simulate",
        "--clip",
        "93_04",
        "--rig",
        "kinect1",
        "--out",
        path_str(&take),
    ]);
    assert!(
        !output.status.success() && text(&output).contains("already exists"),
        "{}",
        text(&output)
    );
    let output = choreo(&["take", "info", path_str(dir.path())]);
    assert!(
        !output.status.success() && text(&output).contains("take.toml"),
        "{}",
        text(&output)
    );
}

#[test]
fn a_simulated_take_is_scored_against_its_truth_with_plots() {
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take");
    let output = choreo(&[
        "capture",
        "simulate",
        "--clip",
        "93_04",
        "--rig",
        "budget4",
        "--seconds",
        "0.5",
        "--registration",
        "0.4",
        "--realism",
        "ideal",
        "--out",
        path_str(&take),
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let report_dir = dir.path().join("report");
    let output = choreo(&[
        "capture",
        "eval",
        "--take",
        path_str(&take),
        "--tracker",
        "choreo,average,paper",
        "--calibrate",
        "--json",
        "--out",
        path_str(&report_dir),
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    let json_end = stdout.rfind('}').expect("a JSON report");
    let report: serde_json::Value = serde_json::from_str(&stdout[..=json_end]).expect("valid JSON");
    assert_eq!(report["rig"], "budget4");
    let rows = report["rows"].as_array().expect("rows");
    // Swing and overall, for each of the three pipelines.
    assert_eq!(rows.len(), 6, "{report}");
    let overall = rows
        .iter()
        .find(|r| r["tracker"] == "choreo" && r["category"] == "overall")
        .expect("Choreo's overall row");
    let head = overall["joints"]["head"]["within_10cm_pct"]
        .as_f64()
        .unwrap();
    assert!(head >= 90.0, "head within 10 cm: {head} %");
    let frames = overall["joints"]["head"]["frames"].as_u64().unwrap();
    assert!(
        (14..=16).contains(&frames),
        "0.5 s of clip at 30 fps: {frames}"
    );
    // The paper's tracker read the take's colour and followed the dancer.
    let paper = rows
        .iter()
        .find(|r| r["tracker"] == "paper" && r["category"] == "overall")
        .expect("the paper's overall row");
    let paper_head = paper["joints"]["head"]["within_10cm_pct"].as_f64().unwrap();
    assert!(
        paper_head >= 80.0,
        "paper's head within 10 cm: {paper_head} %"
    );
    assert_eq!(
        report["paper_particles_layers"],
        serde_json::json!([200, 3])
    );
    for variant in ["choreo", "average", "paper"] {
        let png = std::fs::read(report_dir.join(format!("93_04-{variant}.png"))).expect("a plot");
        assert!(
            png.starts_with(b"\x89PNG") && png.len() > 10_000,
            "{variant}: {} bytes",
            png.len()
        );
    }
    let text_report = std::fs::read_to_string(report_dir.join("report.txt")).unwrap();
    assert!(
        text_report.contains("paper (Table 2)") && text_report.contains("89.5"),
        "{text_report}"
    );

    // The same take tracked into a clip, written as BVH and archived by category.
    let db = dir.path().join("archive.sqlite");
    std::fs::copy(sample_db(), &db).unwrap();
    let bvh = dir.path().join("tracked.bvh");
    let output = Command::new(env!("CARGO_BIN_EXE_choreo"))
        .arg("--db")
        .arg(&db)
        .args([
            "capture",
            "track",
            path_str(&take),
            "--out",
            path_str(&bvh),
            "--archive",
            "--category",
            "swing",
            "--name",
            "tracked-93_04",
            // The archive's own pose prior, 93_04 itself left out.
            "--prior",
        ])
        .env_remove("CHOREO_DB")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", text(&output));
    assert!(
        text(&output).contains("Archived as clip"),
        "{}",
        text(&output)
    );
    let (clip, _) = choreo_core::io::bvh::import_file(
        &bvh,
        &choreo_core::io::bvh::ImportPreset::Standard.options(),
    )
    .expect("the tracked BVH imports again");
    assert_eq!(clip.fps, 30.0);
    assert!(
        (14..=16).contains(&clip.frame_count()),
        "{} frames",
        clip.frame_count()
    );
    let archive =
        choreo_core::db::MotionDb::open(&db, choreo_core::db::OpenMode::ReadOnly).unwrap();
    let stored = archive.find_clip("tracked-93_04").expect("archived");
    assert_eq!(stored.category.label(), "Swing");
    let truth = choreo_core::capture::take::read_truth(&take).unwrap();
    let tracked = archive.load_clip(stored.clip_id).unwrap();
    assert!(
        tracked.meta.notes.contains("with the database pose prior"),
        "{}",
        tracked.meta.notes
    );
    // The dancer registered from the T-pose stands within 10 cm of the performer's height.
    let performer = archive.find_clip("93_04").unwrap();
    assert!(
        (tracked.skeleton.standing_height_m() - performer.standing_height_m).abs() < 0.1,
        "{} m vs {} m",
        tracked.skeleton.standing_height_m(),
        performer.standing_height_m
    );
    assert_eq!(truth.clip, "93_04");

    // A take without its truth cannot be scored, and says so.
    std::fs::remove_file(take.join("truth.json")).unwrap();
    let output = choreo(&["capture", "eval", "--take", path_str(&take)]);
    assert!(
        !output.status.success() && text(&output).contains("no ground truth"),
        "{}",
        text(&output)
    );
}

#[test]
fn a_killed_recording_opens_replays_and_repairs() {
    let clip = choreo_core::shared_data::locate()
        .expect("shared data folder")
        .join("mocap/cmu-charleston/93_05.bvh");
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_choreo"))
        .args([
            "capture",
            "simulate",
            "--clip",
            path_str(&clip),
            "--rig",
            "hex6",
            "--seconds",
            "60",
            "--out",
            path_str(&take),
        ])
        .env_remove("CHOREO_DB")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("the recorder starts");
    // Kill it once every stream has a few frames: mid-take, most likely mid-write.
    let streams = take.join("streams");
    let size = |name: &str| std::fs::metadata(streams.join(name)).map_or(0, |m| m.len());
    let started = Instant::now();
    loop {
        let tofs = (1..=6).all(|i| size(&format!("tof{i}.depth.frames")) > 20_000);
        if tofs && size("rgb6.colour.frames") > 2_000_000 {
            break;
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "the recorder made no progress"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the recorder ended before it was killed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().expect("SIGKILL the recorder");
    child.wait().unwrap();

    let frames = replayed_frames(&take);
    let check = check_take(&take, CheckDepth::Decode).unwrap();
    assert!(
        check.replays(),
        "{:?}",
        check.streams.iter().map(|s| &s.damage).collect::<Vec<_>>()
    );
    let whole: u64 = check.streams.iter().map(|s| s.frames).sum();
    assert_eq!(frames as u64, whole);
    assert!(
        check.streams.iter().all(|s| s.frames >= 1),
        "every stream recorded a frame"
    );
    assert!(check.streams[0].info.sensor == "tof1" && check.meta.source.clip == "93_05");

    let output = choreo(&["take", "check", path_str(&take), "--repair"]);
    assert!(output.status.success(), "{}", text(&output));
    assert!(check_take(&take, CheckDepth::Decode).unwrap().is_clean());
    assert_eq!(
        replayed_frames(&take),
        frames,
        "repair keeps every whole frame"
    );
}

#[test]
fn calibrate_brings_a_miscalibrated_hex6_take_closer_to_its_truth() {
    use choreo_core::capture::rig::Rig;
    use choreo_core::capture::take::read_truth;
    use choreo_core::capture::unify::pose_difference;

    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take");
    let output = choreo(&[
        "capture",
        "simulate",
        "--clip",
        "93_04",
        "--rig",
        "hex6",
        "--seconds",
        "1.5",
        "--registration",
        "0.6",
        "--realism",
        "full",
        "--seed",
        "3",
        "--out",
        path_str(&take),
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let corrected_path = dir.path().join("rig.toml");
    let output = choreo(&[
        "capture",
        "calibrate",
        path_str(&take),
        "--out",
        path_str(&corrected_path),
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("tof2") && stdout.contains("correction"),
        "{stdout}"
    );
    assert!(stdout.contains("vs truth"), "{stdout}");
    assert!(stdout.contains("levelled on its floor"), "{stdout}");
    let tof2 = stdout
        .lines()
        .find(|l| l.contains("tof2") && l.contains("correction"))
        .unwrap_or_default();
    assert!(tof2.contains("levelled on its floor"), "{tof2}");
    assert!(
        stdout.contains("placed on the stage by every sensor's rig-file pose"),
        "{stdout}"
    );
    // Each station's colour camera aligned with its depth sensor, against the truth.
    for station in 1..=6 {
        let line = stdout
            .lines()
            .find(|l| l.contains(&format!("rgb{station}     aligned with tof{station}")))
            .unwrap_or_else(|| panic!("rgb{station} aligned: {stdout}"));
        assert!(line.contains("vs truth at the stage centre"), "{line}");
    }
    // The written rig against the studio's truth: the front sensor levelled on its floor (a
    // point of the floor under the dancer lies nearer y = 0), the others in the front sensor's
    // frame nearer their true poses.
    let nominal = Rig::load(&take.join("rig.toml")).unwrap();
    let corrected = Rig::load(&corrected_path).unwrap();
    let truth = read_truth(&take).unwrap();
    let front = nominal.front;
    let floor_height_m = |rig: &Rig| {
        let in_sensor = truth.sensors[front]
            .world_from_sensor
            .inverse()
            .transform_point(glam::Vec3::new(0.3, 0.0, 0.2));
        rig.sensors[front]
            .world_from_sensor
            .transform_point(in_sensor)
            .y
            .abs()
    };
    assert!(
        floor_height_m(&corrected) < 0.5 * floor_height_m(&nominal),
        "floor {} m off levelled, {} m in the rig file",
        floor_height_m(&corrected),
        floor_height_m(&nominal)
    );
    let relative = |rig: &Rig, i: usize| {
        rig.sensors[front]
            .world_from_sensor
            .inverse()
            .then(&rig.sensors[i].world_from_sensor)
    };
    let mut depth_sensors = 0;
    for (i, sensor) in nominal.sensors.iter().enumerate() {
        if i == front || sensor.depth.is_none() {
            continue;
        }
        depth_sensors += 1;
        let true_pose = truth.sensors[front]
            .world_from_sensor
            .inverse()
            .then(&truth.sensors[i].world_from_sensor);
        let (t0, r0) = pose_difference(&relative(&nominal, i), &true_pose);
        let (t1, r1) = pose_difference(&relative(&corrected, i), &true_pose);
        assert!(
            t1 < t0 && r1 < r0,
            "{}: {t0} m {r0} rad → {t1} m {r1} rad",
            sensor.name
        );
    }
    assert_eq!(depth_sensors, 5);
}

#[test]
fn kiosk_eval_tracks_simulated_visitors_and_searches_their_postures() {
    let output = choreo(&[
        "capture",
        "kiosk-eval",
        "--clips",
        "93_04,60_01",
        "--realism",
        "ideal",
        "--json",
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).expect("a JSON report");
    let rows = report["rows"].as_array().expect("rows");
    let labels: Vec<&str> = rows.iter().filter_map(|r| r["label"].as_str()).collect();
    assert_eq!(
        labels,
        [
            "true posture (the search's bound)",
            "tracked, averaged over the hold",
            "tracked + database pose proposals",
            "… searched doubting one hand (kiosk)"
        ]
    );
    for row in rows {
        assert_eq!(row["postures"], 2, "one visitor per clip: {row}");
    }
    // Each visitor is listed with where their clip ranked as the kiosk searches.
    let visitors = report["visitors"].as_array().expect("visitors");
    let clips: Vec<&str> = visitors.iter().filter_map(|v| v["clip"].as_str()).collect();
    assert_eq!(clips, ["93_04", "60_01"]);
    for v in visitors {
        assert!(
            v["kiosk_rank"].as_u64().is_some_and(|r| r <= 5),
            "an ideal sensor's visitor finds their clip: {v}"
        );
    }
    assert_eq!(rows[3]["top5"], 2);
    // The true postures find their clips; the tracked ones are held and scored.
    assert_eq!(rows[0]["top5"], 2);
    assert_eq!(
        rows[2]["tracked"], 2,
        "both visitors tracked to a held pose"
    );
    assert!(
        report["tracking_ms_per_frame"]
            .as_f64()
            .is_some_and(|ms| ms > 0.0)
    );
}

#[test]
fn kiosk_eval_replays_the_visitors_asked_for() {
    let output = choreo(&[
        "capture",
        "kiosk-eval",
        "--visitor",
        "60_01:763",
        "--realism",
        "ideal",
        "--json",
    ]);
    assert!(output.status.success(), "{}", text(&output));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).expect("a JSON report");
    let visitors = report["visitors"].as_array().expect("visitors");
    assert_eq!(visitors.len(), 1, "{visitors:?}");
    assert_eq!(visitors[0]["clip"], "60_01");
    assert_eq!(visitors[0]["frame"], 763);
    let bad = choreo(&["capture", "kiosk-eval", "--visitor", "60_01"]);
    assert!(!bad.status.success());
    assert!(text(&bad).contains("is not CLIP:FRAME"), "{}", text(&bad));
}
