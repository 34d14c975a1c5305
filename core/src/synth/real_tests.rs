//! Compositions of real dance clips from the shared data, measured against naive concatenation.

use glam::Vec2;

use super::foot_contact::FootPlanting;
use super::quality::{Measured, Quality, naive_concatenation, velocity_jump_p95};
use super::test_clips::shared_clip;
use super::{Baker, Composition, FloorPath, PathParams, PlacedClip, Trim};

/// An S-shaped path of about 14 m, drawn as a user would: 120 points with a little jitter.
fn s_curve() -> FloorPath {
    let points: Vec<Vec2> = (0..120)
        .map(|k| {
            let t = k as f32 / 119.0;
            let jitter = 0.015 * ((k * 7919 % 11) as f32 / 5.0 - 1.0);
            Vec2::new(2.5 * (std::f32::consts::TAU * t).sin() + jitter, 10.0 * t)
        })
        .collect();
    FloorPath::fit(&points, &PathParams::default()).unwrap()
}

/// Four real clips of three styles: a gap, an overlap and a cut between them.
fn dance() -> Composition {
    let mut composition = Composition::new("real dance", s_curve());
    let mut start_s = 0.0;
    let parts: [(&str, f32, f32, f32); 4] = [
        // (clip, trim in, trim out, gap to the next; negative = overlap)
        ("cmu-salsa/60_02_scaled.bvh", 2.0, 9.0, 0.5),
        ("cmu-modern/05_06.bvh", 0.0, 7.0, -0.4),
        ("cmu-charleston/93_04.bvh", 0.0, 4.0, 0.0),
        ("cmu-modern/05_16.bvh", 0.0, 4.3, 0.0),
    ];
    for (name, in_s, out_s, gap_s) in parts {
        let (clip_ref, clip) = shared_clip(name);
        let mut placed = PlacedClip::new(clip_ref, clip, start_s);
        placed.trim = Trim {
            in_s,
            out_s: Some(out_s),
        };
        start_s = placed.end_s() + gap_s;
        composition.add_clip(placed);
    }
    composition
}

fn row(name: &str, q: &Quality) -> String {
    format!(
        "{name:<28} {:>8.3} {:>8.3} {:>10.2} {:>10.2} {:>10.2} {:>6}",
        q.path_distance_mean_m,
        q.path_distance_max_m,
        q.seam_jump_ratio_mean(),
        q.seam_jump_ratio_max(),
        q.skate_cm_per_contact,
        q.contacts
    )
}

#[test]
fn composing_real_clips_beats_naive_concatenation() {
    let composition = dance();
    let mut baker = Baker::new();
    let analyses = baker.analyses(&composition);
    let bake = baker.bake(&composition).unwrap().clone();
    let unplanted = Baker::with_planting(FootPlanting::Off)
        .bake(&composition)
        .unwrap()
        .clone();
    let p95 = velocity_jump_p95(composition.clips().iter().map(|p| p.clip.as_ref()));
    let path = composition.path();
    let synth = Measured::from_bake(&bake, &composition).quality(path, p95);
    let no_pin = Measured::from_bake(&unplanted, &composition).quality(path, p95);
    let naive = naive_concatenation(&composition, &analyses)
        .unwrap()
        .quality(path, p95);
    println!(
        "{:<28} {:>8} {:>8} {:>10} {:>10} {:>10} {:>6}",
        "", "path mean", "path max", "seam mean", "seam max", "skate cm", "steps"
    );
    println!("{}", row("naive concatenation", &naive));
    println!("{}", row("Choreo without foot planting", &no_pin));
    println!("{}", row("Choreo", &synth));
    println!("seams: {:?}", synth.seam_jump_ratios);
    println!("naive seams: {:?}", naive.seam_jump_ratios);
    println!("pins: {:?}", bake.pin_report());
    for (placed, a) in composition.clips().iter().zip(&analyses) {
        let f = placed.source_frames();
        println!(
            "{}: in place {}, progress {:.2} m, contacts {}",
            placed.clip.meta.name,
            a.travel.in_place,
            a.travel.progress_m[f.end - 1] - a.travel.progress_m[f.start],
            a.contacts[f].iter().filter(|c| c[0] || c[1]).count()
        );
    }
    assert!(synth.path_distance_mean_m < naive.path_distance_mean_m);
    assert!(synth.seam_jump_ratio_max() < naive.seam_jump_ratio_max());
    assert!(synth.skate_cm_per_contact <= no_pin.skate_cm_per_contact);
}

