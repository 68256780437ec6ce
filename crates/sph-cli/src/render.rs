//! Frames: picks the renderer (a real GPU through wgpu when there is one,
//! else the CPU renderer, which is faster than a software GPU) and draws a
//! frame of particles and walls.

use glam::Vec2;
use sph_render::image::RgbaImage;
use sph_render::{
    CpuRenderer, GpuContext, GpuOptions, GpuRenderer, Range, Rect, Scene, Style, Wall,
};

use crate::config::{DrawMode, OutputSection, RendererChoice};

/// The renderer chosen for a run.
pub enum Renderer {
    /// The rayon CPU renderer.
    Cpu(CpuRenderer),
    /// wgpu on the named adapter.
    Gpu(Box<GpuRenderer>, String),
}

impl Renderer {
    /// `auto`: a hardware GPU if wgpu finds one, else the CPU renderer;
    /// `gpu`: wgpu on whatever adapter there is (lavapipe included), an
    /// error if none; `cpu`: the CPU renderer.
    pub fn choose(choice: RendererChoice) -> anyhow::Result<Self> {
        match choice {
            RendererChoice::Cpu => Ok(Self::Cpu(CpuRenderer::new())),
            RendererChoice::Gpu => {
                let context = GpuContext::new()
                    .map_err(|e| anyhow::anyhow!("`output.renderer` = \"gpu\": {e}"))?;
                let name = context.adapter_description();
                Ok(Self::Gpu(Box::new(GpuRenderer::new(&context)), name))
            }
            RendererChoice::Auto if !gpu_device_present() => Ok(Self::Cpu(CpuRenderer::new())),
            // Hardware GPUs are behind the primary backends (Vulkan, Metal,
            // DX12); probing GL as well only finds llvmpipe and talks on stderr.
            RendererChoice::Auto => match GpuContext::with_options(&GpuOptions {
                backends: Some(sph_render::wgpu::Backends::PRIMARY),
                ..GpuOptions::default()
            }) {
                Ok(context)
                    if context.adapter.get_info().device_type
                        != sph_render::wgpu::DeviceType::Cpu =>
                {
                    let name = context.adapter_description();
                    Ok(Self::Gpu(Box::new(GpuRenderer::new(&context)), name))
                }
                _ => Ok(Self::Cpu(CpuRenderer::new())),
            },
        }
    }

    /// A short description for the summary.
    pub fn describe(&self) -> String {
        match self {
            Self::Cpu(_) => "cpu".into(),
            Self::Gpu(_, name) => format!("gpu ({name})"),
        }
    }

    /// Draws one frame.
    pub fn draw(&mut self, frame: &Frame<'_>, output: &OutputSection) -> anyhow::Result<RgbaImage> {
        let walls: Vec<Wall<'_>> = frame
            .walls
            .iter()
            .enumerate()
            .map(|(k, (points, closed))| {
                let wall = if *closed {
                    Wall::polygon(points)
                } else {
                    Wall::polyline(points)
                };
                match frame.wall_scalars.get(k) {
                    Some(Some(scalars)) if scalars.len() == points.len() => {
                        wall.with_scalars(scalars)
                    }
                    _ => wall,
                }
            })
            .collect();
        let mut scene = Scene::new(frame.world, frame.positions)
            .with_walls(&walls)
            .with_time(frame.time);
        if let Some(scalars) = frame.scalars {
            scene = scene.with_scalars(scalars);
        }
        let mut style = match output.mode {
            DrawMode::Surface => Style::surface(frame.spacing),
            DrawMode::Points => Style::points(0.5 * frame.spacing),
        };
        style.colormap = output.colormap.colormap();
        style.range = frame.range;
        style.color_bar_label = frame.quantity.to_string();
        // Membrane potentials of the FitzHugh–Nagumo cable span about −2..2.
        style.wall_range = Range::Fixed {
            min: -2.0,
            max: 2.0,
        };
        if frame.scalars.is_none() {
            style.color_bar = None;
        }
        let (w, h) = (output.width, output.height);
        let image = match self {
            Self::Cpu(r) => r.render(&scene, &style, w, h)?,
            Self::Gpu(r, _) => r.render(&scene, &style, w, h)?,
        };
        Ok(image)
    }
}

/// Whether the machine shows a GPU device node (Linux: /dev/dri/renderD*,
/// /dev/nvidia0). Where it shows none, `auto` does not probe wgpu at all:
/// the probe would find at best a software rasteriser.
fn gpu_device_present() -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    let render_node = std::fs::read_dir("/dev/dri").is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with("renderD"))
    });
    render_node || std::path::Path::new("/dev/nvidia0").exists()
}

/// What a frame shows.
pub struct Frame<'a> {
    /// The world rectangle to fit into the image.
    pub world: Rect,
    /// Particle positions.
    pub positions: &'a [Vec2],
    /// Per-particle scalar, if coloured.
    pub scalars: Option<&'a [f32]>,
    /// Its colour range.
    pub range: Range,
    /// The scalar's quantity and unit (the colour bar's label).
    pub quantity: &'static str,
    /// Wall polylines and whether each is closed.
    pub walls: Vec<(Vec<Vec2>, bool)>,
    /// A scalar per vertex for walls that are coloured (indexed like `walls`).
    pub wall_scalars: Vec<Option<Vec<f32>>>,
    /// Simulated time (s).
    pub time: f64,
    /// Particle spacing (m), for the disc size and the surface kernel.
    pub spacing: f32,
}
