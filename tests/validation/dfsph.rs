//! The DFSPH scheme (`fluid.scheme = "dfsph"`) on two of the WCSPH cases:
//! the settled hydrostatic tank (the pressure of both solves' κ against
//! `ρ0 g (H − y)`, tolerance 5 % of ρ0gH as for WCSPH) and the dam-break
//! front against Martin & Moyce (1952) with the dam-break case's tolerances;
//! with the density error each keeps (mean ≤ 0.2 %) and the solves'
//! iteration counts.

use std::fmt::Write as _;

use sph_solver::scene::{DamBreak, hydrostatic_tank};
use sph_solver::{FluidScheme, Scene, Solver, SolverError};

use super::{Row, Settings, Tolerance, interpolate, invariants, read_reference, rms, write_atomic};

/// Largest usable Z of the dam break (the far wall is at Z = 4).
const MAX_Z: f64 = 3.8;
/// Shifts searched (in T units) for the best constant time shift.
const MAX_SHIFT: f64 = 0.6;

fn dfsph(mut scene: Scene) -> Scene {
    scene.fluid.scheme = FluidScheme::Dfsph;
    scene
}

/// Mean `max(ρ/ρ0 − 1, 0)` over the particles.
fn mean_density_error(solver: &Solver) -> f64 {
    let rho0 = f64::from(solver.parameters().rest_density);
    let d = solver.particles().densities();
    d.iter()
        .map(|d| (f64::from(*d) / rho0 - 1.0).max(0.0))
        .sum::<f64>()
        / d.len().max(1) as f64
}

/// Step counts and errors of a run: (steps, mean density error, largest,
/// mean divergence iterations, mean density iterations).
#[derive(Default)]
struct Tally {
    steps: u64,
    mean_error: f64,
    max_error: f64,
    divergence_iterations: u64,
    density_iterations: u64,
}

impl Tally {
    fn add(&mut self, solver: &Solver, stats: &sph_solver::StepStats) {
        self.steps += 1;
        self.mean_error += mean_density_error(solver);
        self.max_error = self.max_error.max(f64::from(stats.max_density_error));
        self.divergence_iterations += u64::from(stats.divergence_iterations);
        self.density_iterations += u64::from(stats.density_iterations);
    }

    fn rows(&self, case: &str, tag: &str) -> Vec<Row> {
        let steps = self.steps.max(1) as f64;
        vec![
            Row::new(
                case,
                &format!("{tag}: mean density error (mean over steps)"),
                self.mean_error / steps,
                0.0,
                Tolerance::AtMost(0.002),
            ),
            Row::new(
                case,
                &format!("{tag}: largest density error"),
                self.max_error,
                0.0,
                Tolerance::Report,
            ),
            Row::new(
                case,
                &format!("{tag}: steps"),
                self.steps as f64,
                0.0,
                Tolerance::Report,
            ),
            Row::new(
                case,
                &format!("{tag}: mean divergence-solve iterations"),
                self.divergence_iterations as f64 / steps,
                0.0,
                Tolerance::Report,
            ),
            Row::new(
                case,
                &format!("{tag}: mean density-solve iterations"),
                self.density_iterations as f64 / steps,
                0.0,
                Tolerance::Report,
            ),
        ]
    }
}

/// The settled tank: probe bins two rows high, off the walls by h and below
/// the surface by h, averaged over the last `window` seconds.
fn hydrostatic(settings: &Settings, csv: &mut String) -> Result<Vec<Row>, SolverError> {
    let case = "dfsph";
    let (width, depth, dx, settle, window) = if settings.quick {
        (0.5f32, 0.5f32, 0.025f32, 2.0, 0.5)
    } else {
        (1.0, 1.0, 0.02, 4.0, 1.0)
    };
    let mut solver = Solver::new(dfsph(hydrostatic_tank(width, depth, dx)))?;
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    let mut tally = Tally::default();
    while solver.time() < settle {
        let stats = solver.step()?;
        tally.add(&solver, &stats);
    }
    let p = *solver.parameters();
    let (h, rho0, g) = (
        f64::from(p.support_radius()),
        f64::from(p.rest_density),
        f64::from(-p.gravity.y),
    );
    let (width, depth, dx) = (f64::from(width), f64::from(depth), f64::from(dx));
    let bin_height = 2.0 * dx;
    let bins = (depth / bin_height).ceil() as usize + 2;
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); bins];
    let end = settle + window;
    // Every step of the window (as the hydrostatic case samples on the CPU).
    while solver.time() < end {
        let stats = solver.step()?;
        tally.add(&solver, &stats);
        let particles = solver.particles();
        for (x, pressure) in particles.positions().iter().zip(particles.pressures()) {
            let (x, y) = (f64::from(x.x), f64::from(x.y));
            if x < h || x > width - h || y < h || y > depth - h {
                continue;
            }
            let bin = (y / bin_height).floor() as usize;
            if bin < bins {
                sums[bin].0 += y;
                sums[bin].1 += f64::from(*pressure);
                sums[bin].2 += 1;
            }
        }
    }
    let scale = rho0 * g * depth;
    let mut worst = 0.0f64;
    let _ = writeln!(
        csv,
        "# hydrostatic, DFSPH: y (m), p (Pa), rho0 g (H - y) (Pa)\ny,p,p_ref"
    );
    for &(y, pressure, n) in sums.iter().filter(|s| s.2 > 0) {
        let (y, pressure) = (y / n as f64, pressure / n as f64);
        let reference = rho0 * g * (depth - y);
        worst = worst.max((pressure - reference).abs() / scale);
        let _ = writeln!(csv, "{y:.5},{pressure:.3},{reference:.3}");
    }
    let mut rows = vec![Row::new(
        case,
        "hydrostatic: max |p − ρ0g(H−y)| / ρ0gH",
        worst,
        0.0,
        Tolerance::AtMost(0.05),
    )];
    rows.extend(tally.rows(case, "hydrostatic"));
    rows.extend(
        invariants(case, &solver, count, mass)
            .into_iter()
            .map(|mut r| {
                r.metric = format!("hydrostatic: {}", r.metric);
                r
            }),
    );
    Ok(rows)
}

