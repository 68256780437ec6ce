//! The solver: the [`World`] (particles, walls, grid, openings, holds, domain,
//! counters) and the [`Scheme`](crate::scheme::Scheme) that advances it; the
//! time step: grid and sort by cell, the scheme's density and forces, time
//! step, integration, walls, openings and checks, each a parallel
//! per-particle gather.

use std::time::Duration;

use glam::Vec2;
use rayon::prelude::*;
use sph_spatial::{Grid, GridConfig, OutOfBounds, Periodic};

use crate::boundary::{Boundaries, FluidSide};
use crate::error::SolverError;
use crate::hold::Hold;
use crate::openings::{Counters, Inflow, Outflow};
use crate::params::{FluidParameters, TimeStep, TimeStepLimit};
use crate::scene::Scene;
use crate::scheme::{self, Scheme};
use crate::state::{Particles, PermuteScratch, StepStats, first_index};

mod fields;
#[cfg(test)]
mod parity;
mod snapshot;
pub use snapshot::{InflowSnapshot, SolverSnapshot, WallSnapshot};

/// Fixed chunk length of the deterministic reductions (energies): the sum
/// order does not depend on the thread count.
const REDUCTION_CHUNK: usize = 4096;
/// Particles per task of the integration (a plain loop inside each).
const INTEGRATE_CHUNK: usize = 2048;

/// Wall-clock time spent in each phase since the solver was created.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Grid rebuild and particle reordering.
    pub grid: Duration,
    /// Density and pressure.
    pub density: Duration,
    /// Pressure, viscosity and body forces.
    pub forces: Duration,
    /// Time-step choice, integration, collision and checks.
    pub integrate: Duration,
    /// Wall motion, wall particles and openings.
    pub boundaries: Duration,
}

/// Where particles are held ([`Hold`]s and inflow buffers) this step.
#[derive(Clone, Copy)]
pub(crate) struct Held<'a> {
    pub(crate) holds: &'a [Hold],
    pub(crate) inflows: &'a [Inflow],
    /// Depth of an inflow's buffer strip (the support radius).
    pub(crate) depth: f32,
}

impl Held<'_> {
    /// Stops a free particle that moved from `previous` into an impermeable
    /// hold (see [`Hold::impermeable`]; `SLIDE` as [`Hold::keep_out`]);
    /// returns whether it did.
    #[inline]
    pub(crate) fn keep_out<const SLIDE: bool>(
        &self,
        x: &mut Vec2,
        v: &mut Vec2,
        previous: Vec2,
    ) -> bool {
        self.holds
            .iter()
            .any(|hold| hold.keep_out::<SLIDE>(x, v, previous))
    }

    /// Whether `x` lies inside an active, impermeable hold.
    #[inline]
    pub(crate) fn blocks(&self, x: Vec2) -> bool {
        self.holds
            .iter()
            .any(|hold| hold.impermeable && hold.contains(x))
    }

    /// The prescribed velocity of a particle at `x`, if it is held: the first
    /// active hold containing it, else the first open inflow whose buffer does.
    #[inline]
    pub(crate) fn velocity(&self, x: Vec2) -> Option<Vec2> {
        if let Some(hold) = self.holds.iter().find(|h| h.contains(x)) {
            return Some(hold.velocity);
        }
        self.inflows
            .iter()
            .find(|i| i.in_buffer(x, self.depth))
            .map(|i| i.velocity)
    }
}

