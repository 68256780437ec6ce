//! The wgpu renderer: headless into an [`RgbaImage`] or into any texture view
//! (a window's surface texture), with adapter selection that works on real
//! GPUs, on lavapipe (software Vulkan) and on EGL/llvmpipe (GL).
//!
//! Passes, in order: (surface mode) splat every particle's kernel into an
//! `R16Float` field with additive blending; then into the target: clear to the
//! letterbox colour, world background, discs or the thresholded and shaded
//! field, walls (all scissored to the world rectangle), then the colour bar and
//! labels. One pipeline per shader file in `shaders/`.

use std::borrow::Cow;

use bytemuck::{Pod, Zeroable};
use image::RgbaImage;
use rayon::prelude::*;

use crate::RenderError;
use crate::colormap::Range;
use crate::frame::{Camera, Frame, OverlayRect, ScalarSource, Segment};
use crate::scene::{Mode, Scene, Style};

/// A pipeline's WGSL source: the shared prelude `shaders/common.wgsl` (bind
/// group, colour helpers), then the pipeline's own file.
macro_rules! pipeline_wgsl {
    ($name:literal) => {
        concat!(
            include_str!("../../../shaders/common.wgsl"),
            include_str!(concat!("../../../shaders/", $name, ".wgsl"))
        )
    };
}

const PARTICLES_WGSL: &str = pipeline_wgsl!("particles");
const SURFACE_SPLAT_WGSL: &str = pipeline_wgsl!("surface_splat");
const SURFACE_SHADE_WGSL: &str = pipeline_wgsl!("surface_shade");
const WALLS_WGSL: &str = pipeline_wgsl!("walls");
const OVERLAY_WGSL: &str = pipeline_wgsl!("overlay");
/// A compute pass over a simulation's device buffers: the prelude, then
/// `shaders/device_common.wgsl` (uniforms, bindings, the particle's scalar),
/// then the pass's own file.
macro_rules! device_wgsl {
    ($name:literal) => {
        concat!(
            include_str!("../../../shaders/common.wgsl"),
            include_str!("../../../shaders/device_common.wgsl"),
            include_str!(concat!("../../../shaders/", $name, ".wgsl"))
        )
    };
}

const DEVICE_RANGE_WGSL: &str = device_wgsl!("device_range");
const DEVICE_UNPACK_WGSL: &str = device_wgsl!("device_unpack");

/// Format of the density field: renderable and blendable on every adapter
/// (32-bit float blending is an optional feature).
const FIELD_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;
/// Format of the headless target.
const HEADLESS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// How to pick the adapter.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// Backends to search; `None` takes `WGPU_BACKEND` from the environment
    /// (e.g. `vulkan`, `gl`) or else all of them.
    pub backends: Option<wgpu::Backends>,
    /// Prefer a low-power adapter over a high-performance one.
    pub low_power: bool,
}

/// A wgpu instance, adapter, device and queue, made headless (no window).
#[derive(Debug)]
pub struct GpuContext {
    /// The instance the adapter came from.
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl GpuContext {
    /// Picks an adapter with default [`GpuOptions`] and creates a device.
    ///
    /// # Errors
    /// [`RenderError::NoAdapter`] (naming what to install) or [`RenderError::NoDevice`].
    pub fn new() -> Result<Self, RenderError> {
        Self::with_options(&GpuOptions::default())
    }

    /// Picks an adapter as `options` say and creates a device with the
    /// adapter's own limits.
    ///
    /// # Errors
    /// [`RenderError::NoAdapter`] (naming what to install) or [`RenderError::NoDevice`].
    pub fn with_options(options: &GpuOptions) -> Result<Self, RenderError> {
        pollster::block_on(Self::create(options))
    }

    async fn create(options: &GpuOptions) -> Result<Self, RenderError> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if let Some(backends) = options.backends {
            descriptor.backends = backends;
        }
        let backends = descriptor.backends;
        let instance = wgpu::Instance::new(descriptor);
        let requested = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: if options.low_power {
                    wgpu::PowerPreference::LowPower
                } else {
                    wgpu::PowerPreference::HighPerformance
                },
                force_fallback_adapter: false,
                compatible_surface: None,
                apply_limit_buckets: false,
            })
            .await;
        let adapter = match requested {
            Ok(adapter) => adapter,
            Err(_) => instance
                .enumerate_adapters(backends)
                .await
                .into_iter()
                .next()
                .ok_or_else(|| RenderError::NoAdapter {
                    backends: format!("{backends:?}"),
                })?,
        };
        let (device, queue) = request_device(&adapter).await?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// A context for drawing into a window: for each set of backends in
    /// turn ([`present_plan`]: those of `options` or `WGPU_BACKEND`, then GL
    /// alone), an instance that knows the window's display (GL needs it to
    /// present), the window's surface, and the best adapter that can present
    /// to it ([`choose_presenter`]). Returns the context and the surface,
    /// unconfigured.
    ///
    /// `display` is the window system's connection (winit's
    /// `OwnedDisplayHandle`), `window` the window (e.g. an `Arc<Window>`).
    ///
    /// # Errors
    /// [`RenderError::NoPresenter`] (listing each adapter and why it was not
    /// taken, and naming what to install) or [`RenderError::NoDevice`].
    pub fn for_window<D, W>(
        options: &GpuOptions,
        display: D,
        window: W,
    ) -> Result<(Self, wgpu::Surface<'static>), RenderError>
    where
        D: wgpu::rwh::HasDisplayHandle + std::fmt::Debug + Clone + Send + Sync + 'static,
        W: Into<wgpu::SurfaceTarget<'static>> + Clone,
    {
        pollster::block_on(Self::create_for_window(options, display, window))
    }

    async fn create_for_window<D, W>(
        options: &GpuOptions,
        display: D,
        window: W,
    ) -> Result<(Self, wgpu::Surface<'static>), RenderError>
    where
        D: wgpu::rwh::HasDisplayHandle + std::fmt::Debug + Clone + Send + Sync + 'static,
        W: Into<wgpu::SurfaceTarget<'static>> + Clone,
    {
        let from_env = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let first = options.backends.unwrap_or(from_env.backends);
        let mut tried = Vec::new();
        for backends in present_plan(first) {
            let mut descriptor = wgpu::InstanceDescriptor::new_with_display_handle_from_env(
                Box::new(display.clone()),
            );
            descriptor.backends = backends;
            let instance = wgpu::Instance::new(descriptor);
            let surface = match instance.create_surface(window.clone()) {
                Ok(surface) => surface,
                Err(e) => {
                    // wgpu ends this one with the (empty) map of backend errors.
                    let reason = e.to_string();
                    let reason = reason.trim_end_matches(": {}");
                    tried.push(format!(
                        "{}: no surface ({reason})",
                        backend_names(backends)
                    ));
                    continue;
                }
            };
            let adapters = instance.enumerate_adapters(backends).await;
            let candidates: Vec<AdapterCandidate> = adapters
                .iter()
                .map(|a| AdapterCandidate::new(&a.get_info(), a.is_surface_supported(&surface)))
                .collect();
            let Some(index) = choose_presenter(&candidates, options.low_power) else {
                tried.push(format!(
                    "{}: {}",
                    backend_names(backends),
                    describe_candidates(&candidates)
                ));
                continue;
            };
            let adapter = adapters
                .into_iter()
                .nth(index)
                .expect("chosen from the list");
            let (device, queue) = request_device(&adapter).await?;
            let context = Self {
                instance,
                adapter,
                device,
                queue,
            };
            return Ok((context, surface));
        }
        Err(RenderError::NoPresenter {
            tried: tried.join("; "),
        })
    }

    /// A one-line description of the adapter: name, backend, device type, driver.
    pub fn adapter_description(&self) -> String {
        let info = self.adapter.get_info();
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            info.name, info.backend, info.device_type, info.driver, info.driver_info
        )
    }
}

