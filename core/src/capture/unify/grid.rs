//! A uniform grid over a point cloud for fixed-radius nearest-neighbour queries.
//!
//! ICP only wants a neighbour within its correspondence distance, so a dense grid whose cells are
//! that distance wide answers every query from the 27 cells around it. Clouds here are a dancer's
//! few thousand points in a box of a few metres, rebuilt per moment and per distance stage, where a
//! grid builds in one counting sort and queries without a tree walk (why this is not a k-d tree
//! crate).

use glam::Vec3;

/// The points of a cloud bucketed by cell.
#[derive(Clone, Debug)]
pub struct PointGrid {
    origin_m: Vec3,
    cell_m: f32,
    dims: [usize; 3],
    /// Per cell, where its points start in `order` (one extra entry at the end).
    starts: Vec<u32>,
    /// Point indices sorted by cell.
    order: Vec<u32>,
}

/// Cells per axis at most, so a stray far point cannot blow up memory.
const MAX_CELLS_PER_AXIS: usize = 512;

impl PointGrid {
    /// A grid of `points_m` with cells `cell_m` wide (the largest query radius it serves).
    pub fn new(points_m: &[Vec3], cell_m: f32) -> Self {
        let cell_m = cell_m.max(1e-4);
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in points_m {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        if points_m.is_empty() {
            (lo, hi) = (Vec3::ZERO, Vec3::ZERO);
        }
        let extent = ((hi - lo) / cell_m).floor();
        let dims = [extent.x, extent.y, extent.z]
            .map(|e| (e.max(0.0) as usize + 1).min(MAX_CELLS_PER_AXIS));
        let mut grid = Self {
            origin_m: lo,
            cell_m,
            dims,
            starts: vec![0; dims[0] * dims[1] * dims[2] + 1],
            order: vec![0; points_m.len()],
        };
        let cells: Vec<usize> = points_m
            .iter()
            .map(|p| grid.cell_of(*p).map_or(usize::MAX, |c| grid.flat(c)))
            .collect();
        for &cell in &cells {
            if let Some(count) = grid.starts.get_mut(cell + 1) {
                *count += 1;
            }
        }
        for i in 1..grid.starts.len() {
            grid.starts[i] += grid.starts[i - 1];
        }
        let mut next = grid.starts.clone();
        let mut kept = 0;
        for (index, &cell) in cells.iter().enumerate() {
            if let Some(slot) = next.get_mut(cell) {
                grid.order[*slot as usize] = index as u32;
                *slot += 1;
                kept += 1;
            }
        }
        grid.order.truncate(kept);
        grid
    }

    fn cell_of(&self, p: Vec3) -> Option<[usize; 3]> {
        let c = ((p - self.origin_m) / self.cell_m).floor();
        let c = [c.x, c.y, c.z];
        let mut out = [0usize; 3];
        for axis in 0..3 {
            if !(c[axis] >= 0.0 && (c[axis] as usize) < self.dims[axis]) {
                return None;
            }
            out[axis] = c[axis] as usize;
        }
        Some(out)
    }

    #[inline]
    fn flat(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// The nearest of `points_m` (the cloud the grid was built from) within `radius_m` (at most
    /// the cell width) of `query_m` that `accept` allows, with its squared distance.
    #[inline]
    pub fn nearest(
        &self,
        points_m: &[Vec3],
        query_m: Vec3,
        radius_m: f32,
        accept: impl Fn(usize) -> bool,
    ) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        let mut best_sq = radius_m * radius_m;
        self.for_each_neighbour_run(query_m, |run| {
            for &index in run {
                let index = index as usize;
                let d_sq = points_m[index].distance_squared(query_m);
                if d_sq < best_sq && accept(index) {
                    best_sq = d_sq;
                    best = Some((index, d_sq));
                }
            }
        });
        best
    }

    /// Every point of `points_m` within `radius_m` (at most the cell width) of `query_m`.
    pub fn within(&self, points_m: &[Vec3], query_m: Vec3, radius_m: f32, found: &mut Vec<usize>) {
        found.clear();
        let radius_sq = radius_m * radius_m;
        self.for_each_neighbour_run(query_m, |run| {
            found.extend(
                run.iter()
                    .map(|&i| i as usize)
                    .filter(|&i| points_m[i].distance_squared(query_m) <= radius_sq),
            );
        });
    }

    /// Calls `visit` with the point indices of the 3×3×3 cells around `query_m`'s cell, one run
    /// per (y, z) row: cells along x are contiguous, so each row is one slice.
    #[inline]
    fn for_each_neighbour_run(&self, query_m: Vec3, mut visit: impl FnMut(&[u32])) {
        let c = ((query_m - self.origin_m) / self.cell_m).floor();
        let c = [c.x as i64, c.y as i64, c.z as i64];
        let x0 = (c[0] - 1).max(0);
        let x1 = (c[0] + 1).min(self.dims[0] as i64 - 1);
        if x0 > x1 {
            return;
        }
        for z in (c[2] - 1).max(0)..=(c[2] + 1).min(self.dims[2] as i64 - 1) {
            for y in (c[1] - 1).max(0)..=(c[1] + 1).min(self.dims[1] as i64 - 1) {
                let row = (z as usize * self.dims[1] + y as usize) * self.dims[0];
                let start = self.starts[row + x0 as usize] as usize;
                let end = self.starts[row + x1 as usize + 1] as usize;
                visit(&self.order[start..end]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_queries_match_a_brute_force_scan() {
        // A seeded spiral of points, queried at other points of the same spiral shifted.
        let points: Vec<Vec3> = (0..2000)
            .map(|i| {
                let t = i as f32 * 0.013;
                Vec3::new(t.cos() * (1.0 + 0.1 * t), t * 0.05, t.sin() * 0.7)
            })
            .collect();
        let grid = PointGrid::new(&points, 0.05);
        let mut found = Vec::new();
        for i in (0..2000).step_by(37) {
            let q = points[i] + Vec3::new(0.011, -0.02, 0.013);
            let brute = points
                .iter()
                .enumerate()
                .map(|(j, p)| (j, p.distance_squared(q)))
                .filter(|(_, d)| *d < 0.04 * 0.04)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let fast = grid.nearest(&points, q, 0.04, |_| true);
            assert_eq!(fast.map(|f| f.0), brute.map(|b| b.0), "query {i}");
            grid.within(&points, q, 0.05, &mut found);
            let expected = points
                .iter()
                .filter(|p| p.distance_squared(q) <= 0.05 * 0.05)
                .count();
            assert_eq!(found.len(), expected);
        }
        assert!(
            grid.nearest(&points, Vec3::splat(10.0), 0.05, |_| true)
                .is_none()
        );
    }
}
