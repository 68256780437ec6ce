//! Frame cost of both renderers at 1920×1080, readback to memory included:
//! `render/{gpu,cpu}/{points,surface}/{10k,100k,1m}` on a seeded lattice block.
//!
//! Run: `cargo bench -p sph-render` (the GPU half is skipped, loudly, without
//! an adapter). On lavapipe the GPU path is slow (seconds per frame at 1M), so
//! its groups use the fewest samples criterion allows.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec2;
use sph_render::samples::lattice_block;
use sph_render::{CpuRenderer, GpuContext, GpuRenderer, Rect, Scene, Style};

const WIDTH: u32 = 1920;
const HEIGHT: u32 = 1080;
const SIZES: [(usize, &str); 3] = [(10_000, "10k"), (100_000, "100k"), (1_000_000, "1m")];

struct Input {
    positions: Vec<Vec2>,
    scalars: Vec<f32>,
    spacing: f32,
}

fn input(count: usize) -> Input {
    let world = Rect::new(Vec2::ZERO, Vec2::new(16.0, 9.0));
    let (positions, spacing) = lattice_block(count, world);
    let scalars = positions.iter().map(|p| p.y).collect();
    Input {
        positions,
        scalars,
        spacing,
    }
}

fn styles(spacing: f32) -> [(&'static str, Style); 2] {
    [
        ("points", Style::points(0.5 * spacing)),
        ("surface", Style::surface(spacing)),
    ]
}

fn bench(c: &mut Criterion) {
    let world = Rect::new(Vec2::ZERO, Vec2::new(16.0, 9.0));
    let inputs: Vec<(Input, &str)> = SIZES.iter().map(|&(n, name)| (input(n), name)).collect();

    let mut group = c.benchmark_group("render");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    let cpu = CpuRenderer::new();
    for (input, size) in &inputs {
        let scene = Scene::new(world, &input.positions)
            .with_scalars(&input.scalars)
            .with_time(1.0);
        for (mode, style) in styles(input.spacing) {
            group.bench_function(format!("cpu/{mode}/{size}"), |b| {
                b.iter(|| {
                    black_box(
                        cpu.render(&scene, &style, WIDTH, HEIGHT)
                            .expect("valid input"),
                    )
                })
            });
        }
    }

    match GpuContext::new() {
        Ok(context) => {
            eprintln!("render/gpu adapter: {}", context.adapter_description());
            let mut gpu = GpuRenderer::new(&context);
            for (input, size) in &inputs {
                let scene = Scene::new(world, &input.positions)
                    .with_scalars(&input.scalars)
                    .with_time(1.0);
                for (mode, style) in styles(input.spacing) {
                    // Criterion's minimum: 10 samples; software GPUs take seconds per 1M frame.
                    group.bench_function(format!("gpu/{mode}/{size}"), |b| {
                        b.iter(|| {
                            black_box(gpu.render(&scene, &style, WIDTH, HEIGHT).expect("renders"))
                        })
                    });
                }
            }
        }
        Err(e) => eprintln!("\n=== SKIPPED render/gpu benchmarks: {e} ===\n"),
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
