//! The uniform cell grid: a counting-sort build over cell keys and
//! neighbour queries that sweep contiguous row spans of cells.
//!
//! Layout after a rebuild (`nc = nx * ny` cells, row-major `c = cy * nx + cx`):
//! * the slot range of each cell, in one of two stores chosen per rebuild:
//!   *dense*, `cell_start[c] .. cell_start[c + 1]` for every cell
//!   (`cell_start.len() == nc + 1`, `cell_start[nc] == n`), when the cells
//!   are few against the particles; *sparse* otherwise, the occupied cells'
//!   keys in ascending order with their first slots ([`SparseCells`]), found
//!   by binary search, so memory grows with the particles and not with the
//!   domain. Both stores give the same slots, in the same order;
//! * `sorted_idx[slot]` is the original index of the particle in that slot,
//!   ascending inside a cell (the counting sort is stable);
//! * `sorted_x[slot]`, `sorted_y[slot]` is its position (wrapped on periodic
//!   axes), so a query reads positions contiguously instead of gathering
//!   them, four candidates per SIMD step (structure of arrays, padded by
//!   `LANES - 1` entries so the last step of a span can load past its end).
//!
//! Because storage is row-major, the cells `cx - 1 ..= cx + 1` of one row are
//! one contiguous slot span; a 3 x 3 query is three linear scans.

use crate::{CellOrder, GridConfig, OutOfBounds, SpatialError};
use glam::{Vec2, Vec4};
use rayon::prelude::*;

/// The largest particle count a [`Grid`] accepts: indices are stored as `u32`.
pub const MAX_PARTICLES: usize = u32::MAX as usize;

/// The dense cell store is used while it has at most this many cells
/// (16 MiB of offsets) or [`DENSE_CELLS_PER_PARTICLE`] per particle.
const DENSE_CELL_FLOOR: u64 = 1 << 22;

/// Cells per particle the dense store may have beyond [`DENSE_CELL_FLOOR`].
const DENSE_CELLS_PER_PARTICLE: u64 = 16;

/// Bytes the cell store of a grid with `cells` cells needs for `particles`
/// particles (the dense offsets, or the sparse store's keys, starts and
/// sort pairs, whichever [`Grid::rebuild`] picks), for memory estimates
/// before a run.
pub fn cell_store_bytes(cells: f64, particles: f64) -> f64 {
    let dense_limit = (DENSE_CELL_FLOOR as f64).max(DENSE_CELLS_PER_PARTICLE as f64 * particles);
    if cells <= dense_limit {
        4.0 * (cells + 1.0)
    } else {
        (8.0 + 4.0 + 16.0) * particles
    }
}

/// The occupied cells of a sparse grid: `keys` ascending, the slots of
/// `keys[m]` are `start[m] .. start[m + 1]` (`start` has one more entry,
/// the particle count).
#[derive(Debug, Clone, Default)]
struct SparseCells {
    keys: Vec<u64>,
    start: Vec<u32>,
    /// (key, index) pairs, sorted by the rebuild (kept for its capacity).
    pairs: Vec<(u64, u32)>,
}

impl SparseCells {
    /// Slot range of the cells with keys `lo ..= hi`.
    #[inline]
    fn range(&self, lo: u64, hi: u64) -> (usize, usize) {
        let a = self.keys.partition_point(|&k| k < lo);
        let b = a + self.keys[a..].partition_point(|&k| k <= hi);
        (self.start[a] as usize, self.start[b] as usize)
    }
}

/// Particles per task when computing cell keys in parallel.
const KEY_CHUNK: usize = 8192;

/// Below this many particles the parallel rebuild runs serially: thread
/// hand-off would cost more than it saves. The result is the same either way.
const PARALLEL_MIN: usize = 16_384;

/// Candidates tested per SIMD step.
const LANES: usize = 4;

/// Entries past the end of the sorted position copies ([`Grid::slot_x`]), so
/// that a caller's pair loop may load up to this many lanes past a span's end
/// (it must mask them: their values are arbitrary finite numbers).
pub const SLOT_PADDING: usize = 7;

/// Capacity of a query's hit buffer (a power of two, so a mask replaces the
/// bounds check); the buffer is flushed to the callback when nearly full.
const HITS: usize = 64;

/// Fails with [`SpatialError::TooManyParticles`] if `count` particles cannot
/// be indexed by `u32`. Separate so the limit is testable without 4 G points.
pub(crate) fn check_count(count: usize) -> Result<(), SpatialError> {
    if count > MAX_PARTICLES {
        Err(SpatialError::TooManyParticles {
            count,
            max: MAX_PARTICLES,
        })
    } else {
        Ok(())
    }
}

