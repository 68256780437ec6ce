//! One beat of the coupled heart with SPH blood: 5 beats of the 0-D model to
//! reach its periodic steady state, then one beat with SPH. Prints the
//! beat's figures, the SPH checks and the wall time.
//!
//! Run: `cargo run --release -p sph-heart --example heart_sph -- [dx_mm] [beats]`
//! (defaults: dx = 1 mm, 1 beat).

use sph_heart::{HeartParameters, HeartSimulation, SphParameters};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dx_mm: f64 = args.next().map_or(Ok(1.0), |a| a.parse())?;
    let beats: usize = args.next().map_or(Ok(1), |a| a.parse())?;
    let sph = SphParameters {
        particle_spacing: dx_mm * 1e-3,
        ..SphParameters::default()
    };
    let mut simulation = HeartSimulation::new(HeartParameters::default(), sph)?;
    println!(
        "dx = {dx_mm} mm: {} fluid particles ({} wall particles), fill offset {:.3} cm², {} threads",
        simulation.initial_particles(),
        simulation.solver().boundaries().particle_count(),
        simulation.fill_offset() * 1e4,
        rayon::current_num_threads()
    );
    let start = std::time::Instant::now();
    for _ in 0..beats {
        simulation.run_beat()?;
    }
    let wall = start.elapsed().as_secs_f64();
    println!("{}", simulation.beats_csv());
    let counters = simulation.solver().counters();
    println!(
        "SPH: {} steps (smallest dt {:.2e} s), created {}, removed {}, bookkeeping exact: {}, leaks: {}, worst area tracking {:.4}, max density error {:.4}, min hinge clearance {:.2} mm",
        simulation.solver().step_count(),
        simulation.min_time_step(),
        counters.created,
        counters.removed,
        simulation.bookkeeping_exact(),
        simulation.worst_leak(),
        simulation.worst_area_tracking(),
        simulation.max_density_error(),
        simulation.min_hinge_clearance() * 1e3
    );
    println!(
        "wall time: {wall:.1} s for {beats} beat(s) ({:.2} ms per step)",
        wall * 1e3 / simulation.solver().step_count() as f64
    );
    Ok(())
}
