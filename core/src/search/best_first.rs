//! Best-first exact top k under lower bounds: how a query avoids scoring most windows.
//!
//! The windows of a query are grouped in blocks ([`BlockSpan`]: consecutive windows of one clip).
//! Each block has a lower bound of the scores of all its windows; opening a block gives a lower
//! bound per window ([`WindowSource::open`]); evaluating a window gives its exact score
//! ([`WindowSource::exact`]). [`best_first`] evaluates windows in rising order of their bounds,
//! opening blocks as their bound is reached, until the greedy non-overlapping top k of the
//! windows evaluated so far has a k-th score `s_k` below every bound not yet evaluated.
//!
//! That is the full scan's answer. The full greedy takes windows in (score, clip, start frame)
//! order and skips those that overlap a window it took; every window not evaluated scores above
//! `s_k`, so the full greedy takes its first k windows before it meets any of them, and each of
//! its decisions up to there depends only on windows with smaller keys — all evaluated, so the
//! decisions are the same as on the evaluated set.
//!
//! A k-th score found on a subset is not an upper bound of the true one: a window evaluated later
//! can displace a pick (it overlaps it and comes first) and so raise `s_k`. So the loop re-runs the
//! greedy after every round and stops only when nothing pending is bounded at or below the current
//! `s_k`, rather than fixing a threshold once.
//!
//! Where an opened window's score is known to lie at most a fixed width above its bound (the
//! quantised scores of a single posture: [`WindowSource::bound_width`]), the opened blocks also
//! bound the k-th score from above before any window is scored ([`Ceiling`]), and the search
//! stops once nothing pending is bounded at or below the smaller of the two: with every window
//! not evaluated scoring above an upper bound of the true k-th score, the full greedy's first k
//! picks and every window before them were evaluated. So the first rounds, whose k-th score is
//! still high or unknown, score only the windows that can matter.
//!
//! A query opens thousands of blocks and scores a few windows of each, so the per-block work
//! around the kernels matters as much as they do: a round's blocks keep their window bounds in
//! one buffer, the workers reuse their buffers across blocks, and an opened block's bounds stay
//! in one arena ([`OpenedBounds`]) between rounds.

use rayon::prelude::*;

use super::frontier::{Entry, Frontier};
use super::score::Alignment;
use super::topk::{Candidate, greedy_top_k};
use super::{ClipId, SearchError};

/// Consecutive windows of one clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct BlockSpan {
    /// Index into `FeatureTable::clips`.
    pub clip_index: u32,
    /// Start frame of the block's first window.
    pub first_window: u32,
    /// Windows in the block.
    pub windows: u32,
}

/// The windows of one query: per-window bounds and exact scores on demand.
pub(crate) trait WindowSource: Sync {
    /// Per-worker buffers.
    type Scratch: Default + Send;

    /// Blocks a worker takes at least: a round of fewer runs on the query's own thread, since
    /// waking a second worker costs tens of microseconds (as much as opening a few hundred blocks
    /// of a single posture, or a few of a sequence).
    const MIN_BLOCKS_PER_WORKER: usize;

    /// Lower bounds of the scores of the block's windows, one per window, into `out`. Windows
    /// whose bound is found above `threshold` (the k-th score so far) may keep a cheaper, looser
    /// bound.
    fn open(
        &self,
        block: &BlockSpan,
        threshold: f64,
        scratch: &mut Self::Scratch,
        out: &mut Vec<f32>,
    ) -> Result<(), SearchError>;

    /// How far above its bound an opened window's score can lie, if that is known: every window's
    /// score is at most its [`WindowSource::open`] bound plus this.
    fn bound_width(&self) -> Option<f64> {
        None
    }

    /// The exact candidates of the block's windows `offsets` (rising; window `first_window +
    /// offset`), appended to `out`.
    fn exact(
        &self,
        block: &BlockSpan,
        offsets: &[u32],
        scratch: &mut Self::Scratch,
        out: &mut Vec<Candidate>,
    ) -> Result<(), SearchError>;
}