/// The world a scheme acts on: particles, walls, the neighbour grid,
/// openings, holds, the domain and the counters, with the fluid's parameters.
#[derive(Debug)]
pub(crate) struct World {
    pub(crate) parameters: FluidParameters,
    pub(crate) mass: f32,
    pub(crate) viscosity_calibration: f32,
    pub(crate) particles: Particles,
    pub(crate) boundaries: Boundaries,
    pub(crate) grid: Grid,
    pub(crate) outflows: Vec<Outflow>,
    pub(crate) inflows: Vec<Inflow>,
    pub(crate) holds: Vec<Hold>,
    pub(crate) counters: Counters,
    pub(crate) body_force: Vec2,
    pub(crate) domain_min: Vec2,
    pub(crate) domain_max: Vec2,
    pub(crate) periodic: Periodic,
    pub(crate) time: f64,
    pub(crate) steps: u64,
    pub(crate) next_id: u32,
    /// Largest `ρ/ρ0 − 1` of the last density evaluation, over the free
    /// particles (held ones are boundary, see [`crate::scheme::held_as_boundary`]).
    pub(crate) max_density_error: f32,
    /// Per particle, while any hold is active or inflow open: whether it is
    /// held (set by the density evaluation; empty when nothing is held).
    pub(crate) held_flags: Vec<bool>,
    /// Scratch: the held particles' extrapolated pressures.
    pub(crate) held_pressures: Vec<f32>,
    /// Per particle: some wall particle within h (set by the density pass).
    pub(crate) near_wall: Vec<bool>,
    /// Per particle: the wall particles within h (set by the density pass,
    /// read by the wall passes until the particles move).
    pub(crate) wall_pairs: crate::boundary::WallPairs,
    permute_scratch: PermuteScratch,
    /// Whether the stored accelerations belong to the stored positions (Verlet).
    pub(crate) accelerations_valid: bool,
    /// Warnings, each said once (see [`Solver::warnings`]).
    pub(crate) warnings: Vec<String>,
    pub(crate) warned_fixed_step: bool,
    pub(crate) phase_times: PhaseTimes,
    // Scratch buffers reused every step (no allocation once warm).
    contact: Vec<bool>,
    keep: Vec<bool>,
    emitted: Vec<(Vec2, Vec2)>,
    /// Scratch for the inflows' lanes (nearest particle per lane).
    lanes: Vec<f32>,
}

impl World {
    /// Rebuilds the grid and sorts the particles into its slot order, so the
    /// pair loops read neighbours as contiguous spans.
    pub(crate) fn rebuild_grid(&mut self) -> Result<(), SolverError> {
        self.grid.rebuild(&self.particles.positions)?;
        if !self.grid.is_in_slot_order() {
            // The grid and the particles are disjoint fields: no copy of the order.
            self.particles
                .permute(self.grid.slot_indices(), &mut self.permute_scratch);
            self.grid.renumber_to_slots();
        }
        Ok(())
    }
}

/// A running simulation: the world and the scheme that advances it.
#[derive(Debug)]
pub struct Solver {
    world: World,
    /// The method, chosen once from the parameters ([`crate::scheme`]).
    scheme: Box<dyn Scheme>,
}

