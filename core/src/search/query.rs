//! Queries and their execution: a single posture (the kiosk) or a posture sequence of `N_f`
//! frames, over all clips or some categories, optionally also mirrored.

use rayon::prelude::*;

use super::kernel::{self, SequenceCoefficients};
use super::score::{
    Align, Alignment, PostureTerms, QueryTotals, SearchWeights, Taper, WindowSums, facing_yaw_rad,
    mirrored_about_yaw, similarity_pct,
};
use super::table::{ClipColumns, FeatureTable};
use super::topk::{Candidate, TopK, select_in_clip};
use super::windows::{
    ENERGY_DIM, FoldedTerms, WINDOW_DIMS, WindowTable, window_count, window_features,
};
use super::{ClipId, SearchError};
use crate::motion::Category;
use crate::motion::features::{FEATURE_DIMS, PostureFeatures, VECTOR_COUNT};

/// What to look for.
#[derive(Clone, Debug, PartialEq)]
pub enum Query {
    /// One posture (a person striking a pose); it is compared with every frame of a window.
    Posture(PostureFeatures),
    /// `N_f` postures of a person moving, frame `j` compared with window frame `j`.
    Sequence(Vec<PostureFeatures>),
}

/// Whether to also search for the left/right-swapped query.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Mirror {
    /// The query as given.
    #[default]
    Off,
    /// The query and its mirror image (about the body's own sagittal plane); each window keeps
    /// the better of the two and says which.
    Both,
}

/// How to search.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchOptions {
    /// `N_f`: frames per window (default 60, two seconds at 30 fps).
    pub window_frames: u32,
    /// A single posture is compared with the central this many frames of each window, weighted
    /// by a triangle ([`Taper`]; default 3: weights 1, 2, 1 on the centre frame and its
    /// neighbours), so the clip returned holds the posture at its centre. A longer taper favours
    /// windows where the pose is held and finds the source of a posture less often (on the shared
    /// clips with 3.5 cm sensor noise, top-5 falls from 94 % at 3 frames to about 80 % at 9 and
    /// 70 % at 15). Sequences use the whole window.
    pub posture_taper_frames: u32,
    /// How many windows to return (default 10).
    pub top_k: usize,
    /// Two returned windows of one clip share at most this fraction of their frames (default
    /// 0.25: windows start at least 45 frames apart at `N_f = 60`).
    pub max_overlap_ratio: f32,
    /// Only clips of these categories; empty for all.
    pub categories: Vec<Category>,
    pub mirror: Mirror,
    pub align: Align,
    pub weights: SearchWeights,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            window_frames: 60,
            posture_taper_frames: 3,
            top_k: 10,
            max_overlap_ratio: 0.25,
            categories: Vec::new(),
            mirror: Mirror::Off,
            align: Align::Yaw,
            weights: SearchWeights::default(),
        }
    }
}

impl SearchOptions {
    /// The taper of single-posture queries.
    pub fn posture_taper(&self) -> Taper {
        Taper::new(self.window_frames, self.posture_taper_frames)
    }

    /// The taper of sequence queries: the whole window.
    pub fn sequence_taper(&self) -> Taper {
        Taper::new(self.window_frames, self.window_frames)
    }

    /// Windows of one clip whose starts are closer than this overlap too much.
    pub fn min_gap_frames(&self) -> usize {
        let allowed = f64::from(self.window_frames) * (1.0 - f64::from(self.max_overlap_ratio));
        (allowed.ceil() as usize).max(1)
    }

    fn validate(&self) -> Result<(), SearchError> {
        if self.window_frames == 0 {
            return Err(SearchError::BadOption(
                "window length must be at least 1 frame".to_owned(),
            ));
        }
        if !(0.0..=1.0).contains(&self.max_overlap_ratio) {
            return Err(SearchError::BadOption(format!(
                "max overlap ratio {} must lie in [0, 1]",
                self.max_overlap_ratio
            )));
        }
        self.weights.validate().map_err(SearchError::BadOption)
    }
}

/// One result: a window of a clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchHit {
    pub clip_id: ClipId,
    /// First frame of the window in the clip.
    pub start_frame: u32,
    /// Frames in the window (`N_f`); the query posture is best matched around
    /// `start_frame + window_frames / 2`.
    pub window_frames: u32,
    /// The eq. 11 window score (0 = identical; see [`super::score`]).
    pub score: f64,
    /// 0–100 % (see [`similarity_pct`]).
    pub similarity_pct: f32,
    /// Whether the mirrored query matched (with [`Mirror::Both`]).
    pub mirrored: bool,
    /// The alignment applied to the database window.
    pub alignment: Alignment,
}

