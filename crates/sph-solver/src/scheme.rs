//! The methods: a [`Scheme`] owns its state and scratch and turns the world's
//! positions and velocities into densities, pressures and accelerations.
//!
//! The solver holds one `Box<dyn Scheme>`, chosen from the parameters when it
//! is built, and hands it the world once per step: the scheme orders the
//! step's phases and runs the passes its settings selected
//! ([`crate::passes`]), so no pair loop tests a setting of the run. [`Wcsph`]
//! is the weakly compressible scheme (Tait or linear equation of state,
//! explicit pressure); [`crate::dfsph::Dfsph`], the divergence-free pressure
//! solver that iterates, is the other implementation of the same trait.

use std::time::Instant;

use glam::Vec2;
use rayon::prelude::*;
use sph_spatial::SLOT_PADDING;

use crate::error::SolverError;
use crate::pairs::PairConstants;
use crate::params::{FluidParameters, FluidScheme, Integrator};
use crate::passes::WallDensity;
use crate::passes::{
    FluidCoefficients, FluidDensityPass, FluidForcePass, FluidInputs, FluidOutputs, WallForcePass,
    WallInputs, pressure_term, select_density_pass, select_force_pass, select_wall_pass,
};
use crate::solver::{Held, World};
use crate::state::StepStats;

/// Particles per parallel task of the pair passes.
const PASS_CHUNK: usize = 2048;

/// A method: the order of a step's phases, what it computes at the current
/// positions, and the state it keeps between steps.
///
/// The phases every scheme shares (grid and sort, time-step limits, wall
/// motion, integration with collision, openings, checks, the step's stats)
/// are methods of [`World`]; a scheme calls them in its own order.
pub(crate) trait Scheme: std::fmt::Debug + Send + Sync {
    /// The method's name, as scene files spell it.
    fn name(&self) -> &'static str;
    /// Advances `world` by one time step.
    fn step(&mut self, world: &mut World) -> Result<StepStats, SolverError>;
    /// Sorts the particles into the grid and fills what the scheme computes
    /// at the current positions (densities, pressures, accelerations) without
    /// advancing; the parity tests compare it with a scalar reference.
    #[cfg_attr(not(test), allow(dead_code))]
    fn evaluate(&mut self, world: &mut World) -> Result<(), SolverError>;
    /// The advection corrections of the last evaluation: the XSPH drift
    /// velocity and the transport-velocity shift acceleration, one per
    /// particle, or empty when off.
    fn advection(&self) -> (&[Vec2], &[Vec2]);
    /// Restores the advection corrections (from a snapshot).
    fn set_advection(&mut self, drift: Vec<Vec2>, shift: Vec<Vec2>);
}

/// The scheme for `parameters` ([`FluidParameters::scheme`]).
pub(crate) fn for_parameters(parameters: &FluidParameters) -> Box<dyn Scheme> {
    match parameters.scheme {
        FluidScheme::Wcsph => Box::new(Wcsph::new(parameters)),
        FluidScheme::Dfsph => Box::new(crate::dfsph::Dfsph::new(parameters)),
    }
}

/// The structure-of-arrays inputs of the force passes, in slot order.
#[derive(Debug, Default)]
struct ForceScratch {
    velocity_x: Vec<f32>,
    velocity_y: Vec<f32>,
    pressure: Vec<f32>,
    pressure_term: Vec<f32>,
    inv_density: Vec<f32>,
    density: Vec<f32>,
}

impl ForceScratch {
    /// The filled arrays as the passes read them ([`Wcsph::fill_force_inputs`]).
    fn inputs<'a>(
        &'a self,
        grid: &'a sph_spatial::Grid,
        constants: PairConstants,
    ) -> FluidInputs<'a> {
        FluidInputs {
            grid,
            velocity_x: &self.velocity_x,
            velocity_y: &self.velocity_y,
            pressure: &self.pressure,
            pressure_term: &self.pressure_term,
            inv_density: &self.inv_density,
            density: &self.density,
            constants,
            smoothing: 0.5 * constants.h,
        }
    }
}

