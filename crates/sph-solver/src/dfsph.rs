//! Divergence-free SPH (Bender & Koschier 2015, 2017): the second pressure
//! scheme ([`FluidScheme::Dfsph`](crate::FluidScheme::Dfsph); model in
//! `docs/physics.md` § Pressure solvers).
//!
//! A step, in order:
//! 1. the grid and the sort into slot order (the warm-start stiffnesses of
//!    the last step travel with the particles, [`Particles`](crate::Particles));
//! 2. densities `ρ_i = Σ_j m W_ij + ρ0 Σ_b V_b W_ib` (fluid and walls) and the
//!    factors `α_i = 1 / (|Σ_j V ∇W_ij + Σ_b V_b ∇W_ib|² + Σ_j |V ∇W_ij|²)`
//!    with `V = m/ρ0`;
//! 3. the divergence solve on the velocity: drive `max(Dρ/Dt, 0)` to zero;
//! 4. the non-pressure forces (body force, viscosity, artificial viscosity)
//!    through the WCSPH force passes with zero pressure, and the time step
//!    (particle-speed CFL);
//! 5. the predicted velocity `v* = v + dt a` and the density solve on it:
//!    drive the predicted compression `max(ρ/ρ0 + dt Dρ/Dt/ρ0 − 1, 0)` to zero;
//! 6. wall motion, `x += dt v*` with the collision layer, openings, checks.
//!
//! With a free surface or walls, both solves are Jacobi iterations on a
//! stiffness κ per particle: an
//! iteration computes each particle's source from its neighbours' velocities
//! (one gather), turns it into `Δκ_i = b_i α_i / s²`, and moves every free
//! particle by `Δv_i = −s (V Σ_j (Δκ_i + Δκ_j) ∇W_ij + Σ_b V_b (Δκ_i + Δκ_b) ∇W_ib)`
//! (a second gather; s = dt for the density solve, 1 for the divergence
//! solve, whose κ is stored times its step). A dummy particle's `Δκ_b` is
//! the Shepard average of the fluid's `Δκ` around it, as its pressure is
//! under WCSPH ([`WallStiffness::Extrapolated`]); the Akinci sheet's is the
//! fluid particle's own (`Δκ_b = Δκ_i`, [`WallStiffness::Mirrored`]). Both
//! walls enter by their volumes `V_b`. No pass scatters, so the result is
//! the same for any thread count. Held particles ([`Hold`](crate::Hold), inflow buffers) keep their
//! prescribed velocity and have no κ of their own: the fluid next to them
//! sees them as it sees a wall.
//!
//! A liquid with no free surface this step (every free particle at least
//! [`SEALED_RATIO`] of ρ0: a channel, a closed chamber) cannot change its
//! volume, so both solves drive the deviations of their sources from the
//! mean to zero (then clamped), not the sources themselves.
//!
//! A liquid that fills a periodic domain with no wall and may pull
//! (`clamp_negative_pressure = false`) solves the two-sided problem instead
//! (sources not clamped), and drives their deviation from the mean to zero:
//! a uniform compression (a sheared lattice's summation density drifts so)
//! is out of reach of any pressure there, and chasing it made κ grow without
//! bound. Jacobi sweeps diverge on that problem, so it is solved by
//! conjugate gradients ([`Dfsph::conjugate_gradient`]).
//!
//! A liquid declared confined ([`DfsphSolve::Confined`]: it fills its
//! container, walls and held particles on every side, as the heart's blood)
//! takes the two-sided problem in every step, its sources' mean kept, with
//! the held particles' κ extrapolated from the free liquid, by BiCGSTAB
//! ([`Dfsph::bicgstab`]). Its held particles push their free neighbours by
//! their own compression ([`held_push`]), and in the density solve the held
//! particles that turn free later (an inflow's buffer, a plug that asks for
//! it) are rows of their own where they meet the free liquid
//! ([`Dfsph::mark_held_rows`]):
//! their velocity stays prescribed, their κ moves the free neighbours until
//! the row meets ρ0, so a row is released at the density it should have.
//!
//! The transport velocity (`transport_pressure` > 0) shifts the particles
//! as far per second as under WCSPH, in sub-steps of WCSPH's acoustic step
//! ([`Dfsph::transport_shift`]); the velocity itself is the solves'.

use std::time::Instant;

use glam::Vec2;
use rayon::prelude::*;
use sph_spatial::SLOT_PADDING;

use crate::dfsph_passes::{self, ChunkPairs, DfsphPasses, TransportInputs};
use crate::error::SolverError;
use crate::pairs::PairConstants;
use crate::params::{DfsphParameters, DfsphSolve, FluidParameters, TimeStep, TimeStepLimit};
use crate::passes::WallDensity;
use crate::passes::{
    FluidCoefficients, FluidDensityPass, FluidForcePass, FluidInputs, WallForcePass, WallInputs,
    select_density_pass, select_force_pass, select_wall_pass,
};
use crate::scheme::Scheme;
use crate::solver::World;
use crate::state::StepStats;

/// Particles per parallel task (and per partial sum of the mean errors).
const CHUNK: usize = 2048;

/// A mirrored wall particle carries the fluid particle's own κ, in the
/// symmetric pair form `(κ_i + κ_b) V_b ∇W_ib` with `κ_b = κ_i`: twice its κ.
/// The factors α count a wall so for both wall models (for dummy layers an
/// upper bound of the particle's own share, so the sweeps there are slightly
/// under-relaxed).
const MIRROR: f32 = 2.0;

/// A liquid counts as sealed in a step when every free particle's density
/// ratio `ρ_i/ρ0` at the step's start is at least this: no particle has the
/// truncated neighbourhood of a free surface (whose rows sit at 0.5–0.8 of
/// ρ0). Its volume is then the container's, so a uniform compression is out
/// of reach of any pressure: both solves drive the sources' deviations from
/// their mean to zero instead of the sources themselves (as the enclosed
/// periodic liquid does). Chasing the uniform part made a channel's summation
/// density creep up (its mean compression 6e-8 → 4e-5 over 1 s) and its
/// pressure slow the flow by 19 % (docs/validation.md).
const SEALED_RATIO: f32 = 0.9;

/// A held particle that turns free later is a row of the confined density
/// solve when its free neighbours carry at least this share of its
/// `Σ_j |∇W_hj|` ([`Dfsph::mark_held_rows`]): only they can move to correct
/// its density, and a row with few of them asks them to move far in one step
/// (at 0.5 the heart's inflow rows shot out at up to 9.6 m/s at 0.8 mm,
/// docs/heart.md §8).
const HELD_ROW_SHARE: f32 = 0.3;

/// The density relaxation of a held row (β of its own density error a
/// step): a row spends hundreds of steps next to the free liquid before it
/// is released, and its few free neighbours answer a larger correction by a
/// kick (at 0.2 the heart's inflow rows left at 4–5 % at 0.8 mm,
/// docs/heart.md §8).
const HELD_ROW_RELAXATION: f32 = 0.05;

/// The most iterations a density solve spends on its peak tolerance
/// (`DfsphParameters::density_peak_tolerance`); after them the mean
/// tolerance alone stops it.
const PEAK_ITERATIONS: u32 = 20;

/// Which stiffness a wall particle carries in the solves' velocity change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum WallStiffness {
    /// Dummy layers: the Shepard average of the fluid's κ around the wall
    /// particle, one value every fluid neighbour sees. Mirroring instead
    /// (each fluid particle meeting the wall at its own κ) drove a settled
    /// tank into a steady flow of about 6 cm/s, largest along its side walls,
    /// and into splashing without artificial viscosity (docs/validation.md).
    Extrapolated,
    /// The Akinci sheet: the fluid particle's own κ (`κ_b = κ_i`).
    Mirrored,
}

impl WallStiffness {
    fn for_model(model: crate::WallModel) -> Self {
        match model {
            crate::WallModel::Dummy => Self::Extrapolated,
            crate::WallModel::Akinci => Self::Mirrored,
        }
    }

    /// The factor of the particle's own `κ_i Σ_b V_b ∇W_ib` in its velocity change.
    fn own_factor(self) -> f32 {
        match self {
            Self::Extrapolated => 1.0,
            Self::Mirrored => MIRROR,
        }
    }
}

/// Iterations in a row whose error grows, ending above [`DIVERGED_GROWTH`]
/// times the solve's first error, before a solve counts as diverged. A
/// Jacobi sweep may raise the mean of the clamped sources for a while as it
/// moves compression around (measured: a dam break at dx = 0.01 m rises
/// from 3.0e-2 to a plateau at 3.6e-2 in its second divergence solve).
const GROWING_ITERATIONS: u32 = 10;

/// See [`GROWING_ITERATIONS`].
const DIVERGED_GROWTH: f32 = 2.0;

/// Which of the two solves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Solve {
    /// The velocity divergence, at the start of the step.
    Divergence,
    /// The predicted density, after the non-pressure forces.
    Density,
}

impl Solve {
    fn name(self) -> &'static str {
        match self {
            Self::Divergence => "divergence",
            Self::Density => "density",
        }
    }

    fn index(self) -> usize {
        match self {
            Self::Divergence => 0,
            Self::Density => 1,
        }
    }
}

/// The most transport sub-steps a step takes (a step at most this many
/// acoustic steps long is sub-stepped in full).
const MAX_TRANSPORT_SUBSTEPS: usize = 64;

