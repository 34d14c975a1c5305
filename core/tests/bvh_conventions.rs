//! Automatic joint mapping across the rigging conventions people export, and position channels
//! on every joint.
//!
//! The fixtures in `fixtures/conventions/` are a shared CMU clip (cmu-modern 05_02, its first
//! 12 frames) renamed to each convention's joint names by [`generate`], some with an extra root
//! above the hips and 6 channels on every joint as Unity and Bandai-Namco exports have. Each is
//! mapped without a preset and must come out as the cgspeed preset renamed the same way: a
//! left/right swap, an arm taken for a leg or a missed toe fails. `UPDATE_FIXTURES=1` rewrites the
//! fixtures from the shared clip; without it the generator's output is compared to them.

use std::path::PathBuf;

use choreo_core::io::bvh::{
    self, AUTO_MAP_NAME, BvhFile, BvhJoint, Channel, ImportOptions, ImportPreset, ImportReport,
};
use choreo_core::motion::Clip;
use choreo_core::shared_data;
use choreo_core::skeleton::retarget::{RetargetMap, SourcePoint};
use choreo_core::skeleton::{JOINT_COUNT, Joint};
use glam::Vec3;

/// The cgspeed CMU joints, in file order: what [`role_of`] reads.
const CGSPEED: [&str; 31] = [
    "Hips",
    "LHipJoint",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RHipJoint",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
    "LowerBack",
    "Spine",
    "Spine1",
    "Neck",
    "Neck1",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "LeftFingerBase",
    "LeftHandIndex1",
    "LThumb",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "RightFingerBase",
    "RightHandIndex1",
    "RThumb",
];