/// How much of the data a query looked at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PruningStats {
    /// Blocks of windows the query could consider (after the category filter).
    pub blocks: usize,
    /// Blocks whose per-window bounds were computed.
    pub blocks_opened: usize,
    /// Windows the query could consider.
    pub windows: usize,
    /// Windows scored exactly.
    pub windows_exact: usize,
}

/// Blocks taken in the first round, per result; each round doubles it, up to [`MAX_BATCH`].
const FIRST_BATCH_PER_RESULT: usize = 8;

/// Most blocks per round: enough to keep the cores busy, few enough that a round does little
/// beyond what the final k-th score needs.
const MAX_BATCH: usize = 4096;

/// The greedy non-overlapping top `k` of the blocks' windows (see the module docs), best first.
/// `block_bounds[b]` bounds every window of `blocks[b]` below; NaN and +∞ bounds count as −∞.
pub(crate) fn best_first<S: WindowSource>(
    source: &S,
    blocks: &[BlockSpan],
    mut block_bounds: Vec<f32>,
    k: usize,
    min_gap_frames: usize,
) -> Result<(Vec<Candidate>, PruningStats), SearchError> {
    debug_assert_eq!(blocks.len(), block_bounds.len());
    let mut stats = PruningStats {
        blocks: blocks.len(),
        windows: blocks.iter().map(|b| b.windows as usize).sum(),
        ..PruningStats::default()
    };
    if k == 0 {
        return Ok((Vec::new(), stats));
    }
    // A bound that is not a number, or +∞ (which would mean no window can score), can only come
    // from broken arithmetic: such blocks are searched first rather than never.
    for bound in &mut block_bounds {
        *bound = usable_bound(*bound);
    }
    // Each block's priority: its bound until opened, then the smallest bound of its windows not
    // yet evaluated (+∞ when none is left). Every window not evaluated scores at least its
    // block's priority. The frontier holds each block with a finite priority once: blocks not
    // yet taken with their bounds, blocks put back with their new priority.
    let mut frontier = Frontier::new(&block_bounds);
    let mut opened = OpenedBounds::default();
    let mut round_buffer = Vec::new();
    let mut scored: Vec<Candidate> = Vec::new();
    let mut batch = FIRST_BATCH_PER_RESULT * k;
    let mut ceiling = source
        .bound_width()
        .map(|width| Ceiling::new(width, k, min_gap_frames));
    loop {
        let picks = greedy_top_k(&mut scored, k, min_gap_frames);
        let kth_score = if picks.len() == k {
            picks[k - 1].score
        } else {
            f64::INFINITY
        };
        let threshold = kth_score.min(ceiling.as_ref().map_or(f64::INFINITY, Ceiling::score));
        let mut round: Vec<Entry> = Vec::new();
        while round.len() < batch {
            match frontier.peek(&block_bounds) {
                Some(entry) if f64::from(entry.priority) <= threshold => {
                    round.push(entry);
                    frontier.pop();
                }
                _ => break,
            }
        }
        if round.is_empty() {
            // Nothing left is bounded at or below the k-th score or its upper bound (or nothing
            // is left at all).
            return Ok((picks, stats));
        }
        batch = (2 * batch).min(MAX_BATCH.max(batch));

        // The `batch` best blocks at or below the threshold: each is opened if it is not yet,
        // and its windows bounded at or below both the threshold (lowered by what the blocks
        // opened now bound) and the smallest priority left in the heap are evaluated, so that
        // windows are evaluated in rising order of their bounds (in batches) and few beyond the
        // final k-th score are.
        let mut jobs = round_jobs(&round, blocks, &opened, &mut round_buffer);
        stats.blocks_opened += jobs.iter().filter(|job| !job.opened()).count();
        // With an upper bound to lower, the fresh blocks are opened first, so that the windows
        // scored this round are cut at the lowered threshold; without one, each block is opened
        // and scored in one pass, which keeps the workers busier.
        let opened_first = ceiling.is_some();
        let threshold_before = threshold;
        let threshold = match &mut ceiling {
            Some(ceiling) => {
                jobs.par_iter_mut()
                    .with_min_len(S::MIN_BLOCKS_PER_WORKER)
                    .filter(|job| !job.opened())
                    .try_for_each_init(
                        || (S::Scratch::default(), Vec::new()),
                        |(scratch, fresh), job| {
                            let block = &blocks[job.block as usize];
                            open_job(source, block, threshold, scratch, fresh, job.bounds)
                        },
                    )?;
                ceiling.add(jobs.iter().filter(|job| !job.opened()).map(|job| {
                    let block = &blocks[job.block as usize];
                    (block, &*job.bounds)
                }));
                threshold.min(ceiling.score())
            }
            None => threshold,
        };
        let cut = frontier
            .peek(&block_bounds)
            .map_or(threshold, |entry| threshold.min(f64::from(entry.priority)));
        // Until k windows are picked the threshold is +∞, and a source refines a window's bound
        // only up to the threshold, so every block opened meanwhile would get its windows'
        // costliest bounds (and the rounds would open blocks without a k-th score to stop at):
        // each block then also scores its most promising window, which gives the next round one.
        let seed = threshold == f64::INFINITY;
        let evaluated: Vec<Vec<Candidate>> = jobs
            .par_iter_mut()
            .with_min_len(S::MIN_BLOCKS_PER_WORKER)
            .try_fold(
                || (S::Scratch::default(), Vec::new(), Vec::new(), Vec::new()),
                |(mut scratch, mut fresh, mut offsets, mut out), job| {
                    let block = &blocks[job.block as usize];
                    if !job.opened() && !opened_first {
                        let bounds = &mut *job.bounds;
                        open_job(
                            source,
                            block,
                            threshold_before,
                            &mut scratch,
                            &mut fresh,
                            bounds,
                        )?;
                    }
                    let cut = if seed {
                        let lowest = job.bounds.iter().copied().fold(f32::INFINITY, f32::min);
                        cut.max(f64::from(lowest))
                    } else {
                        cut
                    };
                    offsets.clear();
                    offsets.extend((0..job.bounds.len() as u32).filter(|&o| {
                        let bound = job.bounds[o as usize];
                        bound < f32::INFINITY && f64::from(bound) <= cut
                    }));
                    if !offsets.is_empty() {
                        source.exact(block, &offsets, &mut scratch, &mut out)?;
                    }
                    for &o in &offsets {
                        job.bounds[o as usize] = f32::INFINITY;
                    }
                    Ok::<_, SearchError>((scratch, fresh, offsets, out))
                },
            )
            .map(|folded| folded.map(|(_, _, _, out)| out))
            .collect::<Result<_, SearchError>>()?;
        // The upper bound of the k-th score only falls, and the search ends once nothing pending
        // is bounded at or below it: a block whose windows left all lie above it is done. (Most
        // blocks a large table opens are, and keeping them would only grow the heap.)
        let live_limit = ceiling.as_ref().map_or(f64::INFINITY, Ceiling::score);
        for job in &jobs {
            let lowest = job.bounds.iter().copied().fold(f32::INFINITY, f32::min);
            if lowest < f32::INFINITY && f64::from(lowest) <= live_limit {
                let tag = opened.keep(job.tag, job.bounds);
                frontier.push(job.block, lowest, tag);
            }
        }
        for candidates in evaluated {
            stats.windows_exact += candidates.len();
            scored.extend(candidates);
        }
    }
}

