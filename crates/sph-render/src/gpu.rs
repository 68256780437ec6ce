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
use crate::frame::{Frame, OverlayRect, Segment};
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
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("sph-render"),
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::NoDevice {
                adapter: adapter.get_info().name,
                reason: e.to_string(),
            })?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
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

    fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        bytes: &[u8],
    ) -> &wgpu::Buffer {
        let needed = (bytes.len() as u64).max(256);
        if self.buffer.as_ref().is_none_or(|b| b.size() < needed) {
            self.buffer = Some(device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: needed.next_power_of_two(),
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        let buffer = self.buffer.as_ref().expect("allocated above");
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
        let mut encoder = self.encode(&frame, scene, &view, HEADLESS_FORMAT)?;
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
        let encoder = self.encode(&frame, scene, view, format)?;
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
        scene: &Scene<'_>,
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
        let particle_count = instances.len() as u32;
        let particles = self
            .particles
            .upload(&self.device, &self.queue, bytemuck::cast_slice(&instances))
            .clone();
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
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("sph-render frame"),
            });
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
