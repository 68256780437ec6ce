//! Why the default pressure force uses the poly6 gradient: energy with the
//! paper's poly6/spiky pair against the energy-consistent poly6/poly6 pair.
//!
//! 1. Two water blocks (1 m × 1 m each, dx = 0.05 m) meet at ±5 m/s with no
//!    gravity and no viscosity: kinetic energy after 0.5 s over before.
//! 2. A 0.5 m × 0.5 m tank (dx = 0.025 m, h/dx = 2, α = 0.05) left to settle: max and
//!    mean speed after 6 s.
//!
//! Run: `cargo run --release -p sph-solver --example pressure_kernels`

use sph_solver::{Domain, FluidParameters, PressureKernel, Scene, Solver, Vec2, scene};

fn collision(kernel: PressureKernel) -> Result<f64, sph_solver::SolverError> {
    let mut fluid = FluidParameters::water(0.05);
    fluid.sound_speed = 62.6;
    fluid.gravity = Vec2::ZERO;
    fluid.dynamic_viscosity = 0.0;
    fluid.pressure_kernel = kernel;
    let domain = Domain {
        min: Vec2::splat(-10.0),
        max: Vec2::splat(10.0),
        periodic: Default::default(),
    };
    let mut scene = Scene::empty("collision", fluid, domain);
    scene.fill_rectangle(
        Vec2::new(-1.0, 0.0),
        Vec2::new(-0.02, 1.0),
        Vec2::new(5.0, 0.0),
    );
    scene.fill_rectangle(
        Vec2::new(0.02, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(-5.0, 0.0),
    );
    scene.expected_speed = 5.0;
    let mut solver = Solver::new(scene)?;
    let before = solver.energies().0;
    solver.run_until(0.5)?;
    Ok(solver.energies().0 / before)
}

fn settling(kernel: PressureKernel) -> Result<(f32, f32), sph_solver::SolverError> {
    let mut scene = scene::hydrostatic_tank(0.5, 0.5, 0.025);
    scene.fluid.pressure_kernel = kernel;
    scene.fluid.artificial_viscosity = 0.05;
    scene.fluid.support_ratio = 2.0;
    let mut solver = Solver::new(scene)?;
    let stats = solver.run_until(6.0)?.expect("at least one step");
    let v = solver.particles().velocities();
    Ok((
        stats.max_speed,
        v.iter().map(|v| v.length()).sum::<f32>() / v.len() as f32,
    ))
}

fn main() -> Result<(), sph_solver::SolverError> {
    println!(
        "{:<10} {:>22} {:>22} {:>22}",
        "gradient", "collision KE after/before", "tank max speed (m/s)", "tank mean speed (m/s)"
    );
    for (name, kernel) in [
        ("poly6", PressureKernel::Density),
        ("spiky", PressureKernel::Spiky),
    ] {
        let ratio = collision(kernel)?;
        let (max, mean) = settling(kernel)?;
        println!("{name:<10} {ratio:>22.4} {max:>22.2e} {mean:>22.2e}");
    }
    Ok(())
}
