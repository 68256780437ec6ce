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
/// SPH run: spacing (m), start after the SA upstroke (s), duration (s);
/// quick: 2 mm through ejection; full: 1 mm over one whole beat.
const SPH_QUICK: (f64, f64, f64) = (2e-3, 0.15, 0.25);
const SPH_FULL: (f64, f64, f64) = (1e-3, 0.0, 0.8);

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
/// tracking, density error (and two reported rows).
pub(super) fn run_sph(settings: &Settings) -> Result<Vec<Row>, sph_solver::SolverError> {
    let (dx, offset, duration) = if settings.quick { SPH_QUICK } else { SPH_FULL };
    Ok(report(
        settings,
        "heart_sph",
        &sph_checks(dx, offset, duration),
    ))
}

/// Writes `checks` as `<case>/checks.csv` and returns them as rows.
fn report(settings: &Settings, case: &str, checks: &[Check]) -> Vec<Row> {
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
    checks.iter().map(|c| row(case, c)).collect()
}