impl Solver {
    /// Validates `scene` and sets up the solver. Every invalid parameter or
    /// inconsistent scene is rejected here with a message naming the field.
    pub fn new(scene: Scene) -> Result<Self, SolverError> {
        let mut warnings = scene.fluid.validate(scene.expected_speed)?;
        let p = &scene.fluid;
        let h = p.support_radius();
        let domain = scene.domain;
        if !(domain.min.is_finite() && domain.max.is_finite() && domain.min.cmplt(domain.max).all())
        {
            return Err(SolverError::InvalidScene(format!(
                "domain must have finite corners with min < max, got {}..{}",
                domain.min, domain.max
            )));
        }
        if !scene.body_force.is_finite() {
            return Err(crate::error::invalid_field(
                crate::error::Field::scene("body_force"),
                scene.body_force,
                "finite components",
            ));
        }
        if scene.positions.len() != scene.velocities.len() {
            return Err(SolverError::InvalidScene(format!(
                "{} positions but {} velocities",
                scene.positions.len(),
                scene.velocities.len()
            )));
        }
        if scene.positions.is_empty() && scene.inflows.is_empty() {
            return Err(SolverError::InvalidScene(
                "the scene has no fluid particles and no inflow".into(),
            ));
        }
        if scene.positions.len() >= u32::MAX as usize / 2 {
            return Err(SolverError::InvalidScene(format!(
                "{} particles is more than this solver indexes",
                scene.positions.len()
            )));
        }
        for (k, inflow) in scene.inflows.iter().enumerate() {
            inflow.validate(k)?;
        }
        for (k, hold) in scene.holds.iter().enumerate() {
            hold.validate(k)?;
        }
        let grid_config = grid_config(&scene, h);
        check_size(&scene)?;
        let boundaries = Boundaries::new(
            scene.walls.clone(),
            p.particle_spacing,
            h,
            p.particle_mass(),
            p.rest_density,
            grid_config,
            p.wall_model,
        )?;
        check_placement(&scene, &boundaries)?;
        let grid = Grid::new(grid_config)?;
        if !grid.supports_cell_spans() {
            return Err(SolverError::InvalidScene(format!(
                "a periodic axis of the domain {}..{} spans fewer than 3 support radii (h = {h}); \
                 make the periodic extent at least 3 h",
                domain.min, domain.max
            )));
        }

        let n = scene.positions.len();
        let particles = Particles {
            positions: scene.positions.clone(),
            velocities: scene.velocities.clone(),
            accelerations: vec![p.gravity; n],
            densities: vec![p.rest_density; n],
            pressures: vec![0.0; n],
            ids: (0..n as u32).collect(),
            kappas: vec![0.0; n],
            divergence_kappas: vec![0.0; n],
        };
        if p.scheme == crate::params::FluidScheme::Dfsph
            && p.dfsph.solve == crate::params::DfsphSolve::Open
            && !p.clamp_negative_pressure
            && !scene.walls.is_empty()
        {
            warnings.push(
                "fluid.clamp_negative_pressure = false: DFSPH lets a liquid pull only where it has no \
                 walls (a periodic box); among walls its liquid only pushes, so a wake or a stretched \
                 region may open up where WCSPH's would hold (docs/physics.md, \"Pressure solvers\")"
                    .into(),
            );
        }
        if let TimeStep::Fixed(dt) = p.time_step {
            let limit = 0.5 * h / dt;
            if scene.expected_speed > limit {
                warnings.push(format!(
                    "fluid.time_step.fixed = {dt} s lets a particle at the expected speed {} m/s move more than h/2 per step",
                    scene.expected_speed
                ));
            }
        }
        let world = World {
            mass: p.particle_mass(),
            viscosity_calibration: p.viscosity_calibration(),
            parameters: *p,
            particles,
            boundaries,
            grid,
            outflows: scene.outflows.clone(),
            inflows: scene.inflows.clone(),
            holds: scene.holds.clone(),
            counters: Counters::default(),
            body_force: scene.body_force,
            domain_min: domain.min,
            domain_max: domain.max,
            periodic: domain.periodic,
            time: 0.0,
            steps: 0,
            next_id: n as u32,
            max_density_error: 0.0,
            held_flags: Vec::new(),
            held_pressures: Vec::new(),
            near_wall: Vec::new(),
            wall_pairs: Default::default(),
            permute_scratch: PermuteScratch::default(),
            accelerations_valid: false,
            warnings,
            warned_fixed_step: false,
            phase_times: PhaseTimes::default(),
            contact: Vec::new(),
            keep: Vec::new(),
            emitted: Vec::new(),
            lanes: Vec::new(),
        };
        Ok(Self {
            scheme: scheme::for_parameters(p),
            world,
        })
    }