/// A device with the adapter's own limits.
async fn request_device(
    adapter: &wgpu::Adapter,
) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("sph-render"),
            required_limits: adapter.limits(),
            ..Default::default()
        })
        .await
        .map_err(|e| RenderError::NoDevice {
            adapter: adapter.get_info().name,
            reason: e.to_string(),
        })
}

/// The backend sets [`GpuContext::for_window`] tries, in order: `first`,
/// then GL alone when `first` is not GL alone (EGL/llvmpipe presents where
/// no Vulkan driver is installed; a GL adapter found beside another backend
/// is tried again on its own instance).
pub fn present_plan(first: wgpu::Backends) -> Vec<wgpu::Backends> {
    let mut plan = vec![first];
    if first != wgpu::Backends::GL {
        plan.push(wgpu::Backends::GL);
    }
    plan
}

fn backend_names(backends: wgpu::Backends) -> String {
    if backends == wgpu::Backends::all() {
        return "all backends".into();
    }
    let names: Vec<&str> = [
        (wgpu::Backends::VULKAN, "Vulkan"),
        (wgpu::Backends::GL, "GL"),
        (wgpu::Backends::METAL, "Metal"),
        (wgpu::Backends::DX12, "DX12"),
        (wgpu::Backends::BROWSER_WEBGPU, "WebGPU"),
    ]
    .into_iter()
    .filter(|(b, _)| backends.contains(*b))
    .map(|(_, name)| name)
    .collect();
    if names.is_empty() {
        "no backend".into()
    } else {
        names.join("+")
    }
}

/// What [`choose_presenter`] knows of an adapter.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterCandidate {
    /// The adapter's name (e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`).
    pub name: String,
    /// Its backend.
    pub backend: wgpu::Backend,
    /// Its device type.
    pub device_type: wgpu::DeviceType,
    /// Whether it can present to the window's surface.
    pub presents: bool,
}

impl AdapterCandidate {
    /// The candidate of an adapter.
    pub fn new(info: &wgpu::AdapterInfo, presents: bool) -> Self {
        Self {
            name: info.name.clone(),
            backend: info.backend,
            device_type: info.device_type,
            presents,
        }
    }

    /// A software rasteriser (lavapipe, llvmpipe, SwiftShader, WARP).
    pub fn is_software(&self) -> bool {
        let name = self.name.to_ascii_lowercase();
        self.device_type == wgpu::DeviceType::Cpu
            || ["llvmpipe", "lavapipe", "softpipe", "swiftshader", "warp"]
                .iter()
                .any(|s| name.contains(s))
    }
}

/// The adapter to draw into a window with: among those that can present,
/// a discrete GPU, then an integrated one (the other way round with
/// `low_power`), then a virtual one, then any other, software last; the
/// listing order (Vulkan before GL) among equals. `None` when none presents.
pub fn choose_presenter(candidates: &[AdapterCandidate], low_power: bool) -> Option<usize> {
    let rank = |c: &AdapterCandidate| {
        if c.is_software() {
            return 4;
        }
        match c.device_type {
            wgpu::DeviceType::DiscreteGpu => u8::from(low_power),
            wgpu::DeviceType::IntegratedGpu => u8::from(!low_power),
            wgpu::DeviceType::VirtualGpu => 2,
            _ => 3,
        }
    };
    candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.presents)
        .min_by_key(|(i, c)| (rank(c), *i))
        .map(|(i, _)| i)
}

