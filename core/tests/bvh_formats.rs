//! BVH variants real tools write: other units, Z up, other skeletons and names, and options.

use choreo_core::io::bvh::{
    self, AutoMapError, BvhFile, BvhJoint, Channel, ConvertError, ExportOptions, ImportOptions,
    ImportStrError, Units, UpAxis,
};
use choreo_core::motion::Clip;
use choreo_core::shared_data;
use choreo_core::skeleton::Joint;
use glam::Vec3;

/// A real canonical clip: the first Charleston take, as imported.
fn charleston() -> Clip {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    let path = dir.join("mocap/cmu-charleston/93_04.bvh");
    bvh::import_file(
        &path,
        &choreo_core::db::sample::shared_file_preset(&path).options(),
    )
    .expect("the shared clip imports")
    .0
}

fn worst_distance_m(a: &Clip, b: &Clip) -> f32 {
    assert_eq!(a.frame_count(), b.frame_count());
    (0..a.frame_count())
        .flat_map(|f| {
            let (p, q) = (a.joint_positions(f), b.joint_positions(f));
            (0..p.len()).map(move |j| p[j].distance(q[j]))
        })
        .fold(0.0, f32::max)
}

#[test]
fn units_and_up_axis_are_detected_and_undone() {
    let clip = charleston();
    for (units, up_axis) in [
        (Units::Centimetres, UpAxis::Z),
        (Units::Millimetres, UpAxis::Y),
        (Units::Inches, UpAxis::Z),
        (Units::Metres, UpAxis::Z),
    ] {
        let file = bvh::from_clip(&clip, &ExportOptions { units, up_axis });
        let (again, report) = bvh::import_str(
            &bvh::to_text(&file),
            "again",
            "memory",
            &ImportOptions::default(),
        )
        .unwrap();
        assert_eq!((report.units, report.up_axis), (units, up_axis));
        assert!(report.units_detected);
        let worst = worst_distance_m(&clip, &again);
        assert!(worst < 1e-4, "{units:?} {up_axis:?}: off by {worst} m");
    }
    // Stated units win over detection.
    let file = bvh::from_clip(&clip, &ExportOptions::default());
    let options = ImportOptions {
        units: Units::Centimetres,
        ..ImportOptions::default()
    };
    let (small, report) = bvh::import_str(&bvh::to_text(&file), "c", "m", &options).unwrap();
    assert!(!report.units_detected);
    assert!(
        (small.skeleton.standing_height_m() - 0.01 * clip.skeleton.standing_height_m()).abs()
            < 1e-4
    );
}

