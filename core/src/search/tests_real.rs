//! Search on the sample database (the real shared dance clips): exactness against the reference,
//! and retrieval of postures perturbed as a depth sensor would see them.

use std::sync::OnceLock;

use glam::{Quat, Vec3};
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng as _};
use rand_distr::{Distribution as _, Normal};

use super::tests::{
    Database, RefClip, assert_same_hits, bounds_at_most_scores, reference_search,
    searched_as_the_reference, varied_options,
};
use super::*;
use crate::db::{MotionDb, OpenMode};
use crate::motion::features::{FEATURE_DIMS, PostureFeatures};
use crate::motion::{Category, Clip, fk};
use crate::skeleton::{JOINT_COUNT, Joint};

/// The committed sample database (every shared clip at 30 fps, by category).
fn sample_db() -> MotionDb {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../sample-db/choreo.sqlite");
    MotionDb::open(&path, OpenMode::ReadOnly).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The sample database's clips, decoded.
fn real_clips() -> &'static [(ClipId, Clip)] {
    static CLIPS: OnceLock<Vec<(ClipId, Clip)>> = OnceLock::new();
    CLIPS.get_or_init(|| {
        let db = sample_db();
        let clips: Vec<(ClipId, Clip)> = db
            .clips()
            .unwrap()
            .into_iter()
            .map(|c| (c.clip_id, db.load_clip(c.clip_id).unwrap()))
            .collect();
        assert!(
            clips.len() >= 51,
            "the 51 shared clips, found {}",
            clips.len()
        );
        clips
    })
}

/// The search table of the sample database's stored features, and those features decoded frame
/// by frame for the reference.
fn real_database() -> &'static Database {
    static DB: OnceLock<Database> = OnceLock::new();
    DB.get_or_init(|| {
        let stored = sample_db().feature_columns().unwrap();
        let clips = stored
            .iter()
            .map(|s| RefClip {
                clip_id: s.clip_id,
                category: s.category.clone(),
                frames: (0..s.frame_count as usize)
                    .map(|f| {
                        let values: [f32; FEATURE_DIMS] = std::array::from_fn(|d| s.column(d)[f]);
                        PostureFeatures::from_array(&values)
                    })
                    .collect(),
            })
            .collect();
        Database {
            table: FeatureTable::from_stored(stored).unwrap(),
            windows: WindowCache::default(),
            clips,
        }
    })
}

#[test]
fn fast_search_equals_the_reference_on_the_real_clips() {
    let db = real_database();
    assert!(
        db.table.frame_count() > 20_000,
        "{} frames",
        db.table.frame_count()
    );
    let mut rng = StdRng::seed_from_u64(42);
    let mut queries = 0;
    for round in 0..8 {
        let options = SearchOptions {
            window_frames: if round < 6 { 60 } else { 20 },
            ..varied_options(round)
        };
        let source = &db.clips[rng.random_range(0..db.clips.len())];
        let frame = rng.random_range(0..source.frames.len());
        let query = Query::Posture(source.frames[frame]);
        let fast = search(&db.table, &db.windows, &query, &options).unwrap();
        assert_eq!(fast.len(), 10);
        let reference = reference_search(&db.clips, &query, &options);
        assert_same_hits(&fast, &reference, &format!("real round {round}"));
        queries += 1;
        if round < 2 {
            let n = options.window_frames as usize;
            let start = rng.random_range(0..=source.frames.len() - n);
            let sequence = Query::Sequence(source.frames[start..start + n].to_vec());
            let fast = search(&db.table, &db.windows, &sequence, &options).unwrap();
            let reference = reference_search(&db.clips, &sequence, &options);
            assert_same_hits(&fast, &reference, &format!("real sequence round {round}"));
            assert_eq!(
                (fast[0].clip_id, fast[0].start_frame),
                (source.clip_id, start as u32)
            );
            queries += 1;
        }
    }
    assert_eq!(queries, 10);
}