/// A convention: its name, the side words, the names of the 19 roles (hips, hip joint, thigh,
/// shin, foot, toe, lower back, spine, upper spine, neck, upper neck, head, clavicle, upper arm,
/// forearm, hand, finger base, finger, thumb), an extra root above the hips, and whether every
/// joint gets 6 channels.
struct Convention {
    name: &'static str,
    sides: [&'static str; 2],
    roles: [&'static str; 19],
    extra_root: Option<&'static str>,
    six_channels: bool,
}

const CONVENTIONS: [Convention; 11] = [
    Convention {
        name: "mixamo",
        sides: ["Left", "Right"],
        roles: [
            "mixamorig:Hips",
            "mixamorig:{S}HipRoot",
            "mixamorig:{S}UpLeg",
            "mixamorig:{S}Leg",
            "mixamorig:{S}Foot",
            "mixamorig:{S}ToeBase",
            "mixamorig:Spine",
            "mixamorig:Spine1",
            "mixamorig:Spine2",
            "mixamorig:Neck",
            "mixamorig:Neck1",
            "mixamorig:Head",
            "mixamorig:{S}Shoulder",
            "mixamorig:{S}Arm",
            "mixamorig:{S}ForeArm",
            "mixamorig:{S}Hand",
            "mixamorig:{S}HandMiddle1",
            "mixamorig:{S}HandMiddle2",
            "mixamorig:{S}HandThumb1",
        ],
        extra_root: None,
        six_channels: false,
    },
    Convention {
        name: "unreal-mannequin",
        sides: ["l", "r"],
        roles: [
            "pelvis",
            "pelvis_{S}",
            "thigh_{S}",
            "calf_{S}",
            "foot_{S}",
            "ball_{S}",
            "spine_01",
            "spine_02",
            "spine_03",
            "neck_01",
            "neck_02",
            "head",
            "clavicle_{S}",
            "upperarm_{S}",
            "lowerarm_{S}",
            "hand_{S}",
            "middle_01_{S}",
            "middle_02_{S}",
            "thumb_01_{S}",
        ],
        extra_root: Some("root"),
        six_channels: false,
    },
    Convention {
        name: "unity-humanoid",
        sides: ["L", "R"],
        roles: [
            "Hips",
            "HipRoot_{S}",
            "UpperLeg_{S}",
            "LowerLeg_{S}",
            "Foot_{S}",
            "Toes_{S}",
            "Spine",
            "Chest",
            "UpperChest",
            "Neck",
            "Neck1",
            "Head",
            "Shoulder_{S}",
            "UpperArm_{S}",
            "LowerArm_{S}",
            "Hand_{S}",
            "MiddleProximal_{S}",
            "MiddleIntermediate_{S}",
            "ThumbProximal_{S}",
        ],
        extra_root: Some("joint_Root"),
        six_channels: true,
    },
    Convention {
        name: "3dsmax-biped",
        sides: ["L", "R"],
        roles: [
            "Bip01 Pelvis",
            "Bip01 {S} HipRoot",
            "Bip01 {S} Thigh",
            "Bip01 {S} Calf",
            "Bip01 {S} Foot",
            "Bip01 {S} Toe0",
            "Bip01 Spine",
            "Bip01 Spine1",
            "Bip01 Spine2",
            "Bip01 Neck",
            "Bip01 Neck1",
            "Bip01 Head",
            "Bip01 {S} Clavicle",
            "Bip01 {S} UpperArm",
            "Bip01 {S} Forearm",
            "Bip01 {S} Hand",
            "Bip01 {S} Finger2",
            "Bip01 {S} Finger21",
            "Bip01 {S} Finger0",
        ],
        extra_root: Some("Bip01"),
        six_channels: false,
    },
    Convention {
        name: "smpl",
        sides: ["L", "R"],
        roles: [
            "Pelvis",
            "{S}_HipRoot",
            "{S}_Hip",
            "{S}_Knee",
            "{S}_Ankle",
            "{S}_Foot",
            "Spine1",
            "Spine2",
            "Spine3",
            "Neck",
            "Neck1",
            "Head",
            "{S}_Collar",
            "{S}_Shoulder",
            "{S}_Elbow",
            "{S}_Wrist",
            "{S}_Hand",
            "{S}_HandTip",
            "{S}_Thumb",
        ],
        extra_root: None,
        six_channels: false,
    },
    Convention {
        name: "rokoko",
        sides: ["Left", "Right"],
        roles: [
            "Hips",
            "{S}HipRoot",
            "{S}Thigh",
            "{S}Shin",
            "{S}Foot",
            "{S}Toe",
            "Spine1",
            "Spine2",
            "Spine4",
            "Neck",
            "Neck1",
            "Head",
            "{S}Shoulder",
            "{S}Arm",
            "{S}ForeArm",
            "{S}Hand",
            "{S}FingerMiddle1",
            "{S}FingerMiddle2",
            "{S}FingerThumb1",
        ],
        extra_root: None,
        six_channels: false,
    },
    Convention {
        name: "xsens-mvn",
        sides: ["Left", "Right"],
        roles: [
            "Pelvis",
            "{S}HipRoot",
            "{S}UpperLeg",
            "{S}LowerLeg",
            "{S}Foot",
            "{S}Toe",
            "L5",
            "L3",
            "T8",
            "Neck",
            "Neck1",
            "Head",
            "{S}Shoulder",
            "{S}UpperArm",
            "{S}ForeArm",
            "{S}Hand",
            "{S}HandMiddle1",
            "{S}HandMiddle2",
            "{S}HandThumb1",
        ],
        extra_root: None,
        six_channels: false,
    },
    Convention {
        name: "perception-neuron",
        sides: ["Left", "Right"],
        roles: [
            "Hips",
            "{S}HipRoot",
            "{S}UpLeg",
            "{S}Leg",
            "{S}Foot",
            "{S}ToeBase",
            "Spine",
            "Spine1",
            "Spine3",
            "Neck",
            "Neck1",
            "Head",
            "{S}Shoulder",
            "{S}Arm",
            "{S}ForeArm",
            "{S}Hand",
            "{S}InHandMiddle",
            "{S}HandMiddle1",
            "{S}HandThumb1",
        ],
        extra_root: Some("Reference"),
        six_channels: false,
    },
    Convention {
        name: "blender-metarig",
        sides: ["L", "R"],
        roles: [
            "spine",
            "pelvis.{S}",
            "thigh.{S}",
            "shin.{S}",
            "foot.{S}",
            "toe.{S}",
            "spine.001",
            "spine.002",
            "spine.003",
            "spine.004",
            "spine.005",
            "spine.006",
            "shoulder.{S}",
            "upper_arm.{S}",
            "forearm.{S}",
            "hand.{S}",
            "f_middle.01.{S}",
            "f_middle.02.{S}",
            "thumb.01.{S}",
        ],
        extra_root: None,
        six_channels: false,
    },
    Convention {
        name: "rigify-def",
        sides: ["L", "R"],
        roles: [
            "DEF-pelvis",
            "DEF-pelvis.{S}",
            "DEF-thigh.{S}",
            "DEF-shin.{S}",
            "DEF-foot.{S}",
            "DEF-toe.{S}",
            "DEF-spine.001",
            "DEF-spine.002",
            "DEF-spine.003",
            "DEF-neck",
            "DEF-neck.001",
            "DEF-head",
            "DEF-shoulder.{S}",
            "DEF-upper_arm.{S}",
            "DEF-forearm.{S}",
            "DEF-hand.{S}",
            "DEF-f_middle.01.{S}",
            "DEF-f_middle.02.{S}",
            "DEF-thumb.01.{S}",
        ],
        extra_root: None,
        six_channels: false,
    },
    // Names that say nothing: the hierarchy and the pose alone decide, left from right too.
    Convention {
        name: "anonymous",
        sides: ["a", "b"],
        roles: [
            "j00", "j01{S}", "j02{S}", "j03{S}", "j04{S}", "j05{S}", "j06", "j07", "j08", "j09",
            "j10", "j11", "j12{S}", "j13{S}", "j14{S}", "j15{S}", "j16{S}", "j17{S}", "j18{S}",
        ],
        extra_root: None,
        six_channels: false,
    },
];

/// The role (index into [`Convention::roles`]) and side (0 left, 1 right) of a cgspeed joint.
fn role_of(cgspeed: &str) -> (usize, Option<usize>) {
    let side = usize::from(!cgspeed.starts_with('L'));
    let role = match cgspeed {
        "Hips" => return (0, None),
        "LowerBack" => return (6, None),
        "Spine" => return (7, None),
        "Spine1" => return (8, None),
        "Neck" => return (9, None),
        "Neck1" => return (10, None),
        "Head" => return (11, None),
        n if n.ends_with("HipJoint") => 1,
        n if n.ends_with("UpLeg") => 2,
        n if n.ends_with("Leg") => 3,
        n if n.ends_with("Foot") => 4,
        n if n.ends_with("ToeBase") => 5,
        n if n.ends_with("Shoulder") => 12,
        n if n.ends_with("ForeArm") => 14,
        n if n.ends_with("Arm") => 13,
        n if n.ends_with("Hand") => 15,
        n if n.ends_with("FingerBase") => 16,
        n if n.ends_with("HandIndex1") => 17,
        _ => 18,
    };
    (role, Some(side))
}

fn rename(convention: &Convention, cgspeed: &str) -> String {
    let (role, side) = role_of(cgspeed);
    let name = convention.roles[role];
    match side {
        Some(side) => name.replace("{S}", convention.sides[side]),
        None => name.to_owned(),
    }
}

const FRAMES: usize = 12;

fn shared_clip() -> BvhFile {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    let text = std::fs::read_to_string(dir.join("mocap/cmu-modern/05_02.bvh"))
        .expect("the shared clip reads");
    let file = bvh::parse(&text).expect("the shared clip parses");
    let names: Vec<&str> = file.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, CGSPEED);
    file
}

/// The fixture of one convention, from the shared cgspeed clip: joints renamed, then optionally
/// an extra root above the hips and 6 channels on every joint (the position channels holding the
/// joint's OFFSET, which replaces it). With `stretch` the forearms' translations grow and shrink
/// by ±10 % over the frames, as animated position channels can.
fn generate(source: &BvhFile, convention: &Convention, stretch: bool) -> BvhFile {
    let position = [Channel::Xposition, Channel::Yposition, Channel::Zposition];
    let mut joints: Vec<BvhJoint> = Vec::new();
    let shift = usize::from(convention.extra_root.is_some());
    if let Some(root) = convention.extra_root {
        joints.push(BvhJoint {
            name: root.to_owned(),
            parent: None,
            offset: Vec3::ZERO,
            channels: [
                position.as_slice(),
                &[Channel::Zrotation, Channel::Yrotation, Channel::Xrotation],
            ]
            .concat(),
            first_channel: 0,
            end_site: None,
        });
    }
    for joint in &source.joints {
        let mut channels = joint.channels.clone();
        if convention.six_channels && channels.len() == 3 {
            channels = [position.as_slice(), &channels].concat();
        }
        joints.push(BvhJoint {
            name: rename(convention, &joint.name),
            parent: joint
                .parent
                .map(|p| p + shift)
                .or(convention.extra_root.map(|_| 0)),
            offset: joint.offset,
            channels,
            first_channel: 0,
            end_site: joint.end_site,
        });
    }
    let mut first_channel = 0;
    for joint in &mut joints {
        joint.first_channel = first_channel;
        first_channel += joint.channels.len();
    }
    let mut motion = Vec::new();
    for frame in 0..FRAMES {
        let values = source.frame(frame).expect("the shared clip has the frame");
        if convention.extra_root.is_some() {
            motion.extend([0.0; 6]);
        }
        for joint in &source.joints {
            let own = &values[joint.first_channel..joint.first_channel + joint.channels.len()];
            if convention.six_channels && joint.channels.len() == 3 {
                let grow = if stretch && joint.name.ends_with("Hand") {
                    1.0 + 0.1 * (frame as f32 * 0.7).sin()
                } else {
                    1.0
                };
                motion.extend((joint.offset * grow).to_array());
            }
            motion.extend_from_slice(own);
        }
    }
    BvhFile {
        joints,
        frame_count: FRAMES,
        frame_time_s: source.frame_time_s,
        motion,
    }
}

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/conventions")
        .join(format!("{name}.bvh"))
}

