//! Golden images: fixed inputs (lattice block, seeded random cloud, ring wall
//! with per-vertex colours, the stored dam-break snapshot) in every mode,
//! drawn by both renderers and compared with `tests/golden/<case>.png` and
//! with each other using NVIDIA's FLIP perceptual metric (`nv-flip`).
//!
//! - A missing golden image fails; it is written only with
//!   `SPH_RENDER_BLESS=1` (`cargo xtask golden --bless`), from the CPU
//!   renderer, which is deterministic on every machine.
//! - On failure the actual image and the FLIP error map are written to
//!   `target/golden/<case>.<renderer>.{actual,diff}.png`.
//! - No GPU adapter: a failure when `CI` or `SPH_RENDER_REQUIRE_GPU` is set
//!   (CI installs lavapipe), a loud skip of the GPU half otherwise.

use std::io::Write;
use std::path::{Path, PathBuf};

use glam::Vec2;
use image::RgbaImage;
use sph_render::samples::{Snapshot, lattice_block, random_cloud, ring_wall};
use sph_render::wgpu;
use sph_render::{
    ColorBarSource, Colormap, CpuRenderer, GpuContext, GpuRenderer, Mode, Range, Rect, Scene,
    Style, Wall,
};

/// Largest mean FLIP error allowed between an image and its reference. FLIP
/// is 0 for identical images and 1 for the largest perceivable difference; a
/// mean of 0.01 is well below what a viewer notices side by side.
const MEAN_FLIP_THRESHOLD: f32 = 0.01;
/// Largest 99th-percentile FLIP error: keeps a small but clearly wrong region
/// (a missing label, a shifted wall) from hiding in the mean.
const P99_FLIP_THRESHOLD: f32 = 0.1;
/// The golden limits as `(mean, p99)`.
const LIMITS: (f32, f32) = (MEAN_FLIP_THRESHOLD, P99_FLIP_THRESHOLD);
/// Limits for sRGB targets against the unorm picture: they blend in linear
/// light (as a window surface should), which changes antialiased edges and
/// overlapping discs but no flat colour.
const SRGB_LIMITS: (f32, f32) = (0.05, 0.35);

const WIDTH: u32 = 384;
const HEIGHT: u32 = 256;

/// One golden case: owned input and its style.
struct Case {
    name: &'static str,
    world: Rect,
    positions: Vec<Vec2>,
    scalars: Option<Vec<f32>>,
    walls: Vec<(Vec<Vec2>, Option<Vec<f32>>, bool)>,
    time: Option<f64>,
    style: Style,
}

