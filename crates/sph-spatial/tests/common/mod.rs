//! Helpers shared by the integration tests: an O(N²) reference search and a
//! recorder for callback sequences.

#![allow(dead_code)] // each test binary uses a different subset

use sph_spatial::{Grid, Vec2};

/// One reported neighbour: index, displacement, distance.
pub(crate) type Hit = (usize, Vec2, f32);

/// Brute-force neighbours of `point`, by the documented rule: `j` is a
/// neighbour iff `|r|² < radius²` with `r = grid.displacement(point, x_j)`.
/// Sorted by index.
pub(crate) fn brute_force(grid: &Grid, positions: &[Vec2], point: Vec2, radius: f32) -> Vec<Hit> {
    let r2 = radius * radius;
    positions
        .iter()
        .enumerate()
        .filter_map(|(j, &p)| {
            let r = grid.displacement(point, p);
            (r.length_squared() < r2).then(|| (j, r, r.length()))
        })
        .collect()
}

/// What the grid reports for particle `i`, in callback order.
pub(crate) fn grid_hits(grid: &Grid, positions: &[Vec2], i: usize, radius: f32) -> Vec<Hit> {
    let mut v = Vec::new();
    grid.for_each_neighbor(positions, i, radius, |j, r, d| v.push((j, r, d)));
    v
}

/// What the grid reports for an arbitrary point, in callback order.
pub(crate) fn grid_point_hits(
    grid: &Grid,
    positions: &[Vec2],
    point: Vec2,
    radius: f32,
) -> Vec<Hit> {
    let mut v = Vec::new();
    grid.for_each_neighbor_of_point(positions, point, radius, |j, r, d| v.push((j, r, d)));
    v
}

/// Sorts hits by index (the brute force's order) and checks no index repeats.
pub(crate) fn sorted(mut v: Vec<Hit>) -> Vec<Hit> {
    v.sort_by_key(|h| h.0);
    assert!(
        v.windows(2).all(|w| w[0].0 < w[1].0),
        "a neighbour was reported twice"
    );
    v
}

/// Every callback of every particle, in order, as raw bits so that two runs
/// can be compared exactly (`-0.0` vs `0.0` included).
pub(crate) fn all_sequences(
    grid: &Grid,
    positions: &[Vec2],
    radius: f32,
) -> Vec<(usize, u32, u32, u32)> {
    let mut v = Vec::new();
    for i in 0..positions.len() {
        grid.for_each_neighbor(positions, i, radius, |j, r, d| {
            v.push((j, r.x.to_bits(), r.y.to_bits(), d.to_bits()));
        });
    }
    v
}

/// A deterministic pseudo-random cloud in `[lo, hi)²` (SplitMix64).
pub(crate) fn cloud(n: usize, lo: Vec2, hi: Vec2, seed: u64) -> Vec<Vec2> {
    let mut s = seed;
    let mut next = || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..n)
        .map(|_| {
            let t = Vec2::new(next(), next());
            lo + (hi - lo) * t
        })
        .collect()
}