fn fixtures() -> Vec<(String, &'static Convention, bool)> {
    let mut out: Vec<(String, &'static Convention, bool)> = CONVENTIONS
        .iter()
        .map(|c| (c.name.to_owned(), c, false))
        .collect();
    out.push(("unity-stretching".to_owned(), &CONVENTIONS[2], true));
    out
}

#[test]
fn fixtures_are_what_the_generator_makes_of_the_shared_clip() {
    let source = shared_clip();
    for (name, convention, stretch) in fixtures() {
        let text = bvh::to_text(&generate(&source, convention, stretch));
        let path = fixture_path(&name);
        if std::env::var_os("UPDATE_FIXTURES").is_some() {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(&path, &text).unwrap();
        }
        let committed = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_FIXTURES=1 writes it)", path.display()));
        assert!(
            committed == text,
            "{name}: the fixture is stale (UPDATE_FIXTURES=1)"
        );
    }
}

fn options() -> ImportOptions {
    ImportPreset::CmuAsfUnits.options()
}

fn import(text: &str, retarget: Option<RetargetMap>) -> (Clip, ImportReport) {
    let options = ImportOptions {
        retarget,
        ..options()
    };
    bvh::import_str(text, "fixture", "memory", &options).expect("the fixture imports")
}

/// The cgspeed preset with every name renamed to the convention's.
fn expected_map(convention: &Convention) -> RetargetMap {
    fn renamed(point: &SourcePoint, convention: &Convention) -> SourcePoint {
        match point {
            SourcePoint::Joint(n) => SourcePoint::Joint(rename(convention, n)),
            SourcePoint::EndSite(n) => SourcePoint::EndSite(rename(convention, n)),
            SourcePoint::Midpoint(a, b) => SourcePoint::Midpoint(
                Box::new(renamed(a, convention)),
                Box::new(renamed(b, convention)),
            ),
        }
    }
    let preset = RetargetMap::cmu_cgspeed();
    RetargetMap {
        name: format!("{}-expected", convention.name),
        points: preset.points.map(|p| renamed(&p, convention)),
    }
}