/// On the real clips, a sensed posture's search scores exactly only a few windows per result,
/// with the hits of the reference: the opened blocks' quantised scores bound the k-th score from
/// above, so the first rounds, before any window is scored, do not score whole blocks.
#[test]
fn a_sensed_posture_scores_few_windows_exactly_on_the_real_clips() {
    let db = real_database();
    let options = SearchOptions::default();
    let mut rng = StdRng::seed_from_u64(12);
    let mut scored: Vec<usize> = (0..9)
        .map(|round| {
            let index = rng.random_range(0..real_clips().len());
            let clip = &real_clips()[index].1;
            let frame = rng.random_range(0..clip.frame_count());
            let posture = sensed_posture(&mut rng, clip, frame, 0.03, Height::Known);
            let query = Query::Posture(posture);
            let label = format!("sensed posture {round}");
            searched_as_the_reference(db, &query, &options, &label).windows_exact
        })
        .collect();
    scored.sort_unstable();
    // Without the upper bound, these queries score a median 184 windows and up to 4,343 (whole
    // first rounds); with it, a median 63 and at most 240.
    let (median, most) = (scored[scored.len() / 2], scored[scored.len() - 1]);
    assert!(
        median <= 10 * options.top_k && most <= 40 * options.top_k,
        "windows scored exactly for {} results: {scored:?}",
        options.top_k
    );
}

/// Where a sensed posture's standing height comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Height {
    /// Estimated from the bones of the noisy posture itself (a single sensor frame).
    Measured,
    /// The person's true height (given in the pose file).
    Known,
}

/// A posture of a real clip as a depth sensor would report it: the same joint rotations on a
/// body of another size (0.6× to 1.25×: a child to a tall adult), turned to a random facing and
/// moved on the floor, each joint displaced by Gaussian noise of `noise_m` RMS.
fn sensed_posture(
    rng: &mut StdRng,
    clip: &Clip,
    frame: usize,
    noise_m: f32,
    height: Height,
) -> PostureFeatures {
    let (positions, height_m) = sensed_positions(rng, clip, frame, noise_m);
    match height {
        Height::Measured => PostureFeatures::from_positions_measured(&positions),
        Height::Known => PostureFeatures::from_positions(&positions, height_m),
    }
}

/// The joints of [`sensed_posture`], and the body's true standing height.
fn sensed_positions(
    rng: &mut StdRng,
    clip: &Clip,
    frame: usize,
    noise_m: f32,
) -> ([Vec3; JOINT_COUNT], f32) {
    let body = clip.skeleton.scaled(rng.random_range(0.6..1.25));
    let mut positions = [Vec3::ZERO; JOINT_COUNT];
    fk::positions(
        &body,
        clip.root_positions_m[frame],
        clip.pose(frame),
        &mut positions,
    );
    let turn = Quat::from_rotation_y(rng.random_range(-std::f32::consts::PI..std::f32::consts::PI));
    let shift = Vec3::new(rng.random_range(-2.0..2.0), 0.0, rng.random_range(1.0..4.0));
    let per_axis = Normal::new(0.0, noise_m / 3f32.sqrt()).unwrap();
    for p in &mut positions {
        let noise = Vec3::new(
            per_axis.sample(rng),
            per_axis.sample(rng),
            per_axis.sample(rng),
        );
        *p = turn * *p + shift + noise;
    }
    (positions, body.standing_height_m())
}

