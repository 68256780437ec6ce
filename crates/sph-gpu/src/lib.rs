//! The weakly compressible SPH step of `sph-solver` on a GPU, through wgpu
//! compute shaders (Vulkan, Metal, DX12, GL), with the CPU solver as its
//! reference.
//!
//! A [`GpuSolver`] is built from a [`sph_solver::Scene`]: the CPU solver
//! lays out and checks the scene (parameters, walls and their particles,
//! the grid), and the GPU solver copies it to the device. From then on the
//! particles stay on the device; a step is one submission of these passes,
//! one WGSL file each under `shaders/step/` (prefixed by `common.wgsl`,
//! which restates the pair formulas of `sph_solver::pairs`):
//!
//! 1. the neighbour grid: a counting sort by cell (histogram, prefix scan,
//!    scatter), made stable by sorting each cell's slots by the particles'
//!    previous index, so the order is that of the CPU grid and no atomic
//!    decides it;
//! 2. density with the walls' share, and the pressure by the equation of state;
//! 3. the dummy-wall pressure extrapolation;
//! 4. the forces, with every WCSPH option (kernels, pressure forms,
//!    artificial viscosity, XSPH, transport velocity, dummy or Akinci walls);
//! 5. the time-step reduction (maxima, then the limits, on the device);
//! 6. integration (symplectic Euler, or velocity Verlet with its second
//!    kick after the forces at the new positions), the collision with the
//!    wall segments, the checks, and the step's report (48 bytes, the only
//!    readback of a step).
//!
//! The run's settings are pipeline-overridable constants, so each pass is
//! specialised once, when its pipeline is built, and no pair loop tests a
//! setting. Results are bit-identical run to run on one adapter (every sum
//! in a fixed order; atomics only count or take maxima), and agree with the
//! CPU solver within f32 rounding (`tests/parity.rs`).
//!
//! Walls that move by a prescribed law (oscillate, translate, rotate, a
//! table) are moved by the CPU solver the scene was built with, to the end of
//! each step as the CPU step moves them, and their particles uploaded (a
//! few kilobytes; such a step reads its `dt` back before it integrates).
//!
//! What it lacks, each refused by name when a scene needs it
//! ([`GpuError::Unsupported`]): DFSPH, openings, holds, and walls driven by
//! the caller (the heart's).
//!
//! # Example
//! ```no_run
//! use sph_gpu::GpuSolver;
//! use sph_solver::{Simulation, scene::DamBreak};
//! let scene = DamBreak { particle_spacing: 0.02, ..DamBreak::default() }.build();
//! let mut gpu = GpuSolver::new(scene)?;
//! println!("on {}", gpu.context().description());
//! for _ in 0..100 {
//!     gpu.step()?;
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod context;
mod layout;
mod passes;
mod solver;

pub use context::{GpuContext, is_software};
pub use solver::{Evaluation, GpuSolver, MAX_BATCH};

/// Whether the GPU backend can run the scene `solver` was built from,
/// without a device: `Err(GpuError::Unsupported)` names what it lacks.
///
/// # Errors
/// [`GpuError::Unsupported`].
pub fn check_supported(solver: &sph_solver::Solver) -> Result<(), GpuError> {
    layout::check_supported(&solver.backend_scene())
}

/// Why a [`GpuSolver`] could not be made or run.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter on any backend.
    #[error(
        "no GPU adapter found (backends {backends}); install a Vulkan driver (on Debian/Ubuntu: `apt-get install mesa-vulkan-drivers` for lavapipe) or run with --backend cpu"
    )]
    NoAdapter {
        /// The backends searched.
        backends: String,
    },
    /// The adapter refused a device.
    #[error("the adapter {adapter} refused a device: {reason}")]
    NoDevice {
        /// Adapter name.
        adapter: String,
        /// Its reason.
        reason: String,
    },
    /// The scene needs something the GPU backend does not do.
    #[error("the GPU backend cannot run this scene: it has {what}; run it with --backend cpu")]
    Unsupported {
        /// What the scene has that the backend lacks.
        what: String,
    },
    /// The device refused a pass's pipeline.
    #[error("the GPU pass `{pass}` failed to build: {reason}")]
    Pipeline {
        /// The pass.
        pass: &'static str,
        /// The device's message.
        reason: String,
    },
    /// A device operation failed (a lost device, a readback).
    #[error("GPU device: {0}")]
    Device(String),
    /// The scene itself is invalid (the CPU solver's checks).
    #[error(transparent)]
    Solver(#[from] sph_solver::SolverError),
}