fn worst_distance_m(a: &Clip, b: &Clip) -> f32 {
    (0..a.frame_count().min(b.frame_count()))
        .flat_map(|f| {
            let (p, q) = (a.joint_positions(f), b.joint_positions(f));
            (0..JOINT_COUNT).map(move |j| p[j].distance(q[j]))
        })
        .fold(0.0, f32::max)
}

#[test]
fn every_convention_maps_like_the_cgspeed_preset_renamed() {
    for (name, convention, stretch) in fixtures() {
        if stretch {
            continue;
        }
        let text = std::fs::read_to_string(fixture_path(&name)).unwrap();
        let (auto_clip, auto) = import(&text, None);
        assert_eq!(auto.retarget_map, AUTO_MAP_NAME, "{name}");
        let (expected_clip, expected) = import(&text, Some(expected_map(convention)));
        for joint in Joint::ALL {
            assert_eq!(
                auto.mapped_points[joint.index()],
                expected.mapped_points[joint.index()],
                "{name}: {joint}"
            );
        }
        assert!(
            worst_distance_m(&auto_clip, &expected_clip) < 1e-4,
            "{name}"
        );
        let map = auto.auto_map.as_ref().unwrap();
        let (weakest, confidence) = map.weakest();
        let floor = if name == "anonymous" { 0.2 } else { 0.6 };
        assert!(confidence >= floor, "{name}: {weakest} at {confidence}");
        // Names that say nothing leave the map to the user to check (the app asks).
        assert_eq!(
            map.is_confident(),
            name != "anonymous",
            "{name}: {confidence}"
        );
        assert!(
            auto_clip
                .meta
                .notes
                .contains("automatic mapping, confidence"),
            "{name}: {}",
            auto_clip.meta.notes
        );
        // Exported (metres, Y up: what Blender reads at its defaults, see `write.rs`), the dancer
        // keeps its height.
        let exported = bvh::write_clip(&auto_clip);
        let (again, _) =
            bvh::import_str(&exported, "again", "memory", &ImportOptions::default()).unwrap();
        let (height, again_height) = (
            auto_clip.skeleton.standing_height_m(),
            again.skeleton.standing_height_m(),
        );
        assert!(
            (height - again_height).abs() < 1e-3,
            "{name}: {height} → {again_height} m"
        );
        // A swapped map puts the hands and feet tens of centimetres away: what the comparison
        // above would catch.
        let mut swapped = expected_map(convention);
        for joint in Joint::ALL {
            swapped.points[joint.index()] =
                expected_map(convention).points[joint.mirrored().index()].clone();
        }
        let (swapped_clip, _) = import(&text, Some(swapped));
        assert!(worst_distance_m(&auto_clip, &swapped_clip) > 0.1, "{name}");
    }
}