/// The scheme's per-step arrays, in slot order (`vx`, `vy`, `k`, `density`,
/// `inv_density`, `zeros` padded by [`SLOT_PADDING`] finite entries).
#[derive(Debug, Default)]
struct Scratch {
    vx: Vec<f32>,
    vy: Vec<f32>,
    /// The κ (or Δκ) the velocity pass reads.
    k: Vec<f32>,
    /// The dummy particles' κ (or Δκ), averaged from `k`.
    wall_kappa: Vec<f32>,
    /// Per dummy particle, the fluid slots it serves and their Shepard
    /// weights ([`WallNeighbours`]).
    wall_neighbours: WallNeighbours,
    /// Whether the liquid has no free surface this step ([`SEALED_RATIO`]).
    sealed: bool,
    /// Whether the two-sided solve drives the sources' deviations from
    /// their mean to zero (a liquid with no wall) rather than the sources
    /// themselves (a confined liquid, whose walls reach the uniform part).
    remove_mean: bool,
    density: Vec<f32>,
    inv_density: Vec<f32>,
    /// Zero pressure terms (the force pass) and pressures (the wall extrapolation).
    zeros: Vec<f32>,
    /// Confined: the held particles' own-compression pressures (zero for
    /// the free ones) and their pressure terms, for the force pass.
    push_pressure: Vec<f32>,
    push_term: Vec<f32>,
    alpha: Vec<f32>,
    /// `Σ_b V_b ∇W_ib`.
    wall_gradient: Vec<Vec2>,
    /// `Σ_b V_b v_b·∇W_ib`.
    wall_flux: Vec<f32>,
    /// The density ratio `ρ_i/ρ0`.
    ratio: Vec<f32>,
    /// The solve's source `b_i` (clamped at ≥ 0).
    source: Vec<f32>,
    /// Pair sums of the passes.
    sums: Vec<Vec2>,
    /// Pair sums of the factor pass.
    squares: Vec<f32>,
    /// Per chunk of [`CHUNK`] slots, the fluid neighbours and their kernel
    /// gradients (listed by the factor pass, read by the solves).
    pairs: Vec<ChunkPairs>,
    /// Whether a particle moves freely (not held).
    free: Vec<bool>,
    /// The velocity at the start of the step.
    start: Vec<Vec2>,
    /// The held particles' slots (listed once a step) and their
    /// extrapolated `k` (a confined liquid's solves).
    held: Vec<u32>,
    held_k: Vec<f32>,
    /// Confined: the held particles that are rows of the density solve
    /// (inflow buffers' and some plugs' next to the free liquid,
    /// [`Dfsph::mark_held_rows`]).
    held_row: Vec<bool>,
    /// The rows of the current solve: the free particles, and in a confined
    /// density solve the held rows.
    rows: Vec<bool>,
    /// The held particles whose `k` the current solve extrapolates (those
    /// that are not its rows).
    extrapolated: Vec<u32>,
    /// BiCGSTAB's vectors (a confined liquid's solves).
    krylov: Krylov,
    /// The transport-velocity shift acceleration (zero drift beside it),
    /// when `transport_pressure` is on; empty otherwise.
    drift: Vec<Vec2>,
    shift: Vec<Vec2>,
    /// The transport sub-steps' positions and sums.
    transport_positions: Vec<Vec2>,
    transport_sums: Vec<Vec2>,
    /// Conjugate gradients (enclosed liquids): the residual, the
    /// preconditioned residual, the operator applied to the direction (the
    /// direction itself is `k`) and the direction's velocity change.
    residual: Vec<f32>,
    preconditioned: Vec<f32>,
    product: Vec<f32>,
    dvx: Vec<f32>,
    dvy: Vec<f32>,
}

/// BiCGSTAB's vectors, kept between solves for their storage: the residual
/// `r`, the shadow `r̂`, `v = B p̂`, the direction `p`, the preconditioned
/// `p̂` and `ŝ`, the intermediate residual `s`, and `p̂`'s velocity change.
#[derive(Debug, Default)]
struct Krylov {
    r: Vec<f32>,
    shadow: Vec<f32>,
    v: Vec<f32>,
    p: Vec<f32>,
    p_hat: Vec<f32>,
    s_hat: Vec<f32>,
    s: Vec<f32>,
    dvx_p: Vec<f32>,
    dvy_p: Vec<f32>,
}

impl Krylov {
    /// `r = r̂ = b`, every other vector `n` zeros.
    fn start(&mut self, b: &[f32]) {
        let n = b.len();
        for x in [&mut self.r, &mut self.shadow] {
            x.clear();
            x.extend_from_slice(b);
        }
        for x in [
            &mut self.v,
            &mut self.p,
            &mut self.p_hat,
            &mut self.s_hat,
            &mut self.s,
            &mut self.dvx_p,
            &mut self.dvy_p,
        ] {
            x.clear();
            x.resize(n, 0.0);
        }
    }
}

/// The fluid neighbours of every wall particle, the recorded fluid-to-wall
/// pairs turned around once per step (in slot order, so deterministic):
/// wall particle `b`'s run is `starts[b]..starts[b + 1]` of `slots` and
/// `weights`, the weights `(1 − r²/h²)³` normalised to sum to one (poly6, the
/// weight the WCSPH extrapolation uses).
#[derive(Debug, Default)]
struct WallNeighbours {
    starts: Vec<u32>,
    slots: Vec<u32>,
    weights: Vec<f32>,
    /// Each run's next free entry while filling (kept for its capacity).
    cursor: Vec<u32>,
}

impl WallNeighbours {
    /// Rebuilds the lists from `world`'s recorded wall pairs.
    fn rebuild(&mut self, world: &World, h2: f32) {
        let walls = world.boundaries.positions().len();
        let n = world.particles.len();
        let (pairs, near_wall) = (&world.wall_pairs, &world.near_wall);
        self.starts.clear();
        self.starts.resize(walls + 1, 0);
        for i in (0..n).filter(|&i| near_wall[i]) {
            for pair in pairs.of(i) {
                self.starts[pair.b as usize + 1] += 1;
            }
        }
        for b in 0..walls {
            self.starts[b + 1] += self.starts[b];
        }
        let total = self.starts[walls] as usize;
        self.slots.clear();
        self.slots.resize(total, 0);
        self.weights.clear();
        self.weights.resize(total, 0.0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.starts[..walls]);
        let inv_h2 = 1.0 / h2;
        for i in (0..n).filter(|&i| near_wall[i]) {
            for pair in pairs.of(i) {
                let at = self.cursor[pair.b as usize] as usize;
                self.cursor[pair.b as usize] += 1;
                self.slots[at] = i as u32;
                let u = (1.0 - pair.d * pair.d * inv_h2).max(0.0);
                self.weights[at] = u * u * u;
            }
        }
        for b in 0..walls {
            let run = self.starts[b] as usize..self.starts[b + 1] as usize;
            let sum: f32 = self.weights[run.clone()].iter().sum();
            // A wall particle whose fluid all sits at the edge of its
            // support carries nothing (and 1/sum would overflow).
            let inv = if sum > 1e-12 { 1.0 / sum } else { 0.0 };
            self.weights[run].iter_mut().for_each(|w| *w *= inv);
        }
    }

    /// `out[b] = Σ_f w_bf k_f` (zero for a wall particle with no fluid near).
    fn average(&self, k: &[f32], out: &mut Vec<f32>) {
        let walls = self.starts.len().saturating_sub(1);
        out.clear();
        out.resize(walls, 0.0);
        out.par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(chunk, out)| {
                for (o, average) in out.iter_mut().enumerate() {
                    let b = chunk * CHUNK + o;
                    let run = self.starts[b] as usize..self.starts[b + 1] as usize;
                    *average = self.slots[run.clone()]
                        .iter()
                        .zip(&self.weights[run])
                        .fold(0.0f32, |sum, (i, w)| w.mul_add(k[*i as usize], sum));
                }
            });
    }
}

/// How often each solve stopped at its iteration cap, and where its warning is.
#[derive(Debug, Default)]
struct Caps {
    count: [u64; 2],
    first_step: [u64; 2],
    warning: [Option<usize>; 2],
}

/// The DFSPH scheme: its selected passes, kernels and scratch.
#[derive(Debug)]
pub(crate) struct Dfsph {
    wall_density: WallDensity,
    pair_constants: PairConstants,
    density_pass: FluidDensityPass,
    force_pass: FluidForcePass,
    wall_pass: WallForcePass,
    passes: DfsphPasses,
    walls: WallStiffness,
    /// The transport velocity's background pressure p_b (Pa; 0 = off),
    /// applied in sub-steps ([`Dfsph::transport_shift`]), not by the force
    /// passes.
    transport_pressure: f32,
    settings: DfsphParameters,
    scratch: Scratch,
    caps: Caps,
}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default)]
struct Outcome {
    iterations: u32,
    error: f32,
}

impl Dfsph {
    /// The scheme for `p`, with its passes selected.
    pub(crate) fn new(p: &FluidParameters) -> Self {
        let h = p.support_radius();
        // The force passes without the transport term: it is sub-stepped here.
        let forces = FluidParameters {
            transport_pressure: 0.0,
            ..*p
        };
        Self {
            wall_density: WallDensity::new(p),
            pair_constants: PairConstants::new(h),
            density_pass: select_density_pass(p),
            force_pass: select_force_pass(&forces),
            wall_pass: select_wall_pass(&forces),
            passes: dfsph_passes::select(p),
            walls: WallStiffness::for_model(p.wall_model),
            transport_pressure: p.transport_pressure,
            settings: p.dfsph,
            scratch: Scratch::default(),
            caps: Caps::default(),
        }
    }
}