    /// The name of the method advancing the fluid (`wcsph`, `dfsph`).
    pub fn scheme_name(&self) -> &'static str {
        self.scheme.name()
    }

    /// The fluid parameters.
    pub fn parameters(&self) -> &FluidParameters {
        &self.world.parameters
    }

    /// The particle mass (kg per metre of depth).
    pub fn particle_mass(&self) -> f32 {
        self.world.mass
    }

    /// Total fluid mass (kg per metre of depth): particle count × mass.
    pub fn total_mass(&self) -> f64 {
        f64::from(self.world.mass) * self.world.particles.len() as f64
    }

    /// The fluid particles.
    pub fn particles(&self) -> &Particles {
        &self.world.particles
    }

    /// The walls and their particles.
    pub fn boundaries(&self) -> &Boundaries {
        &self.world.boundaries
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.world.time
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.world.steps
    }

    /// Particles created and removed by openings so far.
    pub fn counters(&self) -> Counters {
        self.world.counters
    }

    /// Warnings: those found at construction (e.g. a sound speed below 10 ×
    /// the expected speed) and, once, a fixed time step above the adaptive limits.
    pub fn warnings(&self) -> &[String] {
        &self.world.warnings
    }

    /// Wall-clock time per phase so far.
    pub fn phase_times(&self) -> PhaseTimes {
        self.world.phase_times
    }

    /// The outflows, to open or close them between steps (valves).
    pub fn outflows_mut(&mut self) -> &mut [Outflow] {
        &mut self.world.outflows
    }

    /// The inflows, to open or close them or change their velocity between steps.
    pub fn inflows_mut(&mut self) -> &mut [Inflow] {
        &mut self.world.inflows
    }

    /// Sets the vertex positions and velocities of wall `wall` (its state at
    /// the start of the next step; during the step each vertex moves with its
    /// velocity). For deforming walls driven by the caller (the heart).
    pub fn set_wall_state(
        &mut self,
        wall: usize,
        positions: &[Vec2],
        velocities: &[Vec2],
    ) -> Result<(), SolverError> {
        self.world
            .boundaries
            .set_wall_state(wall, positions, velocities, self.world.time)
    }

    /// Moves the walls with prescribed motions to time `end_time`, after a
    /// step of `dt` (s), as [`Solver::step`] does before it integrates: for
    /// a backend that steps the particles elsewhere and keeps this solver's
    /// walls ([`Solver::backend_scene`]) in step with its own clock.
    ///
    /// # Errors
    /// A non-finite wall state.
    pub fn advance_walls(&mut self, end_time: f64, dt: f32) -> Result<(), SolverError> {
        self.world.boundaries.advance(end_time as f32, dt)
    }

    /// The holds ([`Hold`]).
    pub fn holds(&self) -> &[Hold] {
        &self.world.holds
    }

    /// The holds, to switch them or change their velocity between steps.
    pub fn holds_mut(&mut self) -> &mut [Hold] {
        &mut self.world.holds
    }

    /// Advances until `time ≥ end_time`, returning the last step's stats
    /// (`None` if no step was needed).
    pub fn run_until(&mut self, end_time: f64) -> Result<Option<StepStats>, SolverError> {
        let mut last = None;
        while self.world.time < end_time {
            last = Some(self.step()?);
        }
        Ok(last)
    }

    /// Advances the simulation by one time step, in the order of the
    /// scheme (`fluid.scheme`: WCSPH or DFSPH).
    ///
    /// Fails (and leaves the state as it was at the failure) on non-finite
    /// state, a density ratio above `max_density_ratio`, a particle that left
    /// the domain with no opening to account for it, a particle that moved
    /// more than h/2 in the step (the wall collision could miss it; normally
    /// only a too-large fixed step does that), or a diverging pressure solve.
    pub fn step(&mut self) -> Result<StepStats, SolverError> {
        self.scheme.step(&mut self.world)
    }

    /// Sorts the particles into the grid and computes their densities,
    /// pressures and accelerations at the current positions, without
    /// advancing: what another backend's passes are compared with.
    ///
    /// # Errors
    /// A density out of bounds or not finite, as [`Solver::step`].
    pub fn evaluate(&mut self) -> Result<(), SolverError> {
        self.scheme.evaluate(&mut self.world)
    }

    /// The advection corrections of the last evaluation: the XSPH drift
    /// velocity and the transport-velocity shift acceleration, one per
    /// particle, or empty when off.
    pub fn advection(&self) -> (&[Vec2], &[Vec2]) {
        self.scheme.advection()
    }

    /// What a backend that runs the step elsewhere (`sph-gpu`) reads from
    /// this solver, built and checked on the CPU from a scene: the derived
    /// constants, the domain and grid layout, and the walls with their
    /// particles.
    pub fn backend_scene(&self) -> crate::backend::BackendScene<'_> {
        let w = &self.world;
        crate::backend::BackendScene {
            parameters: &w.parameters,
            mass: w.mass,
            viscosity: w.parameters.dynamic_viscosity * w.viscosity_calibration,
            body: w.parameters.gravity + w.body_force,
            domain_min: w.domain_min,
            domain_max: w.domain_max,
            periodic: w.periodic,
            grid: w.grid.layout(),
            boundaries: &w.boundaries,
            openings: w.outflows.len() + w.inflows.len(),
            holds: w.holds.len(),
        }
    }

    /// Kinetic `Σ ½ m v²` and potential `−Σ m g·x` energy (J per metre of
    /// depth), summed in fixed chunks so the result does not depend on the
    /// thread count.
    pub fn energies(&self) -> (f64, f64) {
        self.world.energies()
    }

    /// Total momentum `Σ m v` (kg·m/s per metre of depth), deterministic.
    pub fn momentum(&self) -> glam::DVec2 {
        self.world.momentum()
    }
}

impl World {
    /// Whether any particle can be held now: an active hold or an open inflow.
    pub(crate) fn holds_any(&self) -> bool {
        self.holds.iter().any(|h| h.active) || self.inflows.iter().any(|i| i.open)
    }

