//! Top-k selection: sorting windows by (score, clip id, start frame) and taking them in that
//! order, skipping any that overlaps an already taken window of the same clip by more than the
//! allowed fraction.

use std::cmp::Ordering;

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
    /// Order by (score, clip id, start frame).
    pub fn key_cmp(&self, other: &Self) -> Ordering {
        self.score
            .total_cmp(&other.score)
            .then(self.clip_id.cmp(&other.clip_id))
            .then(self.start_frame.cmp(&other.start_frame))
    }
}

/// The full scan's greedy selection over `scored` (sorted in place): windows in (score, clip,
/// start frame) order, each taken unless it starts fewer than `min_gap_frames` frames from a
/// taken window of its clip, until `k` are taken.
pub(crate) fn greedy_top_k(
    scored: &mut [Candidate],
    k: usize,
    min_gap_frames: usize,
) -> Vec<Candidate> {
    scored.sort_unstable_by(Candidate::key_cmp);
    let gap = min_gap_frames.max(1) as i64;
    let mut taken: Vec<Candidate> = Vec::with_capacity(k);
    for c in scored.iter() {
        if taken.len() == k {
            break;
        }
        let clash = taken.iter().any(|t| {
            t.clip_id == c.clip_id
                && (i64::from(t.start_frame) - i64::from(c.start_frame)).abs() < gap
        });
        if !clash {
            taken.push(*c);
        }
    }
    taken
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
    fn greedy_takes_the_best_and_skips_overlaps_with_ties_by_clip_then_frame() {
        let mut scored = vec![
            candidate(0.5, 1, 0),
            candidate(0.1, 1, 1),
            candidate(0.2, 1, 2),
            candidate(0.3, 1, 3),
            candidate(0.05, 1, 4),
            candidate(0.6, 1, 5),
            candidate(0.7, 1, 6),
            candidate(0.1, 0, 9),
            candidate(0.1, 0, 3),
        ];
        let got: Vec<_> = greedy_top_k(&mut scored, 4, 2)
            .iter()
            .map(|c| (c.clip_id.0, c.start_frame))
            .collect();
        // Clip 1 frame 4 (0.05) removes 3 and 5; then the 0.1 ties by clip and frame; frame 1
        // of clip 1 removes 0 and 2.
        assert_eq!(got, [(1, 4), (0, 3), (0, 9), (1, 1)]);
        assert_eq!(greedy_top_k(&mut scored, 10, 2).len(), 5);
    }
}
