//! Solver step cost on the dam break at 10k, 100k and 1M fluid particles.
//!
//! Run: `cargo bench -p sph-solver --bench solver`
//! The per-phase split and peak memory come from
//! `cargo run --release -p sph-solver --example profile_step`.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use sph_solver::{Solver, scene::DamBreak};

/// Column 1 m × 2 m: `n = 2/dx²` particles.
fn dam_break(particles: usize) -> Solver {
    let dx = (2.0 / particles as f32).sqrt();
    Solver::new(
        DamBreak {
            particle_spacing: dx,
            ..DamBreak::default()
        }
        .build(),
    )
    .expect("valid scene")
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("solver/step");
    for (label, n) in [("10k", 10_000), ("100k", 100_000), ("1m", 1_000_000)] {
        let mut solver = dam_break(n);
        for _ in 0..5 {
            solver.step().expect("warm-up step");
        }
        group.throughput(Throughput::Elements(solver.particles().len() as u64));
        if n >= 1_000_000 {
            group.sample_size(10);
        }
        group.bench_function(BenchmarkId::from_parameter(label), |b| {
            b.iter(|| black_box(solver.step().expect("step")))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
