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

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use rayon::prelude::*;

use super::SearchError;
use super::topk::{Candidate, greedy_top_k};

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

    /// The exact candidates of the block's windows `offsets` (window `first_window + offset`),
    /// appended to `out`.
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
    // block's priority. The frontier holds each block with a finite priority once; a block's
    // priority only changes while it is out of the frontier.
    let mut priority = block_bounds;
    let mut frontier = Frontier::new(&priority);
    let mut window_bounds: HashMap<u32, Vec<f32>> = HashMap::new();
    let mut scored: Vec<Candidate> = Vec::new();
    let mut batch = FIRST_BATCH_PER_RESULT * k;
    loop {
        let picks = greedy_top_k(&mut scored, k, min_gap_frames);
        let threshold = if picks.len() == k {
            picks[k - 1].score
        } else {
            f64::INFINITY
        };
        let mut round: Vec<u32> = Vec::new();
        while round.len() < batch {
            match frontier.peek(&priority) {
                Some(b) if f64::from(priority[b as usize]) <= threshold => {
                    round.push(b);
                    frontier.pop();
                }
                _ => break,
            }
        }
        if round.is_empty() {
            // Nothing left is bounded at or below the k-th score (or nothing is left at all).
            return Ok((picks, stats));
        }
        batch = (2 * batch).min(MAX_BATCH.max(batch));

        // The `batch` best blocks at or below the k-th score: each is opened if it is not yet,
        // and its windows bounded at or below both the k-th score and the smallest priority left
        // in the heap are evaluated, so that windows are evaluated in rising order of their
        // bounds (in batches) and few beyond the final k-th score are.
        let cut = frontier.peek(&priority).map_or(threshold, |b| {
            threshold.min(f64::from(priority[b as usize]))
        });
        let jobs: Vec<(u32, Option<Vec<f32>>)> = round
            .iter()
            .map(|&b| (b, window_bounds.remove(&b)))
            .collect();
        stats.blocks_opened += jobs.iter().filter(|(_, bounds)| bounds.is_none()).count();
        let done: Vec<(u32, Vec<f32>, Vec<Candidate>)> = jobs
            .into_par_iter()
            .map_init(S::Scratch::default, |scratch, (b, bounds)| {
                let block = &blocks[b as usize];
                let mut bounds = match bounds {
                    Some(bounds) => bounds,
                    None => {
                        let mut bounds = Vec::with_capacity(block.windows as usize);
                        source.open(block, threshold, scratch, &mut bounds)?;
                        debug_assert_eq!(bounds.len(), block.windows as usize);
                        for bound in &mut bounds {
                            *bound = usable_bound(*bound);
                        }
                        bounds
                    }
                };
                let offsets: Vec<u32> = (0..bounds.len() as u32)
                    .filter(|&o| {
                        let bound = bounds[o as usize];
                        bound < f32::INFINITY && f64::from(bound) <= cut
                    })
                    .collect();
                let mut out = Vec::with_capacity(offsets.len());
                if !offsets.is_empty() {
                    source.exact(block, &offsets, scratch, &mut out)?;
                }
                for &o in &offsets {
                    bounds[o as usize] = f32::INFINITY;
                }
                Ok((b, bounds, out))
            })
            .collect::<Result<_, SearchError>>()?;
        for (b, bounds, candidates) in done {
            stats.windows_exact += candidates.len();
            let lowest = bounds.iter().copied().fold(f32::INFINITY, f32::min);
            priority[b as usize] = lowest;
            if lowest < f32::INFINITY {
                window_bounds.insert(b, bounds);
                frontier.push(b, lowest);
            }
            scored.extend(candidates);
        }
    }
}

/// The blocks not yet done, smallest priority first: a heap of the best ones and an unsorted
/// rest, all of whose priorities exceed `tier`, moved into the heap a slice at a time (a heap of
/// millions of blocks costs more to build than most queries take).
struct Frontier {
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    rest: Vec<u32>,
    tier: f32,
}

/// Blocks moved from the rest into the heap at a time, at least.
const TIER_BLOCKS: usize = 4096;

impl Frontier {
    fn new(priority: &[f32]) -> Self {
        let mut frontier = Self {
            heap: BinaryHeap::new(),
            rest: (0..priority.len() as u32)
                .filter(|&b| priority[b as usize] < f32::INFINITY)
                .collect(),
            tier: f32::NEG_INFINITY,
        };
        frontier.refill(priority);
        frontier
    }

    /// Moves the next slice of the rest into the heap.
    fn refill(&mut self, priority: &[f32]) {
        let wanted = (self.rest.len() / 32).max(TIER_BLOCKS);
        if self.rest.len() <= wanted {
            self.tier = f32::INFINITY;
        } else {
            // The tier from a sample: about `wanted` blocks lie at or below it.
            let step = (self.rest.len() / 8192).max(1);
            let mut sample: Vec<f32> = self
                .rest
                .iter()
                .step_by(step)
                .map(|&b| priority[b as usize])
                .collect();
            let nth = (sample.len() * wanted / self.rest.len()).min(sample.len() - 1);
            self.tier = *sample.select_nth_unstable_by(nth, f32::total_cmp).1;
        }
        let tier = self.tier;
        let heap = &mut self.heap;
        self.rest.retain(|&b| {
            let p = priority[b as usize];
            let moved = p <= tier;
            if moved {
                heap.push(Reverse((sortable(p), b)));
            }
            !moved
        });
    }

    /// The block with the smallest priority, left in the frontier.
    fn peek(&mut self, priority: &[f32]) -> Option<u32> {
        loop {
            match self.heap.peek() {
                Some(Reverse((_, b))) if priority[*b as usize] <= self.tier => return Some(*b),
                _ if self.rest.is_empty() => return self.heap.peek().map(|Reverse((_, b))| *b),
                _ => self.refill(priority),
            }
        }
    }

    /// Removes the block [`Frontier::peek`] gave.
    fn pop(&mut self) {
        self.heap.pop();
    }

    /// Puts a block back with a new priority (not below the smallest in the frontier).
    fn push(&mut self, block: u32, priority: f32) {
        self.heap.push(Reverse((sortable(priority), block)));
    }
}

/// A key that orders (non-NaN) `f32` as numbers.
fn sortable(x: f32) -> u32 {
    let bits = x.to_bits();
    if bits >> 31 == 1 {
        !bits
    } else {
        bits | (1 << 31)
    }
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
    use crate::search::ClipId;
    use crate::search::score::Alignment;

    /// Windows with known scores and valid but loose bounds.
    struct Scripted {
        /// Per block: (bound, score) of each window.
        windows: Vec<Vec<(f32, f64)>>,
    }

    impl WindowSource for Scripted {
        type Scratch = ();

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
        let mut rng = StdRng::seed_from_u64(17);
        for trial in 0..400 {
            let block_count = rng.random_range(1..40);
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
                            (score - rng.random_range(0.0..3.0)) as f32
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
            let source = Scripted { windows };
            let (fast, stats) = best_first(&source, &blocks, block_bounds, k, gap).unwrap();
            let expected = greedy_top_k(&mut all, k, gap);
            let key = |c: &Candidate| (c.score.to_bits(), c.clip_id, c.start_frame);
            assert_eq!(
                fast.iter().map(key).collect::<Vec<_>>(),
                expected.iter().map(key).collect::<Vec<_>>(),
                "trial {trial}: k {k}, gap {gap}"
            );
            assert!(stats.windows_exact <= stats.windows);
            assert!(stats.blocks_opened <= stats.blocks);
        }
    }
}