#[test]
fn sensed_postures_find_their_source_window() {
    let db = real_database();
    let clips = real_clips();
    let queries_per_level = 100;
    let levels_m = [0.0, 0.02, 0.035, 0.05];
    let configs = [
        (Align::Yaw, Height::Measured),
        (Align::YawShift, Height::Measured),
        (Align::Off, Height::Measured),
        (Align::Yaw, Height::Known),
    ];
    let mut report =
        String::from("noise (cm RMS) | align | height | top-1 | top-5\n---|---|---|---|---\n");
    let mut failures = Vec::new();
    for &noise_m in &levels_m {
        for &(align, height) in &configs {
            let options = SearchOptions {
                align,
                ..SearchOptions::default()
            };
            let half = options.window_frames as usize / 2;
            // Same postures for every configuration, so the rows compare like with like.
            let mut rng = StdRng::seed_from_u64((noise_m * 1000.0) as u64);
            let (mut top1, mut top5) = (0, 0);
            for _ in 0..queries_per_level {
                let (clip_id, clip) = &clips[rng.random_range(0..clips.len())];
                let frame = rng.random_range(half..clip.frame_count() - half);
                let posture = sensed_posture(&mut rng, clip, frame, noise_m, height);
                let hits =
                    search(&db.table, &db.windows, &Query::Posture(posture), &options).unwrap();
                // The source window: same clip, centred within a quarter window of the frame.
                let found = hits.iter().position(|h| {
                    h.clip_id == *clip_id
                        && (h.start_frame as usize + half).abs_diff(frame) <= half / 2
                });
                top1 += usize::from(found == Some(0));
                top5 += usize::from(found.is_some_and(|i| i < 5));
            }
            let pct = |n: usize| 100.0 * n as f64 / queries_per_level as f64;
            report += &format!(
                "{:.1} | {align:?} | {height:?} | {:.0} % | {:.0} %\n",
                noise_m * 100.0,
                pct(top1),
                pct(top5)
            );
            let required = align != Align::Off;
            if required && pct(top5) < 90.0 {
                failures.push(format!("{align:?} {height:?} at {noise_m} m"));
            }
        }
    }
    println!("{report}");
    assert!(
        failures.is_empty(),
        "top-5 below 90 %: {failures:?}\n{report}"
    );
}

/// One view can put a hidden hand anywhere: with one hand 35 cm off (and 3.5 cm noise on every
/// joint), the plain search loses the source window; doubting the hands keeps it, and costs
/// little when the hands are right.
#[test]
fn a_wrong_hand_is_doubted_not_trusted() {
    let db = real_database();
    let clips = real_clips();
    let options = SearchOptions::default();
    let half = options.window_frames as usize / 2;
    let queries = 100;
    let mut rng = StdRng::seed_from_u64(7);
    let (mut plain, mut doubting, mut doubting_right_hands) = (0, 0, 0);
    for _ in 0..queries {
        let (clip_id, clip) = &clips[rng.random_range(0..clips.len())];
        let frame = rng.random_range(half..clip.frame_count() - half);
        let (mut positions, _) = sensed_positions(&mut rng, clip, frame, 0.035);
        let right = PostureFeatures::from_positions_measured(&positions);
        let hand = if rng.random_bool(0.5) {
            Joint::HandRight
        } else {
            Joint::HandLeft
        };
        let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        positions[hand.index()] += Quat::from_rotation_y(yaw) * Vec3::new(0.35, 0.0, 0.0);
        let wrong = PostureFeatures::from_positions_measured(&positions);
        let in_top5 = |hits: Vec<SearchHit>| {
            usize::from(hits.iter().take(5).any(|h| {
                h.clip_id == *clip_id && (h.start_frame as usize + half).abs_diff(frame) <= half / 2
            }))
        };
        let doubt = Doubt::one_hand();
        plain += in_top5(search(&db.table, &db.windows, &Query::Posture(wrong), &options).unwrap());
        doubting +=
            in_top5(search_doubting(&db.table, &db.windows, &wrong, &options, &doubt).unwrap());
        doubting_right_hands +=
            in_top5(search_doubting(&db.table, &db.windows, &right, &options, &doubt).unwrap());
    }
    let pct = |n: usize| 100.0 * n as f64 / queries as f64;
    println!(
        "one hand 35 cm off, top-5: plain {:.0} %, doubting {:.0} %; hands right, doubting {:.0} %",
        pct(plain),
        pct(doubting),
        pct(doubting_right_hands)
    );
    assert!(
        pct(doubting) >= 85.0,
        "doubting found {doubting} of {queries}"
    );
    assert!(
        doubting >= plain + 15,
        "doubting {doubting} vs plain {plain} of {queries}"
    );
    assert!(
        pct(doubting_right_hands) >= 90.0,
        "with the hands right, doubting found {doubting_right_hands} of {queries}"
    );
}