/// `llvmpipe (Gl, Cpu): cannot present; …`, or `no adapter`.
fn describe_candidates(candidates: &[AdapterCandidate]) -> String {
    if candidates.is_empty() {
        return "no adapter".into();
    }
    candidates
        .iter()
        .map(|c| {
            format!(
                "{} ({:?}, {:?}){}",
                c.name,
                c.backend,
                c.device_type,
                if c.presents { "" } else { ": cannot present" }
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Uniforms of every pipeline: layout shared with the `Globals` struct of the shaders.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Globals {
    target_size: [f32; 2],
    world_min: [f32; 2],
    world_max: [f32; 2],
    offset: [f32; 2],
    scale: f32,
    point_radius: f32,
    kernel_radius: f32,
    kernel_amplitude: f32,
    range_min: f32,
    range_inv_span: f32,
    use_lut: u32,
    output_linear: u32,
    threshold: f32,
    depth_pixels: f32,
    rim_pixels: f32,
    wall_half_width: f32,
    particle_color: [f32; 4],
    shallow: [f32; 4],
    deep: [f32; 4],
    highlight: [f32; 4],
}

struct Pipelines {
    format: wgpu::TextureFormat,
    particles: wgpu::RenderPipeline,
    shade: wgpu::RenderPipeline,
    walls: wgpu::RenderPipeline,
    overlay: wgpu::RenderPipeline,
}

/// A buffer that grows to the largest upload it has seen.
struct Growable {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: Option<wgpu::Buffer>,
}

impl Growable {
    fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            label,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            buffer: None,
        }
    }

    /// The buffer, grown to at least `bytes` (contents undefined after growth).
    fn reserve(&mut self, device: &wgpu::Device, bytes: u64) -> &wgpu::Buffer {
        let needed = bytes.max(256);
        if self.buffer.as_ref().is_none_or(|b| b.size() < needed) {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: needed.next_power_of_two(),
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        self.buffer.as_ref().expect("allocated above")
    }

    fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        bytes: &[u8],
    ) -> &wgpu::Buffer {
        let buffer = self.reserve(device, bytes.len() as u64);
        if !bytes.is_empty() {
            queue.write_buffer(buffer, 0, bytes);
        }
        buffer
    }
}

/// A texture kept between frames of the same size.
struct SizedTexture {
    size: (u32, u32),
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// Which per-particle value of [`DeviceParticles`] colours the particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceScalar {
    /// The speed `|v|`, from the velocity in the state buffer.
    Speed,
    /// The density, the fluid buffer's first component.
    Density,
    /// The pressure, the fluid buffer's second component.
    Pressure,
}

impl DeviceScalar {
    /// The code of `device_range.wgsl`'s `params.scalar`.
    fn code(self) -> u32 {
        match self {
            Self::Speed => 1,
            Self::Density => 2,
            Self::Pressure => 3,
        }
    }

    fn needs_fluid(self) -> bool {
        !matches!(self, Self::Speed)
    }
}

/// Particles whose data live in buffers of the renderer's own device (e.g.
/// a GPU simulation's), drawn without reading them back
/// ([`GpuRenderer::render_from_device`], [`GpuRenderer::render_to_view_from_device`]).
///
/// Layouts, in 4-byte floats, one record per particle in the same order:
/// `state` holds `[x, y, vx, vy]` (world units and world units per second),
/// `fluid` holds `[density, pressure, _, _]`. Both must have
/// [`wgpu::BufferUsages::STORAGE`] and at least `16 × count` bytes. A
/// particle with a non-finite position is not drawn; a non-finite scalar
/// draws as the range minimum, as with slices.
#[derive(Debug, Clone, Copy)]
pub struct DeviceParticles<'a> {
    /// Positions and velocities.
    pub state: &'a wgpu::Buffer,
    /// Densities and pressures; needed for [`DeviceScalar::Density`] and
    /// [`DeviceScalar::Pressure`].
    pub fluid: Option<&'a wgpu::Buffer>,
    /// Number of particles.
    pub count: u32,
    /// The colouring scalar; `None` draws every particle in
    /// [`Style::particle_color`].
    pub scalar: Option<DeviceScalar>,
}

impl DeviceParticles<'_> {
    fn check(&self) -> Result<(), RenderError> {
        let needed = 16 * u64::from(self.count);
        let check = |what: &'static str, buffer: &wgpu::Buffer| {
            if !buffer.usage().contains(wgpu::BufferUsages::STORAGE) {
                return Err(RenderError::DeviceBuffer {
                    what,
                    reason: format!("it lacks STORAGE usage (it has {:?})", buffer.usage()),
                });
            }
            if buffer.size() < needed {
                return Err(RenderError::DeviceBuffer {
                    what,
                    reason: format!(
                        "it has {} bytes, {} particles need {needed}",
                        buffer.size(),
                        self.count
                    ),
                });
            }
            Ok(())
        };
        check("state", self.state)?;
        match (self.fluid, self.scalar) {
            (Some(fluid), _) => check("fluid", fluid),
            (None, Some(scalar)) if scalar.needs_fluid() => Err(RenderError::DeviceBuffer {
                what: "fluid",
                reason: format!("colouring by {scalar:?} needs the fluid buffer, none was given"),
            }),
            (None, _) => Ok(()),
        }
    }
}

/// Uniforms of the compute passes `device_range.wgsl` and `device_unpack.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct DeviceParams {
    count: u32,
    scalar: u32,
    /// 0: the range is `range_min` (resolved on the CPU); 1: automatic; 2: symmetric.
    mode: u32,
    _pad0: u32,
    park: [f32; 2],
    range_min: f32,
    _pad1: f32,
}

/// Bytes of the extent buffer: two order keys, then the resolved
/// `range_min` and `range_inv_span`.
const EXTENT_BYTES: u64 = 16;
/// The extent buffer before a reduction: no value seen.
const EXTENT_EMPTY: [u32; 4] = [u32::MAX, 0, 0, 0];

/// The value of an order key of `device_range.wgsl` (its `order_key` inverted).
fn key_value(key: u32) -> f32 {
    f32::from_bits(if key & 0x8000_0000 != 0 {
        key & 0x7fff_ffff
    } else {
        !key
    })
}

/// The extent `[lo, hi]` the keys hold, or `None` when no finite value was seen.
fn extent_of(keys: [u32; 2]) -> Option<[f32; 2]> {
    let [lo, hi] = keys;
    (lo <= hi).then(|| [key_value(lo), key_value(hi)])
}

/// The compute side of drawing from device buffers, made on first use.
struct DevicePasses {
    layout: wgpu::BindGroupLayout,
    range: wgpu::ComputePipeline,
    unpack: wgpu::ComputePipeline,
    params: wgpu::Buffer,
    extent: wgpu::Buffer,
    /// The extent read back at once (headless frames, a viewer's first).
    extent_now: wgpu::Buffer,
    /// The extent read back without waiting, for the next frame's labels.
    extent_later: wgpu::Buffer,
    /// A read of `extent_later` in flight: for which scalar, and its state
    /// (0 waiting, 1 mapped, 2 failed).
    pending: Option<(DeviceScalar, std::sync::Arc<std::sync::atomic::AtomicU8>)>,
    /// The last extent read, and of which scalar.
    last: Option<(DeviceScalar, Option<[f32; 2]>)>,
    instances: Growable,
}

impl DevicePasses {
    fn new(device: &wgpu::Device) -> Self {
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sph-render device particles"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ..uniform_entry(2)
                },
                storage(3, true),
                storage(4, true),
                storage(5, false),
                storage(6, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sph-render device particles"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let compute = |label, source: &str| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(source)),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some("cs_main"),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let buffer = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let readback = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
        Self {
            range: compute("device_range.wgsl", DEVICE_RANGE_WGSL),
            unpack: compute("device_unpack.wgsl", DEVICE_UNPACK_WGSL),
            layout,
            params: buffer(
                "sph-render device params",
                size_of::<DeviceParams>() as u64,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            extent: buffer(
                "sph-render scalar extent",
                EXTENT_BYTES,
                wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
            ),
            extent_now: buffer("sph-render scalar extent readback", 8, readback),
            extent_later: buffer("sph-render scalar extent readback (async)", 8, readback),
            pending: None,
            last: None,
            instances: Growable::new(
                "sph-render device instances",
                wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE,
            ),
        }
    }
}

/// Draws a [`Scene`] with wgpu: headless with [`GpuRenderer::render`], into a
/// window with [`GpuRenderer::render_to_view`]. Draws the picture
/// [`CpuRenderer`](crate::CpuRenderer) draws.
pub struct GpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    globals: wgpu::Buffer,
    luts: wgpu::Buffer,
    globals_bind_group: wgpu::BindGroup,
    field_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    shade_layout: wgpu::PipelineLayout,
    splat: wgpu::RenderPipeline,
    pipelines: Vec<Pipelines>,
    particles: Growable,
    segments: Growable,
    overlay: Growable,
    field: Option<(SizedTexture, wgpu::BindGroup)>,
    target: Option<SizedTexture>,
    readback: Option<wgpu::Buffer>,
    device_passes: Option<DevicePasses>,
}