/// `floor(v)` as an integer without calling libm (`f32::floor` is a library
/// call on baseline x86-64). Saturates for huge values, NaN gives 0.
#[inline]
fn floor_i64(v: f32) -> i64 {
    let t = v as i64;
    if (t as f32) > v {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// A run of cell coordinates `a ..= b` along one axis.
#[derive(Debug, Clone, Copy)]
struct Seg {
    a: u32,
    b: u32,
}

/// The cell runs a query visits along one axis, in scan order: one run, or
/// two when a periodic axis wraps (`[a, n-1]` then `[0, b]`).
#[derive(Debug, Clone, Copy)]
struct Segs {
    s: [Seg; 2],
    len: usize,
}

impl Segs {
    #[inline]
    fn as_slice(&self) -> &[Seg] {
        &self.s[..self.len]
    }
}

/// Precomputed geometry of one axis.
#[derive(Debug, Clone, Copy)]
struct Axis {
    min: f32,
    max: f32,
    /// Number of cells, at least 1.
    n: u32,
    /// Cell width: `cell_size`, or `extent / n` on a periodic axis.
    w: f32,
    inv_w: f32,
    /// `max - min`; the period on a periodic axis.
    extent: f32,
    half_extent: f32,
    periodic: bool,
    /// Query padding in cell units that covers the rounding error of
    /// `(x - min) * inv_w` for in-bounds `x` (see [`Axis::segments`]).
    pad0: f32,
}

impl Axis {
    fn new(
        min: f32,
        max: f32,
        cell_size: f32,
        periodic: bool,
        name: &'static str,
    ) -> Result<Self, SpatialError> {
        let extent = max - min;
        let (n, w) = if periodic {
            if f64::from(extent) < 2.0 * f64::from(cell_size) {
                return Err(SpatialError::InvalidConfig {
                    field: name,
                    value: format!("true with extent {extent} and cell_size {cell_size}"),
                    allowed: "max - min >= 2 * cell_size on a periodic axis",
                });
            }
            let n = (f64::from(extent) / f64::from(cell_size)).floor();
            (n, (f64::from(extent) / n) as f32)
        } else {
            let n = (f64::from(extent) / f64::from(cell_size)).ceil().max(1.0);
            (n, cell_size)
        };
        if n > f64::from(u32::MAX) {
            return Err(SpatialError::InvalidConfig {
                field: "cell_size",
                value: format!("{cell_size} (gives {n} cells along one axis)"),
                allowed: "at most 4294967295 cells along one axis",
            });
        }
        let n = n as u32;
        let inv_w = if periodic {
            (f64::from(n) / f64::from(extent)) as f32
        } else {
            1.0 / cell_size
        };
        Ok(Self {
            min,
            max,
            n,
            w,
            inv_w,
            extent,
            half_extent: 0.5 * extent,
            periodic,
            pad0: 8.0 * f32::EPSILON * (min.abs() + max.abs()) * inv_w + 1e-6,
        })
    }

    /// Wraps `x` into `[min, max]` on a periodic axis (the result can round to
    /// `max`, which is the same place as `min`); identity otherwise and for
    /// `x` already in `[min, max)`, so unwrapped positions stay bit-exact.
    #[inline]
    fn wrap(&self, x: f32) -> f32 {
        if !self.periodic || (x >= self.min && x < self.max) {
            return x;
        }
        // `%` is exact in IEEE arithmetic; only the final re-basing rounds.
        let mut t = (x - self.min) % self.extent;
        if t < 0.0 {
            t += self.extent;
        }
        if !(t >= 0.0 && t < self.extent) {
            t = 0.0;
        }
        self.min + t
    }

    /// Cell coordinate of an (already wrapped) coordinate, clamped into
    /// `0 .. n`. `as u32` truncates, which is `floor` for `u >= 0`. In `f64`,
    /// so that far from `min` (a domain 10⁵ cells wide) two particles closer
    /// than a cell still get cells at most one apart.
    #[inline]
    fn cell(&self, x: f32) -> u32 {
        let u = (f64::from(x) - f64::from(self.min)) * f64::from(self.inv_w);
        if u >= 0.0 {
            (u as u32).min(self.n - 1)
        } else {
            0
        }
    }

    /// The cells a query at (wrapped) coordinate `x` with `radius` must scan.
    ///
    /// The range is taken from the cells of `x - radius` and `x + radius`,
    /// padded by a few ulps, instead of "own cell +- 1": the cell function is
    /// monotone, so every particle with a computed distance below `radius`
    /// lies inside the range even when rounding puts a pair at distance just
    /// under `cell_size` two cell indices apart. Clamping the range (and the
    /// particles' cells under `OutOfBounds::Clamp`) keeps that property.
    #[inline]
    fn segments(&self, x: f32, radius: f32) -> Segs {
        let u = (x - self.min) * self.inv_w;
        let ru = radius * self.inv_w;
        let pad = self.pad0 + 8.0 * f32::EPSILON * (u.abs() + ru);
        let lo = floor_i64(u - ru - pad);
        let hi = floor_i64(u + ru + pad);
        let n = i64::from(self.n);
        let none = Seg { a: 0, b: 0 };
        if !self.periodic {
            let a = lo.clamp(0, n - 1) as u32;
            let b = hi.clamp(0, n - 1) as u32;
            return Segs {
                s: [Seg { a, b }, none],
                len: 1,
            };
        }
        if hi.saturating_sub(lo) >= n - 1 {
            // The range covers the whole period: visit every cell once so no
            // particle is reported twice.
            return Segs {
                s: [
                    Seg {
                        a: 0,
                        b: self.n - 1,
                    },
                    none,
                ],
                len: 1,
            };
        }
        let a = lo.rem_euclid(n) as u32;
        let b = hi.rem_euclid(n) as u32;
        if a <= b {
            Segs {
                s: [Seg { a, b }, none],
                len: 1,
            }
        } else {
            Segs {
                s: [Seg { a, b: self.n - 1 }, Seg { a: 0, b }],
                len: 2,
            }
        }
    }

    /// Minimum-image correction of a difference of two wrapped coordinates
    /// (`|d| <= extent`, so one shift suffices). `|d| == extent / 2` is kept.
    #[inline]
    fn min_image(&self, d: f32) -> f32 {
        if d > self.half_extent {
            d - self.extent
        } else if d < -self.half_extent {
            d + self.extent
        } else {
            d
        }
    }
}

/// Everything a per-particle computation needs, `Copy` so parallel closures
/// can take it while the grid's buffers are borrowed mutably.
#[derive(Debug, Clone, Copy)]
struct Geom {
    ax: Axis,
    ay: Axis,
    reject: bool,
}

impl Geom {
    #[inline]
    fn wrap(&self, p: Vec2) -> Vec2 {
        Vec2::new(self.ax.wrap(p.x), self.ay.wrap(p.y))
    }

    /// Row-major cell key of `p`, or `None` if `p` is not finite or rejected
    /// as out of bounds.
    #[inline]
    fn key(&self, p: Vec2) -> Option<u64> {
        if !p.is_finite() {
            return None;
        }
        if self.reject
            && ((!self.ax.periodic && (p.x < self.ax.min || p.x > self.ax.max))
                || (!self.ay.periodic && (p.y < self.ay.min || p.y > self.ay.max)))
        {
            return None;
        }
        let q = self.wrap(p);
        Some(u64::from(self.ay.cell(q.y)) * u64::from(self.ax.n) + u64::from(self.ax.cell(q.x)))
    }
}

/// A grid's cells as plain numbers ([`Grid::layout`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridLayout {
    /// Lower corner of the cell block (m).
    pub min: Vec2,
    /// Upper corner; on a periodic axis `max - min` is the period (m).
    pub max: Vec2,
    /// Number of cells along x and y.
    pub cells: (u32, u32),
    /// Cells per metre along each axis (`1/cell_size`, or `n/period` on a
    /// periodic axis).
    pub inv_width: Vec2,
    /// The periodic axes.
    pub periodic: crate::Periodic,
}

/// A uniform cell grid over a rectangle, rebuilt from a position slice, that
/// answers fixed-radius neighbour queries.
///
/// Build cost is `O(n + cells)` with the dense cell store, `O(n log n)`
/// with the sparse one (used when the domain has more than 16 cells per
/// particle and more than 4 M cells); a query with `radius <= cell_size`
/// scans 3 x 3 cells (see [`GridConfig::cell_size`]). Memory: 20 bytes per
/// particle plus 4 bytes per cell (dense) or about 30 bytes per particle
/// (sparse). All results are deterministic: they depend
/// only on the configuration and the positions, never on the thread count.
///
/// # Neighbour rule
/// For a query at `x` (a particle's position or any point), particle `j` is
/// reported iff `r.length_squared() < radius * radius` (strict), with
/// `r = x - x_j` computed in `f32` as [`Grid::displacement`] does: on periodic
/// axes both points are wrapped into the bounds and the minimum image is
/// taken. A particle is its own neighbour (`r = 0`) and duplicates are
/// reported with `r = 0` too. Each `j` is reported at most once.
#[derive(Debug, Clone)]
pub struct Grid {
    config: GridConfig,
    geom: Geom,
    n: usize,
    keys: Vec<u64>,
    /// The dense store (empty while the sparse one is in use).
    cell_start: Vec<u32>,
    /// The sparse store, in use when `Some`.
    sparse: Option<SparseCells>,
    /// Tests: use the sparse store whatever the cell count.
    #[cfg(test)]
    force_sparse: bool,
    sorted_idx: Vec<u32>,
    sorted_x: Vec<f32>,
    sorted_y: Vec<f32>,
    /// Per-part particle totals, then bases, of the parallel scatter.
    part_base: Vec<u32>,
}

impl Grid {
    /// Creates an empty grid after validating `config` (rules on
    /// [`GridConfig`]). Allocates nothing: the cell store is sized by the
    /// first [`Grid::rebuild`].
    ///
    /// # Errors
    /// [`SpatialError::InvalidConfig`] naming the first offending field.
    pub fn new(config: GridConfig) -> Result<Self, SpatialError> {
        let fields: [(&'static str, f32); 4] = [
            ("min.x", config.min.x),
            ("min.y", config.min.y),
            ("max.x", config.max.x),
            ("max.y", config.max.y),
        ];
        for (field, v) in fields {
            if !v.is_finite() {
                return Err(SpatialError::InvalidConfig {
                    field,
                    value: v.to_string(),
                    allowed: "a finite number",
                });
            }
        }
        for (field, lo, hi) in [
            ("max.x", config.min.x, config.max.x),
            ("max.y", config.min.y, config.max.y),
        ] {
            if hi <= lo || !(hi - lo).is_finite() {
                return Err(SpatialError::InvalidConfig {
                    field,
                    value: format!("{hi} with min {lo}"),
                    allowed: "max > min with a finite extent max - min",
                });
            }
        }
        let h = config.cell_size;
        if !(h.is_finite() && h > 0.0) {
            return Err(SpatialError::InvalidConfig {
                field: "cell_size",
                value: h.to_string(),
                allowed: "a finite number > 0",
            });
        }
        let ax = Axis::new(
            config.min.x,
            config.max.x,
            h,
            config.periodic.x,
            "periodic.x",
        )?;
        let ay = Axis::new(
            config.min.y,
            config.max.y,
            h,
            config.periodic.y,
            "periodic.y",
        )?;
        Ok(Self {
            config,
            geom: Geom {
                ax,
                ay,
                reject: config.out_of_bounds == OutOfBounds::Reject,
            },
            n: 0,
            keys: Vec::new(),
            cell_start: Vec::new(),
            sparse: None,
            #[cfg(test)]
            force_sparse: false,
            sorted_idx: Vec::new(),
            sorted_x: Vec::new(),
            sorted_y: Vec::new(),
            part_base: Vec::new(),
        })
    }

    /// The configuration the grid was created with.
    pub fn config(&self) -> &GridConfig {
        &self.config
    }

    /// Number of particles of the last successful rebuild (0 before any, and
    /// after a failed one).
    pub fn len(&self) -> usize {
        self.n
    }

    /// `true` if the grid holds no particles; every query then reports nothing.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The cell layout as plain numbers, for another backend that must put
    /// points in the same cells (a GPU grid): a point's cell along an axis is
    /// `floor((x - min) * inv_width)` clamped into `0 .. cells`.
    pub fn layout(&self) -> GridLayout {
        let (ax, ay) = (&self.geom.ax, &self.geom.ay);
        GridLayout {
            min: Vec2::new(ax.min, ay.min),
            max: Vec2::new(ax.max, ay.max),
            cells: (ax.n, ay.n),
            inv_width: Vec2::new(ax.inv_w, ay.inv_w),
            periodic: self.config.periodic,
        }
    }

    /// Number of cells `(nx, ny)` along x and y, each at least 1.
    pub fn cell_dims(&self) -> (u32, u32) {
        (self.geom.ax.n, self.geom.ay.n)
    }

    /// Actual cell width per axis: `cell_size`, or `(max - min) / nx` (which
    /// is `>= cell_size`) on a periodic axis.
    pub fn cell_width(&self) -> Vec2 {
        Vec2::new(self.geom.ax.w, self.geom.ay.w)
    }

    /// Wraps `p` into the bounds on periodic axes (result in `[min, max]`,
    /// where `max` can appear by rounding and means the same as `min`); other
    /// axes and points already inside are returned unchanged.
    pub fn wrap(&self, p: Vec2) -> Vec2 {
        self.geom.wrap(p)
    }

    /// The displacement `a - b` exactly as the queries compute it: on
    /// periodic axes both points are wrapped and the minimum image is taken
    /// (a component of exactly half the period keeps its sign); on other axes
    /// it is the plain difference.
    pub fn displacement(&self, a: Vec2, b: Vec2) -> Vec2 {
        let g = &self.geom;
        let d = g.wrap(a) - g.wrap(b);
        Vec2::new(
            if g.ax.periodic {
                g.ax.min_image(d.x)
            } else {
                d.x
            },
            if g.ay.periodic {
                g.ay.min_image(d.y)
            } else {
                d.y
            },
        )
    }

    /// Sorts `positions` into the grid, in parallel on the current rayon
    /// pool. The result is identical to [`Grid::rebuild_serial`] whatever the
    /// thread count.
    ///
    /// Buffers are reused: once the grid has held `n` particles, rebuilding
    /// with `n` or fewer (on a pool with no more threads) allocates nothing.
    ///
    /// # Errors
    /// * [`SpatialError::TooManyParticles`] if `positions.len() > MAX_PARTICLES`;
    /// * [`SpatialError::NonFinite`] for a NaN or infinite component;
    /// * [`SpatialError::OutOfBounds`] for a position outside `[min, max]` on
    ///   a non-periodic axis under [`OutOfBounds::Reject`].
    ///
    /// The error names the smallest offending index. On error the grid is left
    /// empty.
    pub fn rebuild(&mut self, positions: &[Vec2]) -> Result<(), SpatialError> {
        self.rebuild_impl(positions, true)
    }

    /// Same as [`Grid::rebuild`] (same result, same errors) on the calling
    /// thread only.
    pub fn rebuild_serial(&mut self, positions: &[Vec2]) -> Result<(), SpatialError> {
        self.rebuild_impl(positions, false)
    }

    fn rebuild_impl(&mut self, positions: &[Vec2], parallel: bool) -> Result<(), SpatialError> {
        self.n = 0;
        if let Err(e) = check_count(positions.len()) {
            self.clear_cells();
            return Err(e);
        }
        let n = positions.len();
        let parallel = parallel && n >= PARALLEL_MIN && rayon::current_num_threads() > 1;
        let geom = self.geom;
        self.keys.resize(n, 0);
        let bad = if parallel {
            self.keys
                .par_chunks_mut(KEY_CHUNK)
                .zip(positions.par_chunks(KEY_CHUNK))
                .enumerate()
                .filter_map(|(c, (keys, pos))| {
                    fill_keys(&geom, keys, pos).map(|o| c * KEY_CHUNK + o)
                })
                .min()
        } else {
            fill_keys(&geom, &mut self.keys, positions)
        };
        if let Some(index) = bad {
            self.clear_cells();
            return Err(self.classify(index, positions[index]));
        }
        self.sorted_idx.resize(n, 0);
        self.sorted_x.resize(n + SLOT_PADDING, 0.0);
        self.sorted_y.resize(n + SLOT_PADDING, 0.0);
        if self.dense_fits(n) {
            self.sparse = None;
            let ncells = self.cell_count() as usize;
            if self.cell_start.len() != ncells + 1 {
                self.cell_start = vec![0; ncells + 1];
            }
            if parallel {
                self.scatter_parallel(positions);
            } else {
                self.scatter_serial(positions);
            }
        } else {
            self.cell_start = Vec::new();
            self.scatter_sparse(positions, parallel);
        }
        self.n = n;
        Ok(())
    }

    /// `nx * ny`.
    fn cell_count(&self) -> u64 {
        u64::from(self.geom.ax.n) * u64::from(self.geom.ay.n)
    }

    /// Whether the dense cell store serves `n` particles (see
    /// [`DENSE_CELL_FLOOR`]).
    fn dense_fits(&self, n: usize) -> bool {
        #[cfg(test)]
        if self.force_sparse {
            return false;
        }
        let limit = DENSE_CELL_FLOOR.max(DENSE_CELLS_PER_PARTICLE.saturating_mul(n as u64));
        self.cell_count() <= limit
    }

    /// Whether the last rebuild used the sparse cell store.
    pub fn is_sparse(&self) -> bool {
        self.sparse.is_some()
    }

    /// Leaves every cell empty (after a failed rebuild).
    fn clear_cells(&mut self) {
        self.cell_start.fill(0);
        if let Some(sparse) = &mut self.sparse {
            sparse.keys.clear();
            sparse.start.clear();
            sparse.start.push(0);
        }
    }

    /// The sparse build: the (key, index) pairs sorted (unique, so the order
    /// is the counting sort's: cells ascending, indices ascending inside a
    /// cell), then the occupied cells read off the sorted keys.
    fn scatter_sparse(&mut self, positions: &[Vec2], parallel: bool) {
        let geom = self.geom;
        let mut sparse = self.sparse.take().unwrap_or_default();
        let pairs = &mut sparse.pairs;
        pairs.clear();
        pairs.extend(self.keys.iter().enumerate().map(|(i, &k)| (k, i as u32)));
        if parallel {
            pairs.par_sort_unstable();
        } else {
            pairs.sort_unstable();
        }
        let n = pairs.len();
        for (slot, &(_, i)) in pairs.iter().enumerate() {
            let q = geom.wrap(positions[i as usize]);
            self.sorted_idx[slot] = i;
            self.sorted_x[slot] = q.x;
            self.sorted_y[slot] = q.y;
        }
        sparse.keys.clear();
        sparse.start.clear();
        for (slot, &(k, _)) in pairs.iter().enumerate() {
            if sparse.keys.last() != Some(&k) {
                sparse.keys.push(k);
                sparse.start.push(slot as u32);
            }
        }
        sparse.start.push(n as u32);
        self.sparse = Some(sparse);
    }

    /// Slot range of cells `a ..= b` of row `row` (`a <= b < nx`).
    #[inline]
    fn row_range(&self, row: u32, a: u32, b: u32) -> (usize, usize) {
        let base = u64::from(row) * u64::from(self.geom.ax.n);
        match &self.sparse {
            None => {
                let base = base as usize;
                (
                    self.cell_start[base + a as usize] as usize,
                    self.cell_start[base + b as usize + 1] as usize,
                )
            }
            Some(sparse) => sparse.range(base + u64::from(a), base + u64::from(b)),
        }
    }

    /// The error for an invalid particle found by [`Geom::key`].
    fn classify(&self, index: usize, position: Vec2) -> SpatialError {
        if position.is_finite() {
            SpatialError::OutOfBounds {
                index,
                position,
                min: self.config.min,
                max: self.config.max,
            }
        } else {
            SpatialError::NonFinite { index, position }
        }
    }

    /// Stable counting sort. Counts are turned into inclusive prefix sums
    /// (cell ends) and the scatter walks the particles backwards, decrementing
    /// — so each `cell_start[c]` ends at the cell's start without a second
    /// cursor array, and a cell's particles land in ascending index order.
    fn scatter_serial(&mut self, positions: &[Vec2]) {
        let geom = self.geom;
        let cs = &mut self.cell_start;
        cs.fill(0);
        for &k in &self.keys {
            cs[k as usize] += 1;
        }
        let mut acc = 0u32;
        for c in cs.iter_mut() {
            acc += *c;
            *c = acc;
        }
        for (i, (&k, &p)) in self.keys.iter().zip(positions).enumerate().rev() {
            let c = &mut cs[k as usize];
            *c -= 1;
            let d = *c as usize;
            let q = geom.wrap(p);
            self.sorted_idx[d] = i as u32;
            self.sorted_x[d] = q.x;
            self.sorted_y[d] = q.y;
        }
    }

    /// Parallel counting sort without shared writes: the cells are split into
    /// one contiguous range per thread, each range owns the matching slot
    /// range of the output, and every part scans all keys but only handles
    /// its own cells. Same output as [`Grid::scatter_serial`].
    fn scatter_parallel(&mut self, positions: &[Vec2]) {
        let geom = self.geom;
        let ncells = self.cell_start.len() - 1;
        let parts = rayon::current_num_threads().clamp(1, 64).min(ncells);
        let chunk = ncells.div_ceil(parts);
        let parts = ncells.div_ceil(chunk);
        self.part_base.resize(parts, 0);
        let keys = &self.keys[..];

        // Counts, then local inclusive prefix sums, per part.
        self.cell_start[..ncells]
            .par_chunks_mut(chunk)
            .zip(self.part_base.par_iter_mut())
            .enumerate()
            .for_each(|(p, (cs, total))| {
                cs.fill(0);
                let c0 = p * chunk;
                let len = cs.len();
                for &k in keys {
                    let o = (k as usize).wrapping_sub(c0);
                    if o < len {
                        cs[o] += 1;
                    }
                }
                let mut acc = 0u32;
                for c in cs.iter_mut() {
                    acc += *c;
                    *c = acc;
                }
                *total = acc;
            });
        let mut acc = 0u32;
        for b in self.part_base.iter_mut() {
            let t = *b;
            *b = acc;
            acc += t;
        }
        self.cell_start[ncells] = acc;

        let job = ScatterJob {
            geom: &geom,
            keys,
            positions,
            bases: &self.part_base,
            chunk,
        };
        job.run(
            0,
            parts,
            &mut self.cell_start[..ncells],
            &mut self.sorted_idx,
            &mut self.sorted_x,
            &mut self.sorted_y,
        );
    }

    /// Calls `f(j, r, |r|)` for every particle `j` within `radius` of particle
    /// `i` (strictly closer, see the [neighbour rule](Grid#neighbour-rule)),
    /// including `i` itself with `r = 0`; `r = x_i - x_j`, `j` is the original
    /// index.
    ///
    /// Order is deterministic: rows of cells bottom to top, in each row the
    /// cells left to right (on a periodic axis that wraps, the cells near
    /// `max` before those near `min`), inside a cell ascending `j`.
    ///
    /// `positions` must be the slice given to the last rebuild: only
    /// `positions[i]` is read, neighbour positions come from the grid's own
    /// sorted copy. `radius` may exceed `cell_size` (more cells are scanned);
    /// a radius that is not `> 0` (zero, negative, NaN) reports nothing.
    ///
    /// # Panics
    /// If `i >= positions.len()`; in debug builds also if
    /// `positions.len() != self.len()`.
    #[inline]
    pub fn for_each_neighbor<F: FnMut(usize, Vec2, f32)>(
        &self,
        positions: &[Vec2],
        i: usize,
        radius: f32,
        f: F,
    ) {
        debug_assert_eq!(
            positions.len(),
            self.n,
            "positions must be the slice given to the last rebuild"
        );
        self.for_each_neighbor_of_point(positions, positions[i], radius, f);
    }

    /// Calls `f(j, r, |r|)` for every particle `j` within `radius` of `point`
    /// (strictly closer), with `r = point - x_j` (minimum image on periodic
    /// axes), in the order of [`Grid::for_each_neighbor`].
    ///
    /// `point` may lie anywhere, also outside the bounds; a non-finite point
    /// reports nothing. `positions` is not read (the grid uses its own copy)
    /// and is taken for symmetry with [`Grid::for_each_neighbor`].
    #[inline]
    pub fn for_each_neighbor_of_point<F: FnMut(usize, Vec2, f32)>(
        &self,
        _positions: &[Vec2],
        point: Vec2,
        radius: f32,
        mut f: F,
    ) {
        if self.n == 0 || radius.is_nan() || radius <= 0.0 || !point.is_finite() {
            return;
        }
        let g = &self.geom;
        match (g.ax.periodic, g.ay.periodic) {
            (false, false) => self.query::<F, false, false>(point, radius, &mut f),
            (true, false) => self.query::<F, true, false>(point, radius, &mut f),
            (false, true) => self.query::<F, false, true>(point, radius, &mut f),
            (true, true) => self.query::<F, true, true>(point, radius, &mut f),
        }
    }

    /// The query proper, monomorphised on the periodic axes so the common
    /// non-periodic sweep has no wrap code in its inner loop.
    ///
    /// About a third of the candidates of a 3 x 3 scan are hits, in no
    /// predictable pattern, so `if d2 < r2 { f(..) }` per candidate would
    /// mispredict constantly. Instead four candidates at a time are tested
    /// with SIMD, the hit slots are appended to a small buffer without a
    /// branch (every lane's slot is written, the count advanced by its mask
    /// bit), and the buffer is replayed to `f` at the end. The replay
    /// recomputes `r` with the same operations, so the reported values are
    /// bit-identical to the filter's.
    #[inline]
    fn query<F: FnMut(usize, Vec2, f32), const PX: bool, const PY: bool>(
        &self,
        point: Vec2,
        radius: f32,
        f: &mut F,
    ) {
        let g = &self.geom;
        let x = g.wrap(point);
        let r2 = radius * radius;
        let sx = g.ax.segments(x.x, radius);
        let sy = g.ay.segments(x.y, radius);
        let (qx, qy, r2v) = (Vec4::splat(x.x), Vec4::splat(x.y), Vec4::splat(r2));
        let mut hits = [0u32; HITS];
        let mut k = 0usize;
        for ys in sy.as_slice() {
            for cy in ys.a..=ys.b {
                for xs in sx.as_slice() {
                    let (s, e) = self.row_range(cy, xs.a, xs.b);
                    let mut g0 = s;
                    while g0 < e {
                        if k > HITS - LANES {
                            self.replay::<F, PX, PY>(x, &hits[..k], f);
                            k = 0;
                        }
                        let vx = Vec4::from_slice(&self.sorted_x[g0..g0 + LANES]);
                        let vy = Vec4::from_slice(&self.sorted_y[g0..g0 + LANES]);
                        let mut dx = qx - vx;
                        let mut dy = qy - vy;
                        if PX {
                            dx = min_image4(dx, g.ax.half_extent, g.ax.extent);
                        }
                        if PY {
                            dy = min_image4(dy, g.ay.half_extent, g.ay.extent);
                        }
                        let d2 = dx * dx + dy * dy;
                        // Lanes past the span's end belong to other cells.
                        let valid = (1u32 << (e - g0).min(LANES)) - 1;
                        let m = d2.cmplt(r2v).bitmask() & valid;
                        // Table-driven compaction keeps the dependency
                        // chain on `k` to a single add per step.
                        let lanes = &COMPACT[m as usize];
                        let base = g0 as u32;
                        for t in 0..LANES {
                            hits[(k + t) & (HITS - 1)] = base + u32::from(lanes[t]);
                        }
                        k += usize::from(lanes[LANES]);
                        g0 += LANES;
                    }
                }
            }
        }
        self.replay::<F, PX, PY>(x, &hits[..k], f);
    }

    /// Reports the buffered hit slots to `f`.
    #[inline(always)]
    fn replay<F: FnMut(usize, Vec2, f32), const PX: bool, const PY: bool>(
        &self,
        x: Vec2,
        hits: &[u32],
        f: &mut F,
    ) {
        let g = &self.geom;
        for &slot in hits {
            let slot = slot as usize;
            let mut d = x - Vec2::new(self.sorted_x[slot], self.sorted_y[slot]);
            if PX {
                d.x = g.ax.min_image(d.x);
            }
            if PY {
                d.y = g.ay.min_image(d.y);
            }
            f(self.sorted_idx[slot] as usize, d, d.length_squared().sqrt());
        }
    }

    /// The reordering permutation: `order[k]` is the original index of the
    /// particle that should sit at slot `k` so that the particles of each cell
    /// are contiguous, cells in `order`, and ascending index inside a cell.
    /// Empty for an empty grid. Allocates the result.
    pub fn sorting_permutation(&self, order: CellOrder) -> Vec<u32> {
        let mut out = Vec::new();
        self.sorting_permutation_into(order, &mut out);
        out
    }

    /// Like [`Grid::sorting_permutation`], writing into `out` (cleared
    /// first). Allocates nothing once `out` has the capacity, for either
    /// order.
    pub fn sorting_permutation_into(&self, order: CellOrder, out: &mut Vec<u32>) {
        out.clear();
        match order {
            CellOrder::RowMajor => out.extend_from_slice(&self.sorted_idx[..self.n]),
            CellOrder::ZOrder => {
                if self.n == 0 {
                    return;
                }
                out.reserve(self.n);
                if let Some(sparse) = &self.sparse {
                    // Only the occupied cells, by their Morton codes.
                    let nx = u64::from(self.geom.ax.n);
                    let mut cells: Vec<(u64, usize)> = sparse
                        .keys
                        .iter()
                        .enumerate()
                        .map(|(m, &k)| (morton((k % nx) as u32, (k / nx) as u32), m))
                        .collect();
                    cells.sort_unstable();
                    for (_, m) in cells {
                        let (s, e) = (sparse.start[m] as usize, sparse.start[m + 1] as usize);
                        out.extend_from_slice(&self.sorted_idx[s..e]);
                    }
                    return;
                }
                let (nx, ny) = self.cell_dims();
                let size = nx.max(ny).next_power_of_two();
                self.z_visit(0, 0, size, out);
            }
        }
    }

    /// Appends the particles of the cells in the `size`-wide square at
    /// `(x0, y0)` in Morton order: a quadtree walk that skips quadrants
    /// outside the grid, so no list of cells has to be built and sorted.
    fn z_visit(&self, x0: u32, y0: u32, size: u32, out: &mut Vec<u32>) {
        let (nx, ny) = self.cell_dims();
        if x0 >= nx || y0 >= ny {
            return;
        }
        if size == 1 {
            let c = (y0 * nx + x0) as usize;
            let (s, e) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            out.extend_from_slice(&self.sorted_idx[s..e]);
            return;
        }
        let h = size / 2;
        // x is the lower bit of each Morton bit pair: (0,0) (1,0) (0,1) (1,1).
        self.z_visit(x0, y0, h, out);
        self.z_visit(x0 + h, y0, h, out);
        self.z_visit(x0, y0 + h, h, out);
        self.z_visit(x0 + h, y0 + h, h, out);
    }

    /// The cell `(cx, cy)` that [`Grid::rebuild`] assigns to position `p`
    /// (wrapped on periodic axes, clamped into the grid on the others), or
    /// `None` if `p` is not finite. Unlike `rebuild` this ignores
    /// [`OutOfBounds::Reject`] and reports the nearest border cell.
    pub fn cell_of(&self, p: Vec2) -> Option<(u32, u32)> {
        if !p.is_finite() {
            return None;
        }
        let g = &self.geom;
        let q = g.wrap(p);
        Some((g.ax.cell(q.x), g.ay.cell(q.y)))
    }
}

/// A contiguous run of slots `start .. end` whose positions are to be read
/// shifted by `shift` (a multiple of the period on periodic axes, else zero).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlotSpan {
    /// First slot.
    pub start: u32,
    /// One past the last slot.
    pub end: u32,
    /// Added to each position of the span (periodic image), so the
    /// separation from a point `x` is `x - (x_j + shift)`.
    pub shift: Vec2,
}

/// The slot spans covering the 3 x 3 cells around one cell: at most three
/// rows, each split in two where a periodic x axis wraps.
#[derive(Debug, Clone, Copy, Default)]
pub struct CellSpans {
    spans: [SlotSpan; 6],
    len: usize,
}

impl CellSpans {
    /// The spans, rows bottom to top, each row left to right.
    #[inline]
    pub fn as_slice(&self) -> &[SlotSpan] {
        &self.spans[..self.len]
    }
}

impl Grid {
    /// The sorted x coordinates by slot (wrapped on periodic axes), followed
    /// by [`SLOT_PADDING`] finite padding entries.
    pub fn slot_x(&self) -> &[f32] {
        &self.sorted_x[..self.n + SLOT_PADDING]
    }

    /// The sorted y coordinates by slot, padded like [`Grid::slot_x`].
    pub fn slot_y(&self) -> &[f32] {
        &self.sorted_y[..self.n + SLOT_PADDING]
    }

    /// The original index of the particle in each slot (the last rebuild's
    /// stable counting-sort order: row-major cells, ascending index inside a
    /// cell).
    pub fn slot_indices(&self) -> &[u32] {
        &self.sorted_idx[..self.n]
    }

    /// `true` if every particle already sits at its own slot (the positions
    /// given to the last rebuild were in slot order).
    pub fn is_in_slot_order(&self) -> bool {
        self.sorted_idx[..self.n]
            .iter()
            .enumerate()
            .all(|(s, &i)| s == i as usize)
    }

    /// Declares that the caller has permuted its particle arrays into slot
    /// order (`new[s] = old[slot_indices()[s]]`): from now on every query
    /// reports slot numbers as indices. Cells and positions are unchanged.
    pub fn renumber_to_slots(&mut self) {
        for (s, i) in self.sorted_idx[..self.n].iter_mut().enumerate() {
            *i = s as u32;
        }
    }

    /// Whether [`Grid::cell_spans`] covers every neighbour within
    /// `cell_size`: periodic axes need at least 3 cells (with 2, the cells
    /// either side of a cell are the same cell and a span list would visit
    /// it twice).
    pub fn supports_cell_spans(&self) -> bool {
        let g = &self.geom;
        (!g.ax.periodic || g.ax.n >= 3) && (!g.ay.periodic || g.ay.n >= 3)
    }

    /// The slot spans of the 3 x 3 cells around the cell of slot `slot`
    /// (clamped at the borders of non-periodic axes; wrapped, with the period
    /// as `shift`, on periodic ones). Every particle within `cell_size` of
    /// the slot's particle lies in one of them (up to rounding at exactly the
    /// cell size), each particle at most once when
    /// [`Grid::supports_cell_spans`] holds.
    ///
    /// # Panics
    /// If `slot >= self.len()`.
    #[inline]
    pub fn cell_spans(&self, slot: usize) -> CellSpans {
        let g = &self.geom;
        let (cx, cy) = (
            g.ax.cell(self.sorted_x[slot]),
            g.ay.cell(self.sorted_y[slot]),
        );
        self.spans_of_cell(cx, cy)
    }

    /// The cell `(cx, cy)` of slot `slot` (as the last rebuild sorted it).
    ///
    /// # Panics
    /// If `slot >= self.len()`.
    #[inline]
    pub fn slot_cell(&self, slot: usize) -> (u32, u32) {
        let g = &self.geom;
        (
            g.ax.cell(self.sorted_x[slot]),
            g.ay.cell(self.sorted_y[slot]),
        )
    }

    /// `true` if any of the 3 x 3 cells around `(cx, cy)` (clamped, or
    /// wrapped on periodic axes) holds a particle. Reads cell counts only.
    #[inline]
    pub fn block_occupied(&self, cx: u32, cy: u32) -> bool {
        self.spans_of_cell(cx, cy).len > 0
    }

    /// [`Grid::cell_spans`] for a cell given by its coordinates.
    #[inline]
    pub fn spans_of_cell(&self, cx: u32, cy: u32) -> CellSpans {
        let g = &self.geom;
        let (nx, ny) = (g.ax.n as i64, g.ay.n as i64);
        // Column runs of the row: (first cell, last cell, x shift).
        let mut cols = [(0i64, 0i64, 0.0f32); 2];
        let mut ncols = 1;
        let (cx, cy) = (i64::from(cx), i64::from(cy));
        if g.ax.periodic {
            if cx == 0 {
                cols[0] = (nx - 1, nx - 1, -g.ax.extent);
                cols[1] = (0, 1, 0.0);
                ncols = 2;
            } else if cx == nx - 1 {
                cols[0] = (cx - 1, nx - 1, 0.0);
                cols[1] = (0, 0, g.ax.extent);
                ncols = 2;
            } else {
                cols[0] = (cx - 1, cx + 1, 0.0);
            }
        } else {
            cols[0] = ((cx - 1).max(0), (cx + 1).min(nx - 1), 0.0);
        }
        let mut out = CellSpans::default();
        for dy in -1..=1 {
            let (row, sy) = if g.ay.periodic {
                let r = cy + dy;
                if r < 0 {
                    (ny - 1, -g.ay.extent)
                } else if r >= ny {
                    (0, g.ay.extent)
                } else {
                    (r, 0.0)
                }
            } else {
                let r = cy + dy;
                if r < 0 || r >= ny {
                    continue;
                }
                (r, 0.0)
            };
            for &(a, b, sx) in &cols[..ncols] {
                let (start, end) = self.row_range(row as u32, a as u32, b as u32);
                let (start, end) = (start as u32, end as u32);
                if start < end {
                    out.spans[out.len] = SlotSpan {
                        start,
                        end,
                        shift: Vec2::new(sx, sy),
                    };
                    out.len += 1;
                }
            }
        }
        out
    }
}

/// The Morton code of cell `(cx, cy)`: the bits of `cx` and `cy`
/// interleaved, x in the lower bit of each pair (the order of
/// [`Grid::z_visit`]).
fn morton(cx: u32, cy: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut x = u64::from(v);
        x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
        x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
        x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
        x = (x | (x << 2)) & 0x3333_3333_3333_3333;
        x = (x | (x << 1)) & 0x5555_5555_5555_5555;
        x
    }
    spread(cx) | (spread(cy) << 1)
}

