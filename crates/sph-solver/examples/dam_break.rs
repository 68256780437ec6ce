//! Runs the default dam break (1 m × 2 m column, 4 m tank) and prints the
//! front position, energy and time-step statistics every 0.1 s.
//!
//! Run: `cargo run --release -p sph-solver --example dam_break -- [dx] [end_time]`

use sph_solver::{Solver, scene::DamBreak};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dx: f32 = args.next().map_or(Ok(0.02), |a| a.parse())?;
    let end_time: f64 = args.next().map_or(Ok(1.0), |a| a.parse())?;
    let mut scene = DamBreak {
        particle_spacing: dx,
        ..DamBreak::default()
    }
    .build();
    if std::env::var_os("CONSISTENT").is_some() {
        scene.fluid.pressure_kernel = sph_solver::PressureKernel::Density;
    }
    if let Ok(alpha) = std::env::var("ALPHA") {
        scene.fluid.artificial_viscosity = alpha.parse()?;
    }
    if let Some(courant) = args.next() {
        scene.fluid.time_step = sph_solver::TimeStep::Adaptive {
            courant: courant.parse()?,
            force: 0.25,
            viscous: 0.125,
            max: 1e-2,
        };
    }
    let mut solver = Solver::new(scene)?;
    for warning in solver.warnings() {
        eprintln!("warning: {warning}");
    }
    println!(
        "particles {}, mass {:.4} kg/m each",
        solver.particles().len(),
        solver.particle_mass()
    );
    println!(
        "{:>6} {:>7} {:>10} {:>12} {:>9} {:>9} {:>10} {:>8}",
        "t", "steps", "dt", "limit", "front", "vmax", "ρ err", "E"
    );
    let started = std::time::Instant::now();
    let mut next_report = 0.0;
    while solver.time() < end_time {
        let stats = solver.step()?;
        if stats.time >= next_report {
            next_report += 0.1;
            let front = solver
                .particles()
                .positions()
                .iter()
                .map(|p| p.x)
                .fold(0.0f32, f32::max);
            println!(
                "{:>6.3} {:>7} {:>10.3e} {:>12} {:>9.4} {:>9.4} {:>10.4} {:>8.1}",
                stats.time,
                stats.step,
                stats.dt,
                stats.limit.name(),
                front,
                stats.max_speed,
                stats.max_density_error,
                stats.kinetic_energy + stats.potential_energy
            );
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let particle_steps = solver.particles().len() as f64 * solver.step_count() as f64;
    println!(
        "{} steps in {wall:.2} s: {:.2e} particle-steps/s; phases {:?}",
        solver.step_count(),
        particle_steps / wall,
        solver.phase_times()
    );
    Ok(())
}