/// Opens a block: its windows' bounds into `bounds` (`fresh` is the source's buffer).
fn open_job<S: WindowSource>(
    source: &S,
    block: &BlockSpan,
    threshold: f64,
    scratch: &mut S::Scratch,
    fresh: &mut Vec<f32>,
    bounds: &mut [f32],
) -> Result<(), SearchError> {
    source.open(block, threshold, scratch, fresh)?;
    debug_assert_eq!(fresh.len(), block.windows as usize);
    for (bound, &fresh) in bounds.iter_mut().zip(fresh.iter()) {
        *bound = usable_bound(fresh);
    }
    Ok(())
}

/// An upper bound of the k-th score of the full greedy, from the opened blocks' best windows
/// when every window scores at most a known width above its bound.
///
/// If `k` windows each score at most `U` and no window conflicts with two of them, the full
/// greedy's k-th pick scores at most `U`: each pick at most `U` removes at most one of them, so
/// while fewer than `k` are taken one of them is still free and the next pick comes no later.
/// Windows of different clips, or of one clip at least `2 gap − 1` frames apart, are such a set
/// (a window conflicts with those less than `gap` frames from it), and the greedy top `k` under
/// that wider gap finds one. A bound from some of the windows holds for all, so the smallest
/// found so far is kept, and windows above it can never lower it.
struct Ceiling {
    width: f64,
    k: usize,
    spread_gap_frames: usize,
    /// The best window of each opened block, with its upper bound as the score and the block's
    /// clip index as the clip.
    windows: Vec<Candidate>,
    score: f64,
}