#[test]
fn exports_of_a_real_dance_pass_the_khronos_validator() {
    use crate::character::{gltf_character, mannequin::mannequin};
    use crate::io::gltf::{GltfDancer, export_glb, khronos_validator::validate_glb};
    use crate::synth::formation::{CharacterChoice, Dancer};

    let composition = dance();
    let bake = super::Bake::new(&composition).unwrap();
    let robot_path = crate::shared_data::locate()
        .unwrap()
        .join("characters/RobotExpressive.glb");
    let characters = [
        mannequin(&bake.clip.skeleton).unwrap(),
        gltf_character::load(&robot_path).unwrap(),
    ];
    // Each character alone, then a formation of three: the robot mirrored beside the lead and a
    // mannequin in canon behind, each its own armature with its own keyframe times.
    let canon = Dancer {
        delay_s: 0.5,
        ..Dancer::in_formation(2, CharacterChoice::Mannequin)
    };
    let mirrored = Dancer {
        mirror: true,
        ..Dancer::in_formation(1, CharacterChoice::Mannequin)
    };
    let canon_clip = canon.dance(&bake.clip);
    let mirrored_clip = mirrored.dance(&bake.clip);
    let solo = |k: usize| GltfDancer {
        name: "lead",
        clip: &bake.clip,
        character: &characters[k],
    };
    let scenes = [
        vec![solo(0)],
        vec![solo(1)],
        vec![
            solo(0),
            GltfDancer {
                name: "dancer 2",
                clip: &mirrored_clip,
                character: &characters[1],
            },
            GltfDancer {
                name: "dancer 3",
                clip: &canon_clip,
                character: &characters[0],
            },
        ],
    ];
    for dancers in &scenes {
        let bytes = export_glb("dance", dancers).unwrap();
        let (document, buffers, _) = gltf::import_slice(&bytes).unwrap();
        assert_eq!(document.skins().count(), dancers.len());
        assert_eq!(document.meshes().count(), dancers.len());
        let animation = document.animations().next().unwrap();
        // Every dancer's root rotation track is keyed at every frame of its own clip.
        for (skin, dancer) in document.skins().zip(dancers) {
            let root = skin.joints().next().unwrap().index();
            let channel = animation
                .channels()
                .find(|c| c.target().node().index() == root)
                .unwrap();
            let times: Vec<f32> = channel
                .reader(|b| Some(&buffers[b.index()]))
                .read_inputs()
                .unwrap()
                .collect();
            assert_eq!(times.len(), dancer.clip.frame_count(), "{}", dancer.name);
        }
        if let Some(validation) = validate_glb(&bytes) {
            println!(
                "{} dancers: {} KiB, Khronos validator: {} errors, {} warnings",
                dancers.len(),
                bytes.len() / 1024,
                validation.errors,
                validation.warnings
            );
            assert_eq!(validation.errors, 0, "{}", validation.report);
        }
    }
}

#[test]
fn incremental_bakes_of_real_clips_equal_fresh_ones() {
    let mut composition = dance();
    let mut baker = Baker::new();
    baker.bake(&composition).unwrap();
    for edit in 0..5 {
        match edit {
            0 => {
                composition
                    .set_start(2, composition.clips()[2].start_s + 0.2)
                    .unwrap();
            }
            1 => {
                let p = composition.path().control_points_m()[3] + Vec2::new(0.3, -0.2);
                composition.set_control_point(3, p).unwrap();
            }
            2 => {
                composition
                    .set_trim(
                        1,
                        Trim {
                            in_s: 0.5,
                            out_s: Some(6.5),
                        },
                    )
                    .unwrap();
            }
            3 => {
                composition.set_start(0, 0.3).unwrap();
            }
            _ => {
                composition
                    .set_start(3, composition.clips()[3].start_s + 0.1)
                    .unwrap();
            }
        }
        let incremental = baker.bake(&composition).unwrap().clone();
        let fresh = super::Bake::new(&composition).unwrap();
        super::bake::tests::assert_same(&incremental, &fresh, edit);
    }
}

