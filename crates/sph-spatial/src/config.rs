//! Grid configuration: bounds, cell size and the policies for positions
//! outside the bounds and for periodic axes.

use glam::Vec2;

/// Order of cells in the permutation returned by
/// [`Grid::sorting_permutation`](crate::Grid::sorting_permutation).
///
/// Either way the particles of one cell are contiguous and, inside a cell, in
/// ascending original index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum CellOrder {
    /// Cell `(cx, cy)` has rank `cy * nx + cx`: rows of cells bottom to top,
    /// each row left to right. This is the grid's internal storage order.
    #[default]
    RowMajor,
    /// Cells sorted by their Morton (Z-order) code, the bits of `cx` and `cy`
    /// interleaved (`cx` in the even bits). Keeps cells that are close in 2D
    /// closer in memory than row-major order does, for any `nx`, `ny`.
    ZOrder,
}

/// What [`Grid::rebuild`](crate::Grid::rebuild) does with a finite position
/// outside `[min, max]` on a non-periodic axis.
///
/// Periodic axes never use this policy: their positions are always wrapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum OutOfBounds {
    /// Assign the particle to the nearest border cell. Neighbour results stay
    /// exact for every finite position, because distances always use the true
    /// positions and clamping a cell coordinate never moves two particles'
    /// cells further apart. Only speed suffers when many particles pile up in
    /// the border cells.
    Clamp,
    /// Fail with [`SpatialError::OutOfBounds`](crate::SpatialError::OutOfBounds).
    /// The default: a particle leaving the domain is usually a bug upstream.
    #[default]
    Reject,
}

/// Which axes wrap around (periodic boundary conditions).
///
/// On a periodic axis positions are wrapped into `[min, max)` and every
/// displacement uses the minimum image. The default is no periodic axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Periodic {
    /// `true` if the x axis wraps from `max.x` back to `min.x`.
    pub x: bool,
    /// `true` if the y axis wraps from `max.y` back to `min.y`.
    pub y: bool,
}

/// Geometry and policies of a [`Grid`](crate::Grid).
///
/// All lengths are in the caller's length unit (the same unit as the
/// positions); the grid knows no physics.
///
/// Validated by [`Grid::new`](crate::Grid::new):
/// * `min` and `max` finite, `min < max` on both axes, `max - min` finite;
/// * `cell_size` finite and `> 0`;
/// * the cell count `nx * ny` at most `u32::MAX`, where a non-periodic axis
///   has `nx = ceil((max - min) / cell_size)` cells of width `cell_size`
///   (the last one may stick out beyond `max`);
/// * a periodic axis has `max - min >= 2 * cell_size`. It gets
///   `nx = floor((max - min) / cell_size)` cells, each slightly widened to
///   `(max - min) / nx >= cell_size` so that they tile the period exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridConfig {
    /// Lower corner of the domain.
    pub min: Vec2,
    /// Upper corner of the domain. A position exactly at `max` is inside and
    /// goes to the last cell of a non-periodic axis.
    pub max: Vec2,
    /// Requested cell width, normally the largest query radius (typically the
    /// kernel support). Queries with `radius <= cell_size` scan 3 x 3 cells
    /// (rarely 4 along an axis, when the query lies within a few ulps of a
    /// cell border: the scan range is padded against rounding).
    pub cell_size: f32,
    /// Policy for finite positions outside the bounds on non-periodic axes.
    pub out_of_bounds: OutOfBounds,
    /// Periodic axes.
    pub periodic: Periodic,
}

impl GridConfig {
    /// A configuration with [`OutOfBounds::Reject`] and no periodic axis.
    /// Nothing is validated until [`Grid::new`](crate::Grid::new).
    pub const fn new(min: Vec2, max: Vec2, cell_size: f32) -> Self {
        Self {
            min,
            max,
            cell_size,
            out_of_bounds: OutOfBounds::Reject,
            periodic: Periodic { x: false, y: false },
        }
    }
}