/// Weakly compressible SPH: density by summation, pressure from the
/// equation of state, forces from the symmetric (or the paper's) pressure
/// form, viscosity, artificial viscosity, XSPH and transport velocity as set.
#[derive(Debug)]
pub(crate) struct Wcsph {
    /// The density kernels of the wall term (sph-kernels, as the wall
    /// extrapolation uses them).
    wall_density: WallDensity,
    /// The support radius's pair-formula constants.
    pair_constants: PairConstants,
    /// The passes this run's settings select (chosen once, in `new`).
    density_pass: FluidDensityPass,
    force_pass: FluidForcePass,
    wall_pass: WallForcePass,
    soa: ForceScratch,
    /// XSPH drift velocity, when XSPH or the transport velocity is on.
    drift: Vec<Vec2>,
    /// Transport-velocity shift acceleration (Adami et al. 2013), when on.
    shift: Vec<Vec2>,
}

impl Wcsph {
    /// The scheme for `p`, with its passes selected.
    pub(crate) fn new(p: &FluidParameters) -> Self {
        let h = p.support_radius();
        Self {
            wall_density: WallDensity::new(p),
            pair_constants: PairConstants::new(h),
            density_pass: select_density_pass(p),
            force_pass: select_force_pass(p),
            wall_pass: select_wall_pass(p),
            soa: ForceScratch::default(),
            drift: Vec::new(),
            shift: Vec::new(),
        }
    }
}

impl Scheme for Wcsph {
    fn name(&self) -> &'static str {
        "wcsph"
    }

    /// Evaluate (grid, density, forces) unless Verlet's accelerations are
    /// still valid, time step, walls, kick–drift–collide, openings, checks;
    /// Verlet's second kick at the new positions.
    fn step(&mut self, world: &mut World) -> Result<StepStats, SolverError> {
        if !world.accelerations_valid || world.parameters.integrator == Integrator::SymplecticEuler
        {
            self.evaluate_all(world)?;
        }
        let (dt, limit, fixed_step_exceeds) = world.time_step();
        world.warn_fixed_step(dt, fixed_step_exceeds);

        let start = Instant::now();
        let end_time = world.time + f64::from(dt);
        world.boundaries.advance(end_time as f32, dt)?;
        world.phase_times.boundaries += start.elapsed();

        let start = Instant::now();
        let kick = if world.parameters.integrator == Integrator::VelocityVerlet {
            0.5 * dt
        } else {
            dt
        };
        let contacts = world.integrate::<false>(dt, kick, &self.drift, &self.shift)?;
        world.phase_times.integrate += start.elapsed();

        let start = Instant::now();
        let count_changed = world.apply_openings(dt);
        world.check_domain()?;
        world.phase_times.boundaries += start.elapsed();

        world.time = end_time;
        world.steps += 1;
        if world.parameters.integrator == Integrator::VelocityVerlet {
            // Second kick with the forces at the new positions.
            self.evaluate_all(world)?;
            let half = 0.5 * dt;
            let held = Held {
                holds: &world.holds,
                inflows: &world.inflows,
                depth: world.parameters.support_radius(),
            };
            let particles = &mut world.particles;
            particles
                .velocities
                .par_iter_mut()
                .zip(&particles.accelerations)
                .zip(&particles.positions)
                .for_each(|((v, a), x)| match held.velocity(*x) {
                    Some(u) => *v = u,
                    None => *v += half * *a,
                });
            world.accelerations_valid = true;
        }
        if count_changed {
            world.accelerations_valid = false;
        }
        Ok(world.stats(dt, limit, fixed_step_exceeds, contacts))
    }

    fn evaluate(&mut self, world: &mut World) -> Result<(), SolverError> {
        self.evaluate_all(world)
    }

    fn advection(&self) -> (&[Vec2], &[Vec2]) {
        (&self.drift, &self.shift)
    }

    fn set_advection(&mut self, drift: Vec<Vec2>, shift: Vec<Vec2>) {
        self.drift = drift;
        self.shift = shift;
    }
}

impl Wcsph {
    /// Grid, density and pressure, forces: fills densities, pressures,
    /// accelerations (and the XSPH drift correction).
    fn evaluate_all(&mut self, world: &mut World) -> Result<(), SolverError> {
        let start = Instant::now();
        world.rebuild_grid()?;
        world.phase_times.grid += start.elapsed();

        let start = Instant::now();
        self.evaluate_density(world)?;
        world.phase_times.density += start.elapsed();

        let start = Instant::now();
        self.evaluate_forces(world);
        world.phase_times.forces += start.elapsed();
        Ok(())
    }