    pub(crate) fn held(&self) -> Held<'_> {
        Held {
            holds: &self.holds,
            inflows: &self.inflows,
            depth: self.parameters.support_radius(),
        }
    }

    /// Says once, in the warnings, that a fixed step exceeds an adaptive
    /// limit (it is reported every step in the stats).
    pub(crate) fn warn_fixed_step(&mut self, dt: f32, exceeds: Option<TimeStepLimit>) {
        if let Some(exceeded) = exceeds
            && !self.warned_fixed_step
        {
            self.warned_fixed_step = true;
            self.warnings.push(format!(
                "step {}: fluid.time_step.fixed = {dt} s is above the adaptive {} limit; the run may blow up",
                self.steps,
                exceeded.name()
            ));
        }
    }

    /// The largest particle speed (m/s).
    pub(crate) fn max_speed(&self) -> f32 {
        self.particles
            .velocities
            .par_iter()
            .map(|v| v.length())
            .reduce(|| 0.0, f32::max)
    }

    /// The step size and the limit that set it; with a fixed step, also the
    /// adaptive limit it exceeds (if any).
    pub(crate) fn time_step(&self) -> (f32, TimeStepLimit, Option<TimeStepLimit>) {
        let p = &self.parameters;
        let max_speed = self.max_speed();
        // Held particles move as told: their acceleration limits nothing.
        let held = self.held();
        let max_acceleration = self
            .particles
            .accelerations
            .par_iter()
            .zip(&self.particles.positions)
            .map(|(a, x)| {
                if held.velocity(*x).is_some() {
                    0.0
                } else {
                    a.length()
                }
            })
            .reduce(|| 0.0, f32::max);
        choose_step(
            p,
            |courant| {
                (
                    acoustic_step(p, courant, max_speed),
                    TimeStepLimit::SoundSpeed,
                )
            },
            max_acceleration,
        )
    }

    /// Kick (`v += kick a`), drift (with the advection corrections `drift`
    /// and `shift` when XSPH or the transport velocity is on), collide, keep
    /// out of impermeable holds (sliding along them with `SLIDE`,
    /// [`Hold::keep_out`]); checks finiteness and the displacement bound.
    /// Returns the number of wall contacts.
    pub(crate) fn integrate<const SLIDE: bool>(
        &mut self,
        dt: f32,
        kick: f32,
        drift: &[Vec2],
        shift: &[Vec2],
    ) -> Result<usize, SolverError> {
        let p = &self.parameters;
        let xsph = p.xsph > 0.0 || p.transport_pressure > 0.0;
        let held = Held {
            holds: &self.holds,
            inflows: &self.inflows,
            depth: p.support_radius(),
        };
        let boundaries = &self.boundaries;
        let particles = &mut self.particles;
        let n = particles.positions.len();
        self.contact.resize(n, false);
        // Filled by the force pass for every particle when XSPH is on, empty otherwise.
        self.near_wall.resize(n, true);
        let near_wall = &self.near_wall;
        let limit = 0.5 * p.support_radius();
        let limit2 = limit * limit;
        // Per chunk: the contacts, and the first particle that moved too far
        // (so a too-large fixed step is caught); plain loops inside a chunk,
        // chunk results combined in index order.
        let (moved_too_far, contacts) = particles
            .positions
            .par_chunks_mut(INTEGRATE_CHUNK)
            .zip(particles.velocities.par_chunks_mut(INTEGRATE_CHUNK))
            .zip(particles.accelerations.par_chunks(INTEGRATE_CHUNK))
            .zip(self.contact.par_chunks_mut(INTEGRATE_CHUNK))
            .enumerate()
            .map(|(chunk, (((xs, vs), accelerations), contact))| {
                let first = chunk * INTEGRATE_CHUNK;
                let mut too_far = None;
                let mut contacts = 0;
                for k in 0..xs.len() {
                    let (i, x, v, a) = (first + k, &mut xs[k], &mut vs[k], accelerations[k]);
                    let previous = *x;
                    if let Some(u) = held.velocity(*x) {
                        // Moved as told: no force, no correction, no collision.
                        *v = u;
                        *x += dt * u;
                        contact[k] = false;
                    } else {
                        *v += kick * a;
                        // Advected with the transport velocity ũ = v + dt δa
                        // (Adami et al. 2013) and the XSPH correction, when on.
                        let drift_velocity = if xsph {
                            *v + drift[i] + dt * shift[i]
                        } else {
                            *v
                        };
                        *x += dt * drift_velocity;
                        // A particle with no wall particle within h at the
                        // start of the step cannot reach a wall in it (it
                        // moves less than h/2).
                        let resting = dt * a.length();
                        let mut touched =
                            near_wall[i] && boundaries.collide(x, v, previous, resting);
                        if held.keep_out::<SLIDE>(x, v, previous) && SLIDE {
                            // The slid point was not the collided one: it is
                            // collided too, and one that ends in a hold all
                            // the same (another, or pushed back by a wall)
                            // stops where it started.
                            touched |= near_wall[i] && boundaries.collide(x, v, previous, resting);
                            if held.blocks(*x) {
                                *x = previous;
                            }
                        }
                        contact[k] = touched;
                        contacts += usize::from(touched);
                    }
                    // Squared, so the common case takes no square root.
                    let moved2 = x.distance_squared(previous);
                    if too_far.is_none() && (moved2 > limit2 || moved2.is_nan()) {
                        too_far = Some((i, moved2.sqrt()));
                    }
                }
                (too_far, contacts)
            })
            .reduce(
                || (None, 0),
                |(a, ca), (b, cb)| {
                    let first = match (a, b) {
                        (Some(a), Some(b)) => Some(if a.0 < b.0 { a } else { b }),
                        (a, b) => a.or(b),
                    };
                    (first, ca + cb)
                },
            );
        let particles = &self.particles;
        if let Some(i) = first_index(&particles.positions, &particles.velocities, |x, v| {
            !(x.is_finite() && v.is_finite())
        }) {
            let quantity = if particles.positions[i].is_finite() {
                "velocity"
            } else {
                "position"
            };
            return Err(SolverError::NonFinite {
                step: self.steps,
                particle: particles.ids[i],
                quantity,
                position: particles.positions[i],
            });
        }
        if let Some((i, distance)) = moved_too_far {
            return Err(SolverError::StepTooLarge {
                step: self.steps,
                particle: particles.ids[i],
                distance,
                limit,
            });
        }
        self.wrap_periodic();
        Ok(contacts)
    }

    fn wrap_periodic(&mut self) {
        let (min, max, periodic) = (self.domain_min, self.domain_max, self.periodic);
        if !(periodic.x || periodic.y) {
            return;
        }
        let size = max - min;
        self.particles.positions.par_iter_mut().for_each(|x| {
            if periodic.x {
                x.x = min.x + (x.x - min.x).rem_euclid(size.x);
                if x.x >= max.x {
                    x.x = min.x;
                }
            }
            if periodic.y {
                x.y = min.y + (x.y - min.y).rem_euclid(size.y);
                if x.y >= max.y {
                    x.y = min.y;
                }
            }
        });
    }

    /// Removes particles inside open outflows and emits from open inflows.
    /// Returns whether the particle count changed.
    pub(crate) fn apply_openings(&mut self, dt: f32) -> bool {
        let mut changed = false;
        if self.outflows.iter().any(|o| o.open) {
            let outflows = &self.outflows;
            self.keep.clear();
            self.keep.par_extend(
                self.particles
                    .positions
                    .par_iter()
                    .map(|x| !outflows.iter().any(|o| o.contains(*x))),
            );
            let removed = self.keep.iter().filter(|k| !**k).count();
            if removed > 0 {
                self.particles.retain(&self.keep);
                self.counters.removed += removed as u64;
                changed = true;
            }
        }
        self.emitted.clear();
        let (spacing, depth) = (
            self.parameters.particle_spacing,
            self.parameters.support_radius(),
        );
        for inflow in &mut self.inflows {
            inflow.emit(
                dt,
                spacing,
                depth,
                &self.particles.positions,
                &mut self.lanes,
                &mut self.emitted,
            );
        }
        for &(x, v) in &self.emitted {
            self.particles.push(
                x,
                v,
                self.next_id,
                self.parameters.gravity,
                self.parameters.rest_density,
            );
            self.next_id += 1;
            self.counters.created += 1;
            changed = true;
        }
        changed
    }

    /// Fails if a particle is outside the domain on a non-periodic axis.
    pub(crate) fn check_domain(&self) -> Result<(), SolverError> {
        let (min, max, periodic) = (self.domain_min, self.domain_max, self.periodic);
        let outside = |x: &Vec2| {
            (!periodic.x && (x.x < min.x || x.x > max.x))
                || (!periodic.y && (x.y < min.y || x.y > max.y))
        };
        let positions = &self.particles.positions;
        match first_index(positions, positions, |x, _| outside(x)) {
            Some(i) => Err(SolverError::Escaped {
                step: self.steps,
                particle: self.particles.ids[i],
                position: self.particles.positions[i],
                min,
                max,
            }),
            None => Ok(()),
        }
    }

    pub(crate) fn stats(
        &self,
        dt: f32,
        limit: TimeStepLimit,
        fixed_step_exceeds: Option<TimeStepLimit>,
        contacts: usize,
    ) -> StepStats {
        let (kinetic, potential) = self.energies();
        StepStats {
            step: self.steps,
            time: self.time,
            dt,
            limit,
            fixed_step_exceeds,
            max_speed: self
                .particles
                .velocities
                .par_iter()
                .map(|v| v.length())
                .reduce(|| 0.0, f32::max),
            max_density_error: self.max_density_error,
            kinetic_energy: kinetic,
            potential_energy: potential,
            particle_count: self.particles.len(),
            created: self.counters.created,
            removed: self.counters.removed,
            contacts,
            divergence_iterations: 0,
            divergence_error: 0.0,
            density_iterations: 0,
            density_error: 0.0,
        }
    }

    /// Kinetic `Σ ½ m v²` and potential `−Σ m g·x` energy (J per metre of
    /// depth), summed in fixed chunks so the result does not depend on the
    /// thread count.
    pub(crate) fn energies(&self) -> (f64, f64) {
        let m = f64::from(self.mass);
        let g = self.parameters.gravity.as_dvec2();
        let chunks: Vec<(f64, f64)> = self
            .particles
            .velocities
            .par_chunks(REDUCTION_CHUNK)
            .zip(self.particles.positions.par_chunks(REDUCTION_CHUNK))
            .map(|(v, x)| {
                let kinetic: f64 = v.iter().map(|v| v.as_dvec2().length_squared()).sum();
                let potential: f64 = x.iter().map(|x| -g.dot(x.as_dvec2())).sum();
                (kinetic, potential)
            })
            .collect();
        let (kinetic, potential) = chunks
            .iter()
            .fold((0.0, 0.0), |s, c| (s.0 + c.0, s.1 + c.1));
        (0.5 * m * kinetic, m * potential)
    }

    /// Total momentum `Σ m v` (kg·m/s per metre of depth), deterministic.
    pub(crate) fn momentum(&self) -> glam::DVec2 {
        let m = f64::from(self.mass);
        let chunks: Vec<glam::DVec2> = self
            .particles
            .velocities
            .par_chunks(REDUCTION_CHUNK)
            .map(|v| v.iter().map(|v| v.as_dvec2()).sum())
            .collect();
        chunks.iter().copied().sum::<glam::DVec2>() * m
    }
}

