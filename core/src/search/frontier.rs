//! The blocks a best-first search has not done yet, smallest priority first (see
//! [`super::best_first`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The blocks not yet done, smallest priority first: a heap of the best ones and an unsorted
/// rest, all of whose priorities exceed `tier`, moved into the heap a slice at a time (a heap of
/// millions of blocks costs more to build than most queries take).
pub(crate) struct Frontier {
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    rest: Vec<u32>,
    tier: f32,
}

/// Blocks moved from the rest into the heap at a time, at least.
pub(crate) const TIER_BLOCKS: usize = 4096;

/// Priorities sampled to place a tier (its place need not be exact, only cheap to find).
const TIER_SAMPLE: usize = 1024;

impl Frontier {
    pub(crate) fn new(priority: &[f32]) -> Self {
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
            let step = (self.rest.len() / TIER_SAMPLE).max(1);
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
        let mut moved = Vec::new();
        self.rest.retain(|&b| {
            let p = priority[b as usize];
            let keep = p > tier;
            if !keep {
                moved.push(Reverse((sortable(p), b)));
            }
            keep
        });
        // Extending by a `Vec` rebuilds the heap in linear time where that beats pushing one by
        // one (the first slice is thousands of blocks).
        self.heap.extend(moved);
    }

    /// The block with the smallest priority, left in the frontier.
    pub(crate) fn peek(&mut self, priority: &[f32]) -> Option<u32> {
        loop {
            match self.heap.peek() {
                Some(Reverse((_, b))) if priority[*b as usize] <= self.tier => return Some(*b),
                _ if self.rest.is_empty() => return self.heap.peek().map(|Reverse((_, b))| *b),
                _ => self.refill(priority),
            }
        }
    }

    /// Removes the block [`Frontier::peek`] gave.
    pub(crate) fn pop(&mut self) {
        self.heap.pop();
    }

    /// Puts a block back with a new priority (not below the smallest in the frontier).
    pub(crate) fn push(&mut self, block: u32, priority: f32) {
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
