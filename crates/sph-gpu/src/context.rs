//! The device a [`GpuSolver`](crate::GpuSolver) runs on: adapter choice, the
//! device with the adapter's own limits, and whether it is a real GPU or a
//! software rasteriser (lavapipe, llvmpipe, SwiftShader).

use crate::GpuError;

/// A wgpu device and queue and the adapter they came from.
#[derive(Debug, Clone)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter says of itself.
    pub info: wgpu::AdapterInfo,
    /// Whether the device can write timestamps inside and between passes.
    pub timestamps: bool,
}

impl GpuContext {
    /// The high-performance adapter of the backends in `WGPU_BACKEND` (or
    /// all), with a device holding the adapter's limits.
    ///
    /// # Errors
    /// [`GpuError::NoAdapter`] (naming what to install) or [`GpuError::NoDevice`].
    pub fn new() -> Result<Self, GpuError> {
        pollster::block_on(Self::create())
    }

    /// Wraps a device made elsewhere (a renderer's, so that both share
    /// buffers). `timestamps`: whether `device` was created with
    /// [`wgpu::Features::TIMESTAMP_QUERY`] and
    /// [`wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS`].
    pub fn from_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
        timestamps: bool,
    ) -> Self {
        Self {
            device,
            queue,
            info,
            timestamps,
        }
    }

    async fn create() -> Result<Self, GpuError> {
        let descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let backends = descriptor.backends;
        let instance = wgpu::Instance::new(descriptor);
        let requested = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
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
                .ok_or_else(|| GpuError::NoAdapter {
                    backends: format!("{backends:?}"),
                })?,
        };
        let wanted =
            wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS;
        let features = adapter.features() & wanted;
        let info = adapter.get_info();
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("sph-gpu"),
                required_features: features,
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::NoDevice {
                adapter: info.name.clone(),
                reason: e.to_string(),
            })?;
        Ok(Self {
            device,
            queue,
            info,
            timestamps: features == wanted,
        })
    }

    /// Whether the adapter is a software rasteriser on the CPU, not a GPU.
    pub fn is_software(&self) -> bool {
        is_software(&self.info)
    }

    /// One line: name, backend, device type, driver.
    pub fn description(&self) -> String {
        let i = &self.info;
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            i.name, i.backend, i.device_type, i.driver, i.driver_info
        )
    }
}

/// Whether `info` describes a software rasteriser (lavapipe, llvmpipe,
/// SwiftShader, WARP): a CPU device type, or one of their names on a GL
/// adapter, which reports no device type.
pub fn is_software(info: &wgpu::AdapterInfo) -> bool {
    let name = info.name.to_ascii_lowercase();
    info.device_type == wgpu::DeviceType::Cpu
        || ["llvmpipe", "lavapipe", "softpipe", "swiftshader", "warp"]
            .iter()
            .any(|s| name.contains(s))
}
