//! The dam break of the project's default scene, run by the salva2d 0.11
//! DFSPH solver, for a side-by-side speed figure (see BENCHMARKS.md).
//!
//! Scene: a water column 1 m wide and 2 m high at the left wall of a tank
//! 4 m wide and 3 m high, particle spacing `dx` (default 0.01 m, 20 000
//! particles), support radius 2 dx as in the project, rest density
//! 1000 kg/m³, gravity 9.81 m/s², salva's DFSPH with its default
//! tolerances unless told otherwise, walls as three layers of boundary
//! particles, no viscosity (the peer's cheapest setting).
//!
//! Run: `cargo run --release -- [dx] [end_time] [max_density_error]`
//! (`max_density_error` in salva's own units, also used for the divergence).
//! from this folder. Threads: rayon's default (`RAYON_NUM_THREADS`).
//!
//! Density error: at every substep, from the same sums salva's solver forms
//! (fluid contacts' kernel weights times mass, plus the boundary particles'
//! volumes times ρ0), the compression `max(ρ/ρ0 − 1, 0)` of each particle:
//! its mean over the particles, averaged over substeps, and its largest value.

use std::sync::{Arc, Mutex};
use std::time::Instant;

use nalgebra::Vector2;
use salva2d::counters::Counters;
use salva2d::geometry::ContactManager;
use salva2d::math::{Real, Vector};
use salva2d::object::interaction_groups::InteractionGroups;
use salva2d::object::{Boundary, Fluid};
use salva2d::solver::{DFSPHSolver, DfsphParameters, PressureSolver};
use salva2d::{LiquidWorld, TimestepManager};

/// Density-error statistics over the run.
#[derive(Default)]
struct Errors {
    substeps: u64,
    mean_sum: f64,
    max: f64,
}

/// salva's DFSPH, with the density error read after each density evaluation.
struct Measured {
    inner: DFSPHSolver,
    errors: Arc<Mutex<Errors>>,
}