impl Scheme for Dfsph {
    fn name(&self) -> &'static str {
        "dfsph"
    }

    fn step(&mut self, world: &mut World) -> Result<StepStats, SolverError> {
        self.evaluate_all(world)?;

        let start = Instant::now();
        // The last step's total acceleration (pressure included, still in
        // the particles' accelerations) limits this step as the non-pressure
        // one does.
        let previous = max_free_acceleration(world, &self.scratch.free);
        // The divergence tolerance is a density change over the step: the
        // step estimated from the state it starts from (the velocities and
        // the last step's accelerations; the step itself is chosen after the
        // non-pressure forces).
        let (estimate, _, _) = time_step(world, previous);
        let divergence = self.solve(world, Solve::Divergence, estimate)?;
        self.store_velocities(world);
        world.phase_times.density += start.elapsed();

        let start = Instant::now();
        self.non_pressure_forces(world);
        world.phase_times.forces += start.elapsed();

        let start = Instant::now();
        let non_pressure = max_free_acceleration(world, &self.scratch.free);
        let (dt, limit, fixed_step_exceeds) = time_step(world, non_pressure.max(previous));
        world.warn_fixed_step(dt, fixed_step_exceeds);
        self.predict(world, dt);
        world.phase_times.integrate += start.elapsed();

        let start = Instant::now();
        let density = self.solve(world, Solve::Density, dt)?;
        self.store_velocities(world);
        self.transport_shift(world, dt);
        self.store_pressures(world, dt);
        world.phase_times.density += start.elapsed();

        let start = Instant::now();
        let end_time = world.time + f64::from(dt);
        world.boundaries.advance(end_time as f32, dt)?;
        world.phase_times.boundaries += start.elapsed();

        let start = Instant::now();
        // The velocity is final: no kick, no advection correction; a
        // particle kept out of a hold slides along it, as the density solve
        // expected it to move.
        let contacts =
            world.integrate::<true>(dt, 0.0, &self.scratch.drift, &self.scratch.shift)?;
        self.store_accelerations(world, dt);
        world.phase_times.integrate += start.elapsed();

        let start = Instant::now();
        world.apply_openings(dt);
        world.check_domain()?;
        world.phase_times.boundaries += start.elapsed();

        world.time = end_time;
        world.steps += 1;
        let mut stats = world.stats(dt, limit, fixed_step_exceeds, contacts);
        stats.divergence_iterations = divergence.iterations;
        stats.divergence_error = divergence.error;
        stats.density_iterations = density.iterations;
        stats.density_error = density.error;
        Ok(stats)
    }

    fn evaluate(&mut self, world: &mut World) -> Result<(), SolverError> {
        self.evaluate_all(world)?;
        self.non_pressure_forces(world);
        Ok(())
    }

    fn advection(&self) -> (&[Vec2], &[Vec2]) {
        (&[], &[])
    }

    fn set_advection(&mut self, _drift: Vec<Vec2>, _shift: Vec<Vec2>) {}
}

impl Dfsph {
    /// Grid, densities, factors and the held particles' velocities: what both
    /// solves and the forces read at the step's positions.
    fn evaluate_all(&mut self, world: &mut World) -> Result<(), SolverError> {
        let start = Instant::now();
        world.rebuild_grid()?;
        world.phase_times.grid += start.elapsed();
        let start = Instant::now();
        self.density(world)?;
        self.prepare(world);
        world.phase_times.density += start.elapsed();
        Ok(())
    }

    /// Densities of fluid and walls (as [`crate::scheme::Wcsph`] sums them),
    /// the near-wall flags and the largest density; fails on a non-finite or
    /// too-large density. Pressures are set after the density solve.
    fn density(&mut self, world: &mut World) -> Result<(), SolverError> {
        let worst = crate::scheme::sum_densities::<false>(
            world,
            self.density_pass,
            &self.pair_constants,
            self.wall_density,
        );
        let worst = crate::scheme::held_as_boundary::<false>(world).unwrap_or(worst);
        crate::scheme::check_densities(world, worst)
    }

    /// The held particles' prescribed velocities, the slot-ordered velocity
    /// and density arrays, and per particle the factor α, the walls' gradient
    /// sum `Σ_b V_b ∇W_ib` and flux `Σ_b V_b v_b·∇W_ib`.
    fn prepare(&mut self, world: &mut World) {
        let n = world.particles.len();
        let len = n + SLOT_PADDING;
        let sc = &mut self.scratch;
        for v in [&mut sc.vx, &mut sc.vy, &mut sc.k, &mut sc.zeros] {
            v.clear();
            v.resize(len, 0.0);
        }
        for v in [&mut sc.density, &mut sc.inv_density] {
            v.clear();
            v.resize(len, 1.0);
        }
        for v in [
            &mut sc.alpha,
            &mut sc.wall_flux,
            &mut sc.ratio,
            &mut sc.source,
            &mut sc.squares,
        ] {
            v.resize(n, 0.0);
        }
        sc.wall_gradient.resize(n, Vec2::ZERO);
        sc.sums.resize(n, Vec2::ZERO);
        sc.pairs.resize_with(n.div_ceil(CHUNK), ChunkPairs::default);
        sc.free.resize(n, true);
        sc.start.resize(n, Vec2::ZERO);

        // Held particles (flagged by the density evaluation) move as told:
        // their velocity is set here, once.
        let held = crate::solver::Held {
            holds: &world.holds,
            inflows: &world.inflows,
            depth: world.parameters.support_radius(),
        };
        let flags = &world.held_flags;
        let particles = &mut world.particles;
        let rest_density = world.parameters.rest_density;
        if flags.is_empty() {
            sc.free.fill(true);
        } else {
            particles
                .velocities
                .par_iter_mut()
                .zip(&particles.positions)
                .zip(sc.free.par_iter_mut().zip(flags.par_iter()))
                .for_each(|((v, x), (free, flagged))| {
                    *free = !*flagged;
                    if *flagged && let Some(u) = held.velocity(*x) {
                        *v = u;
                    }
                });
        }
        sc.held.clear();
        sc.held
            .extend((0..n as u32).filter(|&i| !sc.free[i as usize]));
        let particles = &world.particles;
        sc.vx[..n]
            .par_iter_mut()
            .zip(sc.vy[..n].par_iter_mut())
            .zip(sc.density[..n].par_iter_mut())
            .zip(sc.inv_density[..n].par_iter_mut())
            .zip(sc.ratio.par_iter_mut().zip(sc.start.par_iter_mut()))
            .enumerate()
            .for_each(|(i, ((((vx, vy), rho), inv), (ratio, start)))| {
                let v = particles.velocities[i];
                *start = v;
                let d = particles.densities[i];
                (*vx, *vy) = (v.x, v.y);
                *rho = d;
                *inv = 1.0 / d;
                *ratio = d / rest_density;
            });

        if self.walls == WallStiffness::Extrapolated {
            sc.wall_neighbours.rebuild(world, self.pair_constants.h2);
        }
        let sc = &mut self.scratch;
        sc.sealed = sc
            .ratio
            .par_iter()
            .zip(sc.free.par_iter())
            .all(|(ratio, free)| !*free || *ratio >= SEALED_RATIO);
        let (grid, c, factor) = (&world.grid, &self.pair_constants, self.passes.factor);
        let wall_gradient = self.passes.wall_gradient;
        let volume = world.mass / rest_density;
        let boundaries = &world.boundaries;
        let (near_wall, wall_pairs) = (&world.near_wall, &world.wall_pairs);
        // α's floor: an isolated particle (no neighbour in reach) gets α = 0.
        let floor = 1e-6 * c.inv_h * c.inv_h;
        sc.sums
            .par_chunks_mut(CHUNK)
            .zip(sc.squares.par_chunks_mut(CHUNK))
            .zip(sc.alpha.par_chunks_mut(CHUNK))
            .zip(sc.wall_gradient.par_chunks_mut(CHUNK))
            .zip(sc.wall_flux.par_chunks_mut(CHUNK))
            .zip(sc.pairs.par_iter_mut())
            .enumerate()
            .for_each(|(chunk, (((((g, s2), alpha), wg), wf), pairs))| {
                let first = chunk * CHUNK;
                factor(grid, c, first, g, s2, pairs);
                for k in 0..g.len() {
                    let i = first + k;
                    let (mut gw, mut flux) = (Vec2::ZERO, 0.0f32);
                    if near_wall[i] {
                        boundaries.for_each_recorded(
                            wall_pairs.of(i),
                            |_, r, d, v_b, velocity, _| {
                                if d <= 0.0 {
                                    return;
                                }
                                let grad = (v_b * wall_gradient(d, c)) * r;
                                gw += grad;
                                flux += velocity.dot(grad);
                            },
                        );
                    }
                    wg[k] = gw;
                    wf[k] = flux;
                    // Δv_i of its own κ: −s κ_i (V Σ_j ∇W_ij + 2 Σ_b V_b ∇W_ib)
                    // (a mirrored wall; for dummy layers, whose κ_b only
                    // partly follows κ_i, an upper bound); its density rate moves along
                    // V Σ_j ∇W_ij + Σ_b V_b ∇W_ib; its neighbours, by V² Σ|∇W|².
                    let own = volume * g[k] + MIRROR * gw;
                    let rate = volume * g[k] + gw;
                    let denominator = own.dot(rate).max(0.0) + volume * volume * s2[k];
                    alpha[k] = if denominator > floor {
                        1.0 / denominator
                    } else {
                        0.0
                    };
                }
            });
        self.mark_held_rows(world);
    }