/// Runs a query: the `top_k` best windows, best first, ties broken by (clip id, start frame).
///
/// A single posture scans the quantised window table ([`FeatureTable::window_table`], built on
/// first use) and re-ranks with exact features the clips whose best window could be in the top k;
/// a sequence correlates the query with the `f32` frame columns of every clip.
pub fn search(
    table: &FeatureTable,
    query: &Query,
    options: &SearchOptions,
) -> Result<Vec<SearchHit>, SearchError> {
    options.validate()?;
    let variants = query_variants(query, options)?;
    let heap = match query {
        Query::Posture(_) => search_posture(table, &variants, options)?,
        Query::Sequence(_) => search_sequence(table, &variants, options)?,
    };
    Ok(heap
        .into_sorted()
        .into_iter()
        .map(|c| SearchHit {
            clip_id: c.clip_id,
            start_frame: c.start_frame,
            window_frames: options.window_frames,
            score: c.score,
            similarity_pct: similarity_pct(c.score, &options.weights),
            mirrored: c.mirrored,
            alignment: c.alignment,
        })
        .collect())
}

/// The query (and its mirror) as per-frame terms.
struct Variant {
    terms: Vec<PostureTerms>,
    totals: QueryTotals,
    mirrored: bool,
}

fn query_variants(query: &Query, options: &SearchOptions) -> Result<Vec<Variant>, SearchError> {
    let weights = &options.weights;
    let postures: Vec<PostureFeatures> = match query {
        Query::Posture(p) => vec![*p],
        Query::Sequence(frames) => {
            if frames.len() != options.window_frames as usize {
                return Err(SearchError::SequenceLength {
                    expected: options.window_frames as usize,
                    actual: frames.len(),
                });
            }
            frames.clone()
        }
    };
    if let Some(frame) = postures
        .iter()
        .position(|p| !p.to_array().iter().all(|v| v.is_finite()))
    {
        return Err(SearchError::NonFiniteQuery { frame });
    }
    let taper = match query {
        Query::Posture(_) => vec![1.0],
        Query::Sequence(_) => options.sequence_taper().weights(),
    };
    let make = |postures: &[PostureFeatures], mirrored| {
        let terms: Vec<PostureTerms> = postures
            .iter()
            .zip(&taper)
            .map(|(p, &t)| PostureTerms::new(p, weights, t))
            .collect();
        let totals = QueryTotals::from_terms(&terms, weights);
        Variant {
            terms,
            totals,
            mirrored,
        }
    };
    let mut variants = vec![make(&postures, false)];
    if options.mirror == Mirror::Both {
        // One mirror plane for the whole sequence: the facing at its middle frame.
        let yaw_rad = facing_yaw_rad(&postures[postures.len() / 2]);
        let mirrored: Vec<_> = postures
            .iter()
            .map(|p| mirrored_about_yaw(p, yaw_rad))
            .collect();
        variants.push(make(&mirrored, true));
    }
    Ok(variants)
}

fn eligible_clips<'a>(
    table: &'a FeatureTable,
    options: &'a SearchOptions,
) -> impl ParallelIterator<Item = (usize, usize)> + 'a {
    table
        .clips()
        .par_iter()
        .enumerate()
        .filter(|(_, c)| options.categories.is_empty() || options.categories.contains(&c.category))
        .filter_map(|(i, c)| {
            let windows = window_count(c.frame_count, options.window_frames) as usize;
            (windows > 0).then_some((i, windows))
        })
}

/// Scratch buffers of one worker.
#[derive(Default)]
struct Scratch {
    frames: Vec<f32>,
    quantised: Vec<f32>,
    prefix: Vec<[f64; WINDOW_DIMS]>,
    features: Vec<f64>,
    scores: Vec<f64>,
    best_variant: Vec<u8>,
    correlations: [Vec<f32>; 3],
}

