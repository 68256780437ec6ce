//! A tour of `sph-spatial`: build a grid over a jittered lattice, count
//! neighbours, query a point, use a periodic axis, reorder arrays by cell and
//! precompute neighbour lists.
//!
//! Run: `cargo run --release -p sph-spatial --example neighbors [side]`

use sph_spatial::{
    CellOrder, Grid, GridConfig, NeighborLists, Periodic, SpatialError, Vec2, permute,
};
use std::time::Instant;

fn main() -> Result<(), SpatialError> {
    let side: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let dx = 0.01f32;
    let radius = 2.0 * dx;

    // A side x side lattice with a deterministic +-0.1 dx jitter.
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut jitter = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.2 * dx
    };
    let positions: Vec<Vec2> = (0..side * side)
        .map(|k| {
            Vec2::new(
                (k % side) as f32 * dx + jitter(),
                (k / side) as f32 * dx + jitter(),
            )
        })
        .collect();
    let extent = side as f32 * dx;

    // Periodic in x, walls in y (out-of-bounds positions are rejected).
    let config = GridConfig {
        periodic: Periodic { x: true, y: false },
        ..GridConfig::new(
            Vec2::new(-0.5 * dx, -dx),
            Vec2::new(extent - 0.5 * dx, extent),
            radius,
        )
    };
    let mut grid = Grid::new(config)?;
    let t = Instant::now();
    grid.rebuild(&positions)?;
    let (nx, ny) = grid.cell_dims();
    println!(
        "{} particles in {nx} x {ny} cells (width {}), built in {:?}",
        grid.len(),
        grid.cell_width(),
        t.elapsed()
    );

    // Neighbour counts (self included) over all particles.
    let t = Instant::now();
    let (mut min, mut max, mut total) = (usize::MAX, 0, 0);
    for i in 0..positions.len() {
        let mut count = 0;
        grid.for_each_neighbor(&positions, i, radius, |_, _, _| count += 1);
        min = min.min(count);
        max = max.max(count);
        total += count;
    }
    println!(
        "neighbours per particle: min {min}, mean {:.2}, max {max} (serial sweep {:?})",
        total as f64 / positions.len() as f64,
        t.elapsed()
    );

    // A query at an arbitrary point, here on the periodic seam.
    let point = Vec2::new(-0.5 * dx, 0.5 * extent);
    let mut nearest = (usize::MAX, f32::INFINITY);
    grid.for_each_neighbor_of_point(&positions, point, radius, |j, _, d| {
        if d < nearest.1 {
            nearest = (j, d);
        }
    });
    println!(
        "nearest particle to {point}: #{} at distance {:.5} (r = {})",
        nearest.0,
        nearest.1,
        grid.displacement(point, positions[nearest.0])
    );

    // Reorder the particle arrays by cell (Z-order) for memory coherence.
    let order = grid.sorting_permutation(CellOrder::ZOrder);
    let mut sorted = Vec::new();
    permute(&positions, &order, &mut sorted);
    grid.rebuild(&sorted)?;
    println!("reordered; first five original indices: {:?}", &order[..5]);

    // Precomputed CSR lists, same neighbours in the same order.
    let t = Instant::now();
    let mut lists = NeighborLists::new();
    lists.build(&grid, &sorted, radius);
    println!(
        "neighbour lists: {} pairs, built in {:?}; particle 0 has {:?}",
        lists.total_pairs(),
        t.elapsed(),
        lists.neighbors(0)
    );
    Ok(())
}
