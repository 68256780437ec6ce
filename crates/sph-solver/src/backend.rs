//! What a front end (the `sph` runner, its viewer) needs of a simulation,
//! as a narrow object-safe trait, so that another backend (a GPU solver) can
//! stand in for the CPU [`Solver`].
//!
//! The trait holds only what the runner reads or does: step, time and step
//! count, the particles and walls to draw and write, derived fields
//! (vorticity), the bookkeeping for the summary, the checkpoint state and
//! the viewer's push. Everything is plain data ([`ParticlesView`],
//! [`WallOutline`], [`SolverSnapshot`]), none of it tied to the CPU solver's
//! internals. Scene-specific drivers that move walls or switch holds (the
//! heart) keep the concrete [`Solver`].

use glam::Vec2;

use crate::error::SolverError;
use crate::openings::Counters;
use crate::params::FluidParameters;
use crate::solver::{Solver, SolverSnapshot};
use crate::state::{Particles, StepStats};

/// The fluid particles' fields a front end reads, as slices in particle
/// order (one entry per particle in each; the order may change between
/// steps, [`ids`](Self::ids) are stable).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticlesView<'a> {
    /// Positions (m).
    pub positions: &'a [Vec2],
    /// Velocities (m/s).
    pub velocities: &'a [Vec2],
    /// Densities (kg/m³).
    pub densities: &'a [f32],
    /// Pressures (Pa).
    pub pressures: &'a [f32],
    /// Stable ids.
    pub ids: &'a [u32],
}

impl ParticlesView<'_> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

impl<'a> From<&'a Particles> for ParticlesView<'a> {
    fn from(p: &'a Particles) -> Self {
        Self {
            positions: p.positions(),
            velocities: p.velocities(),
            densities: p.densities(),
            pressures: p.pressures(),
            ids: p.ids(),
        }
    }
}

/// A wall as drawn: its current vertices, and whether the last joins the first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallOutline<'a> {
    /// Vertex positions now (m).
    pub vertices: &'a [Vec2],
    /// A closed polygon (else an open polyline).
    pub closed: bool,
}

/// What a backend that runs the step elsewhere reads from a [`Solver`] built
/// from the scene ([`Solver::backend_scene`]): the CPU solver lays out and
/// checks everything (parameters, walls and their particles, the grid), and
/// the other backend copies it.
#[derive(Clone, Copy, Debug)]
pub struct BackendScene<'a> {
    /// The fluid parameters.
    pub parameters: &'a FluidParameters,
    /// Particle mass (kg per metre of depth).
    pub mass: f32,
    /// Dynamic viscosity times the lattice calibration (Pa·s), as the force pass uses it.
    pub viscosity: f32,
    /// Gravity plus the scene's body force (m/s²).
    pub body: Vec2,
    /// Lower corner of the domain (m).
    pub domain_min: Vec2,
    /// Upper corner of the domain (m).
    pub domain_max: Vec2,
    /// Periodic axes.
    pub periodic: sph_spatial::Periodic,
    /// The neighbour grid's cells.
    pub grid: sph_spatial::GridLayout,
    /// The walls and their particles.
    pub boundaries: &'a crate::boundary::Boundaries,
    /// Number of openings (outflows and inflows).
    pub openings: usize,
    /// Number of holds.
    pub holds: usize,
}

/// A simulation as the runner drives it; object safe (`&dyn Simulation`,
/// `Box<dyn Simulation>`). [`Solver`] implements it by delegating to its own
/// methods.
pub trait Simulation {
    /// Advances one step.
    fn step(&mut self) -> Result<StepStats, SolverError>;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn step_count(&self) -> u64;
    /// The fluid parameters it was built with.
    fn parameters(&self) -> &FluidParameters;
    /// The particle mass (kg per metre of depth).
    fn particle_mass(&self) -> f32;
    /// Total fluid mass (kg per metre of depth).
    fn total_mass(&self) -> f64;
    /// The fluid particles now.
    fn particles(&self) -> ParticlesView<'_>;
    /// Vorticity per particle (1/s), in the order of [`particles`](Self::particles).
    fn vorticity(&self) -> Vec<f32>;
    /// Every wall's outline now, in scene order.
    fn walls(&self) -> Vec<WallOutline<'_>>;
    /// Number of wall particles (dummy layers or sheet).
    fn wall_particle_count(&self) -> usize;
    /// Particles created and removed by openings so far.
    fn counters(&self) -> Counters;
    /// Warnings from construction and stepping, each once.
    fn warnings(&self) -> &[String];
    /// The evolving state, for a checkpoint.
    fn snapshot(&self) -> SolverSnapshot;
    /// Puts the simulation into the state of `snapshot`, taken from one built
    /// from the same scene; a snapshot that does not fit is an error and
    /// changes nothing.
    fn restore(&mut self, snapshot: &SolverSnapshot) -> Result<(), SolverError>;
    /// Adds `delta_v` to the velocity of every particle within `radius` of
    /// `center` (the viewer's drag); returns how many it pushed.
    fn push_particles(&mut self, center: Vec2, radius: f32, delta_v: Vec2) -> usize;
    /// How many particles lie outside `min`–`max` (or are not finite) now.
    /// A backend that checks its domain on the device every step may answer
    /// without reading the particles back.
    fn count_outside(&self, min: Vec2, max: Vec2) -> u64 {
        self.particles()
            .positions
            .iter()
            .filter(|x| x.cmplt(min).any() || x.cmpgt(max).any() || !x.is_finite())
            .count() as u64
    }
    /// The force and torque the fluid exerts on each wall now, in
    /// [`Simulation::walls`] order (empty where the backend cannot say).
    fn wall_loads(&self) -> Vec<crate::WallLoad> {
        Vec::new()
    }
}