/// The dam break's front `Z(T)` against Martin & Moyce, as the dam-break case
/// measures it.
fn dam_break(settings: &Settings, csv: &mut String) -> Result<Vec<Row>, SolverError> {
    let case = "dfsph";
    let (_, data) = read_reference("mm1952_n2eq2_a2p25in_front_table2.csv");
    let reference: Vec<(f64, f64)> = data
        .iter()
        .map(|r| (r[0], r[1]))
        .filter(|&(_, z)| z < MAX_Z)
        .collect();
    let end_t = reference.last().map_or(3.0, |r| r.0) + MAX_SHIFT + 0.05;
    let dx = if settings.quick { 0.04 } else { 0.02 };
    let mut solver = Solver::new(dfsph(
        DamBreak {
            particle_spacing: dx as f32,
            ..DamBreak::default()
        }
        .build(),
    ))?;
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    let time_scale = (2.0 * 9.81f64).sqrt();
    let (mut times, mut fronts) = (vec![0.0], vec![1.0]);
    let mut tally = Tally::default();
    while solver.time() * time_scale < end_t {
        let stats = solver.step()?;
        tally.add(&solver, &stats);
        let front = solver
            .particles()
            .positions()
            .iter()
            .map(|p| f64::from(p.x))
            .fold(0.0, f64::max)
            + 0.5 * dx;
        times.push(solver.time() * time_scale);
        fronts.push(front);
    }
    let error = |shift: f64| {
        rms(reference
            .iter()
            .map(|&(t, z)| (interpolate(&times, &fronts, t + shift) - z) / z))
    };
    let (best_shift, best) = (-120..=120)
        .map(|k| k as f64 * MAX_SHIFT / 120.0)
        .map(|s| (s, error(s)))
        .fold((0.0, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
    let tag = format!("dam break dx={dx}");
    let mut rows = vec![
        Row::new(
            case,
            &format!("{tag}: RMS rel. error, no shift"),
            error(0.0),
            0.0,
            Tolerance::Report,
        ),
        Row::new(
            case,
            &format!("{tag}: RMS rel. error, best shift"),
            best,
            0.0,
            Tolerance::AtMost(0.10),
        ),
        Row::new(
            case,
            &format!("{tag}: best time shift (T units)"),
            best_shift,
            0.0,
            Tolerance::Within(0.4),
        ),
    ];
    rows.extend(tally.rows(case, &tag));
    rows.extend(
        invariants(case, &solver, count, mass)
            .into_iter()
            .map(|mut r| {
                r.metric = format!("{tag}: {}", r.metric);
                r
            }),
    );
    let _ = writeln!(
        csv,
        "# dam break, DFSPH, dx = {dx} m, best shift {best_shift:.3}\nT,Z"
    );
    let stride = (times.len() / 400).max(1);
    for k in (0..times.len()).step_by(stride) {
        let _ = writeln!(csv, "{:.4},{:.4}", times[k], fronts[k]);
    }
    Ok(rows)
}

/// Runs the DFSPH case.
pub(super) fn run(settings: &Settings) -> Result<Vec<Row>, SolverError> {
    let dir = settings.case_dir("dfsph");
    let mut csv = String::new();
    let mut rows = hydrostatic(settings, &mut csv)?;
    rows.extend(dam_break(settings, &mut csv)?);
    let _ = write_atomic(&dir.join("dfsph.csv"), &csv);
    Ok(rows)
}