    fn evaluate_density(&mut self, world: &mut World) -> Result<(), SolverError> {
        let worst = sum_densities::<true>(
            world,
            self.density_pass,
            &self.pair_constants,
            self.wall_density,
        );
        let worst = held_as_boundary::<true>(world).unwrap_or(worst);
        // The fluid's final densities and pressures, in slot order: for the
        // wall extrapolation and the force passes.
        self.fill_force_inputs(world);
        // Dummy walls only (the Akinci sheet has no state to extrapolate).
        let fluid = self.soa.inputs(&world.grid, self.pair_constants);
        world
            .boundaries
            .extrapolate(&fluid, &world.parameters, world.body_force);
        check_densities(world, worst)
    }

    /// Fills the structure-of-arrays inputs of the force passes (slot order,
    /// padded with finite values).
    fn fill_force_inputs(&mut self, world: &World) {
        let n = world.particles.len();
        let len = n + SLOT_PADDING;
        let form = world.parameters.pressure_force;
        let soa = &mut self.soa;
        for v in [
            &mut soa.velocity_x,
            &mut soa.velocity_y,
            &mut soa.pressure,
            &mut soa.pressure_term,
            &mut soa.inv_density,
        ] {
            v.resize(len, 0.0);
        }
        soa.density.resize(len, 1.0);
        let particles = &world.particles;
        soa.velocity_x[..n]
            .par_chunks_mut(PASS_CHUNK)
            .zip(soa.velocity_y[..n].par_chunks_mut(PASS_CHUNK))
            .zip(soa.pressure[..n].par_chunks_mut(PASS_CHUNK))
            .zip(soa.pressure_term[..n].par_chunks_mut(PASS_CHUNK))
            .zip(soa.inv_density[..n].par_chunks_mut(PASS_CHUNK))
            .zip(soa.density[..n].par_chunks_mut(PASS_CHUNK))
            .enumerate()
            .for_each(|(chunk, (((((vx, vy), pressure_out), term), inv), rho))| {
                let first = chunk * PASS_CHUNK;
                for k in 0..vx.len() {
                    let i = first + k;
                    let v = particles.velocities[i];
                    let (density, pressure) = (particles.densities[i], particles.pressures[i]);
                    let inv_density = 1.0 / density;
                    vx[k] = v.x;
                    vy[k] = v.y;
                    pressure_out[k] = pressure;
                    term[k] = pressure_term(form, pressure, inv_density);
                    inv[k] = inv_density;
                    rho[k] = density;
                }
            });
        // Padding: finite, and zero-weighted by the passes' lane masks.
        soa.velocity_x[n..].fill(0.0);
        soa.velocity_y[n..].fill(0.0);
        soa.pressure[n..].fill(0.0);
        soa.pressure_term[n..].fill(0.0);
        soa.inv_density[n..].fill(1.0);
        soa.density[n..].fill(1.0);
    }

    /// The force passes; [`Self::fill_force_inputs`] ran in the density
    /// evaluation.
    fn evaluate_forces(&mut self, world: &mut World) {
        let p = world.parameters;
        let n = world.particles.len();
        // The XSPH correction and the transport-velocity shift are stored
        // only when one of them is on (16 bytes a particle).
        let tvf = p.transport_pressure > 0.0;
        let xsph_on = p.xsph > 0.0 || tvf;
        if xsph_on {
            self.drift.clear();
            self.drift.resize(n, Vec2::ZERO);
            self.shift.clear();
            self.shift.resize(n, Vec2::ZERO);
        } else {
            self.drift = Vec::new();
            self.shift = Vec::new();
        }
        let inputs = self.soa.inputs(&world.grid, self.pair_constants);
        let coefficients = FluidCoefficients {
            body: p.gravity + world.body_force,
            mass: world.mass,
            viscosity: p.dynamic_viscosity * world.viscosity_calibration,
            artificial: p.artificial_viscosity * p.sound_speed,
            xsph: p.xsph,
            background: p.transport_pressure,
        };
        let walls = WallInputs {
            boundaries: &world.boundaries,
            velocities: &world.particles.velocities,
            near_wall: &world.near_wall,
            pairs: &world.wall_pairs,
            rest_density: p.rest_density,
        };
        force_passes(
            (self.force_pass, self.wall_pass),
            (&inputs, &walls, &coefficients),
            &mut world.particles.accelerations,
            &mut self.drift,
            &mut self.shift,
        );
    }
}