    /// A confined liquid's held particles that turn free later: flags as
    /// rows of the density solve those of an open inflow's buffer or of a
    /// hold with [`Hold::density_rows`](crate::Hold::density_rows) whose free
    /// neighbours carry at least [`HELD_ROW_SHARE`] of their
    /// `Σ_j |∇W_hj|`, and gives them the factor `α_h = 1/(V² Σ_free |∇W_hj|²)`:
    /// their own velocity is prescribed, so their κ moves only the free
    /// neighbours, and the solve arranges the free liquid so that such a row
    /// meets ρ0 before it is released. Every other held particle is a
    /// boundary (an outlet buffer's as rows kicked the heart's aortic root
    /// at 4.5 m/s, docs/heart.md §8).
    fn mark_held_rows(&mut self, world: &World) {
        let n = world.particles.len();
        let sc = &mut self.scratch;
        sc.held_row.clear();
        sc.held_row.resize(n, false);
        if self.settings.solve != DfsphSolve::Confined || sc.held.is_empty() {
            return;
        }
        let volume = world.mass / world.parameters.rest_density;
        let (holds, positions) = (&world.holds, &world.particles.positions);
        for &h in &sc.held {
            let h = h as usize;
            // The hold that moves it, as `Held::velocity` finds it (none: an
            // inflow's buffer).
            let hold = holds.iter().find(|hold| hold.contains(positions[h]));
            if hold.is_some_and(|hold| !hold.density_rows) {
                continue;
            }
            let (slots, gx, gy) = sc.pairs[h / CHUNK].of(h % CHUNK);
            let (mut all, mut free, mut squares) = (0.0f32, 0.0f32, 0.0f32);
            for ((j, x), y) in slots.iter().zip(gx).zip(gy) {
                let g = x.hypot(*y);
                all += g;
                if sc.free[*j as usize] {
                    free += g;
                    squares = g.mul_add(g, squares);
                }
            }
            if squares > 0.0 && free >= HELD_ROW_SHARE * all {
                sc.held_row[h] = true;
                sc.alpha[h] = 1.0 / (volume * volume * squares);
            }
        }
    }

    /// The rows of `solve` (the free particles; a confined density solve's
    /// held rows too) and the held particles whose `k` it extrapolates;
    /// returns the number of rows.
    fn select_rows(&mut self, solve: Solve) -> usize {
        let sc = &mut self.scratch;
        sc.rows.clear();
        match solve {
            Solve::Divergence => sc.rows.extend_from_slice(&sc.free),
            Solve::Density => sc.rows.extend(
                sc.free
                    .iter()
                    .zip(&sc.held_row)
                    .map(|(free, row)| *free || *row),
            ),
        }
        let (rows, held) = (&sc.rows, &sc.held);
        sc.extrapolated.clear();
        sc.extrapolated
            .extend(held.iter().filter(|&&h| !rows[h as usize]));
        sc.rows.iter().filter(|row| **row).count()
    }

    /// One solve (see the module docs): warm start, then Jacobi iterations
    /// until the mean source is within the tolerance (after at least the
    /// minimum iterations) or the cap is reached. `dt` is the step (for the
    /// divergence solve, the estimate its tolerance is a change over).
    /// Updates the scratch velocities and the particles' κ; the error it
    /// returns is in the tolerance's units.
    fn solve(&mut self, world: &mut World, solve: Solve, dt: f32) -> Result<Outcome, SolverError> {
        let settings = self.settings;
        // Both warm starts take half the last step's κ, as SPlisHSPlasH does:
        // the one-sided sweeps only add to κ, so a full warm start that
        // overshoots is never taken back within the step (measured: a dam
        // break at dx = 0.01 m then shot its top corner up at 10 m/s).
        let warm_factor = 0.5;
        let (tolerance, scale) = solve_scales(settings, solve, dt);
        // A confined liquid solves the two-sided problem by BiCGSTAB, one
        // enclosed without walls (periodic, tension allowed) by conjugate
        // gradients; every other the one-sided one (the liquid only pushes)
        // by Jacobi sweeps.
        let confined = settings.solve == DfsphSolve::Confined;
        let no_walls = world.boundaries.walls().is_empty();
        let enclosed = confined || (!world.parameters.clamp_negative_pressure && no_walls);
        self.scratch.remove_mean = no_walls;
        let sources = if enclosed {
            Self::sources::<false>
        } else {
            Self::sources::<true>
        };
        let row_count = self.select_rows(solve);
        let mut error = sources(self, world, solve, dt, row_count);

        // Warm start: last step's κ (one-sided: where the source is positive).
        let sc = &mut self.scratch;
        let kappas = match solve {
            Solve::Divergence => &mut world.particles.divergence_kappas,
            Solve::Density => &mut world.particles.kappas,
        };
        let any = sc.k[..kappas.len()]
            .par_iter_mut()
            .zip(kappas.par_iter_mut())
            .zip(sc.source.par_iter())
            .zip(sc.free.par_iter())
            .map(|(((k, kappa), b), free)| {
                *kappa = if !*free {
                    0.0
                } else if enclosed {
                    warm_factor * *kappa
                } else if *b > 0.0 {
                    warm_factor * kappa.max(0.0)
                } else {
                    0.0
                };
                *k = *kappa;
                *kappa != 0.0
            })
            .reduce(|| false, |a, b| a || b);
        if any {
            self.apply(world, scale);
            error = sources(self, world, solve, dt, row_count);
        }

        if confined {
            return self.bicgstab(world, solve, dt, error, row_count);
        }
        if enclosed {
            return self.conjugate_gradient(world, solve, dt, error, row_count);
        }
        let mut iterations = 0u32;
        let mut growing = 0u32;
        let first = error;
        loop {
            if !error.is_finite() {
                return Err(diverged(world, solve, iterations, error));
            }
            if iterations >= settings.min_iterations
                && error <= tolerance
                && within_peak(settings, solve, iterations, &self.scratch.source)
            {
                break;
            }
            if iterations >= settings.max_iterations {
                let (error, tolerance) =
                    (reported(solve, error, dt), reported(solve, tolerance, dt));
                self.note_cap(world, solve, error, tolerance);
                break;
            }
            // Δκ_i = b_i α_i / s².
            let inv_s2 = 1.0 / (scale * scale);
            let sc = &mut self.scratch;
            let kappas = match solve {
                Solve::Divergence => &mut world.particles.divergence_kappas,
                Solve::Density => &mut world.particles.kappas,
            };
            sc.k[..kappas.len()]
                .par_iter_mut()
                .zip(kappas.par_iter_mut())
                .zip(sc.source.par_iter())
                .zip(sc.alpha.par_iter())
                .for_each(|(((k, kappa), b), alpha)| {
                    *k = b * alpha * inv_s2;
                    *kappa += *k;
                });
            self.apply(world, scale);
            iterations += 1;
            let next = sources(self, world, solve, dt, row_count);
            growing = if next > error { growing + 1 } else { 0 };
            error = next;
            if growing >= GROWING_ITERATIONS && error > DIVERGED_GROWTH * first {
                return Err(diverged(world, solve, iterations, error));
            }
        }
        Ok(Outcome {
            iterations,
            error: reported(solve, error, dt),
        })
    }

