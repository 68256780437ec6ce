//! Start-up Poiseuille and Couette flow (Morris, Fox & Zhu 1997) against the
//! series solutions; the series is checked against the stored profiles first.

use std::f64::consts::PI;
use std::fmt::Write as _;

use sph_solver::scene;

use super::plot::{Series, line_plot};
use super::{
    Backend, CaseError, Row, Settings, Tolerance, invariants, read_reference, rms, simulation,
    write_atomic,
};

const WIDTH: f64 = 1e-3;
const NU: f64 = 1e-6;
const FORCE: f64 = 2e-4;
const LID: f64 = 2.5e-5;
const TIMES: [f64; 5] = [0.0225, 0.045, 0.1125, 0.225, 1.0];

/// Poiseuille start-up series (VALIDATION.md).
fn poiseuille_exact(y: f64, t: f64) -> f64 {
    let steady = FORCE / (2.0 * NU) * y * (WIDTH - y);
    let transient: f64 = (0..200)
        .map(|k| (2 * k + 1) as f64)
        .map(|n| {
            4.0 * FORCE * WIDTH * WIDTH / (NU * PI.powi(3) * n.powi(3))
                * (n * PI * y / WIDTH).sin()
                * (-n * n * PI * PI * NU * t / (WIDTH * WIDTH)).exp()
        })
        .sum();
    steady - transient
}

/// Couette start-up series (VALIDATION.md).
fn couette_exact(y: f64, t: f64) -> f64 {
    let steady = LID * y / WIDTH;
    let transient: f64 = (1..2000)
        .map(|n| n as f64)
        .map(|n| {
            2.0 * LID / (n * PI)
                * if n as i64 % 2 == 0 { 1.0 } else { -1.0 }
                * (n * PI * y / WIDTH).sin()
                * (-n * n * PI * PI * NU * t / (WIDTH * WIDTH)).exp()
        })
        .sum();
    steady + transient
}

fn run_channel(
    settings: &Settings,
    backend: Backend<'_>,
    name: &str,
    couette: bool,
) -> Result<Vec<Row>, CaseError> {
    let case = &backend.case(name);
    let dir = settings.case_dir(&backend.folder(name));
    let exact: fn(f64, f64) -> f64 = if couette {
        couette_exact
    } else {
        poiseuille_exact
    };
    let u_max = if couette {
        LID
    } else {
        FORCE * WIDTH * WIDTH / (8.0 * NU)
    };
    let mut rows = Vec::new();

    // The series against the stored reference profiles (guards the formula).
    let (header, data) = read_reference(if couette {
        "morris1997_couette_profiles.csv"
    } else {
        "morris1997_poiseuille_profiles.csv"
    });
    let mut series_error: f64 = 0.0;
    for (column, name) in header.iter().enumerate().skip(1) {
        if let Some(t) = name.strip_prefix("u_t").and_then(|t| t.parse::<f64>().ok()) {
            for row in &data {
                series_error =
                    series_error.max((exact(row[0] * WIDTH, t) - row[column]).abs() / u_max);
            }
        }
    }
    rows.push(Row::new(
        case,
        "series vs stored profiles (max |Δu|/u_max)",
        series_error,
        0.0,
        Tolerance::AtMost(1e-3),
    ));

    let rows_across = if settings.quick { 20 } else { 40 };
    let dx = (WIDTH / rows_across as f64) as f32;
    let scene = if couette {
        scene::couette(dx)
    } else {
        scene::poiseuille(dx)
    };
    let mut solver = simulation(scene, backend)?;
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    let mut csv = String::from(
        "# start-up channel flow: y (m), SPH u (m/s, row average), exact u (m/s)\nt,y,u_sph,u_exact\n",
    );
    let mut plot = Vec::new();
    for (k, &t) in TIMES.iter().enumerate() {
        solver.run_until(t)?;
        // Row averages of u_x: the lattice rows sit at (k + 1/2) dx.
        let mut sums = vec![(0.0f64, 0.0f64, 0usize); rows_across];
        let particles = solver.particles();
        for (x, v) in particles.positions.iter().zip(particles.velocities) {
            let row = (f64::from(x.y) / f64::from(dx)).floor();
            if (0.0..rows_across as f64).contains(&row) {
                let s = &mut sums[row as usize];
                s.0 += f64::from(x.y);
                s.1 += f64::from(v.x);
                s.2 += 1;
            }
        }
        let profile: Vec<(f64, f64, f64)> = sums
            .iter()
            .filter(|s| s.2 > 0)
            .map(|&(y, u, n)| {
                let y = y / n as f64;
                (y, u / n as f64, exact(y, solver.time()))
            })
            .collect();
        let error = rms(profile.iter().map(|(_, u, e)| (u - e) / u_max));
        let tolerance = if t >= 0.2 {
            Tolerance::AtMost(0.05)
        } else {
            Tolerance::Report
        };
        rows.push(Row::new(
            case,
            &format!("RMS(u − u_exact)/u_max at t = {t} s"),
            error,
            0.0,
            tolerance,
        ));
        for (y, u, e) in &profile {
            let _ = writeln!(csv, "{t},{y:.6e},{u:.6e},{e:.6e}");
        }
        plot.push(
            Series::markers(
                format!("SPH t = {t} s"),
                profile
                    .iter()
                    .map(|(y, u, _)| (*u / u_max, *y / WIDTH))
                    .collect(),
            )
            .colored(k),
        );
        let fine: Vec<(f64, f64)> = (0..=50)
            .map(|i| i as f64 / 50.0 * WIDTH)
            .map(|y| (exact(y, solver.time()) / u_max, y / WIDTH))
            .collect();
        plot.push(Series::line(format!("exact t = {t} s"), fine).colored(k));
    }
    rows.extend(invariants(case, &*solver, count, mass));
    let _ = write_atomic(&dir.join("profiles.csv"), &csv);
    line_plot(
        &dir.join("profiles.png"),
        &format!(
            "{} start-up, dx = L/{rows_across}{}",
            if couette { "Couette" } else { "Poiseuille" },
            backend.plot_label()
        ),
        "u / u_max",
        "y/L",
        &plot,
    );
    Ok(rows)
}

/// Poiseuille start-up.
pub(super) fn run_poiseuille(
    settings: &Settings,
    backend: Backend<'_>,
) -> Result<Vec<Row>, CaseError> {
    run_channel(settings, backend, "poiseuille", false)
}

/// Couette start-up.
pub(super) fn run_couette(
    settings: &Settings,
    backend: Backend<'_>,
) -> Result<Vec<Row>, CaseError> {
    run_channel(settings, backend, "couette", true)
}
