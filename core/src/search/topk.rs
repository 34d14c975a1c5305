//! Top-k selection: a bounded heap ordered by (score, clip id, frame), and the greedy
//! non-overlap selection inside one clip.
//!
//! The result is what sorting every window by (score, clip id, start frame) and taking windows in
//! that order, skipping any that overlaps an already taken window of the same clip by more than
//! the allowed fraction, would give. Overlap only matters within a clip, so each clip's greedy
//! sequence is independent of the others; the top k of all clips is the k best of the clips'
//! sequences, and a clip's sequence can stop as soon as its next window would not enter the heap.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::ClipId;
use super::score::Alignment;

/// One selected window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Candidate {
    pub score: f64,
    pub clip_id: ClipId,
    pub start_frame: u32,
    pub mirrored: bool,
    pub alignment: Alignment,
}

impl Candidate {
    fn key_cmp(&self, other: &Self) -> Ordering {
        self.score
            .total_cmp(&other.score)
            .then(self.clip_id.cmp(&other.clip_id))
            .then(self.start_frame.cmp(&other.start_frame))
    }
}

/// Heap entry: the worst candidate on top.
#[derive(Clone, Copy, Debug)]
struct Entry(Candidate);

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.0.key_cmp(&other.0) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.key_cmp(&other.0)
    }
}

/// The k best candidates seen so far.
#[derive(Clone, Debug, Default)]
pub(crate) struct TopK {
    k: usize,
    heap: BinaryHeap<Entry>,
}

impl TopK {
    pub fn new(k: usize) -> Self {
        Self {
            k,
            heap: BinaryHeap::with_capacity(k + 1),
        }
    }

    /// Whether a candidate with this key would enter.
    pub fn accepts(&self, score: f64, clip_id: ClipId, start_frame: u32) -> bool {
        if self.k == 0 {
            return false;
        }
        if self.heap.len() < self.k {
            return true;
        }
        self.heap.peek().is_none_or(|worst| {
            let probe = Candidate {
                score,
                clip_id,
                start_frame,
                mirrored: false,
                alignment: Alignment::default(),
            };
            probe.key_cmp(&worst.0) == Ordering::Less
        })
    }

    pub fn push(&mut self, candidate: Candidate) {
        if self.accepts(candidate.score, candidate.clip_id, candidate.start_frame) {
            self.heap.push(Entry(candidate));
            if self.heap.len() > self.k {
                self.heap.pop();
            }
        }
    }

    pub fn merge(mut self, other: Self) -> Self {
        for entry in other.heap {
            self.push(entry.0);
        }
        self
    }

    /// Best first.
    pub fn into_sorted(self) -> Vec<Candidate> {
        let mut out: Vec<Candidate> = self.heap.into_iter().map(|e| e.0).collect();
        out.sort_by(Candidate::key_cmp);
        out
    }
}

/// Greedy non-overlapping selection inside one clip: repeatedly takes the best remaining window
/// (lowest start frame on ties) while the heap accepts it, and removes the windows that start
/// fewer than `min_gap_frames` frames from it. `scores` is consumed (taken windows become +∞).
/// `make(start, score)` builds the candidate for the heap.
pub(crate) fn select_in_clip(
    scores: &mut [f64],
    clip_id: ClipId,
    min_gap_frames: usize,
    heap: &mut TopK,
    mut make: impl FnMut(usize, f64) -> Candidate,
) {
    loop {
        let Some((start, score)) = scores
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, s)| s.is_finite())
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        else {
            return;
        };
        if !heap.accepts(score, clip_id, start as u32) {
            return;
        }
        heap.push(make(start, score));
        let gap = min_gap_frames.max(1);
        let lo = start.saturating_sub(gap - 1);
        let hi = (start + gap).min(scores.len());
        scores[lo..hi].fill(f64::INFINITY);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(score: f64, clip: i64, frame: u32) -> Candidate {
        Candidate {
            score,
            clip_id: ClipId(clip),
            start_frame: frame,
            mirrored: false,
            alignment: Alignment::default(),
        }
    }

    #[test]
    fn keeps_the_k_best_with_ties_by_clip_then_frame() {
        let mut heap = TopK::new(3);
        for c in [
            candidate(0.5, 1, 0),
            candidate(0.1, 2, 5),
            candidate(0.1, 1, 9),
            candidate(0.1, 1, 3),
            candidate(0.9, 0, 0),
        ] {
            heap.push(c);
        }
        let got: Vec<_> = heap
            .into_sorted()
            .iter()
            .map(|c| (c.clip_id.0, c.start_frame))
            .collect();
        assert_eq!(got, [(1, 3), (1, 9), (2, 5)]);
    }

    #[test]
    fn clip_selection_skips_overlapping_windows() {
        let mut scores = vec![0.5, 0.1, 0.2, 0.3, 0.05, 0.6, 0.7];
        let mut heap = TopK::new(10);
        select_in_clip(&mut scores, ClipId(1), 2, &mut heap, |start, score| {
            candidate(score, 1, start as u32)
        });
        let got: Vec<_> = heap.into_sorted().iter().map(|c| c.start_frame).collect();
        // 4 (0.05) removes 3 and 5; 1 (0.1) removes 0 and 2; then 6.
        assert_eq!(got, [4, 1, 6]);
    }
}