/// Where a frame's particle instances come from.
#[derive(Clone, Copy)]
enum Instances<'a> {
    /// The scene's slices, packed on the CPU and uploaded.
    Scene(&'a Scene<'a>),
    /// Device buffers, packed by `device_unpack.wgsl`; `mode` as
    /// [`DeviceParams::mode`].
    Device(&'a DeviceParticles<'a>, u32),
}

impl std::fmt::Debug for GpuRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuRenderer").finish_non_exhaustive()
    }
}

fn vertex_layout<'a>(
    stride: u64,
    attributes: &'a [wgpu::VertexAttribute],
) -> wgpu::VertexBufferLayout<'a> {
    wgpu::VertexBufferLayout {
        array_stride: stride,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes,
    }
}

const PARTICLE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32];
const SPLAT_ATTRIBUTES: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![0 => Float32x2];
/// Explicit offsets: `Segment` pads `use_lut` so that `color` sits at 32.
const SEGMENT_ATTRIBUTES: [wgpu::VertexAttribute; 5] = [
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x2,
        offset: 0,
        shader_location: 0,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x2,
        offset: 8,
        shader_location: 1,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x2,
        offset: 16,
        shader_location: 2,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Uint32,
        offset: 24,
        shader_location: 3,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x4,
        offset: 32,
        shader_location: 4,
    },
];
const OVERLAY_ATTRIBUTES: [wgpu::VertexAttribute; 4] =
    wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Float32x4, 3 => Uint32];

/// Bytes per particle instance: position (2 × f32) and scalar (f32).
const PARTICLE_STRIDE: u64 = 12;

struct PipelineSpec<'a> {
    label: &'a str,
    source: &'a str,
    layout: &'a wgpu::PipelineLayout,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    format: wgpu::TextureFormat,
    blend: wgpu::BlendState,
}

