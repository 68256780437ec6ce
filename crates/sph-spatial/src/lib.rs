//! Fixed-radius neighbour search for 2D particle methods on a uniform cell
//! grid. It knows no physics: it sorts positions into cells and reports, for
//! a particle or a point, every particle closer than a radius.
//!
//! * [`Grid`]: a counting sort of the particles by cell (parallel with rayon,
//!   deterministic, stable, allocation-free once warm) with a cell-ordered
//!   copy of the positions, so a query scans contiguous memory. A query with
//!   `radius <= cell_size` visits 3 x 3 cells as three row spans, testing
//!   four candidates per SIMD step. The cells' slot ranges are a dense array
//!   over the whole domain while that is small against the particle count,
//!   and otherwise a sparse list of the occupied cells (same slots, same
//!   order), so memory grows with the particles, not with the domain
//!   ([`cell_store_bytes`]).
//! * [`NeighborLists`]: optional CSR neighbour lists built from a grid.
//! * [`Grid::sorting_permutation`] and [`permute`]: reorder a solver's arrays
//!   into cell order ([`CellOrder::RowMajor`] or [`CellOrder::ZOrder`]) for
//!   memory coherence.
//!
//! # Rules
//! * Particle `j` is a neighbour of `x` iff `|r|² < radius²` (strict) with
//!   `r = x - x_j`, computed by [`Grid::displacement`]. A particle is its own
//!   neighbour (`r = 0`); duplicate positions are reported with `r = 0`.
//! * The cell of a coordinate is `floor((p - min) / cell_width)`: a point on
//!   a cell border belongs to the higher cell, a point exactly at `max` to
//!   the last cell.
//! * Out-of-bounds finite positions follow [`OutOfBounds`] (`Reject` by
//!   default; `Clamp` stays exact). NaN or infinite positions are an error
//!   ([`SpatialError::NonFinite`]) naming the smallest offending index.
//! * [`Periodic`] axes wrap positions into `[min, max)` and use the minimum
//!   image; they need `max - min >= 2 * cell_size`, and a pair is reported
//!   once, through its nearest image.
//! * Callback order is fixed (rows of cells bottom to top, cells left to
//!   right, ascending index in a cell), and identical for
//!   [`Grid::rebuild`] and [`Grid::rebuild_serial`] at any thread count.
//!
//! # Example
//! ```
//! use sph_spatial::{Grid, GridConfig, NeighborLists, Vec2};
//!
//! let positions = vec![
//!     Vec2::new(1.0, 1.0),
//!     Vec2::new(1.5, 1.0),
//!     Vec2::new(1.0, 1.9),
//!     Vec2::new(5.0, 5.0),
//! ];
//! let mut grid = Grid::new(GridConfig::new(Vec2::ZERO, Vec2::splat(10.0), 1.0))?;
//! grid.rebuild(&positions)?;
//!
//! // Neighbours of particle 0 within radius 1: itself, 1 and 2.
//! let mut found = Vec::new();
//! grid.for_each_neighbor(&positions, 0, 1.0, |j, r, dist| found.push((j, r, dist)));
//! found.sort_by_key(|&(j, _, _)| j);
//! assert_eq!(found.len(), 3);
//! assert_eq!(found[0], (0, Vec2::ZERO, 0.0));
//! assert_eq!(found[1], (1, Vec2::new(-0.5, 0.0), 0.5));
//! assert_eq!(found[2].0, 2);
//!
//! // The same as precomputed lists.
//! let mut lists = NeighborLists::new();
//! lists.build(&grid, &positions, 1.0);
//! assert_eq!(lists.neighbors(3), &[3]);
//! # Ok::<(), sph_spatial::SpatialError>(())
//! ```

mod config;
mod error;
mod grid;
mod lists;
mod permute;

pub use config::{CellOrder, GridConfig, OutOfBounds, Periodic};
pub use error::SpatialError;
pub use glam::Vec2;
pub use grid::{
    CellSpans, Grid, GridLayout, MAX_PARTICLES, SLOT_PADDING, SlotSpan, cell_store_bytes,
};
pub use lists::NeighborLists;
pub use permute::permute;
