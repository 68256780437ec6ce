//! Why the default pressure force uses the density kernel's own gradient:
//! energy with the paper's poly6/spiky pair against the energy-consistent
//! poly6/poly6 pair, and the same with Wendland C2 densities (the default).
//!
//! 1. Two water blocks (1 m × 1 m each, dx = 0.05 m) meet at ±5 m/s with no
//!    gravity and no viscosity: kinetic energy after 0.5 s over before.
//! 2. A 0.5 m × 0.5 m tank (dx = 0.025 m, h/dx = 2, α = 0.05) left to settle: max and
//!    mean speed after 6 s.
//!
//! Run: `cargo run --release -p sph-solver --example pressure_kernels`

use sph_solver::{
    DensityKernel, Domain, FluidParameters, PressureKernel, Scene, Solver, Vec2, scene,
};

fn collision(
    density: DensityKernel,
    kernel: PressureKernel,
) -> Result<f64, sph_solver::SolverError> {
    let mut fluid = FluidParameters::water(0.05);
    fluid.density_kernel = density;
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

fn settling(
    density: DensityKernel,
    kernel: PressureKernel,
) -> Result<(f32, f32), sph_solver::SolverError> {
    let mut scene = scene::hydrostatic_tank(0.5, 0.5, 0.025);
    scene.fluid.density_kernel = density;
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
        "{:<18} {:>26} {:>22} {:>22}",
        "density/gradient",
        "collision KE after/before",
        "tank max speed (m/s)",
        "tank mean speed (m/s)"
    );
    for (name, density, kernel) in [
        ("poly6/poly6", DensityKernel::Poly6, PressureKernel::Density),
        ("poly6/spiky", DensityKernel::Poly6, PressureKernel::Spiky),
        (
            "wendland/wendland",
            DensityKernel::WendlandC2,
            PressureKernel::Density,
        ),
        (
            "wendland/spiky",
            DensityKernel::WendlandC2,
            PressureKernel::Spiky,
        ),
    ] {
        let ratio = collision(density, kernel)?;
        let (max, mean) = settling(density, kernel)?;
        println!("{name:<18} {ratio:>26.4} {max:>22.2e} {mean:>22.2e}");
    }
    Ok(())
}