/// Moving the first clip shifts every output frame's index, but where the next clip's chain point
/// stays (after a gap it starts on its first frame whatever the gap) only the seam, the release
/// of the next clip's alignment and the feet planted across them change: the frames after them
/// are reused by timeline frame, and the bake equals a full recomposition. Some of these moves
/// leave a foot planted elsewhere across the first reused frame, so recomputation runs on until
/// the planting agrees again.
#[test]
fn moving_the_first_clip_recomputes_only_the_seam_it_changes() {
    let mut composition = dance();
    let mut baker = Baker::new();
    baker.bake(&composition).unwrap();
    for start_s in [0.1, 0.2, 0.1, 0.4, 0.0, 0.3] {
        composition.set_start(0, start_s).unwrap();
        let incremental = baker.bake(&composition).unwrap().clone();
        let recomposed = baker.recomposed_frames();
        let fresh = super::Bake::new(&composition).unwrap();
        super::bake::tests::assert_same(&incremental, &fresh, (start_s * 10.0) as usize);
        let frames = incremental.clip.frame_count();
        let first_seam_frame = (composition.seams()[0].window_start_frame
            - composition.clips()[0].start_frame()) as usize;
        println!(
            "start {start_s} s: frames {recomposed:?} of {frames}, seam at {first_seam_frame}"
        );
        assert!(
            recomposed.start >= first_seam_frame.min(frames),
            "{recomposed:?}"
        );
        assert!(recomposed.len() < frames / 4, "{recomposed:?} of {frames}");
    }
}

/// Random edit sequences (moves, trims, control points, removals and insertions, several at once)
/// on real clips: every incremental bake equals a full recomposition bit for bit.
#[test]
fn random_edits_of_real_clips_bake_as_full_recompositions() {
    use rand::rngs::StdRng;
    use rand::{Rng as _, SeedableRng as _};

    let spare = shared_clip("cmu-modern/05_18.bvh");
    let mut composition = dance();
    let mut rng = StdRng::seed_from_u64(4);
    let mut baker = Baker::new();
    let mut full = Baker::new();
    baker.bake(&composition).unwrap();
    let mut baked = 0;
    for step in 0..40 {
        let before = composition.clone();
        // One to three edits before each bake.
        for _ in 0..rng.random_range(1..=3) {
            let clips = composition.clips().len();
            let index = rng.random_range(0..clips);
            match rng.random_range(0..5) {
                0 => {
                    let start_s =
                        composition.clips()[index].start_s + rng.random_range(-0.4..0.4f32);
                    composition.set_start(index, start_s.max(0.0)).unwrap();
                }
                1 => {
                    let placed = &composition.clips()[index];
                    let out_s = placed.trim.out_s.unwrap_or(placed.clip.duration_s());
                    let trim = Trim {
                        in_s: (placed.trim.in_s + rng.random_range(-0.3..0.3f32)).max(0.0),
                        out_s: Some(out_s + rng.random_range(-0.3..0.3f32)),
                    };
                    composition.set_trim(index, trim).unwrap();
                }
                2 | 3 => {
                    let points = composition.path().control_points_m().len();
                    // The first control points move the whole dance along: pick them often.
                    let point = if rng.random_bool(0.5) {
                        rng.random_range(0..2)
                    } else {
                        rng.random_range(0..points)
                    };
                    let offset = Vec2::new(
                        rng.random_range(-0.3..0.3f32),
                        rng.random_range(-0.3..0.3f32),
                    );
                    let p = composition.path().control_points_m()[point] + offset;
                    composition.set_control_point(point, p).unwrap();
                }
                _ if clips > 2 => {
                    // Swap a clip for another (possibly on another skeleton) at the same time.
                    let removed = composition.remove_clip(index).unwrap();
                    let mut placed =
                        PlacedClip::new(spare.0.clone(), spare.1.clone(), removed.start_s);
                    placed.trim = Trim {
                        in_s: 0.0,
                        out_s: Some(removed.duration_s()),
                    };
                    composition.add_clip(placed);
                }
                _ => {}
            }
        }
        if composition.validate().is_err() {
            composition = before;
            continue;
        }
        let incremental = baker.bake(&composition).unwrap().clone();
        full.forget_bake();
        let fresh = if step % 8 == 0 {
            super::Bake::new(&composition).unwrap()
        } else {
            full.bake(&composition).unwrap().clone()
        };
        super::bake::tests::assert_same(&incremental, &fresh, step);
        baked += 1;
    }
    assert!(
        baked >= 25,
        "only {baked} of 40 edit steps gave valid compositions"
    );
}