impl Case {
    fn render<T>(&self, draw: impl FnOnce(&Scene<'_>, &Style) -> T) -> T {
        let walls: Vec<Wall<'_>> = self
            .walls
            .iter()
            .map(|(points, scalars, closed)| Wall {
                points,
                scalars: scalars.as_deref(),
                closed: *closed,
            })
            .collect();
        let scene = Scene {
            world: self.world,
            positions: &self.positions,
            scalars: self.scalars.as_deref(),
            walls: &walls,
            time: self.time,
        };
        draw(&scene, &self.style)
    }
}

fn tank_outline(world: Rect) -> Vec<Vec2> {
    vec![
        Vec2::new(world.min.x, world.max.y),
        world.min,
        Vec2::new(world.max.x, world.min.y),
        world.max,
    ]
}

fn cases() -> Vec<Case> {
    let square = Rect::new(Vec2::ZERO, Vec2::new(1.0, 1.0));
    let wide = Rect::new(Vec2::ZERO, Vec2::new(2.0, 1.0));
    let (block, spacing) = lattice_block(800, wide);
    let heights: Vec<f32> = block.iter().map(|p| p.y).collect();
    let (cloud, pressure) = random_cloud(3000, square, 42);
    let snapshot = Snapshot::parse(include_str!("../../../tests/golden/dam_break_snapshot.csv"))
        .expect("tests/golden/dam_break_snapshot.csv parses");
    let tank = tank_outline(snapshot.world);

    let (ring, potential) = ring_wall(Vec2::new(0.5, 0.5), 0.4, 96, 1.0);
    let (inside, _) = random_cloud(1500, Rect::new(Vec2::splat(0.2), Vec2::splat(0.8)), 9);
    let inlet = vec![
        Vec2::new(0.05, 0.95),
        Vec2::new(0.25, 0.8),
        Vec2::new(0.3, 0.6),
    ];

    let mut coolwarm = Style::points(0.006);
    coolwarm.colormap = Colormap::Coolwarm;
    coolwarm.range = Range::Symmetric;
    let mut lattice_surface = Style::surface(spacing);
    lattice_surface.color_bar = None;
    let mut density = Style::points(0.5 * snapshot.spacing);
    density.range = Range::Fixed {
        min: 990.0,
        max: 1030.0,
    };
    let mut ring_style = Style::points(0.005);
    ring_style.wall_thickness = 5.0;
    ring_style.color_bar = Some(ColorBarSource::Walls);
    let mut ring_surface = Style::surface(0.012);
    ring_surface.wall_thickness = 5.0;
    ring_surface.color_bar = Some(ColorBarSource::Walls);
    let mut fixed_range = Style::points(0.5 * spacing);
    fixed_range.range = Range::Fixed { min: 0.2, max: 0.5 };
    fixed_range.colormap = Colormap::Plasma;
    assert_eq!(ring_surface.mode, Mode::Surface);

    vec![
        Case {
            name: "lattice_points",
            world: wide,
            positions: block.clone(),
            scalars: Some(heights.clone()),
            walls: vec![],
            time: Some(0.0),
            style: Style::points(0.5 * spacing),
        },
        Case {
            name: "lattice_points_fixed_range",
            world: wide,
            positions: block.clone(),
            scalars: Some(heights),
            walls: vec![(tank_outline(wide), None, false)],
            time: None,
            style: fixed_range,
        },
        Case {
            name: "lattice_surface",
            world: wide,
            positions: block,
            scalars: None,
            walls: vec![(tank_outline(wide), None, false)],
            time: Some(0.125),
            style: lattice_surface,
        },
        Case {
            name: "cloud_points_coolwarm",
            world: square,
            positions: cloud,
            scalars: Some(pressure),
            walls: vec![],
            time: Some(12.5),
            style: coolwarm,
        },
        Case {
            name: "ring_walls_points",
            world: square,
            positions: inside.clone(),
            scalars: None,
            walls: vec![
                (ring.clone(), Some(potential.clone()), true),
                (inlet.clone(), None, false),
            ],
            time: Some(0.3),
            style: ring_style,
        },
        Case {
            name: "ring_walls_surface",
            world: square,
            positions: inside,
            scalars: None,
            walls: vec![(ring, Some(potential), true), (inlet, None, false)],
            time: Some(0.3),
            style: ring_surface,
        },
        Case {
            name: "dam_break_points",
            world: snapshot.world,
            positions: snapshot.positions.clone(),
            scalars: Some(snapshot.densities.clone()),
            walls: vec![(tank.clone(), None, false)],
            time: Some(0.6),
            style: density,
        },
        Case {
            name: "dam_break_surface",
            world: snapshot.world,
            positions: snapshot.positions,
            scalars: None,
            walls: vec![(tank, None, false)],
            time: Some(0.6),
            style: Style::surface(snapshot.spacing),
        },
    ]
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn output_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| workspace_root().join("target"), PathBuf::from);
    target.join("golden")
}

fn flag(name: &str) -> bool {
    std::env::var_os(name).is_some_and(|v| !v.is_empty() && v != "0")
}

/// FLIP statistics of `test` against `reference`, and the error map.
struct Difference {
    mean: f32,
    p99: f32,
    map: RgbaImage,
}

fn rgb(image: &RgbaImage) -> nv_flip::FlipImageRgb8 {
    let data: Vec<u8> = image.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
    nv_flip::FlipImageRgb8::with_data(image.width(), image.height(), &data)
}

