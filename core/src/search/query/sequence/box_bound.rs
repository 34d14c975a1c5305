//! The box bound of a sequence's windows (see `query::sequence`): per variant and phase a kernel
//! query over box means, run over whole runs of clips for every window, or over one opened
//! block's windows.

use std::ops::Range;
use std::sync::Arc;

use rayon::prelude::*;

use super::super::super::bounds::{f32_down, f32_up};
use super::super::super::boxes::{
    BOX_CENTROID_X, BOX_CENTROID_Z, BOX_ENERGY, BOX_SPREAD, BoxTable,
};
use super::super::super::kernel::{self, FrameExtras};
use super::super::super::score::{Align, PostureTerms, SearchWeights};
use super::super::super::table::FeatureTable;
use super::super::{SearchOptions, Variant};
use super::kernel_query::{KernelQuery, Norms, SubsetQuery, frame_floor, term_magnitude};
use crate::motion::features::{FEATURE_DIMS, PostureFeatures, VECTOR_COUNT};

/// The box query of a sequence variant for windows whose first whole box starts `phase` frames
/// in (see the module docs): kernel frame `g` is the group of query frames
/// `phase + g L .. phase + (g + 1) L`, compared with the window's `g`-th whole box.
fn box_bound(
    variant: &Variant,
    taper: &[f64],
    weights: &SearchWeights,
    norms: &Norms,
    box_frames: usize,
    phase: usize,
) -> SubsetQuery {
    let mut query = KernelQuery::new();
    let mut covered = vec![0.0; taper.len()];
    let groups = (taper.len().saturating_sub(phase)) / box_frames;
    for g in 0..groups {
        let frames = phase + g * box_frames..phase + (g + 1) * box_frames;
        let tau = taper[frames.clone()]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if tau <= 0.0 {
            continue;
        }
        let postures = &variant.postures[frames.clone()];
        let mut mean = [0.0f64; FEATURE_DIMS];
        for p in postures {
            for (m, x) in mean.iter_mut().zip(p.to_array()) {
                *m += f64::from(x);
            }
        }
        mean = mean.map(|m| m / box_frames as f64);
        // The query's deviations: `Σ_j Σ_i w_i |δu_ij|²` and the spread `A_q`.
        let (mut vector_deviation, mut spread) = (0.0, 0.0);
        for p in postures {
            for (d, (x, m)) in p.to_array().into_iter().zip(mean).enumerate() {
                let delta = f64::from(x) - m;
                let slot = d / 3;
                if slot < VECTOR_COUNT {
                    let w = f64::from(weights.vectors[slot]);
                    vector_deviation += w * delta * delta;
                    spread += 2.0 * w * delta * delta;
                } else {
                    spread += f64::from(weights.normals[slot - VECTOR_COUNT]) * delta * delta;
                }
            }
        }
        let mean_posture = PostureFeatures::from_array(&mean.map(|m| m as f32));
        let weight = tau * box_frames as f64;
        let terms = PostureTerms::new(&mean_posture, weights, weight);
        let spread = f64::from(f32_up(spread.sqrt()));
        query.push(&terms, g, weight, f32_down(-tau * spread));
        query.constant += tau * vector_deviation;
        query.magnitude += weight * term_magnitude(&mean_posture, weights, norms)
            + 2.0 * tau * spread * norms.spread_max;
        // The means are rounded to `f32` too, and the database boxes were.
        query.roundings += 20.0;
        for c in &mut covered[frames] {
            *c = tau;
        }
    }
    for (j, &tau) in taper.iter().enumerate() {
        query.constant += (tau - covered[j]) * frame_floor(&variant.postures[j], weights, norms);
    }
    query.finish(weights)
}

/// The box queries of every variant and phase over one box table.
pub(in crate::search::query) struct BoxQueries {
    boxes: Arc<BoxTable>,
    /// Per variant, per phase.
    phases: Vec<Vec<SubsetQuery>>,
}

impl BoxQueries {
    pub(in crate::search::query) fn new(
        table: &FeatureTable,
        boxes: Arc<BoxTable>,
        variants: &[Variant],
        options: &SearchOptions,
    ) -> Self {
        let taper = options.sequence_taper().weights();
        let norms = Norms::new(table, boxes.spread_max());
        let box_frames = boxes.box_frames();
        let phases = variants
            .iter()
            .map(|v| {
                (0..box_frames)
                    .map(|phase| box_bound(v, &taper, &options.weights, &norms, box_frames, phase))
                    .collect()
            })
            .collect();
        Self { boxes, phases }
    }