    /// The solve of a liquid enclosed without walls (periodic axes, negative
    /// pressure allowed, as the Taylor–Green vortex): the two-sided,
    /// zero-mean problem `B κ = b` with `B` the map from a κ field
    /// to the change of the sources it causes (symmetric and positive on
    /// zero-mean fields: `B = s² D Dᵀ`), by conjugate gradients with the
    /// diagonal `1/α` as preconditioner. Jacobi sweeps, which suit the
    /// one-sided problem of a free surface, diverge here: every particle is
    /// active and the operator's largest eigenvalues exceed twice its
    /// diagonal. Each iteration costs the two gathers of a Jacobi sweep; the
    /// dot products are summed in fixed chunks (deterministic).
    fn conjugate_gradient(
        &mut self,
        world: &mut World,
        solve: Solve,
        dt: f32,
        mut error: f32,
        row_count: usize,
    ) -> Result<Outcome, SolverError> {
        let settings = self.settings;
        let (tolerance, scale) = solve_scales(settings, solve, dt);
        let n = world.particles.len();
        let inv_s2 = 1.0 / (scale * scale);
        let sc = &mut self.scratch;
        // r = the sources (zero mean), z = M⁻¹ r, p = z.
        sc.residual.clear();
        sc.residual.extend_from_slice(&sc.source[..n]);
        sc.preconditioned.resize(n, 0.0);
        sc.product.resize(n, 0.0);
        sc.dvx.resize(n + SLOT_PADDING, 0.0);
        sc.dvy.resize(n + SLOT_PADDING, 0.0);
        precondition(&sc.residual, &sc.alpha, inv_s2, &mut sc.preconditioned);
        sc.k[..n].copy_from_slice(&sc.preconditioned);
        let mut rz = dot(&sc.residual, &sc.preconditioned);
        let mut iterations = 0u32;
        loop {
            if !error.is_finite() || !rz.is_finite() {
                return Err(diverged(world, solve, iterations, error));
            }
            if iterations >= settings.min_iterations
                && error <= tolerance
                && within_peak(settings, solve, iterations, &self.scratch.residual)
            {
                break;
            }
            if iterations >= settings.max_iterations {
                let (error, tolerance) =
                    (reported(solve, error, dt), reported(solve, tolerance, dt));
                self.note_cap(world, solve, error, tolerance);
                break;
            }
            if rz <= 0.0 {
                // The residual is zero to rounding: nothing left to solve.
                break;
            }
            // Δv = −s G p and B p = −(change of the sources by Δv), zero mean.
            self.direction(world, scale);
            self.operator(world, solve, dt, row_count);
            let sc = &mut self.scratch;
            let p_bp = dot(&sc.k[..n], &sc.product);
            if p_bp.is_nan() || p_bp <= 0.0 {
                return Err(diverged(world, solve, iterations, error));
            }
            let step = (rz / p_bp) as f32;
            let kappas = match solve {
                Solve::Divergence => &mut world.particles.divergence_kappas,
                Solve::Density => &mut world.particles.kappas,
            };
            kappas
                .par_iter_mut()
                .zip(sc.k[..n].par_iter())
                .for_each(|(kappa, p)| *kappa += step * p);
            sc.vx[..n]
                .par_iter_mut()
                .zip(sc.vy[..n].par_iter_mut())
                .zip(sc.dvx[..n].par_iter().zip(sc.dvy[..n].par_iter()))
                .for_each(|((vx, vy), (dvx, dvy))| {
                    *vx += step * dvx;
                    *vy += step * dvy;
                });
            sc.residual
                .par_iter_mut()
                .zip(sc.product.par_iter())
                .for_each(|(r, bp)| *r -= step * bp);
            precondition(&sc.residual, &sc.alpha, inv_s2, &mut sc.preconditioned);
            let next = dot(&sc.residual, &sc.preconditioned);
            let beta = (next / rz) as f32;
            rz = next;
            sc.k[..n]
                .par_iter_mut()
                .zip(sc.preconditioned.par_iter())
                .for_each(|(p, z)| *p = z + beta * *p);
            iterations += 1;
            error = mean_magnitude(&sc.residual, row_count);
        }
        Ok(Outcome {
            iterations,
            error: reported(solve, error, dt),
        })
    }

    /// The solve of a confined liquid ([`DfsphSolve::Confined`]): the
    /// two-sided problem `B κ = b` with the held particles' κ extrapolated
    /// from the free liquid around them, so that a uniform κ pushes no free
    /// particle off a plug (as a uniform pressure does not under WCSPH; with
    /// held κ = 0 the free blood arranged itself against the plugs and
    /// buffers and the heart's rows released from them reached 0.78–1.23 of
    /// ρ0, docs/heart.md §8). That makes `B` non-symmetric, which conjugate
    /// gradients do not solve; so BiCGSTAB, right-preconditioned by the
    /// diagonal `1/α`. Each iteration costs two products, four gathers; the
    /// dot products are summed in fixed chunks (deterministic).
    fn bicgstab(
        &mut self,
        world: &mut World,
        solve: Solve,
        dt: f32,
        mut error: f32,
        row_count: usize,
    ) -> Result<Outcome, SolverError> {
        let settings = self.settings;
        let (tolerance, scale) = solve_scales(settings, solve, dt);
        let n = world.particles.len();
        let inv_s2 = 1.0 / (scale * scale);
        let sc = &mut self.scratch;
        sc.product.resize(n, 0.0);
        sc.dvx.resize(n + SLOT_PADDING, 0.0);
        sc.dvy.resize(n + SLOT_PADDING, 0.0);
        // r = r̂ = b; p = v = 0. The vectors live in the scratch between
        // solves (taken out while the products use the rest of it).
        let mut kr = std::mem::take(&mut sc.krylov);
        kr.start(&sc.source[..n]);
        let (mut rho_last, mut alpha, mut omega) = (1.0f64, 1.0f64, 1.0f64);
        let mut iterations = 0u32;
        let result = loop {
            if !error.is_finite() {
                break Err(diverged(world, solve, iterations, error));
            }
            if iterations >= settings.min_iterations
                && error <= tolerance
                && within_peak(settings, solve, iterations, &kr.r)
            {
                break Ok(());
            }
            if iterations >= settings.max_iterations {
                let (error, tolerance) =
                    (reported(solve, error, dt), reported(solve, tolerance, dt));
                self.note_cap(world, solve, error, tolerance);
                break Ok(());
            }
            let rho = dot(&kr.shadow, &kr.r);
            if !rho.is_finite() {
                break Err(diverged(world, solve, iterations, error));
            }
            if rho == 0.0 {
                // The residual is zero to rounding, or orthogonal to the
                // shadow: nothing more this method can do in this solve.
                break Ok(());
            }
            let beta = ((rho / rho_last) * (alpha / omega)) as f32;
            let w_last = omega as f32;
            kr.p.par_iter_mut()
                .zip(kr.r.par_iter().zip(kr.v.par_iter()))
                .for_each(|(p, (r, v))| *p = r + beta * (*p - w_last * v));
            precondition(&kr.p, &self.scratch.alpha, inv_s2, &mut kr.p_hat);
            self.product_of(world, solve, dt, row_count, &kr.p_hat, scale);
            let sc = &self.scratch;
            kr.v.copy_from_slice(&sc.product[..n]);
            kr.dvx_p.copy_from_slice(&sc.dvx[..n]);
            kr.dvy_p.copy_from_slice(&sc.dvy[..n]);
            let shadow_v = dot(&kr.shadow, &kr.v);
            if !shadow_v.is_finite() {
                break Err(diverged(world, solve, iterations, error));
            }
            if shadow_v == 0.0 {
                break Ok(());
            }
            alpha = rho / shadow_v;
            let a = alpha as f32;
            kr.s.par_iter_mut()
                .zip(kr.r.par_iter().zip(kr.v.par_iter()))
                .for_each(|(s, (r, v))| *s = r - a * v);
            precondition(&kr.s, &self.scratch.alpha, inv_s2, &mut kr.s_hat);
            self.product_of(world, solve, dt, row_count, &kr.s_hat, scale);
            let sc = &mut self.scratch;
            let t = &sc.product[..n];
            let tt = dot(t, t);
            omega = if tt > 0.0 { dot(t, &kr.s) / tt } else { 0.0 };
            let w = omega as f32;
            let kappas = match solve {
                Solve::Divergence => &mut world.particles.divergence_kappas,
                Solve::Density => &mut world.particles.kappas,
            };
            kappas
                .par_iter_mut()
                .zip(kr.p_hat.par_iter().zip(kr.s_hat.par_iter()))
                .for_each(|(kappa, (p, s))| *kappa += a * p + w * s);
            sc.vx[..n]
                .par_iter_mut()
                .zip(kr.dvx_p.par_iter().zip(sc.dvx[..n].par_iter()))
                .for_each(|(vx, (p, s))| *vx += a * p + w * s);
            sc.vy[..n]
                .par_iter_mut()
                .zip(kr.dvy_p.par_iter().zip(sc.dvy[..n].par_iter()))
                .for_each(|(vy, (p, s))| *vy += a * p + w * s);
            kr.r.par_iter_mut()
                .zip(kr.s.par_iter().zip(t.par_iter()))
                .for_each(|(r, (s, t))| *r = s - w * t);
            rho_last = rho;
            iterations += 1;
            error = mean_magnitude(&kr.r, row_count);
            if omega == 0.0 {
                break Ok(());
            }
        };
        self.scratch.krylov = kr;
        result?;
        Ok(Outcome {
            iterations,
            error: reported(solve, error, dt),
        })
    }

    /// `B x` of a confined liquid into `product`, and its velocity change
    /// `Δv_i = −s (V Σ_j (x_i + x_j) ∇W_ij + c x_i Σ_b V_b ∇W_ib)` into
    /// `dvx`, `dvy` (`c` the wall model's own factor), with the held
    /// particles' `x_j` extrapolated from the free ones'
    /// ([`Dfsph::extrapolate_held`]). The walls carry no κ of their own
    /// here: with the dummy layers' κ extrapolated as well, a closed box
    /// of liquid set expanding kept gaining speed (0.42 m/s mean by 1.5 s at
    /// 10 ms steps) and diverged at 0.36 s at 1 ms steps, while with them as
    /// here it stays bounded (`a_confined_liquid_stays_bounded_in_a_closed_box`).
    fn product_of(
        &mut self,
        world: &World,
        solve: Solve,
        dt: f32,
        row_count: usize,
        x: &[f32],
        scale: f32,
    ) {
        let n = world.particles.len();
        self.scratch.k[..n].copy_from_slice(x);
        self.extrapolate_held();
        self.direction(world, scale);
        self.operator(world, solve, dt, row_count);
    }

