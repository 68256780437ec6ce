//! Each pass of the GPU step against the CPU solver's, on the same input:
//! densities, pressures, the dummy-wall state, accelerations, XSPH drift and
//! transport shift, for every WCSPH option, within 1e-4 of the terms'
//! magnitude (f32 sums in another order).

mod common;

use common::{by_id, device, worst, worst_scalar};
use sph_solver::scene::{self, DamBreak};
use sph_solver::{
    DensityKernel, EquationOfState, FluidParameters, PressureForce, PressureKernel, Scene, Solver,
    WallModel,
};

const TOLERANCE: f32 = 1e-4;

fn close(what: &str, (diff, scale): (f32, f32), floor: f32) {
    assert!(
        diff <= TOLERANCE * scale.max(floor),
        "{what}: differs by {diff:e} at magnitude {scale:e}"
    );
}

/// Evaluates `scene` on both backends (after `steps` CPU steps, so the
/// particles are off the lattice) and compares every output.
fn compare(name: &str, scene: Scene, steps: usize) {
    let Some(ctx) = device() else { return };
    let mut cpu = Solver::new(scene.clone()).expect("valid scene");
    for _ in 0..steps {
        cpu.step().expect("step");
    }
    let snapshot = cpu.snapshot();
    let mut host = Solver::new(scene).expect("valid scene");
    host.restore(&snapshot).expect("same scene");
    let mut gpu = sph_gpu::GpuSolver::from_solver(host, ctx).expect("supported");
    cpu.evaluate().expect("evaluate");
    let g = gpu.evaluate().expect("evaluate");
    let c = cpu.particles();
    let order = by_id(&g.particles, c);
    assert_eq!(
        order,
        (0..c.len()).collect::<Vec<_>>(),
        "{name}: the same cell order"
    );
    let rest = cpu.parameters().rest_density;
    close(
        &format!("{name} densities"),
        worst_scalar(g.particles.densities(), c.densities(), &order),
        rest,
    );
    let p_scale = c.pressures().iter().fold(0.0f32, |m, p| m.max(p.abs()));
    // The pressure is the equation of state of the density: a density
    // within 1e-4 ρ0 gives a pressure within 1e-4 ρ0 c0² (dp/dρ = c0² at ρ0),
    // whatever the pressure itself (near zero in a shallow layer).
    let c0 = cpu.parameters().sound_speed;
    close(
        &format!("{name} pressures"),
        worst_scalar(g.particles.pressures(), c.pressures(), &order),
        p_scale.max(rest * c0 * c0),
    );
    // The wall-pressure and force passes on the CPU's input: the fluid
    // state (densities, pressures, near-wall flags) and the wall state.
    // (Fed each other's outputs instead, the f32 rounding of a density,
    // amplified by the stiff equation of state, moves a pressure by
    // 7 B δρ/ρ0, about 1e-3 of a particle's acceleration.)
    let b = cpu.boundaries();
    let dummy = b.dummy_state().filter(|_| b.particle_count() > 0);
    let near: Vec<bool> = g.near_wall.clone();
    gpu.set_fluid_state(c.densities(), c.pressures(), &near)
        .expect("fluid state");
    if let Some((pressures, densities, ghosts)) = dummy {
        let all: Vec<usize> = (0..b.particle_count()).collect();
        let w = gpu.run_passes(&["wall_pressure"]).expect("wall pass");
        close(
            &format!("{name} wall pressures"),
            worst_scalar(&w.wall_pressures, pressures, &all),
            p_scale.max(rest * c0 * c0),
        );
        close(
            &format!("{name} wall densities"),
            worst_scalar(&w.wall_densities, densities, &all),
            rest,
        );
        gpu.set_wall_state(pressures, densities, ghosts)
            .expect("wall state");
    }
    let f = gpu.run_passes(&["forces"]).expect("force pass");
    let a_scale = c
        .accelerations()
        .iter()
        .fold(0.0f32, |m, a| m.max(a.length()));
    close(
        &format!("{name} accelerations"),
        worst(f.particles.accelerations(), c.accelerations(), &order),
        a_scale.max(cpu.parameters().gravity.length()),
    );
    let (drift, shift) = cpu.advection();
    if !drift.is_empty() {
        let scale = drift.iter().fold(0.0f32, |m, v| m.max(v.length()));
        close(
            &format!("{name} drift"),
            worst(&f.drift, drift, &order),
            scale,
        );
        // The shift is a sum of terms of size p_b/(ρ0 h) that nearly cancel
        // on a regular arrangement: the terms' size is the scale.
        let p = cpu.parameters();
        let terms = p.transport_pressure / (p.rest_density * p.support_radius());
        let scale = shift.iter().fold(terms, |m, v| m.max(v.length()));
        if scale > 0.0 {
            close(
                &format!("{name} shift"),
                worst(&f.shift, shift, &order),
                scale,
            );
        }
    }
}

fn dam_break(fluid: impl Fn(&mut FluidParameters)) -> Scene {
    let mut scene = DamBreak {
        particle_spacing: 0.04,
        ..DamBreak::default()
    }
    .build();
    fluid(&mut scene.fluid);
    scene
}

#[test]
fn the_default_dam_break_matches() {
    compare("dam break", dam_break(|_| {}), 60);
}

#[test]
fn the_paper_model_matches() {
    compare(
        "paper",
        dam_break(|f| {
            f.density_kernel = DensityKernel::Poly6;
            f.pressure_kernel = PressureKernel::Spiky;
            f.pressure_force = PressureForce::Muller2003;
            f.equation_of_state = EquationOfState::Linear;
            f.clamp_negative_pressure = false;
            f.max_density_ratio = 2.0;
        }),
        60,
    );
}

#[test]
fn artificial_viscosity_xsph_and_transport_velocity_match() {
    compare(
        "options",
        dam_break(|f| {
            f.artificial_viscosity = 0.05;
            f.xsph = 0.1;
            f.transport_pressure = 1000.0;
            f.equation_of_state = EquationOfState::Tait { gamma: 5.0 };
        }),
        60,
    );
}

#[test]
fn akinci_walls_match() {
    compare(
        "akinci",
        dam_break(|f| {
            f.wall_model = WallModel::Akinci;
            f.density_kernel = DensityKernel::Poly6;
        }),
        60,
    );
}

#[test]
fn periodic_flows_match() {
    compare("taylor-green", scene::taylor_green(100.0, 24), 20);
    compare("poiseuille", scene::poiseuille(5e-5), 20);
    compare("couette", scene::couette(5e-5), 20);
}