    /// The box bounds of clip `index`'s windows `windows` (the smallest over the variants).
    pub(in crate::search::query) fn bounds(
        &self,
        index: usize,
        windows: Range<usize>,
        align: Align,
        scores: &mut Vec<f32>,
    ) -> Vec<f32> {
        let mut bounds = self.run_bounds(&[(index, windows)], align, scores);
        bounds.pop().unwrap_or_default()
    }

    /// The box bounds of every window of each of `clips` (`(index, windows)`, in table order),
    /// the smallest over the variants.
    pub(in crate::search::query) fn clip_bounds(
        &self,
        clips: &[(usize, usize)],
        align: Align,
    ) -> Vec<Vec<f32>> {
        box_runs(clips, &self.boxes)
            .par_iter()
            .map_init(Vec::new, |scores, run| {
                let run: Vec<(usize, Range<usize>)> = run
                    .iter()
                    .map(|&(index, windows)| (index, 0..windows))
                    .collect();
                self.run_bounds(&run, align, scores)
            })
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect()
    }

    /// The box bounds of windows of one clip, or of a run of clips that follow one another in
    /// the box table (`(index, windows)`, see [`box_runs`]), the smallest over the variants: one
    /// kernel pass per variant and phase over the run's boxes, since most clips of a real
    /// archive are a few seconds long and alone would fill a fraction of one lane block per pass.
    fn run_bounds(
        &self,
        run: &[(usize, Range<usize>)],
        align: Align,
        scores: &mut Vec<f32>,
    ) -> Vec<Vec<f32>> {
        let box_frames = self.boxes.box_frames();
        let mut bounds: Vec<Vec<f32>> = run
            .iter()
            .map(|(_, windows)| vec![f32::INFINITY; windows.len()])
            .collect();
        let (Some((first_clip, _)), Some((last_clip, _))) = (run.first(), run.last()) else {
            return bounds;
        };
        let run_start = self.boxes.clip_first_box(*first_clip);
        let run_end = self.boxes.clip_first_box(last_clip + 1);
        for variant in &self.phases {
            for (phase, (frames, totals)) in variant.iter().enumerate() {
                // Windows `t = b L − phase` from the first at or after each range's start, `b`
                // the window's first whole box: the first window, and the boxes (in the table)
                // of the scores of the range's windows.
                let positions = |index: usize, windows: &Range<usize>| {
                    let first_box = (windows.start + phase).div_ceil(box_frames);
                    let first_window = first_box * box_frames - phase;
                    let first = self.boxes.clip_first_box(index) + first_box;
                    let count = windows
                        .end
                        .saturating_sub(first_window)
                        .div_ceil(box_frames);
                    (first_window, first..first + count)
                };
                let spans = || {
                    run.iter()
                        .map(|(index, windows)| positions(*index, windows).1)
                        .filter(|span| !span.is_empty())
                };
                let (Some(lo), Some(hi)) = (
                    spans().map(|span| span.start).min(),
                    spans().map(|span| span.end).max(),
                ) else {
                    continue;
                };
                // A window's boxes lie in its clip, so the kernel reads inside the run (a query
                // too short for a whole box reads nothing, and its windows may start in a
                // clip's tail past the last box).
                debug_assert!(
                    frames.is_empty()
                        || hi + frames.iter().map(|f| f.offset).max().unwrap_or(0) <= run_end
                );
                let columns = self.boxes.clip_columns(*first_clip, lo - run_start);
                let extras = FrameExtras {
                    energy: columns[BOX_ENERGY],
                    centroid: [columns[BOX_CENTROID_X], columns[BOX_CENTROID_Z]],
                    spread: Some(columns[BOX_SPREAD]),
                };
                let features: [&[f32]; FEATURE_DIMS] = std::array::from_fn(|d| columns[d]);
                kernel::subset_scores(&features, &extras, hi - lo, frames, totals, align, scores);
                for ((index, windows), bounds) in run.iter().zip(&mut bounds) {
                    let (first_window, span) = positions(*index, windows);
                    if span.is_empty() {
                        continue;
                    }
                    for (t, &s) in (first_window..windows.end)
                        .step_by(box_frames)
                        .zip(&scores[span.start - lo..span.end - lo])
                    {
                        let bound = &mut bounds[t - windows.start];
                        *bound = bound.min(s);
                    }
                }
            }
        }
        bounds
    }
}