impl PressureSolver for Measured {
    fn dfsph_parameters(&self) -> Option<DfsphParameters> {
        self.inner.dfsph_parameters()
    }
    fn set_dfsph_parameters(&mut self, parameters: DfsphParameters) -> bool {
        self.inner.set_dfsph_parameters(parameters)
    }
    fn init_with_fluids(&mut self, fluids: &[Fluid]) {
        self.inner.init_with_fluids(fluids)
    }
    fn init_with_boundaries(&mut self, boundaries: &[Boundary]) {
        self.inner.init_with_boundaries(boundaries)
    }
    fn predict_advection(
        &mut self,
        timestep: &TimestepManager,
        kernel_radius: Real,
        contact_manager: &ContactManager,
        gravity: &Vector<Real>,
        fluids: &mut [Fluid],
        boundaries: &[Boundary],
    ) {
        self.inner.predict_advection(
            timestep,
            kernel_radius,
            contact_manager,
            gravity,
            fluids,
            boundaries,
        )
    }
    fn evaluate_kernels(
        &mut self,
        kernel_radius: Real,
        contact_manager: &mut ContactManager,
        fluids: &[Fluid],
        boundaries: &[Boundary],
    ) {
        self.inner
            .evaluate_kernels(kernel_radius, contact_manager, fluids, boundaries)
    }
    fn compute_densities(
        &mut self,
        contact_manager: &ContactManager,
        fluids: &[Fluid],
        boundaries: &mut [Boundary],
    ) {
        self.inner
            .compute_densities(contact_manager, fluids, boundaries);
        let fluid = &fluids[0];
        let (mut sum, mut max) = (0.0f64, 0.0f64);
        for i in 0..fluid.num_particles() {
            let mut density = 0.0;
            for c in contact_manager.fluid_fluid_contacts[0]
                .particle_contacts(i)
                .read()
                .unwrap()
                .iter()
            {
                density += fluids[c.j_model].particle_mass(c.j) * c.weight;
            }
            for c in contact_manager.fluid_boundary_contacts[0]
                .particle_contacts(i)
                .read()
                .unwrap()
                .iter()
            {
                density += boundaries[c.j_model].volumes[c.j] * fluid.density0 * c.weight;
            }
            let e = f64::from((density / fluid.density0 - 1.0).max(0.0));
            sum += e;
            max = max.max(e);
        }
        let mut errors = self.errors.lock().unwrap();
        errors.substeps += 1;
        errors.mean_sum += sum / fluid.num_particles() as f64;
        errors.max = errors.max.max(max);
    }
    fn step(
        &mut self,
        counters: &mut Counters,
        timestep: &mut TimestepManager,
        gravity: &Vector<Real>,
        contact_manager: &mut ContactManager,
        kernel_radius: Real,
        fluids: &mut [Fluid],
        boundaries: &[Boundary],
    ) {
        self.inner.step(
            counters,
            timestep,
            gravity,
            contact_manager,
            kernel_radius,
            fluids,
            boundaries,
        )
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let dx: Real = args.next().map_or(0.01, |a| a.parse().expect("dx"));
    let end_time: Real = args.next().map_or(0.4, |a| a.parse().expect("end time"));
    let tolerance: Option<Real> = args.next().map(|a| a.parse().expect("max_density_error"));
    let radius = dx / 2.0;
    // h = radius · smoothing_factor · 2 = 2 dx.
    let smoothing_factor = 2.0;
    let errors = Arc::new(Mutex::new(Errors::default()));
    let mut inner = DFSPHSolver::new();
    if let Some(tolerance) = tolerance {
        let mut p = inner.parameters();
        p.max_density_error = tolerance;
        p.max_divergence_error = tolerance;
        inner.set_parameters(p);
    }
    let solver = Measured {
        inner,
        errors: errors.clone(),
    };
    let parameters = solver.inner.parameters();
    let mut world = LiquidWorld::new(solver, radius, smoothing_factor, 1.0);

    let (nx, ny) = ((1.0 / dx).round() as usize, (2.0 / dx).round() as usize);
    let mut fluid_positions = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            fluid_positions.push(Vector2::new(
                (i as Real + 0.5) * dx,
                (j as Real + 0.5) * dx,
            ));
        }
    }
    let n = fluid_positions.len();
    let fluid = world.add_fluid(Fluid::new(
        fluid_positions,
        radius,
        1000.0,
        InteractionGroups::default(),
    ));

    // Three layers of boundary particles below the floor and outside the
    // side walls of the 4 m × 3 m tank.
    let mut wall = Vec::new();
    let (wx, wy) = ((4.0 / dx).round() as i64, (3.0 / dx).round() as i64);
    for layer in 0..3i64 {
        let off = -(layer as Real + 0.5) * dx;
        for i in -3..wx + 3 {
            wall.push(Vector2::new((i as Real + 0.5) * dx, off));
        }
        for j in 0..wy {
            let y = (j as Real + 0.5) * dx;
            wall.push(Vector2::new(off, y));
            wall.push(Vector2::new(4.0 - off, y));
        }
    }
    let walls = wall.len();
    world.add_boundary(Boundary::new(wall, InteractionGroups::default()));

    let gravity = Vector2::new(0.0, -9.81);
    // salva 0.11 takes the step it is given (its own CFL rule is switched
    // off), so the step is chosen here by the rule the project's DFSPH uses:
    // dt = courant · dx / v_max with courant 0.4, at most 0.01 s.
    let (courant, max_step) = (0.4, 0.01);
    let mut time = 0.0f64;
    let mut substeps = 0usize;
    let start = Instant::now();
    while time < f64::from(end_time) - 1e-9 {
        let v_max = world.fluids()[fluid]
            .velocities
            .iter()
            .map(|v| v.norm())
            .fold(0.0, Real::max);
        let dt = (courant * dx / v_max.max(1e-6))
            .min(max_step)
            .min((f64::from(end_time) - time) as Real);
        world.step(dt, &gravity);
        substeps += world.counters.nsubsteps;
        time += f64::from(dt);
    }
    let wall_time = start.elapsed().as_secs_f64();
    let simulated = time;
    let front = world.fluids()[fluid]
        .positions
        .iter()
        .map(|p| p.x)
        .fold(0.0, Real::max);
    let e = errors.lock().unwrap();
    println!(
        "salva2d 0.11 DFSPH dam break: {n} fluid + {walls} boundary particles, dx = {dx} m, \
         {} threads, max_density_error = {} (salva's units), max_divergence_error = {}",
        rayon_threads(),
        parameters.max_density_error,
        parameters.max_divergence_error
    );
    println!(
        "{simulated:.3} s simulated in {wall_time:.2} s: {substeps} substeps, \
         {:.1} s per simulated second, {:.3} M particle-steps/s",
        wall_time / simulated,
        n as f64 * substeps as f64 / wall_time / 1e6
    );
    println!(
        "density error: mean {:.3} %, max {:.2} %; front x = {front:.3} m at t = {simulated:.3} s",
        100.0 * e.mean_sum / e.substeps.max(1) as f64,
        100.0 * e.max
    );
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}