/// The neighbour grid over the domain: cell size h; a margin of h on
/// non-periodic axes; exact period on periodic ones.
fn grid_config(scene: &Scene, h: f32) -> GridConfig {
    let d = scene.domain;
    let margin = Vec2::new(
        if d.periodic.x { 0.0 } else { h },
        if d.periodic.y { 0.0 } else { h },
    );
    GridConfig {
        min: d.min - margin,
        max: d.max + margin,
        cell_size: h,
        out_of_bounds: OutOfBounds::Clamp,
        periodic: d.periodic,
    }
}

/// WCSPH's acoustic step limit `C (h/2)/(c0 + v_max)` at Courant number
/// `courant` (DFSPH's transport sub-steps are as long).
pub(crate) fn acoustic_step(p: &FluidParameters, courant: f32, max_speed: f32) -> f32 {
    courant * (0.5 * p.support_radius()) / (p.sound_speed + max_speed)
}

/// The step from its limits, the binding one, and for a fixed step the
/// adaptive limit it exceeds (if any): `speed(courant)` is the scheme's
/// own speed limit (acoustic for WCSPH, the particle speed for DFSPH), then
/// the force limit `λ_f √(ℓ/|a|max)`, the viscous `λ_ν ℓ²/ν` and `max`.
pub(crate) fn choose_step(
    p: &FluidParameters,
    speed: impl FnOnce(f32) -> (f32, TimeStepLimit),
    max_acceleration: f32,
) -> (f32, TimeStepLimit, Option<TimeStepLimit>) {
    let smoothing = 0.5 * p.support_radius();
    let (courant, force, viscous, max) = match p.time_step {
        TimeStep::Adaptive {
            courant,
            force,
            viscous,
            max,
        } => (courant, force, viscous, max),
        TimeStep::Fixed(_) => (0.4, 0.25, 0.125, f32::INFINITY),
    };
    let mut limits = [
        speed(courant),
        (f32::INFINITY, TimeStepLimit::Force),
        (f32::INFINITY, TimeStepLimit::Viscosity),
        (max, TimeStepLimit::Maximum),
    ];
    if max_acceleration > 0.0 {
        limits[1].0 = force * (smoothing / max_acceleration).sqrt();
    }
    if p.dynamic_viscosity > 0.0 {
        limits[2].0 = viscous * smoothing * smoothing / p.kinematic_viscosity();
    }
    let (adaptive, binding) =
        limits
            .into_iter()
            .fold((f32::INFINITY, TimeStepLimit::Maximum), |best, l| {
                if l.0 < best.0 { l } else { best }
            });
    match p.time_step {
        TimeStep::Adaptive { .. } => (adaptive, binding, None),
        TimeStep::Fixed(dt) => (dt, TimeStepLimit::Fixed, (dt > adaptive).then_some(binding)),
    }
}

