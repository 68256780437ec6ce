//! The GPU step against the CPU step, on the dam break: `gpu/step/{100k,1m,4m}`
//! and the CPU reference `cpu/step/100k` in one run, so ratios come from one
//! machine state.
//!
//! Run: `cargo bench -p sph-gpu --bench gpu` (one `gpu/step/...` id:
//! `cargo bench -p sph-gpu --bench gpu -- gpu/step/1m`).
//!
//! A GPU sample runs its steps as batches of [`BATCH`] steps, one submission
//! and one readback each ([`GpuSolver::advance`]), and reports the time per
//! step. Without an adapter nothing is registered. On a software adapter
//! (lavapipe, llvmpipe) only 100k runs unless `SPH_GPU_BENCH_LARGE=1`; on a
//! real GPU every size runs. `cargo xtask gpu-bench` prints the per-pass
//! split and the bars.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{
    BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main,
};
use sph_gpu::{GpuContext, GpuSolver, MAX_BATCH};
use sph_solver::{Scene, Solver, scene::DamBreak};

/// Steps per submission in a sample (fewer where a sample has fewer).
const BATCH: u32 = 64;
/// Steps run before timing, so the particles are off their lattice.
const WARM_UP_STEPS: u32 = 5;

/// The default dam break (column 1 m × 2 m) with about `particles` fluid
/// particles: `n = 2/dx²`.
fn scene(particles: usize) -> Scene {
    DamBreak {
        particle_spacing: (2.0 / particles as f32).sqrt(),
        ..DamBreak::default()
    }
    .build()
}

fn dam_break(particles: usize) -> Solver {
    Solver::new(scene(particles)).expect("valid scene")
}

/// Runs `steps` steps in batches of at most [`BATCH`]; the host time of all.
fn batched(gpu: &mut GpuSolver, steps: u64) -> Duration {
    let start = Instant::now();
    let mut left = steps;
    while left > 0 {
        let k = left.min(u64::from(BATCH.min(MAX_BATCH))) as u32;
        black_box(gpu.advance(k).expect("GPU steps"));
        left -= u64::from(k);
    }
    start.elapsed()
}

fn bench(c: &mut Criterion) {
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            println!("gpu benches skipped: {e}");
            return;
        }
    };
    let software = ctx.is_software();
    let large = !software || std::env::var_os("SPH_GPU_BENCH_LARGE").is_some_and(|v| v == "1");
    println!(
        "adapter: {}{}",
        ctx.description(),
        if software {
            " — a software adapter, not a GPU"
        } else {
            ""
        }
    );
    if !large {
        println!(
            "gpu/step/1m and gpu/step/4m skipped on a software adapter (SPH_GPU_BENCH_LARGE=1 runs them)"
        );
    }

    let mut group = c.benchmark_group("gpu/step");
    // Each sample is many steps: flat sampling keeps the count per sample
    // the same, and 10 samples keep a software adapter's run short.
    group.sampling_mode(SamplingMode::Flat).sample_size(10);
    if software {
        group
            .warm_up_time(Duration::from_secs(2))
            .measurement_time(Duration::from_secs(15));
    } else {
        group
            .warm_up_time(Duration::from_secs(2))
            .measurement_time(Duration::from_secs(5));
    }
    let sizes: &[(&str, usize)] = if large {
        &[("100k", 100_000), ("1m", 1_000_000), ("4m", 4_000_000)]
    } else {
        &[("100k", 100_000)]
    };
    for &(label, n) in sizes {
        // Built on first use, so a filtered-out size costs nothing; dropped
        // after its benchmark, so the device holds one size at a time.
        let mut solver: Option<GpuSolver> = None;
        let particles = scene(n).positions.len();
        group.throughput(Throughput::Elements(particles as u64));
        group.bench_function(BenchmarkId::from_parameter(label), |b| {
            let gpu = solver.get_or_insert_with(|| {
                let mut gpu =
                    GpuSolver::from_solver(dam_break(n), ctx.clone()).expect("supported scene");
                gpu.advance(WARM_UP_STEPS).expect("warm-up steps");
                gpu
            });
            b.iter_custom(|steps| batched(gpu, steps));
        });
        drop(solver);
    }
    group.finish();

    let mut group = c.benchmark_group("cpu/step");
    group
        .sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    let mut solver: Option<Solver> = None;
    group.throughput(Throughput::Elements(scene(100_000).positions.len() as u64));
    group.bench_function(BenchmarkId::from_parameter("100k"), |b| {
        let cpu = solver.get_or_insert_with(|| {
            let mut cpu = dam_break(100_000);
            for _ in 0..WARM_UP_STEPS {
                cpu.step().expect("warm-up step");
            }
            cpu
        });
        b.iter(|| black_box(cpu.step().expect("step")));
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