impl Ceiling {
    fn new(width: f64, k: usize, min_gap_frames: usize) -> Self {
        Self {
            width,
            k,
            spread_gap_frames: 2 * min_gap_frames.max(1) - 1,
            windows: Vec::new(),
            score: f64::INFINITY,
        }
    }

    /// The upper bound of the k-th score so far (+∞ before `k` such windows are known).
    fn score(&self) -> f64 {
        self.score
    }

    /// Adds the best window of each of these newly opened blocks (their window bounds).
    fn add<'a>(&mut self, opened: impl Iterator<Item = (&'a BlockSpan, &'a [f32])>) {
        for (block, bounds) in opened {
            let Some((offset, &bound)) = bounds
                .iter()
                .enumerate()
                .filter(|(_, b)| b.is_finite())
                .min_by(|a, b| a.1.total_cmp(b.1))
            else {
                continue;
            };
            // Bounds are rounded to `f32` downwards: the value before that rounding lies below
            // the next `f32` up.
            let upper = f64::from(bound.next_up()) + self.width;
            if upper > self.score {
                // It cannot lower the bound.
                continue;
            }
            self.windows.push(Candidate {
                score: upper,
                clip_id: ClipId(i64::from(block.clip_index)),
                start_frame: block.first_window + offset as u32,
                mirrored: false,
                alignment: Alignment::default(),
            });
        }
        let picks = greedy_top_k(&mut self.windows, self.k, self.spread_gap_frames);
        if picks.len() == self.k {
            self.score = self.score.min(picks[self.k - 1].score);
        }
        let score = self.score;
        self.windows.retain(|w| w.score <= score);
    }
}

/// The per-window bounds of the opened blocks that still have windows left to evaluate, in one
/// buffer (a block is opened once, so its windows take the same place all along). A block's place
/// travels with it through the frontier as its tag: one past where its bounds start (0: not
/// opened), so no table indexed by block number is read or written per block.
#[derive(Default)]
struct OpenedBounds {
    bounds: Vec<f32>,
}

impl OpenedBounds {
    /// The bounds of an opened block's windows, if `tag` is an opened block's.
    fn get(&self, tag: u32, windows: usize) -> Option<&[f32]> {
        let start = (tag as usize).checked_sub(1)?;
        Some(&self.bounds[start..start + windows])
    }

    /// Keeps (or updates) an opened block's window bounds; its tag.
    fn keep(&mut self, tag: u32, bounds: &[f32]) -> u32 {
        match (tag as usize).checked_sub(1) {
            Some(start) => {
                self.bounds[start..start + bounds.len()].copy_from_slice(bounds);
                tag
            }
            None => {
                let tag = self.bounds.len() as u32 + 1;
                self.bounds.extend_from_slice(bounds);
                tag
            }
        }
    }
}

/// One block of a round, with its windows' bounds (a slice of one buffer per round, so that the
/// workers allocate nothing per block).
struct RoundJob<'a> {
    block: u32,
    /// Where the block's bounds are kept ([`OpenedBounds`]; 0 before it is opened).
    tag: u32,
    bounds: &'a mut [f32],
}

