//! The heart (docs/heart.md §7): every FitzHugh–Nagumo reference number, the
//! multi-beat 0-D + cable checks (heart rate, volumes, pressures, steady
//! state, mass balance) and the SPH blood checks (no leaks, exact particle
//! bookkeeping, no particle crossing a shut port, chamber-area tracking,
//! density error, and the density error's distribution as reported rows).
//!
//! The checks and their references live in `sph_heart::validation` and
//! `sph_heart::sph::sph_checks`; this case runs them and turns them into table
//! rows (the reference, in words, is part of the metric name).

use std::fmt::Write as _;

use sph_heart::sph::sph_checks;
use sph_heart::validation::{Check, validation_checks};

use super::{Row, Settings, Tolerance, write_atomic};

/// Beats of the 0-D + cable model (quick / full).
const BEATS: (usize, usize) = (12, 20);
/// One whole beat at 75 bpm (s).
const BEAT: f64 = 0.8;
/// SPH run: spacing (m), start after the SA upstroke (s), duration (s);
/// quick: the coarsest validated spacing, 1.5 mm, over one whole beat (the
/// case CI runs); full: the scene's 1 mm over one whole beat.
const SPH_QUICK: (f64, f64, f64) = (1.5e-3, 0.0, BEAT);
const SPH_FULL: (f64, f64, f64) = (1e-3, 0.0, BEAT);
/// The sweep's spacings (m): every 0.1 mm of the validated range and
/// 1.05 mm (quick: its two coarsest). Each runs one whole beat.
const SWEEP: [f64; 9] = [
    0.8e-3, 0.9e-3, 1.0e-3, 1.05e-3, 1.1e-3, 1.2e-3, 1.3e-3, 1.4e-3, 1.5e-3,
];
const SWEEP_QUICK: [f64; 2] = [1.4e-3, 1.5e-3];
/// Outside the validated range, run and reported (not judged) to show why
/// the runner refuses it.
const SWEEP_OUTSIDE: f64 = 2e-3;

fn row(case: &str, check: &Check) -> Row {
    let reported = check.reference.starts_with(sph_heart::sph::REPORT);
    Row {
        case: case.into(),
        metric: format!("{} [ref {}]", check.name, check.reference),
        value: check.value,
        reference: f64::NAN,
        tolerance: if reported {
            Tolerance::Report
        } else {
            Tolerance::Check
        },
        pass: check.passed,
    }
}

/// The FitzHugh–Nagumo numbers and the multi-beat 0-D + cable checks.
pub(super) fn run(settings: &Settings) -> Result<Vec<Row>, sph_solver::SolverError> {
    let beats = if settings.quick { BEATS.0 } else { BEATS.1 };
    Ok(report(settings, "heart", &validation_checks(beats)))
}

/// The SPH blood checks: leaks, bookkeeping, shut-port crossings, area
/// tracking, density error (and two reported rows); with `--scheme dfsph`
/// or `both` also with the blood under DFSPH (rows `heart_sph [dfsph]`,
/// folder `heart_sph_dfsph`, its density target 1 %).
pub(super) fn run_sph(settings: &Settings) -> Result<Vec<Row>, sph_solver::SolverError> {
    use sph_solver::FluidScheme;
    let (dx, offset, duration) = if settings.quick { SPH_QUICK } else { SPH_FULL };
    let mut rows = Vec::new();
    if settings.schemes.wcsph() {
        let checks = sph_checks(FluidScheme::Wcsph, dx, offset, duration);
        rows.extend(report(settings, "heart_sph", &checks));
    }
    if settings.schemes.dfsph() {
        let checks = sph_checks(FluidScheme::Dfsph, dx, offset, duration);
        write_checks(settings, "heart_sph_dfsph", &checks);
        rows.extend(checks.iter().map(|c| row("heart_sph [dfsph]", c)));
    }
    Ok(rows)
}