fn create_pipeline(device: &wgpu::Device, spec: &PipelineSpec<'_>) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(spec.label),
        source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(spec.source)),
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(spec.layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: spec.buffers,
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: spec.format,
                blend: Some(spec.blend),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

impl GpuRenderer {
    /// A renderer on the context's device.
    pub fn new(context: &GpuContext) -> Self {
        Self::from_device(context.device.clone(), context.queue.clone())
    }

    /// A renderer on a device the caller made (e.g. a viewer that created it
    /// for its window surface).
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue) -> Self {
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sph-render globals"),
            size: size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let luts = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sph-render colormaps"),
            size: (2 * crate::colormap::LUT_SIZE * 16) as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sph-render globals"),
            entries: &[uniform_entry(0), uniform_entry(1)],
        });
        let globals_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sph-render globals"),
            layout: &globals_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: luts.as_entire_binding(),
                },
            ],
        });
        let field_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sph-render field"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sph-render"),
            bind_group_layouts: &[Some(&globals_layout)],
            immediate_size: 0,
        });
        let shade_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sph-render shade"),
            bind_group_layouts: &[Some(&globals_layout), Some(&field_layout)],
            immediate_size: 0,
        });
        let additive = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        let splat = create_pipeline(
            &device,
            &PipelineSpec {
                label: "surface_splat.wgsl",
                source: SURFACE_SPLAT_WGSL,
                layout: &pipeline_layout,
                buffers: &[Some(vertex_layout(PARTICLE_STRIDE, &SPLAT_ATTRIBUTES))],
                format: FIELD_FORMAT,
                blend: wgpu::BlendState {
                    color: additive,
                    alpha: additive,
                },
            },
        );
        Self {
            device,
            queue,
            globals,
            luts,
            globals_bind_group,
            field_layout,
            pipeline_layout,
            shade_layout,
            splat,
            pipelines: Vec::new(),
            particles: Growable::new("sph-render particles", wgpu::BufferUsages::VERTEX),
            segments: Growable::new("sph-render walls", wgpu::BufferUsages::VERTEX),
            overlay: Growable::new("sph-render overlay", wgpu::BufferUsages::VERTEX),
            field: None,
            target: None,
            readback: None,
            device_passes: None,
        }
    }

    /// The device this renderer draws with.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The pipelines for `format`, built on first use.
    fn pipelines_index(&mut self, format: wgpu::TextureFormat) -> Result<usize, RenderError> {
        use wgpu::TextureFormat as F;
        if !matches!(
            format,
            F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Bgra8UnormSrgb
        ) {
            return Err(RenderError::UnsupportedFormat {
                format: format!("{format:?}"),
            });
        }
        if let Some(i) = self.pipelines.iter().position(|p| p.format == format) {
            return Ok(i);
        }
        let blend = wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING;
        let make = |label, source, layout, buffers: &[Option<wgpu::VertexBufferLayout<'_>>]| {
            create_pipeline(
                &self.device,
                &PipelineSpec {
                    label,
                    source,
                    layout,
                    buffers,
                    format,
                    blend,
                },
            )
        };
        let pipelines = Pipelines {
            format,
            particles: make(
                "particles.wgsl",
                PARTICLES_WGSL,
                &self.pipeline_layout,
                &[Some(vertex_layout(PARTICLE_STRIDE, &PARTICLE_ATTRIBUTES))],
            ),
            shade: make(
                "surface_shade.wgsl",
                SURFACE_SHADE_WGSL,
                &self.shade_layout,
                &[],
            ),
            walls: make(
                "walls.wgsl",
                WALLS_WGSL,
                &self.pipeline_layout,
                &[Some(vertex_layout(
                    size_of::<Segment>() as u64,
                    &SEGMENT_ATTRIBUTES,
                ))],
            ),
            overlay: make(
                "overlay.wgsl",
                OVERLAY_WGSL,
                &self.pipeline_layout,
                &[Some(vertex_layout(
                    size_of::<OverlayRect>() as u64,
                    &OVERLAY_ATTRIBUTES,
                ))],
            ),
        };
        self.pipelines.push(pipelines);
        Ok(self.pipelines.len() - 1)
    }

    fn max_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// Renders `scene` at `width`×`height` and reads the image back.
    ///
    /// # Errors
    /// Invalid input as for [`CpuRenderer::render`](crate::CpuRenderer::render),
    /// [`RenderError::Readback`] if mapping the result fails.
    pub fn render(
        &mut self,
        scene: &Scene<'_>,
        style: &Style,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        let frame = Frame::prepare(scene, style, width, height, self.max_side())?;
        self.render_headless(&frame, Instances::Scene(scene))
    }

    /// Renders particles that live in device buffers of this renderer's
    /// device (`particles`, e.g. a GPU simulation's) with the walls, world
    /// and time of `scene` (whose own positions and scalars are not drawn),
    /// and reads the image back: the picture [`GpuRenderer::render`] draws
    /// of the same particles given as slices. An automatic or symmetric
    /// range is found on the device (the particles are not read back; the
    /// range's two values are, for the colour bar).
    ///
    /// # Errors
    /// As for [`GpuRenderer::render`], and [`RenderError::DeviceBuffer`]
    /// for a buffer too small or without `STORAGE` usage.
    pub fn render_from_device(
        &mut self,
        scene: &Scene<'_>,
        particles: &DeviceParticles<'_>,
        style: &Style,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        particles.check()?;
        let extent = if needs_extent(style, particles) {
            self.extent_now(particles)?
        } else {
            None
        };
        let frame = self.device_frame(scene, particles, style, width, height, extent)?;
        self.render_headless(&frame, Instances::Device(particles, 0))
    }

    /// Renders particles that live in device buffers of this renderer's
    /// device into `view`, as [`GpuRenderer::render_to_view`] renders
    /// slices, and submits the work; the caller presents. Returns the
    /// frame's camera (for mapping the pointer into the world).
    ///
    /// Nothing is read back per frame: an automatic or symmetric range is
    /// found and applied on the device; only its two values are read, without
    /// waiting, for the colour bar's labels, which therefore show the range
    /// of a frame or two before (the first frame, and the first after the
    /// scalar changes, wait for theirs).
    ///
    /// # Errors
    /// As for [`GpuRenderer::render_to_view`] and [`RenderError::DeviceBuffer`].
    #[allow(clippy::too_many_arguments)]
    pub fn render_to_view_from_device(
        &mut self,
        view: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        width: u32,
        height: u32,
        scene: &Scene<'_>,
        particles: &DeviceParticles<'_>,
        style: &Style,
    ) -> Result<Camera, RenderError> {
        particles.check()?;
        self.collect_extent();
        let scalar = particles.scalar.filter(|_| needs_extent(style, particles));
        let extent = match scalar {
            Some(scalar) => {
                let last = self
                    .device_passes
                    .as_ref()
                    .and_then(|p| p.last)
                    .filter(|(s, _)| *s == scalar);
                match last {
                    Some((_, extent)) => extent,
                    None => self.extent_now(particles)?,
                }
            }
            None => None,
        };
        let frame = self.device_frame(scene, particles, style, width, height, extent)?;
        let mode = match (scalar, style.range) {
            (None, _) | (Some(_), Range::Fixed { .. }) => 0,
            (Some(_), Range::Auto) => 1,
            (Some(_), Range::Symmetric) => 2,
        };
        let mut encoder = self.encode(&frame, Instances::Device(particles, mode), view, format)?;
        let passes = self.device_passes.as_mut().expect("made by encode");
        let read = scalar.filter(|_| passes.pending.is_none() && particles.count > 0);
        if read.is_some() {
            encoder.copy_buffer_to_buffer(&passes.extent, 0, &passes.extent_later, 0, 8);
        }
        self.queue.submit([encoder.finish()]);
        if let Some(scalar) = read {
            let done = std::sync::Arc::new(std::sync::atomic::AtomicU8::new(0));
            let flag = done.clone();
            passes
                .extent_later
                .slice(..)
                .map_async(wgpu::MapMode::Read, move |result| {
                    flag.store(
                        if result.is_ok() { 1 } else { 2 },
                        std::sync::atomic::Ordering::Release,
                    );
                });
            passes.pending = Some((scalar, done));
        }
        Ok(Camera::of(&frame))
    }

    /// The frame of device particles, with the range from `extent`.
    fn device_frame(
        &self,
        scene: &Scene<'_>,
        particles: &DeviceParticles<'_>,
        style: &Style,
        width: u32,
        height: u32,
        extent: Option<[f32; 2]>,
    ) -> Result<Frame, RenderError> {
        let values: &[f32] = match &extent {
            Some(e) => e,
            None => &[],
        };
        Frame::prepare_with(
            scene,
            style,
            width,
            height,
            self.max_side(),
            ScalarSource::Device {
                present: particles.scalar.is_some(),
                extent: values,
            },
        )
    }

    fn device_passes(&mut self) -> &mut DevicePasses {
        if self.device_passes.is_none() {
            self.device_passes = Some(DevicePasses::new(&self.device));
        }
        self.device_passes.as_mut().expect("made above")
    }

    /// Writes the compute passes' uniforms and makes their bind group.
    fn device_bind_group(
        &mut self,
        particles: &DeviceParticles<'_>,
        params: &DeviceParams,
    ) -> wgpu::BindGroup {
        let device = self.device.clone();
        let queue = self.queue.clone();
        let passes = self.device_passes();
        let instances = passes
            .instances
            .reserve(&device, 12 * u64::from(particles.count))
            .clone();
        queue.write_buffer(&passes.params, 0, bytemuck::bytes_of(params));
        queue.write_buffer(&passes.extent, 0, bytemuck::cast_slice(&EXTENT_EMPTY));
        let fluid = particles.fluid.unwrap_or(particles.state);
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sph-render device particles"),
            layout: &passes.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: passes.params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: particles.state.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: fluid.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 5,
                    resource: passes.extent.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: instances.as_entire_binding(),
                },
            ],
        })
    }

    /// The extent of the particles' scalar, reduced on the device and read
    /// back at once (two values).
    fn extent_now(
        &mut self,
        particles: &DeviceParticles<'_>,
    ) -> Result<Option<[f32; 2]>, RenderError> {
        let Some(scalar) = particles.scalar else {
            return Ok(None);
        };
        let params = DeviceParams {
            count: particles.count,
            scalar: scalar.code(),
            mode: 1,
            _pad0: 0,
            park: [0.0; 2],
            range_min: 0.0,
            _pad1: 0.0,
        };
        let bind_group = self.device_bind_group(particles, &params);
        let passes = self.device_passes.as_ref().expect("made above");
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sph-render scalar extent"),
            });
        dispatch(&mut encoder, &passes.range, &bind_group, particles.count);
        encoder.copy_buffer_to_buffer(&passes.extent, 0, &passes.extent_now, 0, 8);
        self.queue.submit([encoder.finish()]);
        let slice = passes.extent_now.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        receiver
            .recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let keys: [u32; 2] = {
            let mapped = slice
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            bytemuck::pod_read_unaligned(&mapped[..8])
        };
        passes.extent_now.unmap();
        let extent = extent_of(keys);
        self.device_passes().last = Some((scalar, extent));
        Ok(extent)
    }

    /// Takes the extent read without waiting, if it has arrived.
    fn collect_extent(&mut self) {
        let Some(passes) = self.device_passes.as_mut() else {
            return;
        };
        let Some((scalar, done)) = passes.pending.clone() else {
            return;
        };
        let _ = self.device.poll(wgpu::PollType::Poll);
        let extent = match done.load(std::sync::atomic::Ordering::Acquire) {
            0 => return,
            1 => passes
                .extent_later
                .slice(..)
                .get_mapped_range()
                .ok()
                .map(|mapped| extent_of(bytemuck::pod_read_unaligned(&mapped[..8]))),
            _ => None,
        };
        if let Some(extent) = extent {
            passes.last = Some((scalar, extent));
            passes.extent_later.unmap();
        }
        passes.pending = None;
    }

    /// Records the packing of device particles into the instance buffer
    /// (and, for `mode` ≠ 0, the range's reduction and its copy into the
    /// globals); returns the instance buffer.
    fn record_device(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &Frame,
        particles: &DeviceParticles<'_>,
        mode: u32,
    ) -> wgpu::Buffer {
        // Far enough beyond the world's lower left corner that no disc or
        // splat of a parked particle reaches the target.
        let margin =
            (frame.width + frame.height) as f32 + frame.point_radius + frame.kernel_radius + 4.0;
        let park = frame.world_min - glam::Vec2::splat(margin / frame.scale);
        let params = DeviceParams {
            count: particles.count,
            scalar: particles.scalar.map_or(0, DeviceScalar::code),
            mode,
            _pad0: 0,
            park: park.to_array(),
            range_min: frame.range_min,
            _pad1: 0.0,
        };
        let bind_group = self.device_bind_group(particles, &params);
        let passes = self.device_passes.as_ref().expect("made above");
        if particles.count > 0 {
            if mode != 0 {
                dispatch(encoder, &passes.range, &bind_group, particles.count);
            }
            dispatch(encoder, &passes.unpack, &bind_group, particles.count);
            if mode != 0 {
                encoder.copy_buffer_to_buffer(
                    &passes.extent,
                    8,
                    &self.globals,
                    std::mem::offset_of!(Globals, range_min) as u64,
                    8,
                );
            }
        }
        passes.instances.buffer.clone().expect("reserved above")
    }

    fn render_headless(
        &mut self,
        frame: &Frame,
        instances: Instances<'_>,
    ) -> Result<RgbaImage, RenderError> {
        let (width, height) = (frame.width, frame.height);
        if self
            .target
            .as_ref()
            .is_none_or(|t| t.size != (width, height))
        {
            let target = self.sized_texture(
                "sph-render target",
                (width, height),
                HEADLESS_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            );
            let padded = padded_bytes_per_row(width);
            self.readback = Some(self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("sph-render readback"),
                size: u64::from(padded) * u64::from(height),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }));
            self.target = Some(target);
        }
        let target = self.target.as_ref().expect("created above");
        let view = target.view.clone();
        let texture = target.texture.clone();
        let mut encoder = self.encode(frame, instances, &view, HEADLESS_FORMAT)?;
        let readback = self.readback.as_ref().expect("created with the target");
        let padded = padded_bytes_per_row(width);
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        read_image(&self.device, readback, width, height)
    }

    /// Renders `scene` into `view` (e.g. a window's surface texture) of the
    /// given `format` and size, and submits the work; the caller presents.
    ///
    /// The format must be 8-bit RGBA or BGRA, unorm or sRGB (for sRGB
    /// targets the shaders output linear values so the picture looks the same).
    ///
    /// # Errors
    /// Invalid input as for [`CpuRenderer::render`](crate::CpuRenderer::render),
    /// [`RenderError::UnsupportedFormat`].
    pub fn render_to_view(
        &mut self,
        view: &wgpu::TextureView,
        format: wgpu::TextureFormat,
        width: u32,
        height: u32,
        scene: &Scene<'_>,
        style: &Style,
    ) -> Result<(), RenderError> {
        let frame = Frame::prepare(scene, style, width, height, self.max_side())?;
        let encoder = self.encode(&frame, Instances::Scene(scene), view, format)?;
        self.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// A 2D texture of `size` pixels with its default view.
    fn sized_texture(
        &self,
        label: &str,
        size: (u32, u32),
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> SizedTexture {
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        SizedTexture {
            size,
            texture,
            view,
        }
    }

    fn field_view(&mut self, width: u32, height: u32) -> (wgpu::TextureView, wgpu::BindGroup) {
        if self
            .field
            .as_ref()
            .is_none_or(|(t, _)| t.size != (width, height))
        {
            let field = self.sized_texture(
                "sph-render density field",
                (width, height),
                FIELD_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("sph-render field"),
                layout: &self.field_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&field.view),
                }],
            });
            self.field = Some((field, bind_group));
        }
        let (texture, bind_group) = self.field.as_ref().expect("created above");
        (texture.view.clone(), bind_group.clone())
    }

    fn encode(
        &mut self,
        frame: &Frame,
        instances: Instances<'_>,
        view: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> Result<wgpu::CommandEncoder, RenderError> {
        let index = self.pipelines_index(format)?;
        let globals = Globals {
            target_size: [frame.width as f32, frame.height as f32],
            world_min: frame.world_min.to_array(),
            world_max: frame.world_max.to_array(),
            offset: frame.offset.to_array(),
            scale: frame.scale,
            point_radius: frame.point_radius,
            kernel_radius: frame.kernel_radius,
            kernel_amplitude: frame.kernel_amplitude,
            range_min: frame.range_min,
            range_inv_span: frame.range_inv_span,
            use_lut: u32::from(frame.use_lut),
            output_linear: u32::from(format.is_srgb()),
            threshold: frame.threshold,
            depth_pixels: frame.depth_pixels,
            rim_pixels: frame.rim_pixels,
            wall_half_width: frame.wall_half_width,
            particle_color: frame.particle_color,
            shallow: frame.shallow,
            deep: frame.deep,
            highlight: frame.highlight,
        };
        self.queue
            .write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let mut luts = Vec::with_capacity(2 * crate::colormap::LUT_SIZE);
        luts.extend_from_slice(&frame.particle_lut);
        luts.extend_from_slice(&frame.wall_lut);
        self.queue
            .write_buffer(&self.luts, 0, bytemuck::cast_slice(&luts));

        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sph-render frame"),
            });
        let (particles, particle_count) = match instances {
            Instances::Scene(scene) => {
                // Non-finite particles are left out, as the CPU renderer skips them.
                let instances: Vec<[f32; 3]> = match scene.scalars {
                    Some(scalars) => scene
                        .positions
                        .par_iter()
                        .zip(scalars.par_iter())
                        .filter(|(p, _)| p.is_finite())
                        .map(|(p, &s)| [p.x, p.y, frame.sanitize(s)])
                        .collect(),
                    None => scene
                        .positions
                        .par_iter()
                        .filter(|p| p.is_finite())
                        .map(|p| [p.x, p.y, 0.0])
                        .collect(),
                };
                let buffer = self
                    .particles
                    .upload(&self.device, &self.queue, bytemuck::cast_slice(&instances))
                    .clone();
                (buffer, instances.len() as u32)
            }
            // Parked (non-finite) particles are drawn off the target.
            Instances::Device(particles, mode) => (
                self.record_device(&mut encoder, frame, particles, mode),
                particles.count,
            ),
        };
        let segments = self
            .segments
            .upload(
                &self.device,
                &self.queue,
                bytemuck::cast_slice(&frame.segments),
            )
            .clone();
        let mut rects = frame.under.clone();
        rects.extend_from_slice(&frame.over);
        let overlay = self
            .overlay
            .upload(&self.device, &self.queue, bytemuck::cast_slice(&rects))
            .clone();
        let under_bytes = (frame.under.len() * size_of::<OverlayRect>()) as u64;
        let rect_bytes = (rects.len() * size_of::<OverlayRect>()) as u64;

        let field =
            (frame.mode == Mode::Surface).then(|| self.field_view(frame.width, frame.height));
        let [x0, y0, x1, y1] = frame.viewport;
        if let Some((field_view, _)) = &field {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sph-render splat"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: field_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            pass.set_scissor_rect(x0, y0, x1 - x0, y1 - y0);
            if particle_count > 0 {
                pass.set_pipeline(&self.splat);
                pass.set_bind_group(0, &self.globals_bind_group, &[]);
                pass.set_vertex_buffer(
                    0,
                    particles.slice(..u64::from(particle_count) * PARTICLE_STRIDE),
                );
                pass.draw(0..6, 0..particle_count);
            }
        }
        let pipelines = &self.pipelines[index];
        let clear = frame.letterbox;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("sph-render composite"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear_color(clear, format.is_srgb())),
                    store: wgpu::StoreOp::Store,
                },
            })],
            ..Default::default()
        });
        pass.set_bind_group(0, &self.globals_bind_group, &[]);
        if under_bytes > 0 {
            pass.set_pipeline(&pipelines.overlay);
            pass.set_vertex_buffer(0, overlay.slice(..under_bytes));
            pass.draw(0..6, 0..frame.under.len() as u32);
        }
        pass.set_scissor_rect(x0, y0, x1 - x0, y1 - y0);
        match &field {
            Some((_, field_bind_group)) => {
                pass.set_pipeline(&pipelines.shade);
                pass.set_bind_group(1, field_bind_group, &[]);
                pass.draw(0..3, 0..1);
            }
            None if particle_count > 0 => {
                pass.set_pipeline(&pipelines.particles);
                pass.set_vertex_buffer(
                    0,
                    particles.slice(..u64::from(particle_count) * PARTICLE_STRIDE),
                );
                pass.draw(0..6, 0..particle_count);
            }
            None => {}
        }
        if !frame.segments.is_empty() {
            pass.set_pipeline(&pipelines.walls);
            pass.set_vertex_buffer(
                0,
                segments.slice(..(frame.segments.len() * size_of::<Segment>()) as u64),
            );
            pass.draw(0..6, 0..frame.segments.len() as u32);
        }
        pass.set_scissor_rect(0, 0, frame.width, frame.height);
        if rect_bytes > under_bytes {
            pass.set_pipeline(&pipelines.overlay);
            pass.set_vertex_buffer(0, overlay.slice(under_bytes..rect_bytes));
            pass.draw(0..6, 0..frame.over.len() as u32);
        }
        drop(pass);
        Ok(encoder)
    }
}

