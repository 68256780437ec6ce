//! The one error type of the crate: what went wrong, with the value and what is allowed.

use thiserror::Error;

/// Everything that can go wrong while preparing or drawing a frame.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum RenderError {
    /// No GPU adapter (real or software) could be found.
    #[error(
        "no GPU adapter found (backends tried: {backends}). Install a driver: on Debian/Ubuntu \
         `apt-get install -y mesa-vulkan-drivers` gives the lavapipe software Vulkan driver; \
         `libegl1 libgl1-mesa-dri` give EGL/llvmpipe for WGPU_BACKEND=gl. \
         Without a GPU use `CpuRenderer`, which draws the same picture"
    )]
    NoAdapter {
        /// The backends that were searched, as wgpu names them.
        backends: String,
    },
    /// No adapter can present to the window ([`crate::GpuContext::for_window`]).
    #[error(
        "no GPU adapter can present to this window (tried {tried}). Install a driver that can: \
         on Debian/Ubuntu `apt-get install -y mesa-vulkan-drivers` gives lavapipe (software \
         Vulkan), which presents to X11 windows; with Mesa's EGL and GL (`libegl1 \
         libgl1-mesa-dri`) try `WGPU_BACKEND=gl`. Check that DISPLAY names a running X server"
    )]
    NoPresenter {
        /// Each set of backends tried and what it found.
        tried: String,
    },
    /// The adapter refused to create a device.
    #[error("the adapter `{adapter}` could not create a device: {reason}")]
    NoDevice {
        /// Name of the adapter.
        adapter: String,
        /// wgpu's explanation.
        reason: String,
    },
    /// The output size is zero or larger than the renderer supports.
    #[error("output size {width}×{height} is not allowed: each side must be in 1..={max}")]
    InvalidSize {
        /// Requested width (pixels).
        width: u32,
        /// Requested height (pixels).
        height: u32,
        /// Largest side allowed (pixels).
        max: u32,
    },
    /// The world rectangle is empty, inverted or not finite.
    #[error(
        "world rectangle {min:?}..{max:?} is not allowed: it must be finite with min < max on both axes"
    )]
    InvalidWorld {
        /// Lower-left corner given.
        min: [f32; 2],
        /// Upper-right corner given.
        max: [f32; 2],
    },
    /// A per-item array does not match the array it annotates.
    #[error("{what} has {found} entries but {expected} were expected (one per {per})")]
    LengthMismatch {
        /// Which array is wrong (e.g. `scalars`).
        what: &'static str,
        /// Its length.
        found: usize,
        /// The length it must have.
        expected: usize,
        /// What each entry belongs to (e.g. `particle`).
        per: &'static str,
    },
    /// A style parameter is out of its range.
    #[error("style field `{field}` = {value} is not allowed: {allowed}")]
    InvalidStyle {
        /// Name of the field.
        field: &'static str,
        /// The value given.
        value: f32,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The target texture format cannot be rendered to by this renderer.
    #[error(
        "target format {format} is not supported: use an 8-bit RGBA/BGRA format (unorm or sRGB)"
    )]
    UnsupportedFormat {
        /// The format given, as wgpu prints it.
        format: String,
    },
    /// A device buffer given as particles ([`crate::DeviceParticles`]) cannot be drawn from.
    #[error("the device particles' {what} buffer cannot be drawn from: {reason}")]
    DeviceBuffer {
        /// Which buffer (`state` or `fluid`).
        what: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// Reading the rendered image back from the GPU failed.
    #[error("reading the frame back from the GPU failed: {0}")]
    Readback(String),
}