fn search_posture(
    table: &FeatureTable,
    variants: &[Variant],
    options: &SearchOptions,
) -> Result<TopK, SearchError> {
    let k = options.top_k;
    let windows_table = table.window_table(options.posture_taper(), &options.weights)?;
    let folded: Vec<FoldedTerms> = variants
        .iter()
        .map(|v| windows_table.fold(&v.terms[0], &v.totals))
        .collect();
    let bound = variants
        .iter()
        .map(|v| windows_table.score_error_bound(&v.terms[0], &v.totals, options.align))
        .fold(0.0, f64::max);

    // Phase 1: every clip's smallest quantised score.
    let minima: Vec<(usize, usize, f64)> = eligible_clips(table, options)
        .map_init(Vec::new, |out, (index, windows)| {
            let min = windows_table.score_clip(index, windows, &folded, options.align, out);
            (index, windows, f64::from(min))
        })
        .collect();
    // Each clip's best window is the first it contributes, so the k-th smallest upper bound of
    // the clips' minima bounds the k-th result; a clip whose lower bound exceeds it has nothing
    // to contribute.
    let mut upper: Vec<f64> = minima.iter().map(|&(_, _, m)| m + bound).collect();
    let threshold = if k == 0 || upper.len() < k {
        f64::INFINITY
    } else {
        *upper.select_nth_unstable_by(k - 1, f64::total_cmp).1
    };
    let candidates: Vec<(usize, usize)> = minima
        .iter()
        .filter(|&&(_, _, m)| m - bound <= threshold)
        .map(|&(i, windows, _)| (i, windows))
        .collect();

    // Phase 2: exact scores of the candidate clips' windows that could be in the top k.
    let pass = PosturePass {
        table,
        windows_table: &windows_table,
        variants,
        folded: &folded,
        bound,
        threshold,
        taper: options
            .posture_taper()
            .weights()
            .into_iter()
            .enumerate()
            .filter(|&(_, w)| w > 0.0)
            .collect(),
        options,
        min_gap: options.min_gap_frames(),
    };
    candidates
        .par_iter()
        .try_fold(
            || (Scratch::default(), TopK::new(k)),
            |(mut scratch, mut heap), &(index, windows)| {
                pass.exact_clip(index, windows, &mut scratch, &mut heap)?;
                Ok((scratch, heap))
            },
        )
        .map(|r| r.map(|(_, heap)| heap))
        .try_reduce(|| TopK::new(k), |a, b| Ok(a.merge(b)))
}

/// What the exact phase of a single-posture query shares between clips.
struct PosturePass<'a> {
    table: &'a FeatureTable,
    windows_table: &'a WindowTable,
    variants: &'a [Variant],
    folded: &'a [FoldedTerms],
    /// Largest quantisation error of a score.
    bound: f64,
    /// No window scoring above this can be in the top k.
    threshold: f64,
    /// The taper's non-zero weights by window frame.
    taper: Vec<(usize, f64)>,
    options: &'a SearchOptions,
    min_gap: usize,
}

impl PosturePass<'_> {
    /// Scores the windows of one clip whose quantised score leaves them a chance exactly (the
    /// others can neither be taken nor, untaken, remove any other window), then selects.
    fn exact_clip(
        &self,
        index: usize,
        windows: usize,
        scratch: &mut Scratch,
        heap: &mut TopK,
    ) -> Result<(), SearchError> {
        let clip = &self.table.clips()[index];
        let align = self.options.align;
        self.windows_table
            .score_clip(index, windows, self.folded, align, &mut scratch.quantised);
        let columns = self.table.clip_columns(index, &mut scratch.frames)?;
        let weights = &self.options.weights;
        let best = |t: usize| -> (usize, f64, Alignment) {
            let values = exact_window_values(&columns, t, &self.taper, weights);
            self.variants
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let (score, alignment) =
                        posture_window_sums(&values, &v.terms[0], weights).score(&v.totals, align);
                    (i, score, alignment)
                })
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
                .unwrap_or((0, f64::INFINITY, Alignment::default()))
        };
        scratch.scores.clear();
        scratch.best_variant.clear();
        for t in 0..windows {
            if f64::from(scratch.quantised[t]) - self.bound > self.threshold {
                scratch.scores.push(f64::INFINITY);
                scratch.best_variant.push(0);
            } else {
                let (variant, score, _) = best(t);
                scratch.scores.push(score);
                scratch.best_variant.push(variant as u8);
            }
        }
        select_in_clip(
            &mut scratch.scores,
            clip.clip_id,
            self.min_gap,
            heap,
            |t, score| {
                let (variant, _, alignment) = best(t);
                Candidate {
                    score,
                    clip_id: clip.clip_id,
                    start_frame: t as u32,
                    mirrored: self.variants[variant].mirrored,
                    alignment,
                }
            },
        );
        Ok(())
    }
}

/// The exact (`f64`) window features of window `t`: taper-weighted means of the 21 features and
/// of `Σ w_i |v_i|²`.
fn exact_window_values(
    columns: &ClipColumns<'_>,
    t: usize,
    taper: &[(usize, f64)],
    weights: &SearchWeights,
) -> [f64; WINDOW_DIMS] {
    let mut values = [0.0; WINDOW_DIMS];
    for &(j, w) in taper {
        let f = t + j;
        let mut energy = 0.0;
        for d in 0..FEATURE_DIMS {
            let x = f64::from(columns[d][f]);
            values[d] += w * x;
            if d < 3 * VECTOR_COUNT {
                energy += f64::from(weights.vectors[d / 3]) * x * x;
            }
        }
        values[ENERGY_DIM] += w * energy;
    }
    values
}

