//! Precomputed neighbour lists in compressed sparse row form, for solvers
//! that visit the same neighbours several times per step.

use crate::Grid;
use glam::Vec2;
use rayon::prelude::*;

/// Particles per parallel task; also the unit of the per-task buffers.
const LIST_CHUNK: usize = 1024;

/// Neighbour lists of every particle, stored as CSR: the neighbours of `i`
/// are `indices[offsets[i] .. offsets[i + 1]]`.
///
/// Each list holds exactly what [`Grid::for_each_neighbor`] reports for `i`
/// (including `i` itself), in the same order, so it is deterministic.
/// Buffers are reused: once warm, rebuilding for the same particles (or
/// fewer, with no more neighbours each) allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct NeighborLists {
    offsets: Vec<usize>,
    indices: Vec<u32>,
    /// One buffer per task; kept between builds so they stay warm.
    chunks: Vec<Vec<u32>>,
}

impl NeighborLists {
    /// Empty lists (zero particles).
    pub fn new() -> Self {
        Self::default()
    }

    /// Fills the lists for every particle of `grid` with the given `radius`
    /// (same rule as [`Grid::for_each_neighbor`]), in parallel on the current
    /// rayon pool. The result does not depend on the thread count.
    ///
    /// # Panics
    /// If `positions.len() != grid.len()`: `positions` must be the slice
    /// given to the grid's last rebuild.
    pub fn build(&mut self, grid: &Grid, positions: &[Vec2], radius: f32) {
        let n = grid.len();
        assert_eq!(
            positions.len(),
            n,
            "positions must be the slice given to the grid's last rebuild"
        );
        self.offsets.resize(n + 1, 0);
        self.offsets[0] = 0;
        let nchunks = n.div_ceil(LIST_CHUNK);
        if self.chunks.len() < nchunks {
            self.chunks.resize_with(nchunks, Vec::new);
        }
        let chunks = &mut self.chunks[..nchunks];
        // Each task writes its particles' counts into offsets[i + 1] and its
        // neighbours into its own buffer; offsets become prefix sums after.
        self.offsets[1..]
            .par_chunks_mut(LIST_CHUNK)
            .zip(chunks.par_iter_mut())
            .enumerate()
            .for_each(|(c, (counts, buf))| {
                buf.clear();
                for (o, count) in counts.iter_mut().enumerate() {
                    let before = buf.len();
                    grid.for_each_neighbor(positions, c * LIST_CHUNK + o, radius, |j, _, _| {
                        buf.push(j as u32);
                    });
                    *count = buf.len() - before;
                }
            });
        for k in 1..=n {
            self.offsets[k] += self.offsets[k - 1];
        }
        self.indices.resize(self.offsets[n], 0);
        copy_chunks(&mut self.indices, &self.chunks[..nchunks]);
    }

    /// Neighbours of particle `i` (original indices, `i` itself included).
    ///
    /// # Panics
    /// If `i >= self.len()`.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Number of particles the lists were built for.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// `true` if built for zero particles (or never built).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of (i, j) entries over all lists, self pairs included.
    pub fn total_pairs(&self) -> usize {
        self.indices.len()
    }

    /// CSR offsets, `len() + 1` entries (empty if never built).
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// CSR neighbour indices, `total_pairs()` entries.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }
}

/// Concatenates `bufs` into `dst` (whose length is their total), splitting in
/// halves with `rayon::join` so the disjoint destination slices need no list.
fn copy_chunks(dst: &mut [u32], bufs: &[Vec<u32>]) {
    if bufs.len() <= 4 {
        let mut at = 0;
        for b in bufs {
            dst[at..at + b.len()].copy_from_slice(b);
            at += b.len();
        }
        return;
    }
    let mid = bufs.len() / 2;
    let left: usize = bufs[..mid].iter().map(Vec::len).sum();
    let (a, b) = dst.split_at_mut(left);
    rayon::join(
        || copy_chunks(a, &bufs[..mid]),
        || copy_chunks(b, &bufs[mid..]),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GridConfig;

    #[test]
    fn lists_match_callbacks() {
        let pos: Vec<Vec2> = (0..5000)
            .map(|k| {
                let t = k as f32;
                Vec2::new(
                    (t * 0.618_034).fract() * 10.0,
                    (t * 0.414_214).fract() * 10.0,
                )
            })
            .collect();
        let mut grid = Grid::new(GridConfig::new(Vec2::ZERO, Vec2::splat(10.0), 0.5)).unwrap();
        grid.rebuild(&pos).unwrap();
        let mut lists = NeighborLists::new();
        assert!(lists.is_empty());
        lists.build(&grid, &pos, 0.4);
        assert_eq!(lists.len(), pos.len());
        let mut total = 0;
        for i in 0..pos.len() {
            let mut expect = Vec::new();
            grid.for_each_neighbor(&pos, i, 0.4, |j, _, _| expect.push(j as u32));
            assert_eq!(lists.neighbors(i), &expect[..]);
            total += expect.len();
        }
        assert_eq!(lists.total_pairs(), total);
        assert_eq!(lists.offsets().len(), pos.len() + 1);

        let ptr = (lists.indices.as_ptr(), lists.offsets.as_ptr());
        lists.build(&grid, &pos, 0.4);
        assert_eq!(ptr, (lists.indices.as_ptr(), lists.offsets.as_ptr()));

        grid.rebuild(&[]).unwrap();
        lists.build(&grid, &[], 0.4);
        assert!(lists.is_empty());
        assert_eq!(lists.total_pairs(), 0);
    }
}
