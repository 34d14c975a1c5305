//! The reference search (straight loops over decoded frames) and the tests that hold the fast
//! path to it.

#![expect(
    clippy::needless_range_loop,
    reason = "the reference indexes like the paper's sums"
)]

use glam::{DQuat, DVec3, Quat, Vec3};
use rand::rngs::StdRng;
use rand::{Rng as _, SeedableRng as _};

use super::score::{Taper, facing_yaw_rad, mirrored_about_yaw};
use super::*;
use crate::motion::features::PostureFeatures;
use crate::motion::{Category, Clip, ClipMeta};
use crate::skeleton::{JOINT_COUNT, Joint, Skeleton};

/// Relative tolerance of scores against the reference, with an absolute floor for scores near 0.
const SCORE_TOLERANCE: f64 = 1e-4;
const SCORE_FLOOR: f64 = 1e-5;

pub(crate) struct RefClip {
    pub clip_id: ClipId,
    pub category: Category,
    pub frames: Vec<PostureFeatures>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RefHit {
    pub clip_id: ClipId,
    pub start_frame: u32,
    pub score: f64,
    pub mirrored: bool,
}

fn d(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// Score of one window by the definition: closed-form θ and s from explicit sums, then the
/// squared distances and normal terms evaluated on the transformed database postures.
pub(crate) fn reference_window_score(
    query: &[PostureFeatures],
    window: &[PostureFeatures],
    taper: Taper,
    weights: &SearchWeights,
    align: Align,
) -> f64 {
    let taper_weights = taper.weights();
    let taper = &taper_weights;
    let q = |j: usize| {
        if query.len() == 1 {
            &query[0]
        } else {
            &query[j]
        }
    };
    let wv: Vec<f64> = weights.vectors.iter().map(|&w| f64::from(w)).collect();
    let wn: Vec<f64> = weights.normals.iter().map(|&w| f64::from(w)).collect();
    let w_total: f64 = wv.iter().sum();
    let (mut dot, mut cross) = (0.0, 0.0);
    let (mut h, mut g) = (DVec3::ZERO, DVec3::ZERO);
    for (j, f) in window.iter().enumerate() {
        let u = q(j);
        let t = taper[j];
        for i in 0..5 {
            let (a, b) = (d(u.vectors[i]), d(f.vectors[i]));
            dot += t * 2.0 * wv[i] * (a.x * b.x + a.z * b.z);
            cross += t * 2.0 * wv[i] * (a.x * b.z - a.z * b.x);
            h += t * wv[i] * DVec3::new(a.x, 0.0, a.z);
            g += t * wv[i] * DVec3::new(b.x, 0.0, b.z);
        }
        for k in 0..2 {
            let (a, b) = (d(u.normals[k]), d(f.normals[k]));
            dot += t * wn[k] * (a.x * b.x + a.z * b.z);
            cross += t * wn[k] * (a.x * b.z - a.z * b.x);
        }
    }
    let (yaw, shift) = match align {
        Align::Off => (0.0, DVec3::ZERO),
        Align::Yaw => (cross.atan2(dot), DVec3::ZERO),
        Align::YawShift => {
            let dot = dot - 2.0 * (h.x * g.x + h.z * g.z) / w_total;
            let cross = cross - 2.0 * (h.x * g.z - h.z * g.x) / w_total;
            let yaw = cross.atan2(dot);
            (yaw, (h - DQuat::from_rotation_y(yaw) * g) / w_total)
        }
    };
    window_score_at(query, window, taper, weights, yaw, shift)
}

/// The score of a window under a given rotation and shift.
pub(crate) fn window_score_at(
    query: &[PostureFeatures],
    window: &[PostureFeatures],
    taper: &[f64],
    weights: &SearchWeights,
    yaw_rad: f64,
    shift: DVec3,
) -> f64 {
    let r = DQuat::from_rotation_y(yaw_rad);
    let mut score = 0.0;
    for (j, f) in window.iter().enumerate() {
        let u = if query.len() == 1 {
            &query[0]
        } else {
            &query[j]
        };
        let mut s = 0.0;
        for i in 0..5 {
            let moved = r * d(f.vectors[i]) + DVec3::new(shift.x, 0.0, shift.z);
            s += f64::from(weights.vectors[i]) * (d(u.vectors[i]) - moved).length_squared();
        }
        for k in 0..2 {
            s += f64::from(weights.normals[k]) * (1.0 - d(u.normals[k]).dot(r * d(f.normals[k])));
        }
        score += taper[j] * s;
    }
    score
}

/// The whole search by the definition: every window scored, sorted by (score, clip, frame),
/// taken greedily unless it overlaps a taken window of its clip too much.
pub(crate) fn reference_search(
    clips: &[RefClip],
    query: &Query,
    options: &SearchOptions,
) -> Vec<RefHit> {
    let n_f = options.window_frames as usize;
    let taper = match query {
        Query::Posture(_) => options.posture_taper(),
        Query::Sequence(_) => options.sequence_taper(),
    };
    let original: Vec<PostureFeatures> = match query {
        Query::Posture(p) => vec![*p],
        Query::Sequence(s) => s.clone(),
    };
    let mut variants = vec![(original.clone(), false)];
    if options.mirror == Mirror::Both {
        let yaw = facing_yaw_rad(&original[original.len() / 2]);
        variants.push((
            original
                .iter()
                .map(|p| mirrored_about_yaw(p, yaw))
                .collect(),
            true,
        ));
    }
    let mut all = Vec::new();
    for clip in clips {
        if !options.categories.is_empty() && !options.categories.contains(&clip.category) {
            continue;
        }
        if clip.frames.len() < n_f {
            continue;
        }
        for t in 0..=clip.frames.len() - n_f {
            let window = &clip.frames[t..t + n_f];
            let mut best = (f64::INFINITY, false);
            for (q, mirrored) in &variants {
                let s = reference_window_score(q, window, taper, &options.weights, options.align);
                if s < best.0 {
                    best = (s, *mirrored);
                }
            }
            all.push(RefHit {
                clip_id: clip.clip_id,
                start_frame: t as u32,
                score: best.0,
                mirrored: best.1,
            });
        }
    }
    all.sort_by(|a, b| {
        a.score
            .total_cmp(&b.score)
            .then(a.clip_id.cmp(&b.clip_id))
            .then(a.start_frame.cmp(&b.start_frame))
    });
    let gap = options.min_gap_frames() as i64;
    let mut taken: Vec<RefHit> = Vec::new();
    for hit in all {
        if taken.len() == options.top_k {
            break;
        }
        let clash = taken.iter().any(|t| {
            t.clip_id == hit.clip_id
                && (i64::from(t.start_frame) - i64::from(hit.start_frame)).abs() < gap
        });
        if !clash {
            taken.push(hit);
        }
    }
    taken
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= SCORE_TOLERANCE * a.abs().max(b.abs()) + SCORE_FLOOR
}

/// Asserts the fast result equals the reference: same windows in the same order, scores within
/// tolerance; two entries may only trade places if their scores tie within tolerance.
pub(crate) fn assert_same_hits(fast: &[SearchHit], reference: &[RefHit], context: &str) {
    assert_eq!(
        fast.len(),
        reference.len(),
        "{context}: {} hits, reference has {}",
        fast.len(),
        reference.len()
    );
    for (i, (f, r)) in fast.iter().zip(reference).enumerate() {
        assert!(
            close(f.score, r.score),
            "{context}: hit {i} score {} vs reference {}",
            f.score,
            r.score
        );
        if (f.clip_id, f.start_frame) != (r.clip_id, r.start_frame) {
            let tie = reference.iter().any(|o| {
                (o.clip_id, o.start_frame) == (f.clip_id, f.start_frame) && close(o.score, r.score)
            });
            assert!(
                tie,
                "{context}: hit {i} is clip {} frame {}, reference clip {} frame {}",
                f.clip_id, f.start_frame, r.clip_id, r.start_frame
            );
        }
    }
}

/// A smoothly moving synthetic dancer: every joint swings around a random offset, the root
/// travels and turns.
pub(crate) fn synthetic_clip(rng: &mut StdRng, frames: usize, name: &str) -> Clip {
    let skeleton = Skeleton::default().scaled(rng.random_range(0.6..1.1));
    let mut axes = Vec::new();
    for _ in 0..JOINT_COUNT {
        let axis = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize_or_zero();
        let amplitude: f32 = rng.random_range(0.1..1.2);
        let speed: f32 = rng.random_range(0.02..0.15);
        let phase: f32 = rng.random_range(0.0..6.3);
        axes.push((axis, amplitude, speed, phase));
    }
    let turn_speed: f32 = rng.random_range(-0.05..0.05);
    let start_yaw: f32 = rng.random_range(-3.1..3.1);
    let mut rotations = Vec::with_capacity(frames * JOINT_COUNT);
    let mut roots = Vec::with_capacity(frames);
    for f in 0..frames {
        let t = f as f32;
        roots.push(Vec3::new(0.01 * t, 0.9 + 0.05 * (0.1 * t).sin(), 0.0));
        for (j, (axis, amplitude, speed, phase)) in axes.iter().enumerate() {
            let angle = amplitude * (speed * t + phase).sin();
            let q = Quat::from_axis_angle(*axis, angle);
            rotations.push(if j == Joint::ROOT.index() {
                Quat::from_rotation_y(start_yaw + turn_speed * t)
                    * Quat::from_axis_angle(*axis, 0.2 * angle)
            } else {
                q
            });
        }
    }
    Clip::new(
        ClipMeta {
            name: name.to_owned(),
            ..ClipMeta::default()
        },
        30.0,
        skeleton,
        roots,
        rotations,
    )
    .unwrap()
}

pub(crate) struct Database {
    pub table: FeatureTable,
    pub windows: WindowCache,
    pub clips: Vec<RefClip>,
}

pub(crate) fn database_of(clips: &[(ClipId, Clip)]) -> Database {
    let table = FeatureTable::from_clips(clips.iter().map(|(id, c)| (*id, c))).unwrap();
    let clips = clips
        .iter()
        .map(|(clip_id, clip)| RefClip {
            clip_id: *clip_id,
            category: clip.meta.category.clone(),
            frames: (0..clip.frame_count() as u32)
                .map(|f| table.frame_features(*clip_id, f).unwrap())
                .collect(),
        })
        .collect();
    Database {
        table,
        windows: WindowCache::default(),
        clips,
    }
}

pub(crate) fn random_database(rng: &mut StdRng, clip_count: usize) -> Database {
    let categories = [Category::Ballet, Category::Latin, Category::Modern];
    let clips: Vec<(ClipId, Clip)> = (0..clip_count)
        .map(|i| {
            let frames = rng.random_range(20..260);
            let mut clip = synthetic_clip(rng, frames, &format!("clip{i}"));
            clip.meta.category = categories[rng.random_range(0..categories.len())].clone();
            // Ids out of order and with gaps, as a database that had deletions.
            (ClipId(1000 - 7 * i as i64), clip)
        })
        .collect();
    database_of(&clips)
}

fn perturbed(rng: &mut StdRng, p: &PostureFeatures, amount: f32) -> PostureFeatures {
    let turn = Quat::from_rotation_y(rng.random_range(-3.1..3.1));
    let mut jitter = || {
        Vec3::new(
            rng.random_range(-amount..amount),
            rng.random_range(-amount..amount),
            rng.random_range(-amount..amount),
        )
    };
    PostureFeatures {
        vectors: p.vectors.map(|v| turn * (v + jitter())),
        normals: p
            .normals
            .map(|n| (turn * (n + jitter())).normalize_or_zero()),
    }
}

#[test]
fn fast_search_equals_the_reference_on_random_databases() {
    let mut checked = 0;
    for seed in 0..6u64 {
        let mut rng = StdRng::seed_from_u64(seed);
        let db = random_database(&mut rng, 14);
        for round in 0..6 {
            let aligns = [Align::Off, Align::Yaw, Align::YawShift];
            let options = SearchOptions {
                window_frames: [1, 7, 30, 60][rng.random_range(0..4)],
                posture_taper_frames: [1, 4, 9, 60][rng.random_range(0..4)],
                top_k: [1, 5, 10, 25][rng.random_range(0..4)],
                max_overlap_ratio: [0.0, 0.25, 0.5, 1.0][rng.random_range(0..4)],
                categories: if round % 3 == 2 {
                    vec![Category::Latin, Category::Modern]
                } else {
                    Vec::new()
                },
                mirror: if round % 2 == 1 {
                    Mirror::Both
                } else {
                    Mirror::Off
                },
                align: aligns[round % 3],
                weights: if seed % 2 == 1 {
                    SearchWeights {
                        vectors: [1.0, 0.5, 2.0, 1.0, 0.25],
                        normals: [0.5, 0.1],
                    }
                } else {
                    SearchWeights::default()
                },
            };
            let source = &db.clips[rng.random_range(0..db.clips.len())];
            let frame = rng.random_range(0..source.frames.len());
            let posture = perturbed(&mut rng, &source.frames[frame], 0.03);
            let query = Query::Posture(posture);
            let fast = search(&db.table, &db.windows, &query, &options).unwrap();
            let reference = reference_search(&db.clips, &query, &options);
            assert_same_hits(
                &fast,
                &reference,
                &format!("seed {seed} round {round} {options:?}"),
            );
            checked += 1;

            // A sequence: a perturbed stretch of some clip.
            let n = options.window_frames as usize;
            let long: Vec<&RefClip> = db.clips.iter().filter(|c| c.frames.len() >= n).collect();
            let source = long[rng.random_range(0..long.len())];
            let start = rng.random_range(0..=source.frames.len() - n);
            let sequence = Query::Sequence(
                source.frames[start..start + n]
                    .iter()
                    .map(|p| perturbed(&mut rng, p, 0.02))
                    .collect(),
            );
            let fast = search(&db.table, &db.windows, &sequence, &options).unwrap();
            let reference = reference_search(&db.clips, &sequence, &options);
            assert_same_hits(
                &fast,
                &reference,
                &format!("sequence seed {seed} round {round}"),
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 72);
}

#[test]
fn closed_form_alignment_is_optimal() {
    let mut rng = StdRng::seed_from_u64(7);
    let db = random_database(&mut rng, 3);
    let weights = SearchWeights::default();
    for _ in 0..40 {
        let clip = &db.clips[rng.random_range(0..db.clips.len())];
        let n = 10.min(clip.frames.len());
        let window = &clip.frames[..n];
        let source = clip.frames[rng.random_range(0..n)];
        let query = vec![perturbed(&mut rng, &source, 0.1)];
        let taper = Taper::new(n as u32, n as u32);
        let tw = taper.weights();
        let yaw_only = reference_window_score(&query, window, taper, &weights, Align::Yaw);
        let full = reference_window_score(&query, window, taper, &weights, Align::YawShift);
        let off = reference_window_score(&query, window, taper, &weights, Align::Off);
        assert!(full <= yaw_only + 1e-12 && yaw_only <= off + 1e-12);
        // No angle on a fine grid, and no nearby shift, does better.
        for step in 0..720 {
            let yaw = f64::from(step) * std::f64::consts::PI / 360.0;
            let at = window_score_at(&query, window, &tw, &weights, yaw, DVec3::ZERO);
            assert!(at >= yaw_only - 1e-12, "yaw {yaw}: {at} < {yaw_only}");
            for shift in [DVec3::X, DVec3::NEG_X, DVec3::Z, DVec3::NEG_Z] {
                let at = window_score_at(&query, window, &tw, &weights, yaw, 0.01 * shift);
                assert!(at >= full - 1e-12);
            }
        }
    }
}

#[test]
fn fast_scores_match_the_window_definition_and_the_alignment_reproduces_them() {
    let mut rng = StdRng::seed_from_u64(11);
    let db = random_database(&mut rng, 5);
    for align in [Align::Off, Align::Yaw, Align::YawShift] {
        let options = SearchOptions {
            align,
            top_k: 5,
            window_frames: 20,
            ..SearchOptions::default()
        };
        let clip = &db.clips[0];
        let posture = perturbed(&mut rng, &clip.frames[10], 0.05);
        for hit in search(&db.table, &db.windows, &Query::Posture(posture), &options).unwrap() {
            let frames = &db
                .clips
                .iter()
                .find(|c| c.clip_id == hit.clip_id)
                .unwrap()
                .frames;
            let window = &frames[hit.start_frame as usize..][..20];
            // Applying the reported alignment to the database window gives the reported score.
            let a = hit.alignment;
            let shift = DVec3::new(
                f64::from(a.shift_xz_heights.x),
                0.0,
                f64::from(a.shift_xz_heights.y),
            );
            let at = window_score_at(
                &[posture],
                window,
                &options.posture_taper().weights(),
                &options.weights,
                f64::from(a.yaw_rad),
                shift,
            );
            assert!(
                (at - hit.score).abs() < 1e-5,
                "{align:?}: {at} vs {}",
                hit.score
            );
            assert!(hit.similarity_pct > 0.0 && hit.similarity_pct <= 100.0);
        }
    }
}

#[test]
fn quantised_scores_stay_within_their_bound() {
    let mut rng = StdRng::seed_from_u64(5);
    let db = random_database(&mut rng, 6);
    let weights = SearchWeights::default();
    let taper = Taper::new(30, 11);
    let windows = db.windows.window_table(&db.table, taper, &weights).unwrap();
    for align in [Align::Off, Align::Yaw, Align::YawShift] {
        let clip = &db.clips[1];
        let posture = perturbed(&mut rng, &clip.frames[3], 0.05);
        let terms = score::PostureTerms::new(&posture, &weights, 1.0);
        let totals = score::QueryTotals::from_terms([&terms], &weights);
        let folded = windows.fold(&terms, &totals);
        let bound = windows.score_error_bound(&terms, &totals, align);
        assert!(bound < 1e-3, "the 16-bit bound is tight: {bound}");
        let mut worst: f64 = 0.0;
        for block in windows.summaries().blocks() {
            let clip = &db.clips[block.clip_index as usize];
            let mut out = Vec::new();
            windows.score_block(block, &[folded], align, &mut out);
            for (o, &quantised) in out.iter().enumerate() {
                let t = block.first_window as usize + o;
                let exact = reference_window_score(
                    &[posture],
                    &clip.frames[t..t + 30],
                    taper,
                    &weights,
                    align,
                );
                let error = (f64::from(quantised) - exact).abs();
                worst = worst.max(error);
                assert!(
                    error <= bound,
                    "{align:?} clip {} window {t}: {error} > {bound}",
                    block.clip_index
                );
            }
        }
        assert!(worst > 0.0, "quantisation does move scores");
    }
}

#[test]
fn column_file_table_searches_like_the_in_memory_one() {
    let mut rng = StdRng::seed_from_u64(3);
    let db = random_database(&mut rng, 8);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("columns.f32");
    let frame_count = db.table.frame_count();
    let mut flat = vec![Vec::new(); crate::motion::features::FEATURE_DIMS];
    for clip in &db.clips {
        for f in &clip.frames {
            for (dim, v) in f.to_array().into_iter().enumerate() {
                flat[dim].push(v);
            }
        }
    }
    FeatureTable::write_column_file(&path, frame_count, |dim, out| {
        out.copy_from_slice(&flat[dim])
    })
    .unwrap();
    let on_disk = FeatureTable::from_column_file(&path, db.table.clips().to_vec()).unwrap();
    let options = SearchOptions {
        mirror: Mirror::Both,
        ..SearchOptions::default()
    };
    let posture = perturbed(&mut rng, &db.clips[2].frames[40], 0.02);
    let a = search(&db.table, &db.windows, &Query::Posture(posture), &options).unwrap();
    let b = search(
        &on_disk,
        &WindowCache::default(),
        &Query::Posture(posture),
        &options,
    )
    .unwrap();
    assert_eq!(a, b);
    assert!(!a.is_empty());
    let long = db.clips.iter().find(|c| c.frames.len() >= 60).unwrap();
    let sequence = Query::Sequence(long.frames[..60].to_vec());
    let a = search(&db.table, &db.windows, &sequence, &options).unwrap();
    let b = search(&on_disk, &WindowCache::default(), &sequence, &options).unwrap();
    assert_eq!(a, b);
    assert!(!a.is_empty());
    // A short file is refused.
    std::fs::write(&path, [0u8; 12]).unwrap();
    assert!(matches!(
        FeatureTable::from_column_file(&path, db.table.clips().to_vec()),
        Err(SearchError::ColumnFileSize { .. })
    ));
}

#[test]
fn bad_queries_and_options_are_errors() {
    let mut rng = StdRng::seed_from_u64(1);
    let db = random_database(&mut rng, 2);
    let p = db.clips[0].frames[0];
    let short = Query::Sequence(vec![p; 3]);
    assert!(matches!(
        search(&db.table, &db.windows, &short, &SearchOptions::default()),
        Err(SearchError::SequenceLength {
            expected: 60,
            actual: 3
        })
    ));
    let mut nan = p;
    nan.vectors[2].x = f32::NAN;
    assert!(matches!(
        search(
            &db.table,
            &db.windows,
            &Query::Posture(nan),
            &SearchOptions::default()
        ),
        Err(SearchError::NonFiniteQuery { frame: 0 })
    ));
    let options = SearchOptions {
        max_overlap_ratio: 1.5,
        ..SearchOptions::default()
    };
    assert!(matches!(
        search(&db.table, &db.windows, &Query::Posture(p), &options),
        Err(SearchError::BadOption(_))
    ));
    let options = SearchOptions {
        top_k: 0,
        ..SearchOptions::default()
    };
    assert!(
        search(&db.table, &db.windows, &Query::Posture(p), &options)
            .unwrap()
            .is_empty()
    );
}

#[test]
fn every_bound_is_at_most_the_score_of_its_window() {
    let mut checked = 0usize;
    for seed in 0..4u64 {
        let mut rng = StdRng::seed_from_u64(100 + seed);
        let db = random_database(&mut rng, 6);
        for align in [Align::Off, Align::Yaw, Align::YawShift] {
            let options = SearchOptions {
                window_frames: [7, 30, 60][rng.random_range(0..3)],
                posture_taper_frames: [1, 3, 9][rng.random_range(0..3)],
                mirror: if seed % 2 == 1 {
                    Mirror::Both
                } else {
                    Mirror::Off
                },
                align,
                weights: if seed >= 2 {
                    SearchWeights {
                        vectors: [1.0, 0.5, 2.0, 0.0, 0.25],
                        normals: [0.5, 0.0],
                    }
                } else {
                    SearchWeights::default()
                },
                ..SearchOptions::default()
            };
            let n = options.window_frames as usize;
            let source = &db.clips[rng.random_range(0..db.clips.len())];
            let frame = rng.random_range(0..source.frames.len());
            let posture = perturbed(&mut rng, &source.frames[frame], 0.03);
            let long: Vec<&RefClip> = db.clips.iter().filter(|c| c.frames.len() >= n).collect();
            let stretch = long[rng.random_range(0..long.len())];
            let start = rng.random_range(0..=stretch.frames.len() - n);
            let sequence: Vec<PostureFeatures> = stretch.frames[start..start + n]
                .iter()
                .map(|p| perturbed(&mut rng, p, 0.02))
                .collect();
            for (query, taper) in [
                (Query::Posture(posture), options.posture_taper()),
                (Query::Sequence(sequence), options.sequence_taper()),
            ] {
                let label = format!("{align:?} {:?}", matches!(query, Query::Sequence(_)));
                checked += bounds_at_most_scores(&db, &query, &options, taper, &label);
            }
        }
    }
    assert!(checked > 10_000, "{checked} windows checked");
}

/// A database like the benchmark's: clips copied many times, each copy turned to another facing
/// and jittered a little, so that most windows have near twins and the bounds must separate
/// near-equal scores.
fn replicated_database(rng: &mut StdRng, clips: usize, copies: usize) -> Database {
    let categories = [Category::Ballet, Category::Latin];
    let originals: Vec<Clip> = (0..clips)
        .map(|i| {
            let frames = rng.random_range(90..220);
            synthetic_clip(rng, frames, &format!("clip{i}"))
        })
        .collect();
    let base = database_of(
        &originals
            .iter()
            .enumerate()
            .map(|(i, c)| (ClipId(i as i64), c.clone()))
            .collect::<Vec<_>>(),
    );
    let mut builder = FeatureTableBuilder::default();
    let mut ref_clips = Vec::new();
    for copy in 0..copies {
        for (i, clip) in base.clips.iter().enumerate() {
            let turn = Quat::from_rotation_y(rng.random_range(-3.1..3.1));
            let frames: Vec<PostureFeatures> = clip
                .frames
                .iter()
                .map(|p| {
                    let mut jitter = || {
                        0.002
                            * Vec3::new(
                                rng.random_range(-1.0..1.0),
                                rng.random_range(-1.0..1.0),
                                rng.random_range(-1.0..1.0),
                            )
                    };
                    PostureFeatures {
                        vectors: p.vectors.map(|v| turn * v + jitter()),
                        normals: p.normals.map(|n| (turn * n + jitter()).normalize_or_zero()),
                    }
                })
                .collect();
            let mut columns = vec![0.0; frames.len() * crate::motion::features::FEATURE_DIMS];
            for (f, p) in frames.iter().enumerate() {
                for (d, v) in p.to_array().into_iter().enumerate() {
                    columns[d * frames.len() + f] = v;
                }
            }
            let clip_id = ClipId((copy * clips + i) as i64 + 1);
            let category = categories[(copy + i) % 2].clone();
            builder
                .push(clip_id, category.clone(), 30.0, &columns)
                .unwrap();
            ref_clips.push(RefClip {
                clip_id,
                category,
                frames,
            });
        }
    }
    Database {
        table: builder.finish(),
        windows: WindowCache::default(),
        clips: ref_clips,
    }
}

/// Asserts every window's lower bound for `query` is at most the reference score of the window
/// against the query (and, with [`Mirror::Both`], its mirror about the middle posture's
/// facing); returns how many windows were checked.
pub(super) fn bounds_at_most_scores(
    db: &Database,
    query: &Query,
    options: &SearchOptions,
    taper: Taper,
    label: &str,
) -> usize {
    let original = match query {
        Query::Posture(p) => vec![*p],
        Query::Sequence(s) => s.clone(),
    };
    let mut variants = vec![original.clone()];
    if options.mirror == Mirror::Both {
        let yaw = facing_yaw_rad(&original[original.len() / 2]);
        variants.push(
            original
                .iter()
                .map(|p| mirrored_about_yaw(p, yaw))
                .collect(),
        );
    }
    let n = options.window_frames as usize;
    let mut checked = 0;
    let bounds = query::window_lower_bounds(&db.table, &db.windows, query, options).unwrap();
    for (index, bounds) in bounds {
        let clip = &db.clips[index];
        for (t, &bound) in bounds.iter().enumerate() {
            let score = variants
                .iter()
                .map(|q| {
                    reference_window_score(
                        q,
                        &clip.frames[t..t + n],
                        taper,
                        &options.weights,
                        options.align,
                    )
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                f64::from(bound) <= score,
                "{label}: clip {index} window {t} bound {bound} > score {score}"
            );
            checked += 1;
        }
    }
    checked
}

/// Searches `db` fast and by the reference, asserts the same `options.top_k` hits, and gives
/// the fast search's pruning.
pub(super) fn searched_as_the_reference(
    db: &Database,
    query: &Query,
    options: &SearchOptions,
    label: &str,
) -> PruningStats {
    let (fast, stats) = search_with_stats(&db.table, &db.windows, query, options).unwrap();
    let reference = reference_search(&db.clips, query, options);
    assert_same_hits(&fast, &reference, label);
    assert_eq!(fast.len(), options.top_k, "{label}");
    stats
}

/// The options of an exactness round: the three alignments in turn, the mirror on odd rounds,
/// and a category filter on round 4.
pub(super) fn varied_options(round: usize) -> SearchOptions {
    SearchOptions {
        align: [Align::Yaw, Align::YawShift, Align::Off][round % 3],
        mirror: if round % 2 == 1 {
            Mirror::Both
        } else {
            Mirror::Off
        },
        categories: if round == 4 {
            vec![Category::Latin]
        } else {
            Vec::new()
        },
        ..SearchOptions::default()
    }
}

#[test]
fn bounded_search_equals_the_reference_on_a_replicated_database_and_skips_most_of_it() {
    let mut rng = StdRng::seed_from_u64(21);
    let db = replicated_database(&mut rng, 4, 8);
    let mut skipped_posture = 0;
    let mut skipped_sequence = 0;
    for round in 0..6 {
        let options = SearchOptions {
            // Fewer than the copies of each clip: the best windows are near twins.
            top_k: 5,
            ..varied_options(round)
        };
        let source = &db.clips[rng.random_range(0..db.clips.len())];
        let frame = rng.random_range(0..source.frames.len() - 60);
        let posture = Query::Posture(perturbed(&mut rng, &source.frames[frame + 30], 0.02));
        // One facing for the whole sequence, as a sensor sees a dancer, and jitter per frame.
        let turn = Quat::from_rotation_y(rng.random_range(-3.1..3.1));
        let sequence = Query::Sequence(
            source.frames[frame..frame + 60]
                .iter()
                .map(|p| {
                    let mut jitter = || {
                        Vec3::new(
                            rng.random_range(-0.01..0.01),
                            rng.random_range(-0.01..0.01),
                            rng.random_range(-0.01..0.01),
                        )
                    };
                    PostureFeatures {
                        vectors: p.vectors.map(|v| turn * (v + jitter())),
                        normals: p.normals.map(|n| turn * n),
                    }
                })
                .collect(),
        );
        for query in [posture, sequence] {
            let is_sequence = matches!(query, Query::Sequence(_));
            let stats = searched_as_the_reference(
                &db,
                &query,
                &options,
                &format!("round {round}, sequence {is_sequence}"),
            );
            if stats.windows_exact * 4 < stats.windows {
                if is_sequence {
                    skipped_sequence += 1;
                } else {
                    skipped_posture += 1;
                }
            }
        }
    }
    // The bounds rule out most windows for most queries; not for unaligned queries of a turned
    // dancer (every window scores high) nor where the category keeps fewer twins than results.
    assert!(
        skipped_posture >= 4 && skipped_sequence >= 3,
        "{skipped_posture}, {skipped_sequence}"
    );
}