/// The window sums of a window for a single-posture query from its exact features.
fn posture_window_sums(
    values: &[f64; WINDOW_DIMS],
    terms: &PostureTerms,
    weights: &SearchWeights,
) -> WindowSums {
    let mut sums = WindowSums {
        kappa: values[ENERGY_DIM],
        ..WindowSums::default()
    };
    for (d, &x) in values.iter().enumerate().take(FEATURE_DIMS) {
        sums.a += f64::from(terms.cos[d]) * x;
        sums.b += f64::from(terms.sin[d]) * x;
        sums.kappa -= f64::from(terms.vertical[d]) * x;
    }
    for i in 0..VECTOR_COUNT {
        let w = f64::from(weights.vectors[i]);
        sums.centroid_xz[0] += w * values[3 * i];
        sums.centroid_xz[1] += w * values[3 * i + 2];
    }
    sums
}

/// `G` of window `t`: `Σ w_i` times the window-mean x and z of each vector.
fn window_centroid(
    features: &[f64],
    windows: usize,
    t: usize,
    weights: &SearchWeights,
) -> [f64; 2] {
    let mut g = [0.0; 2];
    for i in 0..VECTOR_COUNT {
        let w = f64::from(weights.vectors[i]);
        g[0] += w * features[3 * i * windows + t];
        g[1] += w * features[(3 * i + 2) * windows + t];
    }
    g
}

fn sequence_coefficients(terms: &[PostureTerms]) -> SequenceCoefficients {
    terms
        .iter()
        .map(|t| {
            std::array::from_fn(|slot| {
                let (x, y, z) = (3 * slot, 3 * slot + 1, 3 * slot + 2);
                [t.cos[x], t.cos[z], t.sin[x], t.sin[z], t.vertical[y]]
            })
        })
        .collect()
}

fn search_sequence(
    table: &FeatureTable,
    variants: &[Variant],
    options: &SearchOptions,
) -> Result<TopK, SearchError> {
    let k = options.top_k;
    let min_gap = options.min_gap_frames();
    let coefficients: Vec<SequenceCoefficients> = variants
        .iter()
        .map(|v| sequence_coefficients(&v.terms))
        .collect();
    eligible_clips(table, options)
        .try_fold(
            || (Scratch::default(), TopK::new(k)),
            |(mut scratch, mut heap), (index, windows)| {
                sequence_clip(
                    table,
                    index,
                    windows,
                    variants,
                    &coefficients,
                    options,
                    min_gap,
                    &mut scratch,
                    &mut heap,
                )?;
                Ok((scratch, heap))
            },
        )
        .map(|r| r.map(|(_, heap)| heap))
        .try_reduce(|| TopK::new(k), |a, b| Ok(a.merge(b)))
}

#[expect(
    clippy::too_many_arguments,
    reason = "one worker step; all borrowed context"
)]
fn sequence_clip(
    table: &FeatureTable,
    index: usize,
    windows: usize,
    variants: &[Variant],
    coefficients: &[SequenceCoefficients],
    options: &SearchOptions,
    min_gap: usize,
    scratch: &mut Scratch,
    heap: &mut TopK,
) -> Result<(), SearchError> {
    let clip = &table.clips()[index];
    let Scratch {
        frames,
        prefix,
        features,
        scores,
        best_variant,
        correlations,
        ..
    } = scratch;
    let columns = table.clip_columns(index, frames)?;
    // The window energies and centroids do not depend on the query frames.
    window_features(
        &columns,
        clip.frame_count as usize,
        options.sequence_taper(),
        &options.weights,
        prefix,
        features,
    );
    scores.clear();
    scores.resize(windows, f64::INFINITY);
    best_variant.clear();
    best_variant.resize(windows, 0);
    let mut all_sums: Vec<Vec<WindowSums>> = Vec::with_capacity(variants.len());
    for (vi, (variant, coefficients)) in variants.iter().zip(coefficients).enumerate() {
        kernel::correlate_sequence(&columns, windows, coefficients, correlations);
        let [a, b, y] = &*correlations;
        let sums: Vec<WindowSums> = (0..windows)
            .map(|t| WindowSums {
                kappa: features[ENERGY_DIM * windows + t] - f64::from(y[t]),
                a: f64::from(a[t]),
                b: f64::from(b[t]),
                centroid_xz: window_centroid(features, windows, t, &options.weights),
            })
            .collect();
        for (t, s) in sums.iter().enumerate() {
            let score = s.score(&variant.totals, options.align).0;
            if score < scores[t] {
                scores[t] = score;
                best_variant[t] = vi as u8;
            }
        }
        all_sums.push(sums);
    }
    select_in_clip(scores, clip.clip_id, min_gap, heap, |t, score| {
        let vi = usize::from(best_variant[t]);
        Candidate {
            score,
            clip_id: clip.clip_id,
            start_frame: t as u32,
            mirrored: variants[vi].mirrored,
            alignment: all_sums[vi][t].score(&variants[vi].totals, options.align).1,
        }
    });
    Ok(())
}
