//! Drawing from device buffers: the picture `render_from_device` (and the
//! window path, `render_to_view_from_device`) draws of particles in a
//! simulation-like state buffer (`[x, y, vx, vy]`) and fluid buffer
//! (`[ρ, p, _, _]`) is the picture `render` draws of the same particles as
//! slices: exactly where the scalar is copied (density, pressure, none),
//! within FLIP noise where the device computes it (the speed, whose square
//! root a GPU may fuse differently). Non-finite positions and scalars
//! included. Skipped loudly without an adapter (a failure under `CI` or
//! `SPH_RENDER_REQUIRE_GPU`), as the golden images.

use std::io::Write;

use glam::Vec2;
use image::RgbaImage;
use sph_render::samples::{Rng, Snapshot};
use sph_render::wgpu;
use sph_render::{
    Colormap, DeviceParticles, DeviceScalar, GpuContext, GpuRenderer, Range, RenderError, Scene,
    Style, Wall,
};

const WIDTH: u32 = 384;
const HEIGHT: u32 = 256;

fn flag(name: &str) -> bool {
    std::env::var_os(name).is_some_and(|v| !v.is_empty() && v != "0")
}

fn gpu_context(what: &str) -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(context) => Some(context),
        Err(e) if flag("CI") || flag("SPH_RENDER_REQUIRE_GPU") => {
            panic!("a GPU adapter is required here (CI or SPH_RENDER_REQUIRE_GPU is set): {e}")
        }
        Err(e) => {
            let _ = writeln!(
                std::io::stderr(),
                "\n==================== SKIPPED: {what} ====================\n{e}\n"
            );
            None
        }
    }
}

/// The stored dam-break frame with seeded velocities and pressures, and a
/// few non-finite entries: a particle at NaN, one at +∞, a NaN density, an
/// infinite pressure, an infinite speed.
struct Particles {
    snapshot: Snapshot,
    positions: Vec<Vec2>,
    velocities: Vec<Vec2>,
    densities: Vec<f32>,
    pressures: Vec<f32>,
}

fn particles() -> Particles {
    let snapshot = Snapshot::parse(include_str!("../../../tests/golden/dam_break_snapshot.csv"))
        .expect("tests/golden/dam_break_snapshot.csv parses");
    let mut rng = Rng::new(5);
    let mut positions = snapshot.positions.clone();
    let mut densities = snapshot.densities.clone();
    let mut velocities: Vec<Vec2> = positions
        .iter()
        .map(|p| {
            Vec2::new(
                3.0 * (rng.next_f32() - 0.5) + p.y,
                2.0 * (rng.next_f32() - 0.5),
            )
        })
        .collect();
    let mut pressures: Vec<f32> = densities.iter().map(|d| 400.0 * (d - 1000.0)).collect();
    positions[10] = Vec2::new(f32::NAN, 1.0);
    positions[20] = Vec2::new(0.5, f32::INFINITY);
    densities[30] = f32::NAN;
    pressures[40] = f32::INFINITY;
    velocities[50] = Vec2::new(f32::INFINITY, 0.0);
    Particles {
        snapshot,
        positions,
        velocities,
        densities,
        pressures,
    }
}

impl Particles {
    fn scalars(&self, scalar: Option<DeviceScalar>) -> Option<Vec<f32>> {
        Some(match scalar? {
            DeviceScalar::Speed => self.velocities.iter().map(|v| v.length()).collect(),
            DeviceScalar::Density => self.densities.clone(),
            DeviceScalar::Pressure => self.pressures.clone(),
        })
    }

    /// The state and fluid buffers, as a GPU simulation keeps them.
    fn buffers(&self, context: &GpuContext) -> (wgpu::Buffer, wgpu::Buffer) {
        let state: Vec<[f32; 4]> = self
            .positions
            .iter()
            .zip(&self.velocities)
            .map(|(x, v)| [x.x, x.y, v.x, v.y])
            .collect();
        let fluid: Vec<[f32; 4]> = self
            .densities
            .iter()
            .zip(&self.pressures)
            .map(|(&d, &p)| [d, p, 0.0, 0.0])
            .collect();
        let make = |label, data: &[[f32; 4]]| {
            let buffer = context.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16 * data.len() as u64,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            context
                .queue
                .write_buffer(&buffer, 0, bytemuck::cast_slice(data));
            buffer
        };
        (make("state", &state), make("fluid", &fluid))
    }
}

/// The styles tried: each range kind, both modes.
fn styles(spacing: f32) -> Vec<(&'static str, Option<DeviceScalar>, Style)> {
    let mut density_fixed = Style::points(0.5 * spacing);
    density_fixed.range = Range::Fixed {
        min: 990.0,
        max: 1030.0,
    };
    let mut pressure = Style::points(0.5 * spacing);
    pressure.range = Range::Symmetric;
    pressure.colormap = Colormap::Coolwarm;
    pressure.color_bar_label = "pressure Pa".into();
    let mut speed = Style::points(0.5 * spacing);
    speed.color_bar_label = "speed m/s".into();
    vec![
        ("density fixed", Some(DeviceScalar::Density), density_fixed),
        (
            "density auto",
            Some(DeviceScalar::Density),
            Style::points(0.5 * spacing),
        ),
        ("pressure symmetric", Some(DeviceScalar::Pressure), pressure),
        ("speed auto", Some(DeviceScalar::Speed), speed),
        ("plain points", None, Style::points(0.5 * spacing)),
        ("surface", None, Style::surface(spacing)),
        (
            "surface with a scalar",
            Some(DeviceScalar::Density),
            Style::surface(spacing),
        ),
    ]
}

