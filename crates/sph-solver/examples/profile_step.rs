//! Per-phase cost of a solver step and peak memory, on the dam break.
//!
//! Run: `cargo run --release -p sph-solver --example profile_step -- [particles] [steps]`
//! (defaults: 100000 particles, 200 steps). Peak memory is the process's
//! high-water mark (VmHWM, Linux) divided by the particle count.

use std::time::Instant;

use sph_solver::{Solver, scene::DamBreak};

fn peak_resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let particles: usize = args.next().map_or(Ok(100_000), |a| a.parse())?;
    let steps: u64 = args.next().map_or(Ok(200), |a| a.parse())?;
    let dx = (2.0 / particles as f32).sqrt();
    let baseline = peak_resident_bytes().unwrap_or(0);
    let mut solver = Solver::new(
        DamBreak {
            particle_spacing: dx,
            ..DamBreak::default()
        }
        .build(),
    )?;
    let n = solver.particles().len();
    let start = Instant::now();
    for _ in 0..steps {
        solver.step()?;
    }
    let wall = start.elapsed().as_secs_f64();
    let phases = solver.phase_times();
    let per_step = |d: std::time::Duration| d.as_secs_f64() * 1e3 / steps as f64;
    println!(
        "dam break, {n} fluid + {} wall particles, {steps} steps, {} threads",
        solver.boundaries().particle_count(),
        rayon::current_num_threads()
    );
    println!(
        "step      {:8.3} ms  ({:.2e} particle-steps/s)",
        wall * 1e3 / steps as f64,
        n as f64 * steps as f64 / wall
    );
    println!("  grid       {:8.3} ms", per_step(phases.grid));
    println!("  density    {:8.3} ms", per_step(phases.density));
    println!("  forces     {:8.3} ms", per_step(phases.forces));
    println!("  integrate  {:8.3} ms", per_step(phases.integrate));
    println!("  boundaries {:8.3} ms", per_step(phases.boundaries));
    if let Some(peak) = peak_resident_bytes() {
        println!(
            "peak memory {:.1} MiB = {:.0} bytes/particle (process total; {:.1} MiB before the scene)",
            peak as f64 / 1048576.0,
            peak as f64 / n as f64,
            baseline as f64 / 1048576.0
        );
    }
    Ok(())
}
