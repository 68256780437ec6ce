//! Where and when the SPH blood's density error peaks during one beat: runs
//! the coupled heart (5 warm-up beats of the 0-D model, then one beat with
//! SPH) and prints how many steps reach a threshold (3 %), the per-step distribution, and,
//! for a sample of those steps, the time, the error, the worst particle's
//! position and the valve states; then the area tracking, leaks and crossings.
//!
//! Run: `cargo run --release -p sph-heart --example heart_density -- [dx_mm] [sound_speed] [h/dx or auto] [threshold]`
//! (defaults: 1 mm and the scene's sound speed and support ratio, threshold 0.03).

use sph_heart::{HeartParameters, HeartSimulation, SphParameters};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dx_mm: f64 = args.next().map_or(Ok(1.0), |a| a.parse())?;
    let defaults = SphParameters::default();
    let sound_speed: f64 = args
        .next()
        .map_or(Ok(defaults.sound_speed), |a| a.parse())?;
    let support_ratio: Option<f64> = args
        .next()
        .filter(|a| a != "auto")
        .map(|a| a.parse())
        .transpose()?;
    let threshold: f32 = args.next().map_or(Ok(0.03), |a| a.parse())?;
    let sph = SphParameters {
        support_ratio,
        particle_spacing: dx_mm * 1e-3,
        sound_speed,
        expected_speed: sound_speed / 10.0,
        ..defaults
    };
    let rest_density = sph.rest_density as f32;
    let ratio = sph.support_ratio();
    let mut simulation = HeartSimulation::new(HeartParameters::default(), sph)?;
    let start = simulation.model().time();
    let clock = std::time::Instant::now();
    let mut events = Vec::new();
    while simulation.model().time() < start + 0.8 {
        let stats = simulation.step()?;
        if stats.max_density_error >= threshold {
            let particles = simulation.solver().particles();
            let (k, density) = particles.densities().iter().copied().enumerate().fold(
                (0, 0.0f32),
                |best, (k, d)| if d > best.1 { (k, d) } else { best },
            );
            events.push((
                simulation.model().time(),
                density / rest_density - 1.0,
                particles.positions()[k],
                simulation.model().valves_open(),
            ));
        }
    }
    let steps = simulation.step_density_errors().len();
    println!(
        "dx = {dx_mm} mm, c0 = {sound_speed} m/s, h/dx = {ratio}: {} of {steps} steps have a density error ≥ {:.1} % ({:.1} s)",
        events.len(),
        100.0 * threshold,
        clock.elapsed().as_secs_f64()
    );
    println!(
        "per-step largest density error: median {:.4}, 99 % {:.4}, 99.9 % {:.4}, max {:.4}",
        simulation.density_error_quantile(0.5),
        simulation.density_error_quantile(0.99),
        simulation.density_error_quantile(0.999),
        simulation.max_density_error()
    );
    println!("t (s)     error   worst particle (mm)   valves (mitral, aortic) open");
    for (t, error, x, open) in events.iter().step_by((events.len() / 30).max(1)) {
        println!(
            "{t:.4}  {error:.3}   ({:6.1}, {:6.1})      {open:?}",
            x.x * 1e3,
            x.y * 1e3
        );
    }
    println!(
        "area tracking {:.4}, leaks {}, shut-port crossings {}, bookkeeping exact {}",
        simulation.worst_area_tracking(),
        simulation.worst_leak(),
        simulation.closed_port_crossings(),
        simulation.bookkeeping_exact()
    );
    Ok(())
}