fn mean_flip(reference: &RgbaImage, test: &RgbaImage) -> f32 {
    let rgb = |image: &RgbaImage| {
        let data: Vec<u8> = image.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
        nv_flip::FlipImageRgb8::with_data(image.width(), image.height(), &data)
    };
    let error = nv_flip::flip(
        rgb(reference),
        rgb(test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    nv_flip::FlipPool::from_image(&error).mean()
}

fn tank(world: sph_render::Rect) -> Vec<Vec2> {
    vec![
        Vec2::new(world.min.x, world.max.y),
        world.min,
        Vec2::new(world.max.x, world.min.y),
        world.max,
    ]
}

#[test]
fn device_buffers_draw_the_picture_of_the_same_slices() {
    let Some(context) = gpu_context("drawing from device buffers") else {
        return;
    };
    println!("adapter: {}", context.adapter_description());
    let data = particles();
    let (state, fluid) = data.buffers(&context);
    let outline = tank(data.snapshot.world);
    let walls = [Wall::polyline(&outline)];
    let mut gpu = GpuRenderer::new(&context);
    let mut failures = Vec::new();
    for (name, scalar, style) in styles(data.snapshot.spacing) {
        let scalars = data.scalars(scalar);
        let mut scene = Scene::new(data.snapshot.world, &data.positions)
            .with_walls(&walls)
            .with_time(0.6);
        if let Some(s) = &scalars {
            scene = scene.with_scalars(s);
        }
        let from_slices = gpu
            .render(&scene, &style, WIDTH, HEIGHT)
            .expect("slices render");
        let device = DeviceParticles {
            state: &state,
            fluid: Some(&fluid),
            count: data.positions.len() as u32,
            scalar,
        };
        // The device path must not look at the scene's particles.
        let bare = Scene::new(data.snapshot.world, &[])
            .with_walls(&walls)
            .with_time(0.6);
        let from_device = gpu
            .render_from_device(&bare, &device, &style, WIDTH, HEIGHT)
            .expect("device buffers render");
        let flip = mean_flip(&from_slices, &from_device);
        let exact = from_slices == from_device;
        println!("{name:<24} exact {exact}  mean FLIP {flip:.6}");
        let computed = scalar == Some(DeviceScalar::Speed);
        if !(exact || computed && flip < 1e-3) {
            let dir = std::env::temp_dir();
            let stem = name.replace(' ', "_");
            let _ = from_slices.save(dir.join(format!("device.{stem}.slices.png")));
            let _ = from_device.save(dir.join(format!("device.{stem}.device.png")));
            failures.push(format!(
                "{name}: differs from the slices (mean FLIP {flip}); images in {}",
                dir.display()
            ));
        }

        // The window path, into a surface-like texture.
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
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        // Twice: the first frame waits for its range, the second takes the
        // one read without waiting after the first.
        for frame in 0..2 {
            let camera = gpu
                .render_to_view_from_device(
                    &view,
                    wgpu::TextureFormat::Rgba8Unorm,
                    WIDTH,
                    HEIGHT,
                    &bare,
                    &device,
                    &style,
                )
                .expect("device buffers render into a view");
            let expected = sph_render::Camera::new(&scene, &style, WIDTH, HEIGHT).expect("valid");
            assert_eq!(camera, expected, "{name}: the camera of the frame");
            let image = read_texture(&context, &texture);
            let flip = mean_flip(&from_slices, &image);
            println!("{name:<24} window frame {frame}: mean FLIP {flip:.6}");
            if flip > 1e-3 {
                failures.push(format!(
                    "{name}: window frame {frame} differs (mean FLIP {flip})"
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn unusable_device_buffers_are_refused_by_name() {
    let Some(context) = gpu_context("device buffer checks") else {
        return;
    };
    let mut gpu = GpuRenderer::new(&context);
    let data = particles();
    let (state, _) = data.buffers(&context);
    let bare = Scene::new(data.snapshot.world, &[]);
    let style = Style::points(0.01);
    let count = data.positions.len() as u32;
    let mut try_with = |particles: DeviceParticles<'_>| match gpu
        .render_from_device(&bare, &particles, &style, 64, 64)
    {
        Err(RenderError::DeviceBuffer { what, reason }) => format!("{what}: {reason}"),
        other => panic!("expected a DeviceBuffer error, got {other:?}"),
    };
    let no_fluid = try_with(DeviceParticles {
        state: &state,
        fluid: None,
        count,
        scalar: Some(DeviceScalar::Density),
    });
    assert!(
        no_fluid.starts_with("fluid") && no_fluid.contains("Density"),
        "{no_fluid}"
    );
    let short = try_with(DeviceParticles {
        state: &state,
        fluid: None,
        count: count + 1,
        scalar: None,
    });
    assert!(
        short.starts_with("state") && short.contains("bytes"),
        "{short}"
    );
    let vertex_only = context.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("vertex only"),
        size: 16 * u64::from(count),
        usage: wgpu::BufferUsages::VERTEX,
        mapped_at_creation: false,
    });
    let usage = try_with(DeviceParticles {
        state: &vertex_only,
        fluid: None,
        count,
        scalar: Some(DeviceScalar::Speed),
    });
    assert!(usage.contains("STORAGE"), "{usage}");
    // No particles at all is a valid (empty) frame.
    let empty = DeviceParticles {
        state: &state,
        fluid: None,
        count: 0,
        scalar: Some(DeviceScalar::Speed),
    };
    gpu.render_from_device(&bare, &empty, &style, 64, 64)
        .expect("an empty frame renders");
}

/// Reads an `Rgba8Unorm` texture back.
fn read_texture(context: &GpuContext, texture: &wgpu::Texture) -> RgbaImage {
    sph_render::read_texture(&context.device, &context.queue, texture).expect("reads back")
}