    /// Gives every held particle of the scratch `k` the average of its free
    /// neighbours' `k`, weighted by `|∇W|` (zero with none in reach), so
    /// that held blood meets the free liquid as a dummy wall does.
    fn extrapolate_held(&mut self) {
        let sc = &mut self.scratch;
        if sc.extrapolated.is_empty() {
            return;
        }
        let (free, k, pairs) = (&sc.free, &sc.k, &sc.pairs);
        sc.held_k.clear();
        sc.held_k.par_extend(sc.extrapolated.par_iter().map(|&h| {
            let h = h as usize;
            let (slots, gx, gy) = pairs[h / CHUNK].of(h % CHUNK);
            let (mut weight, mut sum) = (0.0f32, 0.0f32);
            for ((j, x), y) in slots.iter().zip(gx).zip(gy) {
                let j = *j as usize;
                if free[j] {
                    let w = x.hypot(*y);
                    weight += w;
                    sum = w.mul_add(k[j], sum);
                }
            }
            if weight > 0.0 { sum / weight } else { 0.0 }
        }));
        for (&h, &value) in sc.extrapolated.iter().zip(&sc.held_k) {
            sc.k[h as usize] = value;
        }
    }

    /// `Δv_i = −s (V Σ_j (p_i + p_j) ∇W_ij + c p_i Σ_b V_b ∇W_ib)` of the
    /// direction `p` (the scratch `k`) into `dvx`, `dvy` (`c` the wall
    /// model's own factor, [`WallStiffness::own_factor`]); zero for a held
    /// particle.
    fn direction(&mut self, world: &World, scale: f32) {
        let n = world.particles.len();
        let sc = &mut self.scratch;
        let wall = WallTerm {
            own: self.walls.own_factor(),
            kappa: &[],
            gradient: self.passes.wall_gradient,
            constants: self.pair_constants,
        };
        velocity_change::<false>(
            world,
            &sc.pairs,
            (&sc.k, &sc.wall_gradient, &sc.free),
            &wall,
            scale,
            (&mut sc.dvx[..n], &mut sc.dvy[..n], &mut sc.sums),
        );
    }