#[test]
fn both_cmu_conversions_map_automatically_like_their_presets() {
    let dir = shared_data::locate().expect("shared data folder beside the repository");
    for (file, preset) in [
        ("mocap/cmu-modern/05_02.bvh", RetargetMap::cmu_cgspeed()),
        ("mocap/cmu-salsa/60_01_scaled.bvh", RetargetMap::cmu_poser()),
    ] {
        let path = dir.join(file);
        let options = choreo_core::db::sample::shared_file_preset(&path).options();
        let source = bvh::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let auto = bvh::auto_map(&source, options.skip_leading_frames as usize).unwrap();
        for joint in Joint::ALL {
            let (got, want) = (auto.map.point(joint), preset.point(joint));
            // The presets raise the poser pelvis and put its head between the eyes; the
            // automatic map takes the joints themselves. Limbs must agree exactly.
            let spine_or_head = matches!(
                joint,
                Joint::SpineBase | Joint::SpineMid | Joint::Neck | Joint::Head
            );
            if !spine_or_head {
                assert_eq!(got, want, "{file}: {joint}");
            }
        }
    }
}

#[test]
fn position_channels_replace_the_offset_and_stretching_is_reported() {
    let source = shared_clip();
    let plain = bvh::to_text(&generate(&source, &CONVENTIONS[0], false));
    let (plain_clip, _) = import(&plain, None);
    let six = std::fs::read_to_string(fixture_path("unity-humanoid")).unwrap();
    let (six_clip, six_report) = import(&six, None);
    // The same motion: position channels holding the OFFSETs change nothing (added to the
    // OFFSETs they would double every bone).
    assert!(worst_distance_m(&plain_clip, &six_clip) < 1e-4);
    let height = six_clip.skeleton.standing_height_m();
    assert!(
        (height - plain_clip.skeleton.standing_height_m()).abs() < 1e-4,
        "{height} m"
    );
    assert!(six_report.bone_stretch.is_none());
    assert!(six_report.warnings.is_empty(), "{:?}", six_report.warnings);

    let stretching = std::fs::read_to_string(fixture_path("unity-stretching")).unwrap();
    let (clip, report) = import(&stretching, None);
    let stretch = report.bone_stretch.as_ref().expect("the forearms stretch");
    assert!(stretch.joint.starts_with("Hand_"), "{}", stretch.summary());
    assert!(
        (0.12..0.22).contains(&stretch.ratio()),
        "{}",
        stretch.summary()
    );
    // The bones are fixed at their robust mean, so the hands miss by up to the stretch.
    assert!(
        report.retarget_residual.max_m > 0.005,
        "{}",
        report.retarget_residual.summary()
    );
    assert!(
        clip.meta.notes.contains("bones stretch over time"),
        "{}",
        clip.meta.notes
    );
    assert!(
        clip.meta.notes.contains("retarget residual"),
        "{}",
        clip.meta.notes
    );
}

