//! Each pass of the GPU step against the CPU solver's, on the same input:
//! densities, pressures, the dummy-wall state, accelerations, XSPH drift and
//! transport shift, for every WCSPH option, within 1e-4 of the terms'
//! magnitude (f32 sums in another order).

mod common;

use common::{by_id, device, gpu, worst, worst_scalar};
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
    assert_eq!(order, (0..c.len()).collect::<Vec<_>>(), "{name}: the same cell order");
    let rest = cpu.parameters().rest_density;
    close(
        &format!("{name} densities"),
        worst_scalar(g.particles.densities(), c.densities(), &order),
        rest,
    );
    let p_scale = c.pressures().iter().fold(0.0f32, |m, p| m.max(p.abs()));
    // A pressure is a difference of densities times c0²: its error scales
    // with ρ0 c0², not with the pressure itself.
    let c0 = cpu.parameters().sound_speed;
    close(
        &format!("{name} pressures"),
        worst_scalar(g.particles.pressures(), c.pressures(), &order),
        p_scale.max(rest * c0 * c0 * 1e-2),
    );
    let g_scale = cpu.parameters().gravity.length().max(1e-6);
    close(
        &format!("{name} accelerations"),
        worst(g.particles.accelerations(), c.accelerations(), &order),
        g_scale,
    );
    let b = cpu.boundaries();
    if b.model() == WallModel::Dummy && b.particle_count() > 0 {
        let all: Vec<usize> = (0..b.particle_count()).collect();
        close(
            &format!("{name} wall pressures"),
            worst_scalar(&g.wall_pressures, b.pressures(), &all),
            p_scale.max(rest * c0 * c0 * 1e-2),
        );
        let (densities, _) = b.dummy_state();
        close(
            &format!("{name} wall densities"),
            worst_scalar(&g.wall_densities, densities, &all),
            rest,
        );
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

#[test]
fn the_drift_and_shift_match() {
    let Some(ctx) = device() else { return };
    let scene = dam_break(|f| {
        f.xsph = 0.1;
        f.transport_pressure = 1000.0;
    });
    let mut cpu = Solver::new(scene.clone()).expect("valid");
    let mut g = gpu(scene, ctx);
    cpu.evaluate().expect("evaluate");
    let e = g.evaluate().expect("evaluate");
    let (drift, shift) = cpu.advection();
    let order = by_id(&e.particles, cpu.particles());
    let scale = drift.iter().fold(0.0f32, |m, v| m.max(v.length()));
    close("drift", worst(&e.drift, drift, &order), scale.max(1e-6));
    let scale = shift.iter().fold(0.0f32, |m, v| m.max(v.length()));
    close("shift", worst(&e.shift, shift, &order), scale.max(1e-6));
}