/// Whether drawing `particles` with `style` needs the extent of their scalar.
fn needs_extent(style: &Style, particles: &DeviceParticles<'_>) -> bool {
    particles.scalar.is_some() && !matches!(style.range, Range::Fixed { .. })
}

/// One compute pass of `pipeline` over `count` particles: workgroups of 64
/// in rows of at most 65535 (the shaders' particle index).
fn dispatch(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    bind_group: &wgpu::BindGroup,
    count: u32,
) {
    const ROW: u32 = 65535;
    let groups = count.div_ceil(64);
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some("sph-render device particles"),
        timestamp_writes: None,
    });
    pass.set_pipeline(pipeline);
    pass.set_bind_group(0, bind_group, &[]);
    pass.dispatch_workgroups(groups.min(ROW), groups.div_ceil(ROW), 1);
}

/// The clear colour as the attachment stores it (linear for sRGB targets).
fn clear_color(c: [f32; 4], linear: bool) -> wgpu::Color {
    let channel = |v: f32| {
        let v = f64::from(v);
        if linear {
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        } else {
            v
        }
    };
    wgpu::Color {
        r: channel(c[0]),
        g: channel(c[1]),
        b: channel(c[2]),
        a: f64::from(c[3]),
    }
}

/// Bytes per row of the readback buffer: `4 × width` rounded up to wgpu's
/// 256-byte copy alignment.
pub(crate) fn padded_bytes_per_row(width: u32) -> u32 {
    let unpadded = 4 * width;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    unpadded.div_ceil(align) * align
}