#[test]
fn names_match_ignoring_case_punctuation_and_namespaces() {
    let clip = charleston();
    let mut file = bvh::from_clip(&clip, &ExportOptions::default());
    for joint in &mut file.joints {
        joint.name = format!("rig:{}", joint.name.to_uppercase());
    }
    let (again, report) = bvh::import_str(
        &bvh::to_text(&file),
        "again",
        "memory",
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(report.retarget_map, "kinect");
    assert!(worst_distance_m(&clip, &again) < 1e-4);
}

/// Name, parent, offset (cm), End Site (cm).
type Bone = (&'static str, Option<usize>, [f32; 3], Option<[f32; 3]>);

/// A skeleton with bvh_anim's mocapbank names and layout (19 joints, arms hanging down at rest,
/// hands, feet and head top as End Sites, Z X Y channel order, centimetres), with its own
/// proportions and a made-up dance of sinusoids.
fn mocapbank_like(frames: usize) -> BvhFile {
    let rot = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let root = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Zrotation,
        Channel::Xrotation,
        Channel::Yrotation,
    ];
    let layout: [Bone; 19] = [
        ("Hips", None, [0.0, 0.0, 0.0], None),
        ("Chest", Some(0), [0.0, 11.0, 0.0], None),
        ("Chest2", Some(1), [0.0, 15.0, -2.0], None),
        ("LeftCollar", Some(2), [0.0, 17.0, 0.5], None),
        ("LeftShoulder", Some(3), [17.0, -3.0, 1.5], None),
        ("LeftElbow", Some(4), [2.0, -27.0, 1.0], None),
        (
            "LeftWrist",
            Some(5),
            [2.0, -24.0, 1.0],
            Some([1.0, -15.0, 1.0]),
        ),
        ("RightCollar", Some(2), [0.0, 17.0, 0.5], None),
        ("RightShoulder", Some(7), [-17.0, -3.0, 1.5], None),
        ("RightElbow", Some(8), [-2.0, -27.0, 1.0], None),
        (
            "RightWrist",
            Some(9),
            [-2.0, -24.0, 1.0],
            Some([-1.0, -15.0, 1.0]),
        ),
        ("Neck", Some(2), [0.0, 17.0, 0.5], None),
        ("Head", Some(11), [0.0, 11.0, 4.0], Some([0.0, 19.0, 0.0])),
        ("LeftHip", Some(0), [9.5, 0.0, 3.0], None),
        ("LeftKnee", Some(13), [0.0, -46.0, 0.0], None),
        (
            "LeftAnkle",
            Some(14),
            [0.0, -41.0, -4.0],
            Some([1.0, -7.0, 16.0]),
        ),
        ("RightHip", Some(0), [-9.5, 0.0, 3.0], None),
        ("RightKnee", Some(16), [0.0, -46.0, 0.0], None),
        (
            "RightAnkle",
            Some(17),
            [0.0, -41.0, -4.0],
            Some([-1.0, -7.0, 16.0]),
        ),
    ];
    let mut first_channel = 0;
    let joints: Vec<BvhJoint> = layout
        .iter()
        .map(|(name, parent, offset, end)| {
            let channels = if parent.is_some() {
                rot.to_vec()
            } else {
                root.to_vec()
            };
            let joint = BvhJoint {
                name: (*name).to_owned(),
                parent: *parent,
                offset: Vec3::from_array(*offset),
                channels,
                first_channel,
                end_site: end.map(Vec3::from_array),
            };
            first_channel += joint.channels.len();
            joint
        })
        .collect();
    let mut motion = Vec::new();
    for frame in 0..frames {
        let t = frame as f32 / 30.0;
        motion.extend([40.0 * t, 98.0 + 3.0 * (6.0 * t).sin(), 10.0 * t]);
        motion.extend([5.0 * t.sin(), 3.0 * (2.0 * t).sin(), 90.0 * t]);
        for (j, joint) in joints.iter().enumerate().skip(1) {
            // Collarbones and the lower chest move little in real motion; limbs a lot.
            let amplitude = match joint.name.as_str() {
                "LeftCollar" | "RightCollar" | "Chest" | "Chest2" => 0.2,
                "Neck" | "Head" => 0.4,
                _ => 1.0,
            };
            let phase = j as f32;
            motion.extend([
                amplitude * 25.0 * (2.0 * t + phase).sin(),
                amplitude * 30.0 * (1.5 * t + 2.0 * phase).sin(),
                amplitude * 20.0 * (t + 3.0 * phase).cos(),
            ]);
        }
    }
    BvhFile {
        joints,
        frame_count: frames,
        frame_time_s: 1.0 / 30.0,
        motion,
    }
}

#[test]
fn a_mocapbank_skeleton_retargets_closely() {
    let file = mocapbank_like(90);
    let (clip, report) = bvh::import_str(
        &bvh::to_text(&file),
        "mb",
        "memory",
        &ImportOptions::default(),
    )
    .unwrap();
    assert_eq!(report.retarget_map, "mocapbank");
    assert_eq!(
        (report.units, report.up_axis),
        (Units::Centimetres, UpAxis::Y)
    );
    assert_eq!(clip.frame_count(), 90);
    let folded: Vec<&str> = report
        .folded
        .iter()
        .map(|(name, _)| name.as_str())
        .collect();
    assert_eq!(folded, ["Chest", "LeftCollar", "RightCollar", "Neck"]);
    // The source has collarbones and a pelvis the canonical skeleton lacks: a few centimetres.
    let residual = &report.retarget_residual;
    assert!(residual.mean_m < 0.02, "{}", residual.summary());
    let height = report.standing_height_after_m;
    assert!((1.5..1.9).contains(&height), "{height} m");
}

#[test]
fn options_and_skeletons_that_cannot_work_are_errors() {
    let file = mocapbank_like(3);
    let text = bvh::to_text(&file);
    let import = |options: &ImportOptions| bvh::import_str(&text, "x", "memory", options);
    let skip = ImportOptions {
        skip_leading_frames: 3,
        ..ImportOptions::default()
    };
    assert_eq!(
        import(&skip).unwrap_err(),
        ImportStrError::Convert(ConvertError::SkipTooMany { skip: 3, frames: 3 })
    );
    let rate = ImportOptions {
        fps_override: Some(-1.0),
        ..ImportOptions::default()
    };
    assert_eq!(
        import(&rate).unwrap_err(),
        ImportStrError::Convert(ConvertError::BadFrameRate(-1.0))
    );
    let height = ImportOptions {
        target_height_m: Some(f32::NAN),
        ..ImportOptions::default()
    };
    assert!(matches!(
        import(&height).unwrap_err(),
        ImportStrError::Convert(ConvertError::BadTargetHeight(_))
    ));
    // An unknown name is mapped by its place in the hierarchy and its shape.
    let mut unknown = file.clone();
    unknown.joints[6].name = "Paw".to_owned();
    let (_, report) =
        bvh::import_str(&bvh::to_text(&unknown), "x", "m", &ImportOptions::default()).unwrap();
    assert_eq!(report.retarget_map, bvh::AUTO_MAP_NAME);
    assert_eq!(report.mapped_points[Joint::WristLeft.index()], "Paw");
    assert_eq!(report.mapped_points[Joint::ElbowLeft.index()], "LeftElbow");
    // Without legs there are no hips to map.
    let mut legless = file.clone();
    legless.joints.truncate(13);
    let stride = file.channel_count();
    let kept = legless.channel_count();
    legless.motion = file
        .motion
        .chunks(stride)
        .flat_map(|frame| frame[..kept].to_vec())
        .collect();
    let err =
        bvh::import_str(&bvh::to_text(&legless), "x", "m", &ImportOptions::default()).unwrap_err();
    assert_eq!(
        err,
        ImportStrError::Convert(ConvertError::NoRetargetMap {
            preset: "mocapbank".to_owned(),
            missing: [
                "LeftHip",
                "LeftKnee",
                "LeftAnkle",
                "RightHip",
                "RightKnee",
                "RightAnkle"
            ]
            .map(str::to_owned)
            .to_vec(),
            reason: AutoMapError::NoHips,
        })
    );
}

#[test]
fn rate_override_and_skipped_frames_change_timing_only() {
    let clip = charleston();
    let text = bvh::write_clip(&clip);
    let options = ImportOptions {
        fps_override: Some(15.0),
        skip_leading_frames: 1,
        resample_to_fps: None,
        ..ImportOptions::default()
    };
    let (slow, report) = bvh::import_str(&text, "slow", "memory", &options).unwrap();
    assert_eq!(slow.fps, 15.0);
    assert_eq!(slow.frame_count(), clip.frame_count() - 1);
    assert!(report.fps_overridden && report.frames_skipped == 1);
    assert!(
        slow.meta.notes.contains("frame rate overridden"),
        "{}",
        slow.meta.notes
    );
    assert!(slow.joint_positions(0)[4].distance(clip.joint_positions(1)[4]) < 1e-4);
}

#[test]
fn shared_folder_presets_follow_the_data_readme() {
    use choreo_core::db::sample::shared_folder_preset;
    use choreo_core::io::bvh::ImportPreset;
    assert_eq!(
        shared_folder_preset("cmu-modern"),
        ImportPreset::CmuAsfUnits
    );
    let modern = ImportPreset::CmuAsfUnits.options();
    assert_eq!(modern.skip_leading_frames, 1);
    assert_eq!(modern.units, Units::Factor(bvh::CMU_ASF_METRES_PER_UNIT));
    assert_eq!(shared_folder_preset("cmu-salsa"), ImportPreset::Cmu60Fps);
    let salsa = ImportPreset::Cmu60Fps.options();
    assert_eq!(salsa.fps_override, Some(60.0));
    assert_eq!(salsa.target_height_m, Some(bvh::TYPICAL_HEIGHT_M));
    for other in ["cmu-charleston", "cmu-chicken-dance", "anything"] {
        assert_eq!(shared_folder_preset(other), ImportPreset::Standard);
    }
    assert_eq!(ImportPreset::Standard.options(), ImportOptions::default());
}

#[test]
fn presets_are_named_on_the_command_line() {
    use choreo_core::io::bvh::ImportPreset;
    for preset in ImportPreset::ALL {
        assert_eq!(preset.name().parse::<ImportPreset>(), Ok(preset));
        assert_eq!(preset.to_string(), preset.name());
    }
    assert!("cmu-modern".parse::<ImportPreset>().is_err());
}
