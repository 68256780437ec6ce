//! Taylor–Green vortex at Re = 100: decay of kinetic energy and peak speed
//! against `exp(−16π² t/Re)` and `exp(−8π² t/Re)`.

use std::f64::consts::PI;
use std::fmt::Write as _;

use sph_solver::{Solver, scene};

use super::plot::{Series, line_plot};
use super::{
    Backend, CaseError, Row, Settings, Sim, Tolerance, invariants, prepare, read_reference, slope,
    write_atomic,
};

const REYNOLDS: f64 = 100.0;

/// Runs the Taylor–Green case.
pub(super) fn run(settings: &Settings, backend: Backend<'_>) -> Result<Vec<Row>, CaseError> {
    let case = &backend.case("taylor_green");
    let dir = settings.case_dir(&backend.folder("taylor_green"));
    let n = if settings.quick { 40 } else { 80 };
    let built = Solver::new(prepare(scene::taylor_green(REYNOLDS as f32, n), backend))?;
    let e0 = built.energies().0;
    let mut solver = Sim::from_solver(built, backend)?;
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    let mut samples = vec![(0.0, 1.0, 1.0)];
    let mut next: f64 = 0.02;
    while solver.time() < 1.0 {
        // The steps of a step-by-step loop that samples at the first step
        // at or past `next` (the GPU in batches).
        let stats = solver.step_until(next.min(1.0))?;
        if stats.time >= next {
            next += 0.02;
            samples.push((
                stats.time,
                stats.kinetic_energy / e0,
                f64::from(stats.max_speed),
            ));
        }
    }
    let times: Vec<f64> = samples.iter().map(|s| s.0).collect();
    let energy_rate = slope(
        &times,
        &samples.iter().map(|s| s.1.ln()).collect::<Vec<_>>(),
    );
    let speed_rate = slope(
        &times,
        &samples.iter().map(|s| s.2.ln()).collect::<Vec<_>>(),
    );
    let exact_energy_rate = -16.0 * PI * PI / REYNOLDS;
    let exact_speed_rate = -8.0 * PI * PI / REYNOLDS;
    let mut rows = vec![
        Row::new(
            case,
            &format!("kinetic-energy decay rate (1/s), {n}²"),
            energy_rate,
            exact_energy_rate,
            Tolerance::Relative(0.10),
        ),
        Row::new(
            case,
            &format!("peak-speed decay rate (1/s), {n}²"),
            speed_rate,
            exact_speed_rate,
            Tolerance::Relative(0.10),
        ),
    ];
    rows.extend(invariants(case, &*solver, count, mass));

    let (header, data) = read_reference("taylor_green_decay.csv");
    let column = header.iter().position(|h| h == "Ek_Re100").unwrap_or(5);
    let mut csv = String::from(
        "# Taylor-Green Re = 100: t (s), E/E0 and peak speed (SPH), exact E/E0\nt,energy_sph,umax_sph,energy_exact\n",
    );
    for (t, e, u) in &samples {
        let _ = writeln!(
            csv,
            "{t:.4},{e:.6},{u:.6},{:.6}",
            (exact_energy_rate * t).exp()
        );
    }
    let _ = write_atomic(&dir.join("decay.csv"), &csv);
    line_plot(
        &dir.join("decay.png"),
        &format!(
            "Taylor–Green vortex, Re = 100, {n}×{n} particles{}",
            backend.plot_label()
        ),
        "t (s)",
        "E/E0, u_max/U",
        &[
            Series::line(
                "SPH kinetic energy",
                samples.iter().map(|s| (s.0, s.1)).collect(),
            ),
            Series::line(
                "SPH peak speed",
                samples.iter().map(|s| (s.0, s.2)).collect(),
            ),
            Series::markers(
                "exact E/E0 (tests/data)",
                data.iter().map(|r| (r[0], r[column])).collect(),
            ),
            Series::line(
                "exact exp(−16π²t/Re)",
                (0..=50)
                    .map(|k| k as f64 / 50.0)
                    .map(|t| (t, (exact_energy_rate * t).exp()))
                    .collect(),
            ),
        ],
    );
    Ok(rows)
}