/// The fluid and wall force passes over every particle, in chunks of
/// [`PASS_CHUNK`] slots: accelerations, and the XSPH drift and transport
/// shift into `drift` and `shift` when they are not empty (both or neither;
/// the passes write only what their run-fixed options compute).
pub(crate) fn force_passes(
    (force_pass, wall_pass): (FluidForcePass, WallForcePass),
    (inputs, walls, coefficients): (&FluidInputs<'_>, &WallInputs<'_>, &FluidCoefficients),
    accelerations: &mut [Vec2],
    drift: &mut [Vec2],
    shift: &mut [Vec2],
) {
    let run = |chunk: usize, a: &mut [Vec2], d: &mut [Vec2], s: &mut [Vec2]| {
        let first = chunk * PASS_CHUNK;
        force_pass(
            inputs,
            coefficients,
            first,
            FluidOutputs {
                acceleration: &mut *a,
                drift: &mut *d,
                shift: &mut *s,
            },
        );
        wall_pass(
            inputs,
            walls,
            coefficients,
            first,
            FluidOutputs {
                acceleration: a,
                drift: d,
                shift: s,
            },
        );
    };
    if drift.is_empty() {
        accelerations
            .par_chunks_mut(PASS_CHUNK)
            .enumerate()
            .for_each(|(chunk, a)| run(chunk, a, &mut [], &mut []));
    } else {
        accelerations
            .par_chunks_mut(PASS_CHUNK)
            .zip(drift.par_chunks_mut(PASS_CHUNK))
            .zip(shift.par_chunks_mut(PASS_CHUNK))
            .enumerate()
            .for_each(|(chunk, ((a, d), s))| run(chunk, a, d, s));
    }
}

/// The densities of the fluid (the pair pass times the mass, plus the walls'
/// share times ρ0), the near-wall flags and the wall neighbours
/// ([`crate::boundary::WallPairs`]) at the current positions, and,
/// with `EOS`, the pressures by the equation of state; returns the largest
/// density (a max, so it does not depend on the order: deterministic).
pub(crate) fn sum_densities<const EOS: bool>(
    world: &mut World,
    density_pass: FluidDensityPass,
    constants: &PairConstants,
    wall_density: WallDensity,
) -> f32 {
    let p = &world.parameters;
    let (grid, boundaries, mass) = (&world.grid, &world.boundaries, world.mass);
    let positions = &world.particles.positions;
    let rest_density = p.rest_density;
    world.near_wall.resize(positions.len(), false);
    let pair_lists = world.wall_pairs.chunks_mut(positions.len(), PASS_CHUNK);
    world
        .particles
        .densities
        .par_chunks_mut(PASS_CHUNK)
        .zip(world.particles.pressures.par_chunks_mut(PASS_CHUNK))
        .zip(world.near_wall.par_chunks_mut(PASS_CHUNK))
        .zip(pair_lists.par_iter_mut())
        .enumerate()
        .map(|(chunk, (((densities, pressures), near_wall), pairs))| {
            let first = chunk * PASS_CHUNK;
            pairs.clear();
            density_pass(grid, constants, first, densities);
            let mut worst = f32::NEG_INFINITY;
            let mut cached = ((u32::MAX, u32::MAX), false);
            for (k, (density, near_wall)) in
                densities.iter_mut().zip(near_wall.iter_mut()).enumerate()
            {
                let cell = grid.slot_cell(first + k);
                if cell != cached.0 {
                    cached = (cell, boundaries.block_may_be_near(cell.0, cell.1));
                }
                let (wall, near) = if cached.1 {
                    wall_density.share(boundaries, positions[first + k], &mut pairs.pairs)
                } else {
                    (0.0, false)
                };
                pairs.end_slot();
                *near_wall = near;
                *density = mass * *density + rest_density * wall;
                worst = worst.max(*density);
            }
            if EOS {
                p.pressures(densities, pressures);
            }
            worst
        })
        .reduce(|| f32::NEG_INFINITY, f32::max)
}