/// The spacing sweep: one whole SPH beat at each spacing of [`SWEEP`] with
/// the default h/dx and c0, every SPH check of docs/heart.md §7 judged at
/// each, and 2 mm (outside the validated range) reported; writes
/// `heart_sweep/sweep.csv` and prints the table. With `--scheme dfsph` or
/// `both` the blood also runs under DFSPH (rows `heart_sweep [dfsph]`, its
/// density target 1 %), side by side with WCSPH in the table (a heart
/// scene runs it with `fluid.scheme = "dfsph"`, docs/heart.md §7).
pub(super) fn run_sweep(settings: &Settings) -> Result<Vec<Row>, sph_solver::SolverError> {
    use sph_solver::FluidScheme;
    let case = "heart_sweep";
    let spacings: &[f64] = if settings.quick { &SWEEP_QUICK } else { &SWEEP };
    let schemes = [
        (
            settings.schemes.wcsph(),
            FluidScheme::Wcsph,
            case.to_string(),
        ),
        (
            settings.schemes.dfsph(),
            FluidScheme::Dfsph,
            format!("{case} [dfsph]"),
        ),
    ];
    let mut rows = Vec::new();
    let mut checks_csv = Vec::new();
    let mut table = String::from(
        "scheme,dx_mm,h_over_dx,c0_m_s,particles,steps,wall_s,max_density_error,p99_density_error,steps_at_or_above_3pct,area_tracking,leaks,shut_port_crossings,bookkeeping_exact,judged\n",
    );
    for (dx, judged) in spacings
        .iter()
        .map(|dx| (*dx, true))
        .chain(std::iter::once((SWEEP_OUTSIDE, false)))
    {
        for (_, scheme, label) in schemes.iter().filter(|(runs, _, _)| *runs) {
            let name = sph_solver::variant_name(scheme).unwrap_or("?");
            eprintln!("validate: {label} at dx = {:.2} mm …", dx * 1e3);
            let start = std::time::Instant::now();
            let sim = match sph_heart::sph::sph_run_with(*scheme, dx, 0.0, BEAT) {
                Ok(sim) => sim,
                Err(e) => {
                    let row = Row::failure(label, &format!("dx {:.2} mm: {e}", dx * 1e3));
                    rows.push(if judged { row } else { reported_outside(row) });
                    let _ = writeln!(
                        table,
                        "{name},{:.2},,,,,,,,,,,,,{judged} (failed: {e})",
                        dx * 1e3
                    );
                    continue;
                }
            };
            let wall = start.elapsed().as_secs_f64();
            let checks = sph_heart::sph::checks_of(&sim, 0.0, BEAT);
            let sph = sim.sph_parameters();
            let errors = sim.step_density_errors();
            let _ = writeln!(
                table,
                "{name},{:.2},{},{},{},{},{:.1},{:.5},{:.5},{},{:.5},{},{},{},{}",
                dx * 1e3,
                sph.support_ratio(),
                sph.sound_speed,
                sim.initial_particles(),
                sim.solver().step_count(),
                wall,
                sim.max_density_error(),
                sim.density_error_quantile(0.99),
                errors.iter().filter(|e| **e >= 0.03).count(),
                sim.worst_area_tracking(),
                sim.worst_leak(),
                sim.closed_port_crossings(),
                sim.bookkeeping_exact(),
                judged
            );
            for check in &checks {
                let row = row(label, check);
                rows.push(if judged { row } else { reported_outside(row) });
            }
            checks_csv.extend(checks);
        }
    }
    let dir = settings.case_dir(case);
    if let Err(e) = write_atomic(&dir.join("sweep.csv"), &table) {
        eprintln!("warning: cannot write {case}/sweep.csv: {e}");
    }
    eprintln!("heart_sweep (one SPH beat per spacing, default h/dx and c0):\n{table}");
    write_checks(settings, case, &checks_csv);
    Ok(rows)
}

/// A row of a spacing outside the validated range: reported, not judged.
fn reported_outside(mut row: Row) -> Row {
    row.metric = format!("{} (outside the validated spacings: reported)", row.metric);
    row.tolerance = Tolerance::Report;
    row.pass = true;
    row
}

/// Writes `checks` as `<case>/checks.csv` and returns them as rows.
fn report(settings: &Settings, case: &str, checks: &[Check]) -> Vec<Row> {
    write_checks(settings, case, checks);
    checks.iter().map(|c| row(case, c)).collect()
}

/// Writes `checks` as `<case>/checks.csv`.
fn write_checks(settings: &Settings, case: &str, checks: &[Check]) {
    let dir = settings.case_dir(case);
    let mut csv = String::from("check,value,reference,passed\n");
    for c in checks {
        let _ = writeln!(
            csv,
            "\"{}\",{},\"{}\",{}",
            c.name.replace('"', "'"),
            c.value,
            c.reference.replace('"', "'"),
            c.passed
        );
    }
    if let Err(e) = write_atomic(&dir.join("checks.csv"), &csv) {
        eprintln!("warning: cannot write {case}/checks.csv: {e}");
    }
}