impl Simulation for Solver {
    fn step(&mut self) -> Result<StepStats, SolverError> {
        Solver::step(self)
    }
    fn time(&self) -> f64 {
        Solver::time(self)
    }
    fn step_count(&self) -> u64 {
        Solver::step_count(self)
    }
    fn parameters(&self) -> &FluidParameters {
        Solver::parameters(self)
    }
    fn particle_mass(&self) -> f32 {
        Solver::particle_mass(self)
    }
    fn total_mass(&self) -> f64 {
        Solver::total_mass(self)
    }
    fn particles(&self) -> ParticlesView<'_> {
        Solver::particles(self).into()
    }
    fn vorticity(&self) -> Vec<f32> {
        Solver::vorticity(self)
    }
    fn walls(&self) -> Vec<WallOutline<'_>> {
        self.boundaries()
            .walls()
            .iter()
            .map(|w| WallOutline {
                vertices: w.vertices(),
                closed: w.is_closed(),
            })
            .collect()
    }
    fn wall_particle_count(&self) -> usize {
        self.boundaries().particle_count()
    }
    fn counters(&self) -> Counters {
        Solver::counters(self)
    }
    fn warnings(&self) -> &[String] {
        Solver::warnings(self)
    }
    fn snapshot(&self) -> SolverSnapshot {
        Solver::snapshot(self)
    }
    fn restore(&mut self, snapshot: &SolverSnapshot) -> Result<(), SolverError> {
        Solver::restore(self, snapshot)
    }
    fn wall_loads(&self) -> Vec<crate::WallLoad> {
        Solver::wall_loads(self)
    }
    fn push_particles(&mut self, center: Vec2, radius: f32, delta_v: Vec2) -> usize {
        Solver::push_particles(self, center, radius, delta_v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::DamBreak;

    fn solver() -> Solver {
        Solver::new(
            DamBreak {
                particle_spacing: 0.1,
                ..DamBreak::default()
            }
            .build(),
        )
        .expect("valid")
    }

    /// Through the trait object the solver steps, snapshots and restores
    /// exactly as through its own methods.
    #[test]
    fn the_solver_behind_a_trait_object_is_the_solver() {
        let mut direct = solver();
        let mut boxed: Box<dyn Simulation> = Box::new(solver());
        for _ in 0..5 {
            assert_eq!(direct.step().expect("step"), boxed.step().expect("step"));
        }
        assert_eq!(boxed.time().to_bits(), direct.time().to_bits());
        assert_eq!(boxed.step_count(), 5);
        assert_eq!(boxed.snapshot(), direct.snapshot());
        assert_eq!(boxed.particles(), ParticlesView::from(direct.particles()));
        assert_eq!(boxed.particles().len(), 200);
        assert_eq!(boxed.vorticity(), direct.vorticity());
        assert_eq!(boxed.walls().len(), direct.boundaries().walls().len());
        assert!(boxed.walls().iter().all(|w| w.closed));
        assert_eq!(
            boxed.wall_particle_count(),
            direct.boundaries().particle_count()
        );
        assert_eq!(boxed.total_mass(), direct.total_mass());
        assert_eq!(boxed.counters(), direct.counters());
        let snapshot = boxed.snapshot();
        boxed.step().expect("step");
        boxed.restore(&snapshot).expect("same scene");
        assert_eq!(boxed.snapshot(), snapshot);
        let pushed = boxed.push_particles(Vec2::new(0.5, 0.5), 0.3, Vec2::X);
        assert!(pushed > 0);
    }
}