/// For each 4-bit hit mask: the set lanes in ascending order (unused
/// entries repeat lane 0, they are overwritten or ignored), then their count.
const COMPACT: [[u8; LANES + 1]; 16] = {
    let mut t = [[0u8; LANES + 1]; 16];
    let mut m = 0;
    while m < 16 {
        let mut k = 0;
        let mut lane = 0;
        while lane < LANES {
            if m & (1 << lane) != 0 {
                t[m][k] = lane as u8;
                k += 1;
            }
            lane += 1;
        }
        t[m][LANES] = k as u8;
        m += 1;
    }
    t
};

/// Four-lane [`Axis::min_image`], with the same operations per lane.
#[inline(always)]
fn min_image4(d: Vec4, half: f32, extent: f32) -> Vec4 {
    let (h, l) = (Vec4::splat(half), Vec4::splat(extent));
    Vec4::select(d.cmpgt(h), d - l, Vec4::select(d.cmplt(-h), d + l, d))
}

/// Writes the cell key of each position; returns the offset of the first
/// invalid one, if any.
fn fill_keys(geom: &Geom, keys: &mut [u64], positions: &[Vec2]) -> Option<usize> {
    for (o, (k, &p)) in keys.iter_mut().zip(positions).enumerate() {
        match geom.key(p) {
            Some(key) => *k = key,
            None => return Some(o),
        }
    }
    None
}

