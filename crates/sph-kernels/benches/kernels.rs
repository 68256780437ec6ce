//! Kernel evaluations per second (f32, 2D), the cost a pair loop pays per neighbour.
//!
//! Run: `cargo bench -p sph-kernels --bench kernels`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sph_kernels::{CubicSpline, Kernel, Poly6, Spiky, Viscosity, WendlandC2};

const COUNT: usize = 100_000;

/// Seeded distances in [0, 1.2 h): a few fall outside the support, as in a real sweep.
fn distances(h: f32) -> Vec<f32> {
    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
    (0..COUNT)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32 * 1.2 * h
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let h = 0.02f32;
    let r = distances(h);
    let r2: Vec<f32> = r.iter().map(|r| r * r).collect();
    let mut group = c.benchmark_group("kernels");
    group.throughput(Throughput::Elements(COUNT as u64));

    let poly6 = Kernel::<Poly6, f32, 2>::new(h);
    group.bench_function("poly6/value_from_squared", |b| {
        b.iter(|| {
            black_box(&r2)
                .iter()
                .map(|&q| poly6.value_from_squared(q))
                .sum::<f32>()
        })
    });
    let spiky = Kernel::<Spiky, f32, 2>::new(h);
    group.bench_function("spiky/gradient_factor", |b| {
        b.iter(|| {
            black_box(&r)
                .iter()
                .map(|&q| spiky.gradient_factor(q))
                .sum::<f32>()
        })
    });
    let viscosity = Kernel::<Viscosity, f32, 2>::new(h);
    group.bench_function("viscosity/laplacian", |b| {
        b.iter(|| {
            black_box(&r)
                .iter()
                .map(|&q| viscosity.laplacian(q))
                .sum::<f32>()
        })
    });
    let cubic = Kernel::<CubicSpline, f32, 2>::new(h);
    group.bench_function("cubic_spline/value", |b| {
        b.iter(|| black_box(&r).iter().map(|&q| cubic.value(q)).sum::<f32>())
    });
    let wendland = Kernel::<WendlandC2, f32, 2>::new(h);
    group.bench_function("wendland_c2/value", |b| {
        b.iter(|| {
            black_box(&r)
                .iter()
                .map(|&q| wendland.value(q))
                .sum::<f32>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
