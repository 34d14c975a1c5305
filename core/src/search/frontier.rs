//! The blocks a best-first search has not done yet, smallest priority first (see
//! [`super::best_first`]).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The blocks not yet done, smallest priority first: a heap of the best ones and an unsorted
/// rest, all of whose priorities exceed `tier`, moved into the heap a slice at a time (a heap of
/// millions of blocks costs more to build than most queries take). The heap's entries carry their
/// priority and what the search keeps of an opened block, so that taking one reads nothing indexed
/// by block number (on a large table, a cache miss each).
pub(crate) struct Frontier {
    heap: BinaryHeap<Reverse<(u32, u32, u32)>>,
    rest: Vec<u32>,
    tier: f32,
}

/// A block in the frontier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Entry {
    pub(crate) block: u32,
    pub(crate) priority: f32,
    /// What the search gave [`Frontier::push`] (0 for a block not yet taken).
    pub(crate) tag: u32,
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
                moved.push(Reverse((sortable(p), b, 0)));
            }
            keep
        });
        // Extending by a `Vec` rebuilds the heap in linear time where that beats pushing one by
        // one (the first slice is thousands of blocks).
        self.heap.extend(moved);
    }

    /// The block with the smallest priority, left in the frontier.
    pub(crate) fn peek(&mut self, priority: &[f32]) -> Option<Entry> {
        loop {
            match self.heap.peek() {
                Some(&Reverse(entry)) if entry.0 <= sortable(self.tier) => {
                    return Some(entry_of(entry));
                }
                _ if self.rest.is_empty() => {
                    return self.heap.peek().map(|&Reverse(entry)| entry_of(entry));
                }
                _ => self.refill(priority),
            }
        }
    }

    /// Removes the block [`Frontier::peek`] gave.
    pub(crate) fn pop(&mut self) {
        self.heap.pop();
    }

    /// Puts a block back with a new priority (not below the smallest in the frontier) and a
    /// non-zero `tag`, which [`Frontier::peek`] gives back with it.
    pub(crate) fn push(&mut self, block: u32, priority: f32, tag: u32) {
        debug_assert_ne!(tag, 0);
        self.heap.push(Reverse((sortable(priority), block, tag)));
    }
}

fn entry_of((key, block, tag): (u32, u32, u32)) -> Entry {
    Entry {
        block,
        priority: from_sortable(key),
        tag,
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

/// The `f32` whose [`sortable`] key is `key`.
fn from_sortable(key: u32) -> f32 {
    f32::from_bits(if key >> 31 == 1 {
        key & !(1 << 31)
    } else {
        !key
    })
}

#[cfg(test)]
mod tests {
    use rand::rngs::StdRng;
    use rand::{Rng as _, SeedableRng as _};

    use super::*;

    /// Over several tiers, with blocks put back: every block comes out once per time it went in,
    /// in rising priority, with the priority and tag it went in with.
    #[test]
    fn blocks_come_out_in_rising_priority_across_tiers() {
        let mut rng = StdRng::seed_from_u64(5);
        let mut priority: Vec<f32> = (0..3 * TIER_BLOCKS * 40)
            .map(|_| rng.random_range(0.0..100.0))
            .collect();
        priority[7] = f32::INFINITY; // never in the frontier
        let mut frontier = Frontier::new(&priority);
        let (mut last, mut taken, mut put_back) = (f32::NEG_INFINITY, 0, 0);
        while let Some(entry) = frontier.peek(&priority) {
            frontier.pop();
            assert!(entry.priority >= last, "{} after {last}", entry.priority);
            last = entry.priority;
            taken += 1;
            if entry.tag == 0 {
                assert_eq!(entry.priority, priority[entry.block as usize]);
                if entry.block % 5 == 0 {
                    frontier.push(entry.block, entry.priority + 0.5, entry.block + 1);
                    put_back += 1;
                }
            } else {
                assert_eq!(entry.tag, entry.block + 1);
            }
        }
        assert_eq!(taken, priority.len() - 1 + put_back);
    }

    #[test]
    fn sortable_keys_order_as_the_numbers_and_give_them_back() {
        let values = [
            f32::NEG_INFINITY,
            -3.5e7,
            -1.0,
            -f32::MIN_POSITIVE,
            -0.0,
            0.0,
            1e-30,
            2.5,
            f32::MAX,
            f32::INFINITY,
        ];
        for pair in values.windows(2) {
            assert!(sortable(pair[0]) <= sortable(pair[1]), "{pair:?}");
        }
        for v in values {
            assert_eq!(from_sortable(sortable(v)).to_bits(), v.to_bits());
        }
    }
}