/// Reads an 8-bit RGBA or BGRA texture (one with `COPY_SRC` usage: a
/// window-like target, a test's) back from the device as an RGBA image, the
/// BGRA channels swapped into place.
///
/// # Errors
/// [`RenderError::Readback`] when the copy cannot be mapped, or the texture
/// is not 8-bit RGBA/BGRA.
pub fn read_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
) -> Result<RgbaImage, RenderError> {
    use wgpu::TextureFormat as F;
    let bgra = match texture.format() {
        F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
        F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
        other => {
            return Err(RenderError::Readback(format!(
                "a {other:?} texture (8-bit RGBA or BGRA only)"
            )));
        }
    };
    let (width, height) = (texture.width(), texture.height());
    let padded = padded_bytes_per_row(width);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("texture readback"),
        size: u64::from(padded) * u64::from(height),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    let mut image = read_image(device, &buffer, width, height)?;
    if bgra {
        for p in image.pixels_mut() {
            p.0.swap(0, 2);
        }
    }
    Ok(image)
}

fn read_image(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    width: u32,
    height: u32,
) -> Result<RgbaImage, RenderError> {
    let padded = padded_bytes_per_row(width) as usize;
    let size = padded as u64 * u64::from(height);
    let slice = buffer.slice(..size);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        // The receiver waits below; a send can only fail if it is gone.
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| RenderError::Readback(e.to_string()))?
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let row = 4 * width as usize;
    let mut pixels = vec![0u8; row * height as usize];
    {
        let mapped = slice
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        for (dst, src) in pixels
            .chunks_exact_mut(row)
            .zip(mapped.chunks_exact(padded))
        {
            dst.copy_from_slice(&src[..row]);
        }
    }
    buffer.unmap();
    RgbaImage::from_raw(width, height, pixels)
        .ok_or_else(|| RenderError::Readback("image size mismatch".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_padded_to_the_copy_alignment() {
        assert_eq!(padded_bytes_per_row(64), 256);
        assert_eq!(padded_bytes_per_row(65), 512);
        assert_eq!(padded_bytes_per_row(1920), 7680);
        assert_eq!(padded_bytes_per_row(1), 256);
    }

    /// `order_key` of `device_range.wgsl`, restated.
    fn order_key(x: f32) -> u32 {
        let bits = if x == 0.0 { 0 } else { x.to_bits() };
        if bits & 0x8000_0000 != 0 {
            !bits
        } else {
            bits | 0x8000_0000
        }
    }

    #[test]
    fn order_keys_sort_as_the_floats_and_invert() {
        let values = [
            -f32::MAX,
            -1e3,
            -1.0,
            -1e-40,
            -0.0,
            0.0,
            1e-40,
            1.0,
            2.5,
            f32::MAX,
        ];
        for pair in values.windows(2) {
            assert!(order_key(pair[0]) <= order_key(pair[1]), "{pair:?}");
        }
        for v in values {
            let back = key_value(order_key(v));
            assert_eq!(back, v);
            assert!(v != 0.0 || back.is_sign_positive(), "-0 counts as +0");
        }
        assert_eq!(extent_of(EXTENT_EMPTY[..2].try_into().unwrap()), None);
        assert_eq!(
            extent_of([order_key(-2.0), order_key(3.0)]),
            Some([-2.0, 3.0])
        );
    }

    fn candidate(
        name: &str,
        backend: wgpu::Backend,
        kind: wgpu::DeviceType,
        presents: bool,
    ) -> AdapterCandidate {
        AdapterCandidate {
            name: name.into(),
            backend,
            device_type: kind,
            presents,
        }
    }

    /// The machine of the report: GL/llvmpipe only. Without the display
    /// handle its adapter could not present; with it, it is taken.
    #[test]
    fn the_presenter_is_the_best_adapter_that_can_present() {
        use wgpu::{Backend, DeviceType};
        let llvmpipe = |presents| {
            candidate(
                "llvmpipe (LLVM 15.0.6, 256 bits)",
                Backend::Gl,
                DeviceType::Cpu,
                presents,
            )
        };
        assert_eq!(choose_presenter(&[llvmpipe(false)], false), None);
        assert_eq!(choose_presenter(&[llvmpipe(true)], false), Some(0));
        assert_eq!(choose_presenter(&[], false), None);
        let machine = [
            candidate(
                "llvmpipe (LLVM 15.0.6, 256 bits)",
                Backend::Vulkan,
                DeviceType::Cpu,
                true,
            ),
            candidate(
                "Intel(R) UHD Graphics",
                Backend::Vulkan,
                DeviceType::IntegratedGpu,
                true,
            ),
            candidate(
                "NVIDIA GeForce RTX 4070",
                Backend::Vulkan,
                DeviceType::DiscreteGpu,
                false,
            ),
            candidate(
                "NVIDIA GeForce RTX 4070",
                Backend::Gl,
                DeviceType::DiscreteGpu,
                true,
            ),
            candidate(
                "Intel(R) UHD Graphics",
                Backend::Gl,
                DeviceType::IntegratedGpu,
                true,
            ),
        ];
        assert_eq!(
            choose_presenter(&machine, false),
            Some(3),
            "the discrete GPU that presents"
        );
        assert_eq!(
            choose_presenter(&machine, true),
            Some(1),
            "low power: integrated, Vulkan first"
        );
        let software = [
            candidate("llvmpipe", Backend::Gl, DeviceType::Other, true),
            candidate("lavapipe", Backend::Vulkan, DeviceType::Cpu, true),
        ];
        assert_eq!(
            choose_presenter(&software, false),
            Some(0),
            "listing order among software"
        );
        assert!(software[0].is_software(), "by name on GL");
    }

    #[test]
    fn the_plan_tries_gl_alone_after_the_requested_backends() {
        use wgpu::Backends;
        assert_eq!(
            present_plan(Backends::all()),
            vec![Backends::all(), Backends::GL]
        );
        assert_eq!(
            present_plan(Backends::VULKAN),
            vec![Backends::VULKAN, Backends::GL]
        );
        assert_eq!(present_plan(Backends::GL), vec![Backends::GL]);
        assert_eq!(backend_names(Backends::VULKAN | Backends::GL), "Vulkan+GL");
        assert_eq!(backend_names(Backends::all()), "all backends");
    }

    /// What a user without a presenting driver reads: what was found, what
    /// to install, what to try.
    #[test]
    fn no_presenter_names_the_package_and_the_variable() {
        let tried = format!(
            "all backends: {}; GL: no adapter",
            describe_candidates(&[candidate(
                "llvmpipe (LLVM 15.0.6, 256 bits)",
                wgpu::Backend::Gl,
                wgpu::DeviceType::Cpu,
                false
            )])
        );
        let message = RenderError::NoPresenter { tried }.to_string();
        for needle in [
            "llvmpipe (LLVM 15.0.6, 256 bits) (Gl, Cpu): cannot present",
            "GL: no adapter",
            "apt-get install -y mesa-vulkan-drivers",
            "WGPU_BACKEND=gl",
            "DISPLAY",
        ] {
            assert!(
                message.contains(needle),
                "{needle:?} missing from: {message}"
            );
        }
    }

    #[test]
    fn device_params_match_the_wgsl_layout() {
        // u32 × 4, vec2 at 16, two f32: 32 bytes; the range the unpack
        // pass writes lands on `Globals.range_min` and `range_inv_span`.
        assert_eq!(size_of::<DeviceParams>(), 32);
        assert_eq!(std::mem::offset_of!(DeviceParams, park), 16);
        assert_eq!(std::mem::offset_of!(Globals, range_min), 48);
        assert_eq!(std::mem::offset_of!(Globals, range_inv_span), 52);
    }

    #[test]
    fn globals_match_the_wgsl_layout() {
        // 4 vec2 + 12 scalars + 4 vec4 (offset 80, 16-aligned).
        assert_eq!(size_of::<Globals>(), 144);
        assert_eq!(size_of::<Segment>(), 48);
        assert_eq!(size_of::<OverlayRect>(), 48);
        assert_eq!(
            std::mem::offset_of!(Segment, color),
            SEGMENT_ATTRIBUTES[4].offset as usize
        );
        assert_eq!(
            std::mem::offset_of!(OverlayRect, lut),
            OVERLAY_ATTRIBUTES[3].offset as usize
        );
    }
}