/// Boxes of one coarse kernel pass, about: a few thousand windows keep the lanes full and the
/// pass's columns in the core's cache.
const RUN_BOXES: usize = 2048;

/// The clips (`(index, windows)`, in table order) cut into runs of clips that follow one another
/// in the box table, each up to about [`RUN_BOXES`] boxes.
fn box_runs<'a>(clips: &'a [(usize, usize)], boxes: &BoxTable) -> Vec<&'a [(usize, usize)]> {
    let mut runs = Vec::new();
    let mut start = 0;
    for i in 1..=clips.len() {
        let ends = i == clips.len()
            || clips[i].0 != clips[i - 1].0 + 1
            || boxes.clip_first_box(clips[i].0) - boxes.clip_first_box(clips[start].0) >= RUN_BOXES;
        if ends {
            runs.push(&clips[start..i]);
            start = i;
        }
    }
    runs
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;
    use rand::rngs::StdRng;

    use super::super::super::super::boxes::{COARSE_BOX_FRAMES, FINE_BOX_FRAMES};
    use super::super::super::super::tests::random_database;
    use super::super::super::{Mirror, Query, eligible_clips, query_variants};
    use super::*;
    use crate::motion::Category;

    /// The coarse pass scores runs of clips in one kernel pass each; every window's bound must be
    /// the one its clip gets alone (and a block of its windows), whatever the runs (gaps where a
    /// category is left out, runs cut at [`RUN_BOXES`]).
    #[test]
    fn bounds_over_runs_of_clips_equal_each_clips_own() {
        let mut rng = StdRng::seed_from_u64(7);
        let db = random_database(&mut rng, 300);
        let mut runs_seen = 0;
        for (round, align) in [Align::Off, Align::Yaw, Align::YawShift]
            .into_iter()
            .enumerate()
        {
            let options = SearchOptions {
                mirror: Mirror::Both,
                align,
                categories: if round == 1 {
                    vec![Category::Ballet, Category::Modern]
                } else {
                    Vec::new()
                },
                ..SearchOptions::default()
            };
            let n = options.window_frames as usize;
            let stretch = db.clips.iter().find(|c| c.frames.len() >= n + 5).unwrap();
            let query = Query::Sequence(stretch.frames[5..5 + n].to_vec());
            let variants = query_variants(&query, &options).unwrap();
            let clips = eligible_clips(&db.table, &options);
            for box_frames in [COARSE_BOX_FRAMES, FINE_BOX_FRAMES] {
                let boxes = db
                    .windows
                    .box_table(&db.table, &options.weights, box_frames)
                    .unwrap();
                runs_seen += box_runs(&clips, &boxes).len();
                let queries = BoxQueries::new(&db.table, boxes, &variants, &options);
                let together = queries.clip_bounds(&clips, align);
                assert_eq!(together.len(), clips.len());
                let mut scores = Vec::new();
                for (&(index, windows), together) in clips.iter().zip(&together) {
                    let alone = queries.bounds(index, 0..windows, align, &mut scores);
                    assert!(alone.iter().all(|b| b.is_finite()));
                    assert_eq!(
                        together.iter().map(|b| b.to_bits()).collect::<Vec<_>>(),
                        alone.iter().map(|b| b.to_bits()).collect::<Vec<_>>(),
                        "clip {index}, {box_frames}-frame boxes, {align:?}"
                    );
                    // And an opened block's windows get the same bounds as in their whole clip.
                    let block = windows / 3..(windows / 3 + 32).min(windows);
                    let part = queries.bounds(index, block.clone(), align, &mut scores);
                    assert_eq!(
                        part.iter().map(|b| b.to_bits()).collect::<Vec<_>>(),
                        alone[block].iter().map(|b| b.to_bits()).collect::<Vec<_>>(),
                        "clip {index}, a block of its windows"
                    );
                }
            }
        }
        // Several runs per pass: cut by length and, with a category left out, by gaps.
        assert!(runs_seen > 12, "{runs_seen} runs");
    }
}