    /// `B p`: minus the change of the sources by the velocity change in
    /// `dvx`, `dvy` (the walls' own velocities do not change), into
    /// `product`, its mean over the solve's rows removed where the sources'
    /// is (no wall).
    fn operator(&mut self, world: &World, solve: Solve, dt: f32, row_count: usize) {
        let sc = &mut self.scratch;
        let pairs = &sc.pairs;
        let volume = world.mass / world.parameters.rest_density;
        let factor = match solve {
            Solve::Divergence => 1.0,
            Solve::Density => dt,
        };
        let (dvx, dvy, wall_gradient, rows) = (&sc.dvx, &sc.dvy, &sc.wall_gradient, &sc.rows);
        let sums: Vec<f64> = sc
            .product
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(chunk, out)| {
                let first = chunk * CHUNK;
                dfsph_passes::divergence(&pairs[chunk], dvx, dvy, first, out);
                let mut sum = 0.0f64;
                for (k, b) in out.iter_mut().enumerate() {
                    let i = first + k;
                    *b = if rows[i] {
                        let dv = Vec2::new(dvx[i], dvy[i]);
                        -factor * (volume * *b + dv.dot(wall_gradient[i]))
                    } else {
                        0.0
                    };
                    sum += f64::from(*b);
                }
                sum
            })
            .collect();
        let mean = if sc.remove_mean {
            (sums.iter().sum::<f64>() / row_count.max(1) as f64) as f32
        } else {
            0.0
        };
        sc.product
            .par_iter_mut()
            .zip(sc.rows.par_iter())
            .for_each(|(b, row)| {
                if *row {
                    *b -= mean;
                }
            });
    }

    /// The sources `b_i` of `solve` from the scratch velocities, and their
    /// mean over the solve's rows (the free particles, and a confined density
    /// solve's held rows at [`HELD_ROW_RELAXATION`]; summed in fixed
    /// chunks: deterministic).
    /// With `CLAMP` they are clamped at zero (for a sealed liquid after their
    /// mean is removed, [`SEALED_RATIO`]); without, the enclosed liquid's
    /// deviations from the mean.
    fn sources<const CLAMP: bool>(
        &mut self,
        world: &World,
        solve: Solve,
        dt: f32,
        row_count: usize,
    ) -> f32 {
        let sc = &mut self.scratch;
        let pairs = &sc.pairs;
        let volume = world.mass / world.parameters.rest_density;
        let (vx, vy) = (&sc.vx, &sc.vy);
        let (wall_gradient, wall_flux, ratio, rows, held_row) = (
            &sc.wall_gradient,
            &sc.wall_flux,
            &sc.ratio,
            &sc.rows,
            &sc.held_row,
        );
        // A sealed liquid's sources are clamped after their mean is removed.
        let clamp_now = CLAMP && !sc.sealed;
        let relaxation = self.settings.density_relaxation;
        let sums: Vec<f64> = sc
            .source
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(chunk, out)| {
                let first = chunk * CHUNK;
                dfsph_passes::divergence(&pairs[chunk], vx, vy, first, out);
                let mut sum = 0.0f64;
                for (k, b) in out.iter_mut().enumerate() {
                    let i = first + k;
                    if !rows[i] {
                        *b = 0.0;
                        continue;
                    }
                    // Dρ̂/Dt = V Σ_j (v_i − v_j)·∇W_ij + Σ_b V_b (v_i − v_b)·∇W_ib.
                    let vi = Vec2::new(vx[i], vy[i]);
                    let rate = volume * *b + vi.dot(wall_gradient[i]) - wall_flux[i];
                    let beta = if held_row[i] {
                        HELD_ROW_RELAXATION
                    } else {
                        relaxation
                    };
                    let b_i = match solve {
                        Solve::Divergence => rate,
                        // Bender's full correction keeps its own rounding.
                        Solve::Density if beta == 1.0 => ratio[i] + dt * rate - 1.0,
                        Solve::Density => beta * (ratio[i] - 1.0) + dt * rate,
                    };
                    *b = if clamp_now { b_i.max(0.0) } else { b_i };
                    sum += f64::from(*b);
                }
                sum
            })
            .collect();
        let total: f64 = sums.iter().sum();
        let mean = (total / row_count.max(1) as f64) as f32;
        if clamp_now {
            return mean;
        }
        // Sealed (clamped) or enclosed without walls (two-sided): a uniform
        // compression is out of reach of any pressure, so the solve drives
        // the deviations from the mean source to zero. A confined liquid
        // among walls solves for the sources themselves: the layer at its
        // walls reaches the uniform part, and removing it let the heart's
        // chamber compress by 5 % while both valves were shut (docs/heart.md).
        let mean = if CLAMP || sc.remove_mean { mean } else { 0.0 };
        deviations::<CLAMP>(&mut sc.source, rows, mean, row_count)
    }

    /// `v_i −= s (V Σ_j (k_i + k_j) ∇W_ij + Σ_b V_b (k_i + k_b) ∇W_ib)` for
    /// every free particle, with the scratch `k` (`k_b` per [`WallStiffness`]).
    fn apply(&mut self, world: &World, scale: f32) {
        let n = world.particles.len();
        if self.settings.solve == DfsphSolve::Confined {
            self.extrapolate_held();
        }
        let sc = &mut self.scratch;
        // Dummy layers: each wall particle's k_b, the Shepard average of `k`
        // (a confined liquid's walls carry none, [`Dfsph::product_of`]).
        let extrapolated = self.walls == WallStiffness::Extrapolated
            && !world.boundaries.positions().is_empty()
            && self.settings.solve == DfsphSolve::Open;
        if extrapolated {
            sc.wall_neighbours.average(&sc.k, &mut sc.wall_kappa);
        }
        let wall = WallTerm {
            own: self.walls.own_factor(),
            kappa: if extrapolated { &sc.wall_kappa } else { &[] },
            gradient: self.passes.wall_gradient,
            constants: self.pair_constants,
        };
        velocity_change::<true>(
            world,
            &sc.pairs,
            (&sc.k, &sc.wall_gradient, &sc.free),
            &wall,
            scale,
            (&mut sc.vx[..n], &mut sc.vy[..n], &mut sc.sums),
        );
    }

    /// The step's total acceleration `(v − v_start)/dt` of every free particle
    /// (pressure and collision included), kept as the particles'
    /// acceleration: the next step's force limit reads it.
    fn store_accelerations(&self, world: &mut World, dt: f32) {
        let sc = &self.scratch;
        let inv_dt = 1.0 / dt;
        let particles = &mut world.particles;
        particles
            .accelerations
            .par_iter_mut()
            .zip(&particles.velocities)
            .zip(sc.start.par_iter().zip(sc.free.par_iter()))
            .for_each(|((a, v), (start, free))| {
                *a = if *free {
                    (*v - *start) * inv_dt
                } else {
                    Vec2::ZERO
                };
            });
    }

    /// The transport velocity's shift over the step, into the scratch
    /// `shift` (as the acceleration `Δr/Δt²` the integration adds).
    ///
    /// The shift keeps particles spread by moving them down the gradient
    /// of their concentration, `δa_i = −p_b (Σ_j m (1/ρ_i² + 1/ρ_j²) ∇W_ij +
    /// Σ_b m_b (1/ρ_i² + 1/ρ_b²) ∇W_ib)`, and WCSPH applies it once per
    /// acoustic step `Δt_c = C (h/2)/(c0 + v_max)` as `Δt_c² δa`. What it
    /// must keep up with is the flow's shearing of the particles, a rate
    /// per second, not per step: DFSPH's steps are 5–10 Δt_c, and the same
    /// displacement once per step regularised 5–10 times less (the
    /// Taylor–Green vortex lost energy twice as fast as WCSPH's), while one
    /// displacement 25–100 times larger is unstable. So the step is cut into
    /// `n = ⌈Δt/Δt_c⌉` sub-steps of `τ = Δt/n ≤ Δt_c` that follow the
    /// particles through the step as WCSPH's steps do: each moves them by
    /// `τ v + τ Δt_c δa` (the step's final velocity, and WCSPH's transport
    /// velocity `Δt_c δa` for a time `τ`), with `δa` re-evaluated where the
    /// last one left them (the step's neighbour list and wall pairs, their
    /// separations updated, the walls moved at their velocities; the
    /// density kernel's gradient, as in the solves; densities as at the
    /// step's start). The shifts' sum is added to the step's
    /// drift, so the collision with the walls still sees it. Called after
    /// the density solve, when the velocity is final.
    fn transport_shift(&mut self, world: &World, dt: f32) {
        let background = self.transport_pressure;
        let n = world.particles.len();
        let sc = &mut self.scratch;
        if background <= 0.0 {
            sc.drift.clear();
            sc.shift.clear();
            return;
        }
        let p = &world.parameters;
        let courant = match p.time_step {
            TimeStep::Adaptive { courant, .. } => courant,
            TimeStep::Fixed(_) => 0.4,
        };
        let acoustic = crate::solver::acoustic_step(p, courant, world.max_speed());
        let substeps = (dt / acoustic)
            .ceil()
            .clamp(1.0, MAX_TRANSPORT_SUBSTEPS as f32) as usize;
        let tau = dt / substeps as f32;
        let (mass, rest_density) = (world.mass, p.rest_density);
        let extent = world.domain_max - world.domain_min;
        let period = Vec2::new(
            if world.periodic.x { extent.x } else { 0.0 },
            if world.periodic.y { extent.y } else { 0.0 },
        );
        let start = &world.particles.positions;
        sc.transport_positions.clear();
        sc.transport_positions.extend_from_slice(start);
        sc.transport_sums.resize(n, Vec2::ZERO);
        // Dummy layers take part at rest density, as in the solves (their
        // extrapolated densities follow WCSPH's pressures, zero here); the
        // Akinci sheet has no transport term, as under WCSPH.
        let dummy_walls = self.walls == WallStiffness::Extrapolated;
        let inv_rho_b = 1.0 / rest_density;
        let (c, transport, wall_gradient) = (
            &self.pair_constants,
            self.passes.transport,
            self.passes.wall_gradient,
        );
        let (boundaries, near_wall, wall_pairs) =
            (&world.boundaries, &world.near_wall, &world.wall_pairs);
        let scale = -background * tau * acoustic;
        for substep in 0..substeps {
            let elapsed = tau * substep as f32;
            let inputs = TransportInputs {
                positions: &sc.transport_positions,
                inv_density: &sc.inv_density,
                free: &sc.free,
                mass,
                period,
            };
            sc.transport_sums
                .par_chunks_mut(CHUNK)
                .zip(sc.pairs.par_iter())
                .enumerate()
                .for_each(|(chunk, (out, pairs))| {
                    let first = chunk * CHUNK;
                    transport(pairs, &inputs, first, c, out);
                    if !dummy_walls {
                        return;
                    }
                    for (k, out) in out.iter_mut().enumerate() {
                        let i = first + k;
                        if !(inputs.free[i] && near_wall[i]) {
                            continue;
                        }
                        let moved = inputs.positions[i] - start[i];
                        let inv_rho_i2 = inputs.inv_density[i] * inputs.inv_density[i];
                        let mut wall = Vec2::ZERO;
                        boundaries.for_each_recorded(wall_pairs.of(i), |_, r, d, v_b, u_b, _| {
                            if d <= 0.0 {
                                return;
                            }
                            let r = r + moved - elapsed * u_b;
                            let m_b = rest_density * v_b;
                            wall += (m_b
                                * inv_rho_b.mul_add(inv_rho_b, inv_rho_i2)
                                * wall_gradient(r.length(), c))
                                * r;
                        });
                        *out += wall;
                    }
                });
            sc.transport_positions
                .par_iter_mut()
                .zip(sc.transport_sums.par_iter())
                .zip(world.particles.velocities.par_iter())
                .for_each(|((x, s), v)| *x += scale * *s + tau * *v);
        }
        let inv_dt2 = 1.0 / (dt * dt);
        sc.drift.clear();
        sc.drift.resize(n, Vec2::ZERO);
        sc.shift.clear();
        sc.shift.extend(
            sc.transport_positions
                .iter()
                .zip(start)
                .zip(&world.particles.velocities)
                .map(|((x, x0), v)| (*x - *x0 - dt * *v) * inv_dt2),
        );
    }

    /// Copies the scratch velocities back to the particles.
    fn store_velocities(&self, world: &mut World) {
        let sc = &self.scratch;
        world
            .particles
            .velocities
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = Vec2::new(sc.vx[i], sc.vy[i]));
    }

    /// `p_i = (κ_i + κᵥ_i/dt) ρ_i²/ρ0`: the pressure whose symmetric force
    /// over the step `dt` is the velocity change of both solves (for output;
    /// ≥ 0 as the κ are).
    fn store_pressures(&self, world: &mut World, dt: f32) {
        let inv_rest = 1.0 / world.parameters.rest_density;
        let inv_dt = 1.0 / dt;
        let particles = &mut world.particles;
        particles
            .pressures
            .par_iter_mut()
            .zip(&particles.kappas)
            .zip(
                particles
                    .divergence_kappas
                    .par_iter()
                    .zip(&particles.densities),
            )
            .for_each(|((p, kappa), (divergence, rho))| {
                *p = (kappa + divergence * inv_dt) * rho * rho * inv_rest;
            });
    }

    /// Body force, viscosity and artificial viscosity: the WCSPH force passes
    /// with every pressure zero (for dummy walls the ghost velocities are
    /// extrapolated from the fluid's velocities after the divergence solve).
    fn non_pressure_forces(&mut self, world: &mut World) {
        let p = world.parameters;
        let sc = &mut self.scratch;
        // The transport shift is set after the density solve
        // (`transport_shift`), the force passes leave it out.
        sc.drift.clear();
        sc.shift.clear();
        // A confined liquid's held particles push back by their own
        // compression, at the pressure WCSPH would give it (their κ in the
        // solves is the free liquid's around them, which knows nothing of it).
        let pushing = self.settings.solve == DfsphSolve::Confined && !sc.held.is_empty();
        if pushing {
            held_push(sc, &p);
        }
        // Zero pressures: the extrapolation passes the ghost velocities on,
        // the force passes the viscosity.
        let inputs = FluidInputs {
            grid: &world.grid,
            velocity_x: &sc.vx,
            velocity_y: &sc.vy,
            pressure: &sc.zeros,
            pressure_term: &sc.zeros,
            inv_density: &sc.inv_density,
            density: &sc.density,
            constants: self.pair_constants,
            smoothing: 0.5 * p.support_radius(),
        };
        world.boundaries.extrapolate(&inputs, &p, world.body_force);
        let inputs = FluidInputs {
            pressure: if pushing {
                &sc.push_pressure
            } else {
                &sc.zeros
            },
            pressure_term: if pushing { &sc.push_term } else { &sc.zeros },
            ..inputs
        };
        let coefficients = FluidCoefficients {
            body: p.gravity + world.body_force,
            mass: world.mass,
            viscosity: p.dynamic_viscosity * world.viscosity_calibration,
            artificial: p.artificial_viscosity * p.sound_speed,
            xsph: 0.0,
            background: 0.0,
        };
        let walls = WallInputs {
            boundaries: &world.boundaries,
            velocities: &world.particles.velocities,
            near_wall: &world.near_wall,
            pairs: &world.wall_pairs,
            rest_density: p.rest_density,
        };
        crate::scheme::force_passes(
            (self.force_pass, self.wall_pass),
            (&inputs, &walls, &coefficients),
            &mut world.particles.accelerations,
            &mut sc.drift,
            &mut sc.shift,
        );
    }

    /// `v* = v + dt a` for the free particles (scratch and particles).
    fn predict(&mut self, world: &mut World, dt: f32) {
        let sc = &mut self.scratch;
        let n = world.particles.len();
        let particles = &mut world.particles;
        particles
            .velocities
            .par_iter_mut()
            .zip(&particles.accelerations)
            .zip(sc.vx[..n].par_iter_mut().zip(sc.vy[..n].par_iter_mut()))
            .zip(sc.free.par_iter())
            .for_each(|(((v, a), (vx, vy)), free)| {
                if *free {
                    *v += dt * *a;
                    (*vx, *vy) = (v.x, v.y);
                }
            });
    }

    /// Counts a solve that stopped at its cap and says so once in the
    /// warnings, the count kept up to date there.
    /// `error` and `tolerance` in the tolerance's units ([`reported`]).
    fn note_cap(&mut self, world: &mut World, solve: Solve, error: f32, tolerance: f32) {
        let k = solve.index();
        let caps = &mut self.caps;
        if caps.count[k] == 0 {
            caps.first_step[k] = world.steps;
        }
        caps.count[k] += 1;
        let text = format!(
            "step {}: the DFSPH {} solve stopped at fluid.dfsph.max_iterations = {} with mean error {error:.3e} (tolerance {tolerance:.1e}); {} step(s) so far",
            caps.first_step[k],
            solve.name(),
            self.settings.max_iterations,
            caps.count[k]
        );
        match caps.warning[k] {
            Some(index) if index < world.warnings.len() => world.warnings[index] = text,
            _ => {
                caps.warning[k] = Some(world.warnings.len());
                world.warnings.push(text);
            }
        }
    }
}

