//! The heart (HEART.md §7): every FitzHugh–Nagumo reference number, the
//! multi-beat 0-D + cable checks (heart rate, volumes, pressures, steady
//! state, mass balance) and the SPH blood checks (no leaks, exact particle
//! bookkeeping, chamber-area tracking, density error).
//!
//! The checks and their references live in `sph_heart::validation` and
//! `sph_heart::sph::sph_checks`; this case runs them and turns them into table
//! rows (the reference, in words, is part of the metric name).

use std::fmt::Write as _;

use sph_heart::sph::sph_checks;
use sph_heart::validation::{Check, validation_checks};

use super::{Row, Settings, Tolerance, write_atomic};

/// Beats of the 0-D + cable model (quick / full).
const BEATS: (usize, usize) = (8, 20);
/// SPH run: spacing (m), start after the SA upstroke (s), duration (s);
/// quick: 2 mm through ejection; full: 1 mm over one whole beat.
const SPH_QUICK: (f64, f64, f64) = (2e-3, 0.15, 0.25);
const SPH_FULL: (f64, f64, f64) = (1e-3, 0.0, 0.8);

fn row(check: &Check) -> Row {
    Row {
        case: "heart".into(),
        metric: format!("{} [ref {}]", check.name, check.reference),
        value: check.value,
        reference: f64::NAN,
        tolerance: Tolerance::Check,
        pass: check.passed,
    }
}

/// Runs the heart checks; errors become failed rows (they are in the checks).
pub fn run(settings: &Settings) -> Result<Vec<Row>, sph_solver::SolverError> {
    let beats = if settings.quick { BEATS.0 } else { BEATS.1 };
    let (dx, offset, duration) = if settings.quick {
        SPH_QUICK
    } else {
        SPH_FULL
    };
    let mut checks = validation_checks(beats);
    checks.extend(sph_checks(dx, offset, duration));
    let dir = settings.case_dir("heart");
    let mut csv = String::from("check,value,reference,passed\n");
    for c in &checks {
        let _ = writeln!(
            csv,
            "\"{}\",{},\"{}\",{}",
            c.name.replace('"', "'"),
            c.value,
            c.reference.replace('"', "'"),
            c.passed
        );
    }
    if let Err(e) = write_atomic(&dir.join("heart_checks.csv"), &csv) {
        eprintln!("warning: cannot write heart_checks.csv: {e}");
    }
    Ok(checks.iter().map(row).collect())
}
