//! A weakly compressible 2D SPH liquid after Müller, Charypar & Gross (2003),
//! with the corrections of `docs/physics.md` (§ Errata) and particle walls that never leak.
//!
//! - Density by Wendland C2 (default) or poly6 ([`DensityKernel`]; self
//!   included), pressure by a linear or Tait equation of state, pressure force
//!   in the symmetric (momentum-conserving) form or the paper's form, with the
//!   density kernel's gradient (energy-conserving, default) or the paper's
//!   spiky gradient ([`PressureKernel`]), viscosity by the 2D viscosity-kernel
//!   Laplacian `40/(π h⁵)(h − r)` (lattice-calibrated), gravity and body
//!   forces; optionally the transport velocity of Adami et al. (2013) for
//!   flows without a free surface.
//! - Walls ([`boundary`]) sampled with layers of dummy particles (Adami et al.
//!   2012; default) or a calibrated Akinci (2012) sheet ([`WallModel`]), plus
//!   a collision layer with Newton's law of restitution; walls may move and
//!   deform.
//! - Openings ([`Outflow`], [`Inflow`]) are the only way the particle count
//!   changes; [`Hold`]s move the particles in a box kinematically (a closed
//!   valve as a plug of liquid); periodic axes for channel flows.
//! - An adaptive time step that reports which limit bound it.
//! - A second pressure scheme ([`FluidScheme::Dfsph`]): divergence-free SPH
//!   (Bender & Koschier 2015, 2017), iterative solves on the velocity
//!   divergence and the density, a step bound by the particle speed.
//! - Parallel (rayon) per-particle gathers: bit-identical results for any
//!   thread count.
//! - What a front end needs of a simulation as the object-safe trait
//!   [`Simulation`] (implemented by [`Solver`]), so other backends can plug in;
//!   the method enums derive serde (`rename_all = "snake_case"`), their names
//!   read back by [`variant_names`] and [`variant_name`].
//!
//! Units are SI; the solver is 2D, so mass is kg per metre of depth.
//!
//! # Example
//! A small dam break, run for a few steps:
//! ```
//! use sph_solver::{Solver, scene::DamBreak};
//! let scene = DamBreak { particle_spacing: 0.1, ..DamBreak::default() }.build();
//! let mut solver = Solver::new(scene)?;
//! for _ in 0..10 {
//!     let stats = solver.step()?;
//!     assert_eq!(stats.particle_count, 200);
//! }
//! assert!(solver.time() > 0.0);
//! # Ok::<(), sph_solver::SolverError>(())
//! ```

mod backend;
pub mod boundary;
mod dfsph;
mod dfsph_passes;
mod error;
mod hold;
mod lanes;
mod loads;
mod names;
mod openings;
pub mod pairs;
mod params;
mod passes;
pub mod scene;
mod scheme;
mod solver;
mod state;

pub use backend::{BackendScene, ParticlesView, Simulation, WallOutline};
pub use boundary::WallModel;
pub use error::{Field, Owner, SolverError};
pub use glam::Vec2;
pub use hold::Hold;
pub use loads::WallLoad;
pub use names::{variant_name, variant_names};
pub use openings::{Counters, Inflow, Outflow};
pub use params::{
    DensityKernel, DfsphParameters, DfsphSolve, EquationOfState, EquationOfStateKind,
    FluidParameters, FluidScheme, Integrator, Preset, PressureForce, PressureKernel, TimeStep,
    TimeStepLimit,
};
pub use scene::{Domain, Scene};
pub use solver::{InflowSnapshot, PhaseTimes, Solver, SolverSnapshot, WallSnapshot};
pub use sph_spatial::{GridLayout, Periodic, cell_store_bytes};
pub use state::{Particles, StepStats};