fn diverged(world: &World, solve: Solve, iteration: u32, error: f32) -> SolverError {
    SolverError::SolveDiverged {
        step: world.steps,
        solve: solve.name(),
        iteration,
        error,
    }
}

/// The largest acceleration of a free particle.
fn max_free_acceleration(world: &World, free: &[bool]) -> f32 {
    world
        .particles
        .accelerations
        .par_iter()
        .zip(free)
        .map(|(a, free)| if *free { a.length() } else { 0.0 })
        .reduce(|| 0.0, f32::max)
}

/// The step: the particle-speed CFL `λ_c dx/|v|max` (wall particles
/// included: a wall that starts to move in a liquid at rest sets the pace),
/// the force limit `λ_f √(ℓ/|a|max)` of `max_acceleration` (the larger of the
/// non-pressure accelerations and the last step's total ones), the viscous
/// limit `λ_ν ℓ²/ν` and the maximum, as [`World::time_step`] reports them;
/// with a fixed step, also the adaptive limit it exceeds. Besides, the body
/// force may move a particle by at most the density tolerance of a spacing in
/// one step, `|g| dt² ≤ η dx` (reported as the force limit): a column at rest
/// has no pressure yet, and its solve builds one up only a few rows per
/// iteration (measured: a 2 m column at dx = 0.01 m started with the CFL's
/// 8 ms step blew up within 0.03 s).
fn time_step(world: &World, max_acceleration: f32) -> (f32, TimeStepLimit, Option<TimeStepLimit>) {
    let p = &world.parameters;
    let speed = |v: &[Vec2]| v.par_iter().map(|v| v.length()).reduce(|| 0.0, f32::max);
    let max_speed = speed(&world.particles.velocities).max(speed(world.boundaries.velocities()));
    let body = (p.gravity + world.body_force).length();
    let start_up = if body > 0.0 {
        (p.dfsph.density_tolerance * p.particle_spacing / body).sqrt()
    } else {
        f32::INFINITY
    };
    crate::solver::choose_step(
        p,
        |courant| {
            let cfl = if max_speed > 0.0 {
                courant * p.particle_spacing / max_speed
            } else {
                f32::INFINITY
            };
            if start_up < cfl {
                (start_up, TimeStepLimit::Force)
            } else {
                (cfl, TimeStepLimit::ParticleSpeed)
            }
        },
        max_acceleration,
    )
}

/// The tolerance of `solve` in the units its sources are in, and the scale
/// `s` of its velocity change: the density solve's sources are density
/// changes over the step, the divergence solve's are rates, and its
/// tolerance is a change over the step `dt`.
fn solve_scales(settings: DfsphParameters, solve: Solve, dt: f32) -> (f32, f32) {
    match solve {
        Solve::Divergence => (settings.divergence_tolerance / dt, 1.0),
        Solve::Density => (settings.density_tolerance, dt),
    }
}

/// A solve's error in its tolerance's units (see [`solve_scales`]).
fn reported(solve: Solve, error: f32, dt: f32) -> f32 {
    match solve {
        Solve::Divergence => error * dt,
        Solve::Density => error,
    }
}

/// `z_i = r_i α_i / s²`: the inverse diagonal of the solve's operator.
fn precondition(residual: &[f32], alpha: &[f32], inv_s2: f32, out: &mut [f32]) {
    out.par_iter_mut()
        .zip(residual.par_iter().zip(alpha.par_iter()))
        .for_each(|(z, (r, alpha))| *z = r * alpha * inv_s2);
}

/// `Σ a_i b_i`, in f64 over fixed chunks (the same bits for any thread count).
fn dot(a: &[f32], b: &[f32]) -> f64 {
    let sums: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(x, y)| f64::from(*x) * f64::from(*y))
                .sum()
        })
        .collect();
    sums.iter().sum()
}

/// `⟨|r|⟩` over `count` particles (the held ones carry 0), in fixed chunks.
fn mean_magnitude(residual: &[f32], count: usize) -> f32 {
    let sums: Vec<f64> = residual
        .par_chunks(CHUNK)
        .map(|r| r.iter().map(|x| f64::from(x.abs())).sum())
        .collect();
    (sums.iter().sum::<f64>() / count.max(1) as f64) as f32
}

/// Whether the density solve's residuals (`residual`, one per particle, zero
/// off its rows) are all within `density_peak_tolerance`, where one is set:
/// always true for the divergence solve, with none set, or after
/// [`PEAK_ITERATIONS`] iterations.
fn within_peak(settings: DfsphParameters, solve: Solve, iterations: u32, residual: &[f32]) -> bool {
    let Some(peak) = settings.density_peak_tolerance else {
        return true;
    };
    solve == Solve::Divergence
        || iterations >= PEAK_ITERATIONS
        || residual.par_iter().all(|r| r.abs() <= peak)
}

/// Subtracts `mean` from every row's source (`rows`) and returns the
/// solve's error: with `CLAMP` (a sealed liquid) the deviations are clamped at
/// zero and the error is their mean; without (an enclosed liquid that may
/// pull) the error is their mean magnitude. Summed in fixed chunks.
fn deviations<const CLAMP: bool>(
    source: &mut [f32],
    rows: &[bool],
    mean: f32,
    row_count: usize,
) -> f32 {
    let sums: Vec<f64> = source
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(chunk, out)| {
            let first = chunk * CHUNK;
            let mut sum = 0.0f64;
            for (k, b) in out.iter_mut().enumerate() {
                if rows[first + k] {
                    *b -= mean;
                    if CLAMP {
                        *b = b.max(0.0);
                    }
                    sum += f64::from(b.abs());
                }
            }
            sum
        })
        .collect();
    (sums.iter().sum::<f64>() / row_count.max(1) as f64) as f32
}

/// How the walls enter a velocity change: the factor of the particle's own
/// `k_i Σ_b V_b ∇W_ib` ([`WallStiffness::own_factor`]) and, for dummy layers,
/// the wall particles' own `k_b` (empty for a mirrored wall or none).
struct WallTerm<'a> {
    own: f32,
    kappa: &'a [f32],
    gradient: fn(f32, &PairConstants) -> f32,
    constants: PairConstants,
}

/// The velocity change `Δv_i = −s (V Σ_j (k_i + k_j) ∇W_ij + Σ_b V_b (c k_i + k_b) ∇W_ib)`
/// (`c = wall.own`, `k_b = wall.kappa[b]` where given)
/// of the stiffnesses `k` for every free particle (zero for a held one):
/// added to `(x, y)` with `ADD`, else written there, from the step's
/// neighbour lists `pairs`. `sums` is the pair pass's scratch.
fn velocity_change<const ADD: bool>(
    world: &World,
    pairs: &[ChunkPairs],
    (k, wall_gradient, free): (&[f32], &[Vec2], &[bool]),
    wall: &WallTerm<'_>,
    scale: f32,
    (x, y, sums): (&mut [f32], &mut [f32], &mut [Vec2]),
) {
    let volume = world.mass / world.parameters.rest_density;
    let own_wall = wall.own;
    let (near_wall, wall_pairs, boundaries) =
        (&world.near_wall, &world.wall_pairs, &world.boundaries);
    x.par_chunks_mut(CHUNK)
        .zip(y.par_chunks_mut(CHUNK))
        .zip(sums.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(chunk, ((x, y), sums))| {
            let first = chunk * CHUNK;
            dfsph_passes::kappa(&pairs[chunk], k, first, sums);
            for (s, sum) in sums.iter().enumerate() {
                let i = first + s;
                let dv = if free[i] {
                    -scale * (volume * *sum + (own_wall * k[i]) * wall_gradient[i])
                } else {
                    Vec2::ZERO
                };
                if ADD {
                    x[s] += dv.x;
                    y[s] += dv.y;
                } else {
                    (x[s], y[s]) = (dv.x, dv.y);
                }
                if !wall.kappa.is_empty() && free[i] && near_wall[i] {
                    let mut sum = Vec2::ZERO;
                    boundaries.for_each_recorded(wall_pairs.of(i), |b, r, d, v_b, _, _| {
                        if d > 0.0 {
                            sum += (v_b * (wall.gradient)(d, &wall.constants) * wall.kappa[b]) * r;
                        }
                    });
                    x[s] -= scale * sum.x;
                    y[s] -= scale * sum.y;
                }
            }
        });
}

/// Fills the scratch's push pressures: the fluid's equation of state at
/// every held particle `h`'s density, compression only (`max(p(ρ_h), 0)`),
/// zero for the free ones (their pressure term too).
fn held_push(sc: &mut Scratch, p: &FluidParameters) {
    let len = sc.zeros.len();
    for v in [&mut sc.push_pressure, &mut sc.push_term] {
        v.clear();
        v.resize(len, 0.0);
    }
    for &slot in &sc.held {
        let i = slot as usize;
        let pressure = p.pressure(sc.density[i]).max(0.0);
        sc.push_pressure[i] = pressure;
        sc.push_term[i] =
            crate::passes::pressure_term(p.pressure_force, pressure, sc.inv_density[i]);
    }
}