/// Held particles ([`crate::Hold`]s, inflow buffers) as boundary particles of
/// the pressure: each held particle that has free neighbours takes their
/// Shepard-weighted pressure (poly6 weights, as the dummy walls extrapolate)
/// plus the head of the body force across the gap,
/// `p_h = Σ_f (p_f + ρ_f (g + b)·(x_h − x_f)) W_hf / Σ_f W_hf`, instead of
/// the equation of state of its own density. A held particle is placed by its
/// prescribed motion, not by the pressure, so a held row that the free liquid
/// crowds against (an inflow buffer's plug flow meeting a no-slip stub, a
/// shut valve's plug with the chamber pressing on it) would otherwise compress
/// without bound and push the free liquid away at many times the flow speed
/// (measured in the heart at dx = 1.1 mm: 6 % in the buffer's last row, free
/// particles below it kicked to 0.8 m/s in a 0.05 m/s inflow). With
/// `EXTRAPOLATE = false` (DFSPH, whose solves treat held particles as walls)
/// only the flags are set. Sets `world.held_flags` (empty when nothing is
/// held) and returns the largest density of the free particles (`None` when
/// nothing is held): a held particle's density is that of a boundary
/// particle, set by its prescribed placement, so the step's density error
/// counts the free ones. Run after the densities and pressures, before the
/// walls' extrapolation reads the fluid pressures.
pub(crate) fn held_as_boundary<const EXTRAPOLATE: bool>(world: &mut World) -> Option<f32> {
    if !world.holds_any() {
        world.held_flags.clear();
        return None;
    }
    let held = Held {
        holds: &world.holds,
        inflows: &world.inflows,
        depth: world.parameters.support_radius(),
    };
    let (positions, densities) = (&world.particles.positions, &world.particles.densities);
    world.held_flags.resize(positions.len(), false);
    let free_worst = world
        .held_flags
        .par_iter_mut()
        .zip(positions.par_iter().zip(densities.par_iter()))
        .map(|(flag, (x, d))| {
            *flag = held.velocity(*x).is_some();
            if *flag { f32::NEG_INFINITY } else { *d }
        })
        .reduce(|| f32::NEG_INFINITY, f32::max);
    if !EXTRAPOLATE {
        return Some(free_worst);
    }
    let p = &world.parameters;
    let h = p.support_radius();
    let kernel = sph_kernels::Kernel::<sph_kernels::Poly6, f32, 2>::new(h);
    let load = p.gravity + world.body_force;
    let clamp = p.clamp_negative_pressure;
    let (grid, particles, flags) = (&world.grid, &world.particles, &world.held_flags);
    world.held_pressures.resize(positions.len(), 0.0);
    world
        .held_pressures
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, out)| {
            let own = particles.pressures[i];
            if !flags[i] {
                *out = own;
                return;
            }
            let (mut weight, mut sum) = (0.0f32, 0.0f32);
            grid.for_each_neighbor(&particles.positions, i, h, |j, r, d| {
                // r = x_h − x_j.
                if !flags[j] {
                    let w = kernel.value(d);
                    weight += w;
                    sum += w * (particles.pressures[j] + particles.densities[j] * load.dot(r));
                }
            });
            *out = if weight > 0.0 {
                let extrapolated = sum / weight;
                if clamp {
                    extrapolated.max(0.0)
                } else {
                    extrapolated
                }
            } else {
                own
            };
        });
    std::mem::swap(&mut world.particles.pressures, &mut world.held_pressures);
    Some(free_worst)
}

/// Records the largest density error from `worst` (the largest density; of
/// the free particles when some are held, [`held_as_boundary`]) and fails on
/// the first non-finite density or one above `max_density_ratio`.
pub(crate) fn check_densities(world: &mut World, worst: f32) -> Result<(), SolverError> {
    let rest_density = world.parameters.rest_density;
    let max_ratio = world.parameters.max_density_ratio;
    world.max_density_error = (worst / rest_density - 1.0).max(0.0);
    let densities = &world.particles.densities;
    let bad = crate::state::first_index(densities, densities, |d, _| {
        !d.is_finite() || *d > max_ratio * rest_density
    });
    let Some(i) = bad else {
        return Ok(());
    };
    let d = densities[i];
    let (particle, position) = (world.particles.ids[i], world.particles.positions[i]);
    Err(if d.is_finite() {
        SolverError::DensityOutOfBounds {
            step: world.steps,
            particle,
            position,
            ratio: d / rest_density,
            max: max_ratio,
        }
    } else {
        SolverError::NonFinite {
            step: world.steps,
            particle,
            quantity: "density",
            position,
        }
    })
}
