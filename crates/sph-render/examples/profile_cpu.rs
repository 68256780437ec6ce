//! Times the CPU renderer at 1920×1080 on a seeded lattice block, per mode and
//! size, to see where a frame goes without criterion's overhead.
//!
//! Run: `cargo run --release -p sph-render --example profile_cpu -- [particles]`

use std::time::Instant;

use glam::Vec2;
use sph_render::samples::lattice_block;
use sph_render::{CpuRenderer, Rect, Scene, Style};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let count: usize = std::env::args()
        .nth(1)
        .map_or(Ok(1_000_000), |a| a.parse())?;
    let world = Rect::new(Vec2::ZERO, Vec2::new(16.0, 9.0));
    let (positions, spacing) = lattice_block(count, world);
    let scalars: Vec<f32> = positions.iter().map(|p| p.y).collect();
    let scene = Scene::new(world, &positions)
        .with_scalars(&scalars)
        .with_time(1.0);
    let cpu = CpuRenderer::new();
    for (mode, style) in [
        ("points", Style::points(0.5 * spacing)),
        ("surface", Style::surface(spacing)),
    ] {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let start = Instant::now();
            let image = cpu.render(&scene, &style, 1920, 1080)?;
            std::hint::black_box(image);
            best = best.min(start.elapsed().as_secs_f64());
        }
        println!(
            "{mode:<8} {count} particles: best of 5 {:.1} ms",
            best * 1e3
        );
    }
    Ok(())
}