/// Shared inputs of the parallel scatter's recursive split.
struct ScatterJob<'a> {
    geom: &'a Geom,
    keys: &'a [u64],
    positions: &'a [Vec2],
    /// First output slot of each part.
    bases: &'a [u32],
    /// Cells per part.
    chunk: usize,
}

impl ScatterJob<'_> {
    /// Scatters parts `p0 .. p1`, whose cell offsets are `cs` (holding local
    /// inclusive prefix sums) and whose output slots are `idx` / `pos`.
    /// Splits by halves with `rayon::join` so that the disjoint output slices
    /// need no allocated list.
    fn run(
        &self,
        p0: usize,
        p1: usize,
        cs: &mut [u32],
        idx: &mut [u32],
        xs: &mut [f32],
        ys: &mut [f32],
    ) {
        if p1 - p0 > 1 {
            let mid = (p0 + p1) / 2;
            let (cs_a, cs_b) = cs.split_at_mut((mid - p0) * self.chunk);
            let out_split = (self.bases[mid] - self.bases[p0]) as usize;
            let (idx_a, idx_b) = idx.split_at_mut(out_split);
            let (xs_a, xs_b) = xs.split_at_mut(out_split);
            let (ys_a, ys_b) = ys.split_at_mut(out_split);
            rayon::join(
                || self.run(p0, mid, cs_a, idx_a, xs_a, ys_a),
                || self.run(mid, p1, cs_b, idx_b, xs_b, ys_b),
            );
            return;
        }
        let c0 = p0 * self.chunk;
        let len = cs.len();
        for (i, (&k, &p)) in self.keys.iter().zip(self.positions).enumerate().rev() {
            let o = (k as usize).wrapping_sub(c0);
            if o < len {
                let c = &mut cs[o];
                *c -= 1;
                let d = *c as usize;
                let q = self.geom.wrap(p);
                idx[d] = i as u32;
                xs[d] = q.x;
                ys[d] = q.y;
            }
        }
        let base = self.bases[p0];
        for c in cs.iter_mut() {
            *c += base;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Periodic;

    fn cfg(min: f32, max: f32, h: f32) -> GridConfig {
        GridConfig::new(Vec2::splat(min), Vec2::splat(max), h)
    }

    /// A deterministic cloud without a dependency on an RNG crate.
    fn cloud(n: usize, lo: f32, hi: f32, seed: u64) -> Vec<Vec2> {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            lo + (hi - lo) * ((z >> 40) as f32 / (1u64 << 24) as f32)
        };
        (0..n).map(|_| Vec2::new(next(), next())).collect()
    }

    /// The cell spans of every slot cover exactly its neighbours within the
    /// cell size, each once, with the periodic image as the span's shift;
    /// `block_occupied` agrees with the spans.
    #[test]
    fn cell_spans_cover_every_neighbour_once() {
        for (px, py) in [(false, false), (true, false), (false, true), (true, true)] {
            let h = 0.1;
            let mut config = cfg(0.0, 1.0, h);
            config.periodic = Periodic { x: px, y: py };
            config.out_of_bounds = OutOfBounds::Clamp;
            let mut grid = Grid::new(config).unwrap();
            assert!(grid.supports_cell_spans());
            let points = cloud(600, 0.0, 0.999, 7);
            grid.rebuild(&points).unwrap();
            let order: Vec<u32> = grid.slot_indices().to_vec();
            let sorted: Vec<Vec2> = order.iter().map(|&k| points[k as usize]).collect();
            grid.renumber_to_slots();
            assert!(grid.is_in_slot_order());
            for i in 0..sorted.len() {
                let mut seen = vec![0u32; sorted.len()];
                for span in grid.cell_spans(i).as_slice() {
                    for j in span.start as usize..span.end as usize {
                        let r = sorted[i] - (sorted[j] + span.shift);
                        if r.length_squared() < h * h * 0.999 {
                            seen[j] += 1;
                        }
                    }
                }
                for j in 0..sorted.len() {
                    let near =
                        grid.displacement(sorted[i], sorted[j]).length_squared() < h * h * 0.999;
                    assert_eq!(
                        seen[j],
                        u32::from(near),
                        "periodic {px}/{py}: pair {i}, {j}"
                    );
                }
                let (cx, cy) = grid.slot_cell(i);
                assert!(grid.block_occupied(cx, cy));
            }
        }
        // An empty grid has no spans and no neighbours anywhere.
        let mut grid = Grid::new(cfg(0.0, 1.0, 0.1)).unwrap();
        grid.rebuild(&[]).unwrap();
        assert!(!grid.block_occupied(3, 3));
    }

    /// The sparse cell store gives the dense store's slots, spans,
    /// neighbours and orders, on every combination of periodic axes.
    #[test]
    fn sparse_cells_give_the_dense_layout() {
        for (px, py) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut config = cfg(0.0, 1.0, 0.05);
            config.periodic = Periodic { x: px, y: py };
            config.out_of_bounds = OutOfBounds::Clamp;
            let points = cloud(3000, -0.02, 1.02, 11);
            let mut dense = Grid::new(config).unwrap();
            let mut sparse = Grid::new(config).unwrap();
            sparse.force_sparse = true;
            for parallel in [false, true] {
                if parallel {
                    dense.rebuild(&points).unwrap();
                    sparse.rebuild(&points).unwrap();
                } else {
                    dense.rebuild_serial(&points).unwrap();
                    sparse.rebuild_serial(&points).unwrap();
                }
                assert!(!dense.is_sparse() && sparse.is_sparse());
                assert_eq!(dense.slot_indices(), sparse.slot_indices());
                assert_eq!(dense.slot_x(), sparse.slot_x());
                assert_eq!(dense.slot_y(), sparse.slot_y());
                let (nx, ny) = dense.cell_dims();
                for cy in 0..ny {
                    for cx in 0..nx {
                        assert_eq!(
                            dense.spans_of_cell(cx, cy).as_slice(),
                            sparse.spans_of_cell(cx, cy).as_slice(),
                            "periodic {px}/{py}, cell {cx}, {cy}"
                        );
                    }
                }
                for i in (0..points.len()).step_by(37) {
                    let (mut a, mut b) = (Vec::new(), Vec::new());
                    dense.for_each_neighbor(&points, i, 0.08, |j, r, d| a.push((j, r, d)));
                    sparse.for_each_neighbor(&points, i, 0.08, |j, r, d| b.push((j, r, d)));
                    assert_eq!(a, b);
                }
                for order in [CellOrder::RowMajor, CellOrder::ZOrder] {
                    assert_eq!(
                        dense.sorting_permutation(order),
                        sparse.sorting_permutation(order)
                    );
                }
            }
        }
    }

    /// A domain of 10¹⁶ cells with a few thousand particles builds in
    /// memory proportional to the particles, and finds the same neighbours
    /// as a brute-force search.
    #[test]
    fn a_huge_domain_costs_memory_per_particle_only() {
        let mut grid = Grid::new(cfg(0.0, 1.0e6, 0.01)).unwrap();
        let mut points = cloud(2000, 500.0, 500.5, 5);
        points.extend(cloud(500, 9.0e5, 9.0e5 + 0.2, 6));
        grid.rebuild(&points).unwrap();
        assert!(grid.is_sparse());
        assert!(grid.cell_start.capacity() == 0);
        for i in (0..points.len()).step_by(13) {
            let mut found = Vec::new();
            grid.for_each_neighbor(&points, i, 0.01, |j, _, _| found.push(j));
            found.sort_unstable();
            let expected: Vec<usize> = (0..points.len())
                .filter(|&j| (points[i] - points[j]).length_squared() < 0.01 * 0.01)
                .collect();
            assert_eq!(found, expected, "particle {i}");
        }
        assert_eq!(
            grid.sorting_permutation(CellOrder::ZOrder).len(),
            points.len()
        );
    }

    #[test]
    fn check_count_limit() {
        assert!(check_count(0).is_ok());
        assert!(check_count(MAX_PARTICLES).is_ok());
        let e = check_count(MAX_PARTICLES + 1).unwrap_err();
        assert_eq!(
            e,
            SpatialError::TooManyParticles {
                count: MAX_PARTICLES + 1,
                max: MAX_PARTICLES
            }
        );
        assert!(e.to_string().contains("4294967296"));
        assert!(e.to_string().contains("4294967295"));
    }

    #[test]
    fn floor_matches_std() {
        for v in [
            -2.5f32, -2.0, -1.0, -0.5, -0.0, 0.0, 0.5, 1.0, 1.5, 3.999, 1e10, -1e10,
        ] {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
        assert_eq!(floor_i64(f32::NAN), 0);
        assert_eq!(floor_i64(f32::INFINITY), i64::MAX);
        assert_eq!(floor_i64(f32::NEG_INFINITY), i64::MIN);
    }

    /// Spreads the 32 bits of `v` into the even bits of a `u64`.
    fn spread(v: u32) -> u64 {
        let mut x = u64::from(v);
        x = (x | (x << 16)) & 0x0000_FFFF_0000_FFFF;
        x = (x | (x << 8)) & 0x00FF_00FF_00FF_00FF;
        x = (x | (x << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
        x = (x | (x << 2)) & 0x3333_3333_3333_3333;
        x = (x | (x << 1)) & 0x5555_5555_5555_5555;
        x
    }

    /// Morton code with `cx` in the even and `cy` in the odd bits.
    fn morton(cx: u32, cy: u32) -> u64 {
        spread(cx) | (spread(cy) << 1)
    }

    #[test]
    fn z_order_matches_sorted_morton_codes() {
        for (nx_max, ny_max) in [(7.0f32, 3.0f32), (1.0, 9.0), (16.0, 16.0), (5.0, 0.5)] {
            let g_cfg = GridConfig::new(Vec2::ZERO, Vec2::new(nx_max, ny_max), 1.0);
            let mut g = Grid::new(g_cfg).unwrap();
            let pos = cloud(2000, 0.0, 1.0, 11)
                .into_iter()
                .map(|p| p * Vec2::new(nx_max, ny_max))
                .collect::<Vec<_>>();
            g.rebuild(&pos).unwrap();
            let z = g.sorting_permutation(CellOrder::ZOrder);
            let mut expect: Vec<u32> = (0..pos.len() as u32).collect();
            expect.sort_by_key(|&i| {
                let (cx, cy) = g.cell_of(pos[i as usize]).unwrap();
                (morton(cx, cy), i)
            });
            assert_eq!(z, expect);
        }
    }

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(0, 0), 0);
        assert_eq!(morton(1, 0), 1);
        assert_eq!(morton(0, 1), 2);
        assert_eq!(morton(3, 3), 15);
        assert_eq!(morton(u32::MAX, 0), 0x5555_5555_5555_5555);
    }

    #[test]
    fn parallel_scatter_equals_serial() {
        for &(n, h) in &[(50_000usize, 0.01f32), (20_000, 0.3), (30_000, 0.002)] {
            let pos = cloud(n, 0.0, 1.0, n as u64);
            let mut a = Grid::new(cfg(0.0, 1.0, h)).unwrap();
            let mut b = a.clone();
            a.rebuild_serial(&pos).unwrap();
            for threads in [2, 3, 7] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| b.rebuild(&pos)).unwrap();
                assert_eq!(a.cell_start, b.cell_start);
                assert_eq!(a.sorted_idx, b.sorted_idx);
                assert_eq!(a.sorted_x, b.sorted_x);
                assert_eq!(a.sorted_y, b.sorted_y);
                assert_eq!(a.keys, b.keys);
            }
        }
    }

    #[test]
    fn sorted_layout_is_consistent() {
        let pos = cloud(5000, -1.0, 3.0, 7);
        let mut g = Grid::new(cfg(-1.0, 3.0, 0.25)).unwrap();
        g.rebuild(&pos).unwrap();
        assert_eq!(*g.cell_start.last().unwrap() as usize, pos.len());
        for c in 0..g.cell_start.len() - 1 {
            let (s, e) = (g.cell_start[c] as usize, g.cell_start[c + 1] as usize);
            assert!(s <= e);
            for slot in s..e {
                let i = g.sorted_idx[slot] as usize;
                assert_eq!(g.keys[i] as usize, c);
                assert_eq!(Vec2::new(g.sorted_x[slot], g.sorted_y[slot]), pos[i]);
                if slot > s {
                    assert!(g.sorted_idx[slot - 1] < g.sorted_idx[slot]);
                }
            }
        }
    }

    #[test]
    fn warm_rebuild_keeps_buffers() {
        let pos = cloud(40_000, 0.0, 1.0, 3);
        let mut g = Grid::new(cfg(0.0, 1.0, 0.01)).unwrap();
        g.rebuild(&pos).unwrap();
        let ptrs = |g: &Grid| {
            (
                g.keys.as_ptr() as usize,
                g.sorted_idx.as_ptr() as usize,
                g.sorted_x.as_ptr() as usize,
                g.sorted_y.as_ptr() as usize,
                g.cell_start.as_ptr() as usize,
                g.keys.capacity(),
                g.sorted_idx.capacity(),
                g.sorted_x.capacity(),
            )
        };
        let before = ptrs(&g);
        g.rebuild(&pos).unwrap();
        assert_eq!(ptrs(&g), before);
        g.rebuild_serial(&pos[..1000]).unwrap();
        assert_eq!(ptrs(&g), before);
        g.rebuild(&pos).unwrap();
        assert_eq!(ptrs(&g), before);
    }

    #[test]
    fn periodic_cells_tile_the_period() {
        let mut c = cfg(0.0, 1.0, 0.3);
        c.periodic = Periodic { x: true, y: false };
        let g = Grid::new(c).unwrap();
        assert_eq!(g.cell_dims(), (3, 4));
        assert!((g.cell_width().x - 1.0 / 3.0).abs() < 1e-6);
        assert_eq!(g.cell_width().y, 0.3);
    }

    #[test]
    fn wrap_and_min_image() {
        let mut c = cfg(0.0, 2.0, 0.5);
        c.periodic = Periodic { x: true, y: true };
        let g = Grid::new(c).unwrap();
        assert_eq!(g.wrap(Vec2::new(0.5, 1.5)), Vec2::new(0.5, 1.5));
        assert_eq!(g.wrap(Vec2::new(2.5, -0.5)), Vec2::new(0.5, 1.5));
        assert_eq!(g.wrap(Vec2::new(2.0, -4.0)), Vec2::new(0.0, 0.0));
        let w = g.wrap(Vec2::new(-1e-9, 7.25));
        assert!((0.0..=2.0).contains(&w.x) && w.y == 1.25, "{w}");
        let d = g.displacement(Vec2::new(0.1, 1.9), Vec2::new(1.9, 0.1));
        assert!((d - Vec2::new(0.2, -0.2)).abs().max_element() < 1e-6, "{d}");
        // Half the period keeps its sign.
        assert_eq!(
            g.displacement(Vec2::new(1.5, 0.0), Vec2::new(0.5, 0.0)),
            Vec2::new(1.0, 0.0)
        );
    }
}
