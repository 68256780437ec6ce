//! # sph-render
//!
//! Pictures of 2D particle sets you would rather look at than read: particles
//! as antialiased discs coloured by any per-particle scalar (viridis, plasma,
//! a diverging cool-warm map; automatic, symmetric or fixed range), a liquid
//! surface (a smooth kernel splatted per particle, thresholded with an
//! antialiased edge and shaded as water), walls as thick polylines optionally
//! coloured vertex by vertex, a colour bar with its range and a time label in a
//! built-in bitmap font, and a camera that letterboxes a world rectangle into
//! any image size.
//!
//! Two renderers draw the same picture:
//!
//! - [`GpuRenderer`] (wgpu): headless into an [`image::RgbaImage`], or into any
//!   texture view such as a window's surface texture
//!   ([`GpuRenderer::render_to_view`]). Works on real GPUs, on lavapipe
//!   (software Vulkan, `apt-get install mesa-vulkan-drivers`) and on
//!   EGL/llvmpipe (`WGPU_BACKEND=gl`).
//! - [`CpuRenderer`] (rayon): the same formulas on the CPU. The fast path on
//!   machines without a GPU, and the yardstick the golden tests hold the GPU
//!   path to.
//!
//! The input is plain slices ([`Scene`]): positions, an optional scalar per
//! particle, walls, a world rectangle. The crate knows no solver. A
//! simulation that keeps its particles on the renderer's device hands its
//! buffers over instead ([`DeviceParticles`]: one `[x, y, vx, vy]` and one
//! `[density, pressure, _, _]` per particle, coloured by a [`DeviceScalar`]),
//! and [`GpuRenderer::render_to_view_from_device`] draws them with no
//! readback of the particles: a compute pass packs them into the instances
//! the slices would give, so the picture is the same.
//!
//! ```
//! use glam::Vec2;
//! use sph_render::{CpuRenderer, Rect, Scene, Style};
//!
//! // A 20 × 10 block of particles 0.05 apart, coloured by height.
//! let positions: Vec<Vec2> = (0..200)
//!     .map(|i| Vec2::new((i % 20) as f32 * 0.05 + 0.025, (i / 20) as f32 * 0.05 + 0.025))
//!     .collect();
//! let heights: Vec<f32> = positions.iter().map(|p| p.y).collect();
//! let scene = Scene::new(Rect::new(Vec2::ZERO, Vec2::new(1.0, 1.0)), &positions)
//!     .with_scalars(&heights)
//!     .with_time(0.25);
//! let image = CpuRenderer::new().render(&scene, &Style::points(0.025), 320, 240)?;
//! assert_eq!(image.dimensions(), (320, 240));
//!
//! // The liquid look, same input.
//! let water = CpuRenderer::new().render(&scene, &Style::surface(0.05), 320, 240)?;
//! assert_eq!(water.dimensions(), (320, 240));
//! # Ok::<(), sph_render::RenderError>(())
//! ```
//!
//! On a GPU (or lavapipe) the same call through [`GpuRenderer`]:
//!
//! ```no_run
//! # use glam::Vec2;
//! # use sph_render::{GpuContext, GpuRenderer, Rect, Scene, Style};
//! # let positions = vec![Vec2::splat(0.5)];
//! let context = GpuContext::new()?; // RenderError::NoAdapter says what to install
//! println!("adapter: {}", context.adapter_description());
//! let mut renderer = GpuRenderer::new(&context);
//! let scene = Scene::new(Rect::new(Vec2::ZERO, Vec2::ONE), &positions);
//! let image = renderer.render(&scene, &Style::points(0.02), 1920, 1080)?;
//! image.save("frame.png").expect("writable");
//! # Ok::<(), sph_render::RenderError>(())
//! ```

mod colormap;
mod cpu;
mod error;
mod font;
mod frame;
mod gpu;
pub mod samples;
mod scene;

pub use colormap::{Colormap, LUT_SIZE, Range, lookup};
pub use cpu::CpuRenderer;
pub use error::RenderError;
pub use frame::Camera;
pub use gpu::{
    AdapterCandidate, DeviceParticles, DeviceScalar, GpuContext, GpuOptions, GpuRenderer,
    choose_presenter, present_plan, read_texture,
};
pub use image;
pub use scene::{Color, ColorBarSource, Mode, Rect, Scene, Style, SurfaceStyle, Wall};
pub use wgpu;