fn compare(reference: &RgbaImage, test: &RgbaImage) -> Difference {
    let error = nv_flip::flip(
        rgb(reference),
        rgb(test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut pool = nv_flip::FlipPool::from_image(&error);
    let colored = error.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    let map = RgbaImage::from_fn(reference.width(), reference.height(), |x, y| {
        let i = 3 * (y * reference.width() + x) as usize;
        image::Rgba([colored[i], colored[i + 1], colored[i + 2], 255])
    });
    Difference {
        mean: pool.mean(),
        p99: pool.get_percentile(0.99, false),
        map,
    }
}

/// Compares and, on failure, writes the actual image and the error map.
fn check(
    case: &str,
    renderer: &str,
    reference: &RgbaImage,
    actual: &RgbaImage,
    limits: (f32, f32),
    failures: &mut Vec<String>,
) -> Difference {
    let difference = compare(reference, actual);
    let (mean_limit, p99_limit) = limits;
    let pass = difference.mean <= mean_limit && difference.p99 <= p99_limit;
    println!(
        "{case:<28} {renderer:<12} mean FLIP {:.5}  p99 {:.4}  {}",
        difference.mean,
        difference.p99,
        if pass { "ok" } else { "FAIL" }
    );
    if !pass {
        let dir = output_dir();
        std::fs::create_dir_all(&dir).expect("target/golden is writable");
        let actual_path = dir.join(format!("{case}.{renderer}.actual.png"));
        let diff_path = dir.join(format!("{case}.{renderer}.diff.png"));
        actual.save(&actual_path).expect("actual image is writable");
        difference
            .map
            .save(&diff_path)
            .expect("diff image is writable");
        failures.push(format!(
            "{case} ({renderer}): mean FLIP {:.5} (limit {mean_limit}), p99 {:.4} (limit {p99_limit}); wrote {} and {}",
            difference.mean,
            difference.p99,
            actual_path.display(),
            diff_path.display()
        ));
    }
    difference
}

fn golden_path(case: &str) -> PathBuf {
    workspace_root()
        .join("tests/golden")
        .join(format!("{case}.png"))
}

/// The golden image of `case`, writing it from `cpu` first when blessing.
fn golden(case: &str, cpu: &RgbaImage, failures: &mut Vec<String>) -> Option<RgbaImage> {
    let path = golden_path(case);
    if flag("SPH_RENDER_BLESS") {
        cpu.save(&path).expect("tests/golden is writable");
        println!("blessed {}", path.display());
    }
    match image::open(&path) {
        Ok(image) => Some(image.to_rgba8()),
        Err(e) => {
            failures.push(format!(
                "{case}: golden image {} is missing or unreadable ({e}); create it with `cargo xtask golden --bless`",
                path.display()
            ));
            None
        }
    }
}

#[test]
fn cpu_renders_match_the_golden_images() {
    let mut failures = Vec::new();
    let cpu = CpuRenderer::new();
    for case in cases() {
        let image = case
            .render(|scene, style| cpu.render(scene, style, WIDTH, HEIGHT))
            .expect("golden input is valid");
        let again = case
            .render(|scene, style| cpu.render(scene, style, WIDTH, HEIGHT))
            .expect("golden input is valid");
        assert!(
            image == again,
            "{}: CPU render is not deterministic",
            case.name
        );
        if let Some(reference) = golden(case.name, &image, &mut failures) {
            check(case.name, "cpu", &reference, &image, LIMITS, &mut failures);
        }
    }
    assert!(
        failures.is_empty(),
        "golden images differ:\n{}",
        failures.join("\n")
    );
}

/// The GPU context, or `None` after a loud skip; a failure under CI.
fn gpu_context(what: &str) -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(context) => Some(context),
        Err(e) if flag("CI") || flag("SPH_RENDER_REQUIRE_GPU") => {
            panic!("a GPU adapter is required here (CI or SPH_RENDER_REQUIRE_GPU is set): {e}")
        }
        Err(e) => {
            // Straight to the stderr handle: libtest captures `eprintln!`, and
            // a skip must be seen.
            let _ = writeln!(
                std::io::stderr(),
                "\n==================== SKIPPED: {what} ====================\n{e}\n\
                 ===================================================================\n"
            );
            None
        }
    }
}