/// Most wall particles a scene may have (each costs about 60 bytes).
const MAX_WALL_PARTICLES: f64 = 1e8;

/// Refuses, before anything is allocated, a scene whose walls would need
/// more than [`MAX_WALL_PARTICLES`] particles: walls 10⁶ m long are refused
/// at once instead of filling the memory. (The neighbour grid needs no such
/// rule: its cell store grows with the particles, not with the domain, see
/// [`sph_spatial::cell_store_bytes`].)
fn check_size(scene: &Scene) -> Result<(), SolverError> {
    let p = &scene.fluid;
    let dx = f64::from(p.particle_spacing);
    let length: f64 = scene
        .walls
        .iter()
        .map(|w| {
            let v = w.vertices();
            let open: f64 = v.windows(2).map(|e| f64::from(e[0].distance(e[1]))).sum();
            let closing = match (w.is_closed(), v.first(), v.last()) {
                (true, Some(a), Some(b)) => f64::from(a.distance(*b)),
                _ => 0.0,
            };
            open + closing
        })
        .sum();
    let walls = crate::boundary::estimated_wall_particles(length, dx, p.support_ratio);
    if !walls.is_finite() || walls > MAX_WALL_PARTICLES {
        return Err(SolverError::InvalidScene(format!(
            "the walls are {length:.3e} m long, which at a particle spacing of {dx} m needs about \
             {walls:.2e} wall particles (at most {MAX_WALL_PARTICLES:.0e}); shorten the walls or \
             choose a larger spacing"
        )));
    }
    Ok(())
}