#[test]
fn an_implausible_height_is_warned_about_with_its_cause() {
    let text = std::fs::read_to_string(fixture_path("mixamo")).unwrap();
    let options = ImportOptions {
        units: bvh::Units::Centimetres,
        ..options()
    };
    let (clip, report) = bvh::import_str(&text, "cm", "memory", &options).unwrap();
    assert!(report.standing_height_after_m < 1.2);
    let [warning] = &report.warnings[..] else {
        panic!("{:?}", report.warnings)
    };
    assert!(warning.contains("likely cause: units"), "{warning}");
    assert!(
        clip.meta.notes.contains("warning: standing height"),
        "{}",
        clip.meta.notes
    );
    // A stated height rescales the dancer and needs no warning.
    let rescaled = ImportOptions {
        target_height_m: Some(1.7),
        ..options
    };
    let (clip, report) = bvh::import_str(&text, "cm", "memory", &rescaled).unwrap();
    assert!((clip.skeleton.standing_height_m() - 1.7).abs() < 1e-3);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
}

#[test]
fn names_that_contradict_the_pose_make_the_mapping_unsure() {
    // Left and right swapped in every name: the names still win (a mirrored capture is named
    // for the dancer), but the pose disagrees, so the mapping is flagged for a look.
    let text = std::fs::read_to_string(fixture_path("mixamo"))
        .unwrap()
        .replace("Left", "Tfel")
        .replace("Right", "Left")
        .replace("Tfel", "Right");
    let (clip, report) = import(&text, None);
    let (_, confidence) = report.auto_map.as_ref().unwrap().weakest();
    assert!(confidence < bvh::CONFIDENT_RATIO, "{confidence}");
    assert!(
        report.warnings.iter().any(|w| w.contains("not confident")),
        "{:?}",
        report.warnings
    );
    assert!(
        clip.meta
            .notes
            .contains("warning: the automatic joint mapping")
    );
    assert_eq!(
        report.mapped_points[Joint::HipLeft.index()],
        "mixamorig:LeftUpLeg"
    );
}
