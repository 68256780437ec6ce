//! Criterion benchmarks of the grid: build, one full parallel neighbour
//! sweep, and both, on a jittered square lattice with ~12 neighbours each.
//!
//! Run: `cargo bench -p sph-spatial --bench spatial -- --warm-up-time 1 --measurement-time 5`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;
use sph_spatial::{Grid, GridConfig, Vec2};
use std::hint::black_box;

/// Lattice spacing; the radius is `2 * DX` and the cell size equals it.
const DX: f32 = 1.0;
const RADIUS: f32 = 2.0 * DX;

/// SplitMix64: a tiny seeded generator so inputs are reproducible without an
/// RNG dependency.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[-1, 1)`.
    fn signed_unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
}

/// `n` particles on a square lattice (row by row) with jitter of +-0.1 DX,
/// and a grid config covering them.
fn lattice(n: usize) -> (Vec<Vec2>, GridConfig) {
    let side = (n as f64).sqrt().ceil() as usize;
    let mut rng = SplitMix(0x5EED ^ n as u64);
    let pos = (0..n)
        .map(|k| {
            let base = Vec2::new((k % side) as f32, (k / side) as f32) * DX;
            base + Vec2::new(rng.signed_unit(), rng.signed_unit()) * 0.1 * DX
        })
        .collect();
    let extent = side as f32 * DX;
    let config = GridConfig::new(Vec2::splat(-DX), Vec2::splat(extent + DX), RADIUS);
    (pos, config)
}

/// One full sweep: every particle sums `1 / (1 + r)` over its neighbours.
fn sweep(grid: &Grid, pos: &[Vec2], out: &mut [f32]) {
    out.par_iter_mut().enumerate().for_each(|(i, s)| {
        let mut acc = 0.0f32;
        grid.for_each_neighbor(pos, i, RADIUS, |_, _, r| acc += 1.0 / (1.0 + r));
        *s = acc;
    });
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("spatial");
    for (label, n) in [("10k", 10_000usize), ("100k", 100_000), ("1m", 1_000_000)] {
        let (pos, config) = lattice(n);
        let mut grid = Grid::new(config).expect("valid config");
        grid.rebuild(&pos).expect("lattice inside bounds");
        let mut out = vec![0.0f32; n];
        group.throughput(Throughput::Elements(n as u64));

        group.bench_function(BenchmarkId::new("build", label), |b| {
            b.iter(|| grid.rebuild(black_box(&pos)).expect("rebuild"));
        });
        group.bench_function(BenchmarkId::new("build_serial", label), |b| {
            b.iter(|| grid.rebuild_serial(black_box(&pos)).expect("rebuild"));
        });
        group.bench_function(BenchmarkId::new("sweep", label), |b| {
            b.iter(|| {
                sweep(&grid, black_box(&pos), &mut out);
                black_box(&out);
            });
        });
        group.bench_function(BenchmarkId::new("build_sweep", label), |b| {
            b.iter(|| {
                grid.rebuild(black_box(&pos)).expect("rebuild");
                sweep(&grid, &pos, &mut out);
                black_box(&out);
            });
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