impl RoundJob<'_> {
    /// Whether `bounds` holds the block's window bounds already (else it is to be opened).
    fn opened(&self) -> bool {
        self.tag != 0
    }
}

/// The jobs of a round's blocks, their bounds in `buffer`.
fn round_jobs<'a>(
    round: &[Entry],
    blocks: &[BlockSpan],
    opened: &OpenedBounds,
    buffer: &'a mut Vec<f32>,
) -> Vec<RoundJob<'a>> {
    buffer.clear();
    buffer.resize(
        round
            .iter()
            .map(|entry| blocks[entry.block as usize].windows as usize)
            .sum(),
        f32::NEG_INFINITY,
    );
    let mut rest: &mut [f32] = buffer;
    let mut jobs = Vec::with_capacity(round.len());
    for entry in round {
        let windows = blocks[entry.block as usize].windows as usize;
        let (bounds, tail) = std::mem::take(&mut rest).split_at_mut(windows);
        rest = tail;
        if let Some(known) = opened.get(entry.tag, windows) {
            bounds.copy_from_slice(known);
        }
        jobs.push(RoundJob {
            block: entry.block,
            tag: entry.tag,
            bounds,
        });
    }
    jobs
}

/// NaN and +∞ bounds count as −∞ (see [`best_first`]).
fn usable_bound(bound: f32) -> f32 {
    if bound.is_nan() || bound == f32::INFINITY {
        f32::NEG_INFINITY
    } else {
        bound
    }
}

/// Splits `windows` windows of clip `clip_index` into blocks of at most `block_windows`.
pub(crate) fn push_blocks(
    clip_index: usize,
    windows: usize,
    block_windows: usize,
    out: &mut Vec<BlockSpan>,
) {
    for first in (0..windows).step_by(block_windows) {
        out.push(BlockSpan {
            clip_index: clip_index as u32,
            first_window: first as u32,
            windows: (windows - first).min(block_windows) as u32,
        });
    }
}

#[cfg(test)]
mod tests {
    use rand::rngs::StdRng;
    use rand::{Rng as _, SeedableRng as _};

    use super::*;
    use crate::search::frontier::TIER_BLOCKS;