#[test]
fn gpu_renders_match_the_golden_images_and_the_cpu() {
    let Some(context) = gpu_context("GPU golden images") else {
        return;
    };
    println!("adapter: {}", context.adapter_description());
    let mut gpu = GpuRenderer::new(&context);
    let cpu = CpuRenderer::new();
    let mut failures = Vec::new();
    let mut worst: f32 = 0.0;
    for case in cases() {
        let image = case
            .render(|scene, style| gpu.render(scene, style, WIDTH, HEIGHT))
            .expect("golden input renders on the GPU");
        let again = case
            .render(|scene, style| gpu.render(scene, style, WIDTH, HEIGHT))
            .expect("golden input renders on the GPU");
        assert!(
            image == again,
            "{}: GPU render is not repeatable",
            case.name
        );
        let reference_cpu = case
            .render(|scene, style| cpu.render(scene, style, WIDTH, HEIGHT))
            .expect("golden input is valid");
        let versus_cpu = check(
            case.name,
            "gpu-vs-cpu",
            &reference_cpu,
            &image,
            LIMITS,
            &mut failures,
        );
        worst = worst.max(versus_cpu.mean);
        let path = golden_path(case.name);
        if let Ok(reference) = image::open(&path) {
            check(
                case.name,
                "gpu",
                &reference.to_rgba8(),
                &image,
                LIMITS,
                &mut failures,
            );
        } else if !flag("SPH_RENDER_BLESS") {
            failures.push(format!(
                "{}: golden image {} is missing",
                case.name,
                path.display()
            ));
        }
    }
    println!("largest mean FLIP, GPU against CPU: {worst:.5}");
    assert!(
        failures.is_empty(),
        "GPU images differ:\n{}",
        failures.join("\n")
    );
}

/// Reads an `Rgba8*`/`Bgra8*` texture back as RGBA (`bgra`: the texture is
/// BGRA, which the readback swaps into place).
fn read_texture(context: &GpuContext, texture: &wgpu::Texture, bgra: bool) -> RgbaImage {
    let bgra_format = matches!(
        texture.format(),
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    assert_eq!(bgra, bgra_format, "the texture's channel order");
    sph_render::read_texture(&context.device, &context.queue, texture).expect("reads back")
}

/// `render_to_view` (the window path) draws the headless picture into
/// surface-like targets: BGRA and sRGB (where the shaders output linear values).
#[test]
fn render_to_view_matches_headless_on_surface_formats() {
    let Some(context) = gpu_context("render_to_view on surface formats") else {
        return;
    };
    let mut gpu = GpuRenderer::new(&context);
    let mut failures = Vec::new();
    for case in cases()
        .into_iter()
        .filter(|c| c.name.starts_with("ring_walls"))
    {
        let headless = case
            .render(|scene, style| gpu.render(scene, style, WIDTH, HEIGHT))
            .expect("renders");
        for (format, bgra) in [
            (wgpu::TextureFormat::Bgra8Unorm, true),
            (wgpu::TextureFormat::Rgba8UnormSrgb, false),
            (wgpu::TextureFormat::Bgra8UnormSrgb, true),
        ] {
            let texture = context.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("surface-like target"),
                size: wgpu::Extent3d {
                    width: WIDTH,
                    height: HEIGHT,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            case.render(|scene, style| {
                gpu.render_to_view(&view, format, WIDTH, HEIGHT, scene, style)
            })
            .expect("renders into the view");
            let image = read_texture(&context, &texture, bgra);
            let limits = if format.is_srgb() {
                SRGB_LIMITS
            } else {
                (1e-4, 0.01) // the same pipelines and blending: identical in practice
            };
            check(
                case.name,
                &format!("{format:?}"),
                &headless,
                &image,
                limits,
                &mut failures,
            );
        }
    }
    let unsupported = cases()[0].render(|scene, style| {
        let texture = context.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("float target"),
            size: wgpu::Extent3d {
                width: 8,
                height: 8,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        gpu.render_to_view(&view, wgpu::TextureFormat::Rgba16Float, 8, 8, scene, style)
    });
    assert!(matches!(
        unsupported,
        Err(sph_render::RenderError::UnsupportedFormat { .. })
    ));
    assert!(
        failures.is_empty(),
        "render_to_view differs:\n{}",
        failures.join("\n")
    );
}
