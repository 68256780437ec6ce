//! Renders the README pictures: the stored dam-break snapshot as discs
//! coloured by density and as a liquid surface, and a ring wall coloured by a
//! travelling excitation around a liquid.
//!
//! Run: `cargo run --release -p sph-render --example render -- [--gpu] [--out docs/images] [--size 960x540]`
//!
//! Writes `render_points.png`, `render_surface.png` and `render_walls.png`.
//! `--gpu` draws with wgpu (lavapipe, EGL or a real GPU) instead of the CPU.

use std::path::PathBuf;
use std::time::Instant;

use glam::Vec2;
use sph_render::samples::{Snapshot, random_cloud, ring_wall};
use sph_render::{
    ColorBarSource, CpuRenderer, GpuContext, GpuRenderer, Range, Rect, RenderError, Scene, Style,
    Wall,
};

const SNAPSHOT: &str = include_str!("../../../tests/golden/dam_break_snapshot.csv");

enum Renderer {
    Cpu(CpuRenderer),
    Gpu(Box<GpuRenderer>),
}

impl Renderer {
    fn render(
        &mut self,
        scene: &Scene<'_>,
        style: &Style,
        size: (u32, u32),
    ) -> Result<image::RgbaImage, RenderError> {
        match self {
            Renderer::Cpu(cpu) => cpu.render(scene, style, size.0, size.1),
            Renderer::Gpu(gpu) => gpu.render(scene, style, size.0, size.1),
        }
    }
}

fn parse_size(text: &str) -> Option<(u32, u32)> {
    let (w, h) = text.split_once('x')?;
    Some((w.parse().ok()?, h.parse().ok()?))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut out = PathBuf::from("docs/images");
    let mut size = (960, 540);
    let mut use_gpu = false;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--gpu" => use_gpu = true,
            "--out" => out = args.next().ok_or("--out needs a directory")?.into(),
            "--size" => {
                let text = args.next().ok_or("--size needs WxH")?;
                size = parse_size(&text)
                    .ok_or_else(|| format!("--size {text}: expected WxH, e.g. 960x540"))?;
            }
            other => {
                return Err(format!(
                    "unknown argument `{other}` (expected --gpu, --out DIR, --size WxH)"
                )
                .into());
            }
        }
    }
    let mut renderer = if use_gpu {
        let context = GpuContext::new()?;
        println!("adapter: {}", context.adapter_description());
        Renderer::Gpu(Box::new(GpuRenderer::new(&context)))
    } else {
        Renderer::Cpu(CpuRenderer::new())
    };
    std::fs::create_dir_all(&out)?;

    let snapshot =
        Snapshot::parse(SNAPSHOT).ok_or("tests/golden/dam_break_snapshot.csv is malformed")?;
    let world = snapshot.world;
    let tank = [
        Vec2::new(world.min.x, world.max.y),
        world.min,
        Vec2::new(world.max.x, world.min.y),
        world.max,
    ];
    let tank_walls = [Wall::polyline(&tank)];
    let dam_break = Scene::new(world, &snapshot.positions)
        .with_scalars(&snapshot.densities)
        .with_walls(&tank_walls)
        .with_time(0.6);

    let mut points = Style::points(0.5 * snapshot.spacing);
    points.range = Range::Fixed {
        min: 990.0,
        max: 1030.0,
    };
    let surface = Style::surface(snapshot.spacing);

    let square = Rect::new(Vec2::ZERO, Vec2::ONE);
    let (ring, potential) = ring_wall(Vec2::splat(0.5), 0.42, 128, 1.0);
    let (blob, _) = random_cloud(6000, Rect::new(Vec2::splat(0.22), Vec2::splat(0.78)), 3);
    let ring_walls = [Wall::polygon(&ring).with_scalars(&potential)];
    let chamber = Scene::new(square, &blob)
        .with_walls(&ring_walls)
        .with_time(0.3);
    let mut walls = Style::surface(0.008);
    walls.wall_thickness = 8.0;
    walls.color_bar = Some(ColorBarSource::Walls);

    for (name, scene, style) in [
        ("render_points.png", &dam_break, &points),
        ("render_surface.png", &dam_break, &surface),
        ("render_walls.png", &chamber, &walls),
    ] {
        let start = Instant::now();
        let image = renderer.render(scene, style, size)?;
        let path = out.join(name);
        image.save(&path)?;
        println!(
            "{} ({}×{}, {:.1} ms)",
            path.display(),
            size.0,
            size.1,
            start.elapsed().as_secs_f64() * 1e3
        );
    }
    Ok(())
}