    /// Windows with known scores and valid but loose bounds.
    struct Scripted<'a> {
        /// Per block: (bound, score) of each window.
        windows: &'a [Vec<(f32, f64)>],
        /// How far above its bound a score can lie, if the search is told.
        width: Option<f64>,
    }

    impl WindowSource for Scripted<'_> {
        type Scratch = ();
        const MIN_BLOCKS_PER_WORKER: usize = 1;

        fn open(
            &self,
            block: &BlockSpan,
            _: f64,
            _: &mut (),
            out: &mut Vec<f32>,
        ) -> Result<(), SearchError> {
            out.clear();
            out.extend(self.windows[block_index(block)].iter().map(|w| w.0));
            Ok(())
        }

        fn bound_width(&self) -> Option<f64> {
            self.width
        }

        fn exact(
            &self,
            block: &BlockSpan,
            offsets: &[u32],
            _: &mut (),
            out: &mut Vec<Candidate>,
        ) -> Result<(), SearchError> {
            for &o in offsets {
                out.push(candidate(
                    block,
                    o,
                    self.windows[block_index(block)][o as usize].1,
                ));
            }
            Ok(())
        }
    }

    /// The scripted blocks are numbered by `first_window`'s high bits (see below).
    fn block_index(block: &BlockSpan) -> usize {
        (block.first_window / 1000) as usize
    }

    fn candidate(block: &BlockSpan, offset: u32, score: f64) -> Candidate {
        Candidate {
            score,
            clip_id: ClipId(i64::from(block.clip_index)),
            start_frame: block.first_window + offset,
            mirrored: false,
            alignment: Alignment::default(),
        }
    }

    #[test]
    fn best_first_equals_the_full_greedy_with_loose_bounds() {
        equals_the_full_greedy(17, 400, 1..40, 3.0);
    }

    /// More blocks than the frontier's first slice, so that it refills from the rest and rounds
    /// take blocks opened in earlier rounds again.
    #[test]
    fn best_first_equals_the_full_greedy_over_many_blocks() {
        let (most_opened, _) = equals_the_full_greedy(23, 4, 3 * TIER_BLOCKS..4 * TIER_BLOCKS, 3.0);
        assert!(
            most_opened > TIER_BLOCKS,
            "at most {most_opened} blocks opened: the frontier never refilled"
        );
    }

    /// Bounds at most half a score step loose, and the search told so: the same picks, and the
    /// upper bound of the k-th score spares windows the first rounds would score.
    #[test]
    fn an_upper_bound_of_the_kth_score_spares_windows() {
        let (_, [without, with]) = equals_the_full_greedy(31, 400, 1..40, 0.125);
        assert!(
            with < without,
            "{with} windows scored with the upper bound, {without} without"
        );
    }

    /// Random trials of scripted blocks (`block_counts` of them, bounds up to `looseness` below
    /// the scores), best-first against the full greedy, the search not told and told how loose
    /// the bounds are; the most blocks a trial opened, and the windows all trials scored each way.
    fn equals_the_full_greedy(
        seed: u64,
        trials: usize,
        block_counts: std::ops::Range<usize>,
        looseness: f64,
    ) -> (usize, [usize; 2]) {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut most_opened = 0;
        let mut scored = [0; 2];
        for trial in 0..trials {
            let block_count = rng.random_range(block_counts.clone());
            let mut blocks = Vec::new();
            let mut windows = Vec::new();
            let mut block_bounds = Vec::new();
            let mut all = Vec::new();
            for b in 0..block_count {
                let block = BlockSpan {
                    // Few clips, so that windows of different blocks overlap.
                    clip_index: rng.random_range(0..3),
                    // Blocks of a clip start 1000 frames apart, their windows overlap inside.
                    first_window: 1000 * b as u32,
                    windows: rng.random_range(1..12),
                };
                let w: Vec<(f32, f64)> = (0..block.windows)
                    .map(|_| {
                        // Coarse scores make ties; bounds anywhere below (or NaN, as −∞).
                        let score = f64::from(rng.random_range(0..20u8)) / 4.0;
                        let bound = if rng.random_bool(0.05) {
                            f32::NAN
                        } else {
                            (score - rng.random_range(0.0..looseness)) as f32
                        };
                        (bound, score)
                    })
                    .collect();
                let lowest = w.iter().map(|x| x.1 as f32).fold(f32::INFINITY, f32::min);
                block_bounds.push(if rng.random_bool(0.05) {
                    f32::INFINITY
                } else {
                    lowest - rng.random_range(0.0..2.0f32)
                });
                all.extend(
                    w.iter()
                        .enumerate()
                        .map(|(o, x)| candidate(&block, o as u32, x.1)),
                );
                blocks.push(block);
                windows.push(w);
            }
            let k = rng.random_range(0..15);
            let gap = rng.random_range(1..6);
            let expected = greedy_top_k(&mut all, k, gap);
            let key = |c: &Candidate| (c.score.to_bits(), c.clip_id, c.start_frame);
            for (told, width) in [None, Some(looseness)].into_iter().enumerate() {
                let source = Scripted {
                    windows: &windows,
                    width,
                };
                let (fast, stats) =
                    best_first(&source, &blocks, block_bounds.clone(), k, gap).unwrap();
                assert_eq!(
                    fast.iter().map(key).collect::<Vec<_>>(),
                    expected.iter().map(key).collect::<Vec<_>>(),
                    "trial {trial}: k {k}, gap {gap}, width {width:?}"
                );
                assert!(stats.windows_exact <= stats.windows);
                assert!(stats.blocks_opened <= stats.blocks);
                most_opened = most_opened.max(stats.blocks_opened);
                scored[told] += stats.windows_exact;
            }
        }
        (most_opened, scored)
    }
}