/// The sample database without every fourth clip (by id), and those clips held out as the
/// source of queries: no query has a near-copy in the table, as on a real archive of distinct
/// takes (the benchmark's replicated table has near-copies of every window), so the bounds must
/// separate windows that all score well above 0.
fn held_out_database() -> &'static (Database, Vec<RefClip>) {
    static DB: OnceLock<(Database, Vec<RefClip>)> = OnceLock::new();
    DB.get_or_init(|| {
        let full = real_database();
        let held = |id: ClipId| id.0 % 4 == 0;
        let stored: Vec<_> = sample_db()
            .feature_columns()
            .unwrap()
            .into_iter()
            .filter(|s| !held(s.clip_id))
            .collect();
        let frames = |c: &RefClip| RefClip {
            clip_id: c.clip_id,
            category: c.category.clone(),
            frames: c.frames.clone(),
        };
        let kept: Vec<RefClip> = full
            .clips
            .iter()
            .filter(|c| !held(c.clip_id))
            .map(frames)
            .collect();
        let out: Vec<RefClip> = full
            .clips
            .iter()
            .filter(|c| held(c.clip_id))
            .map(frames)
            .collect();
        assert!(out.len() >= 10, "{} clips held out", out.len());
        let table = FeatureTable::from_stored(stored).unwrap();
        assert_eq!(table.clips().len(), kept.len());
        (
            Database {
                table,
                windows: WindowCache::default(),
                clips: kept,
            },
            out,
        )
    })
}

/// A stretch of `n` frames of a held-out clip as a sensor sees a dancer: turned to another facing
/// and each vector jittered by up to 1 cm per component (in standing heights).
fn held_out_sequence(rng: &mut StdRng, clips: &[RefClip], n: usize) -> Vec<PostureFeatures> {
    let long: Vec<&RefClip> = clips.iter().filter(|c| c.frames.len() >= n).collect();
    let source = long[rng.random_range(0..long.len())];
    let start = rng.random_range(0..=source.frames.len() - n);
    let turn = Quat::from_rotation_y(rng.random_range(-3.1..3.1));
    source.frames[start..start + n]
        .iter()
        .map(|p| PostureFeatures {
            vectors: p.vectors.map(|v| {
                let jitter = Vec3::new(
                    rng.random_range(-0.01..0.01),
                    rng.random_range(-0.01..0.01),
                    rng.random_range(-0.01..0.01),
                );
                turn * (v + jitter)
            }),
            normals: p.normals.map(|m| turn * m),
        })
        .collect()
}

#[test]
fn fast_search_equals_the_reference_without_near_copies_in_the_table() {
    let (db, held_out) = held_out_database();
    let mut rng = StdRng::seed_from_u64(7);
    let mut skipped = 0;
    for round in 0..6 {
        let options = varied_options(round);
        let sequence = held_out_sequence(&mut rng, held_out, options.window_frames as usize);
        let posture = sequence[sequence.len() / 2];
        for query in [Query::Sequence(sequence), Query::Posture(posture)] {
            let is_sequence = matches!(query, Query::Sequence(_));
            let stats = searched_as_the_reference(
                db,
                &query,
                &options,
                &format!("held-out round {round}, sequence {is_sequence}"),
            );
            skipped += usize::from(stats.windows_exact * 4 < stats.windows);
        }
    }
    // Far from every window, the bounds still rule most of them out for most queries.
    assert!(
        skipped >= 8,
        "{skipped} of 12 queries scored under a quarter"
    );
}

#[test]
fn every_sequence_bound_is_at_most_its_window_score_without_near_copies() {
    let (db, held_out) = held_out_database();
    let mut rng = StdRng::seed_from_u64(11);
    let mut checked = 0usize;
    for (round, align) in [Align::Yaw, Align::YawShift, Align::Off]
        .into_iter()
        .enumerate()
    {
        let options = SearchOptions {
            window_frames: [60, 37, 60][round],
            mirror: if round == 1 {
                Mirror::Both
            } else {
                Mirror::Off
            },
            align,
            categories: vec![[Category::Latin, Category::Ballet, Category::Modern][round].clone()],
            ..SearchOptions::default()
        };
        let n = options.window_frames as usize;
        let sequence = held_out_sequence(&mut rng, held_out, n);
        let taper = options.sequence_taper();
        let label = format!("{align:?}");
        checked += bounds_at_most_scores(db, &Query::Sequence(sequence), &options, taper, &label);
    }
    assert!(checked > 5_000, "{checked} windows checked");
}