/// Rejects fluid placed outside the domain, inside an obstacle, or outside
/// every container.
fn check_placement(scene: &Scene, boundaries: &Boundaries) -> Result<(), SolverError> {
    let d = scene.domain;
    if let Some(i) = scene.positions.iter().position(|x| !x.is_finite()) {
        return Err(SolverError::InvalidScene(format!(
            "fluid particle {i} has a non-finite position {}",
            scene.positions[i]
        )));
    }
    if let Some(i) = scene.velocities.iter().position(|v| !v.is_finite()) {
        return Err(SolverError::InvalidScene(format!(
            "fluid particle {i} has a non-finite velocity {}",
            scene.velocities[i]
        )));
    }
    if let Some(i) = scene
        .positions
        .iter()
        .position(|x| x.cmplt(d.min).any() || x.cmpgt(d.max).any())
    {
        return Err(SolverError::InvalidScene(format!(
            "fluid particle {i} at {} is outside the domain {}..{}",
            scene.positions[i], d.min, d.max
        )));
    }
    let walls = boundaries.walls();
    let containers: Vec<_> = walls
        .iter()
        .filter(|w| w.is_closed() && w.side() == FluidSide::Inside)
        .collect();
    let obstacles: Vec<_> = walls
        .iter()
        .filter(|w| w.is_closed() && w.side() == FluidSide::Outside)
        .collect();
    let misplaced = scene.positions.par_iter().position_first(|x| {
        let in_container = containers.is_empty() || containers.iter().any(|w| w.contains(*x));
        let in_obstacle = obstacles.iter().any(|w| w.contains(*x));
        !in_container || in_obstacle
    });
    if let Some(i) = misplaced {
        return Err(SolverError::InvalidScene(format!(
            "fluid particle {i} at {} is outside the walls (outside every container or inside an obstacle)",
            scene.positions[i]
        )));
    }
    Ok(())
}
