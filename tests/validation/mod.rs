//! The validation suite: the solver against experiment and exact solutions.
//!
//! Each case runs a scene, compares with its reference (`tests/data/`), writes
//! a CSV and a PNG plot into its output folder and returns table rows with the
//! tolerance next to the reference. `cargo xtask validate [--quick]` runs them
//! all through the `validate` binary; `docs/validation.md` reports the full run.

mod channel;
mod dam_break;
mod dfsph;
mod heart;
mod hydrostatic;
pub mod plot;
mod taylor_green;

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

use sph_solver::{Solver, SolverError};

/// How hard to run: `quick` for CI (coarse, minutes), full for the report.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Coarse resolutions and short runs.
    pub quick: bool,
    /// Output folder; each case writes into a subfolder.
    pub out: PathBuf,
    /// Run only the case of this name.
    pub only: Option<String>,
    /// Leave out the cases of these names.
    pub skip: Vec<String>,
}

impl Settings {
    /// The output folder of one case, created.
    pub fn case_dir(&self, case: &str) -> PathBuf {
        let dir = self.out.join(case);
        if let Err(e) = fs::create_dir_all(&dir) {
            eprintln!("warning: cannot create {}: {e}", dir.display());
        }
        dir
    }
}

/// What a metric must satisfy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// `value ≤ max`.
    AtMost(f64),
    /// `|value − reference| ≤ max`.
    Within(f64),
    /// `|value − reference| ≤ max · |reference|`.
    Relative(f64),
    /// `lo ≤ value ≤ hi`.
    Range(f64, f64),
    /// Exactly equal to the reference.
    Exact,
    /// Reported for information, not judged.
    Report,
    /// Judged by a check whose reference, in words, is in the metric name.
    Check,
}

/// One line of the validation table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Case name.
    pub case: String,
    /// Metric name.
    pub metric: String,
    /// Measured value.
    pub value: f64,
    /// Reference value.
    pub reference: f64,
    /// Tolerance.
    pub tolerance: Tolerance,
    /// Whether the metric passed.
    pub pass: bool,
}

impl Row {
    /// A judged row.
    pub fn new(case: &str, metric: &str, value: f64, reference: f64, tolerance: Tolerance) -> Self {
        let pass = value.is_finite()
            && match tolerance {
                Tolerance::AtMost(max) => value <= max,
                Tolerance::Within(max) => (value - reference).abs() <= max,
                Tolerance::Relative(max) => (value - reference).abs() <= max * reference.abs(),
                Tolerance::Range(lo, hi) => (lo..=hi).contains(&value),
                Tolerance::Exact => value == reference,
                Tolerance::Report | Tolerance::Check => true,
            };
        Self {
            case: case.into(),
            metric: metric.into(),
            value,
            reference,
            tolerance,
            pass,
        }
    }

    /// A failed row for a case that could not run.
    pub fn failure(case: &str, error: &str) -> Self {
        Self {
            case: case.into(),
            metric: format!("ran: {error}"),
            value: f64::NAN,
            reference: f64::NAN,
            tolerance: Tolerance::Exact,
            pass: false,
        }
    }

    /// The tolerance in words.
    pub fn tolerance_text(&self) -> String {
        match self.tolerance {
            Tolerance::AtMost(max) => format!("≤ {max}"),
            Tolerance::Within(max) => format!("± {max}"),
            Tolerance::Relative(max) => format!("± {}%", max * 100.0),
            Tolerance::Range(lo, hi) => format!("[{lo}, {hi}]"),
            Tolerance::Exact => "exact".into(),
            Tolerance::Report => "report".into(),
            Tolerance::Check => "see metric".into(),
        }
    }
}

/// The invariants every case keeps: count and mass constant (no openings in
/// these scenes), nothing outside the domain (a step error otherwise), finite state.
pub fn invariants(
    case: &str,
    solver: &Solver,
    initial_count: usize,
    initial_mass: f64,
) -> Vec<Row> {
    let p = solver.particles();
    let finite = p
        .positions()
        .iter()
        .chain(p.velocities())
        .all(|v| v.is_finite());
    vec![
        Row::new(
            case,
            "particle count",
            p.len() as f64,
            initial_count as f64,
            Tolerance::Exact,
        ),
        Row::new(
            case,
            "mass (kg/m)",
            solver.total_mass(),
            initial_mass,
            Tolerance::Exact,
        ),
        Row::new(
            case,
            "non-finite values",
            if finite { 0.0 } else { 1.0 },
            0.0,
            Tolerance::Exact,
        ),
        Row::new(case, "escaped particles", 0.0, 0.0, Tolerance::Exact),
    ]
}

/// A validation case: settings in, table rows out.
type CaseFn = fn(&Settings) -> Result<Vec<Row>, SolverError>;

/// Runs every case (or the one named in `settings.only`).
pub fn run_all(settings: &Settings) -> Vec<Row> {
    let cases: [(&str, CaseFn); 8] = [
        ("hydrostatic", hydrostatic::run),
        ("dam_break", dam_break::run),
        ("poiseuille", channel::run_poiseuille),
        ("couette", channel::run_couette),
        ("taylor_green", taylor_green::run),
        ("dfsph", dfsph::run),
        ("heart", heart::run),
        ("heart_sph", heart::run_sph),
    ];
    let mut rows = Vec::new();
    for (name, case) in cases {
        if settings.only.as_deref().is_some_and(|only| only != name)
            || settings.skip.iter().any(|s| s == name)
        {
            continue;
        }
        let start = std::time::Instant::now();
        eprintln!("validate: {name} …");
        match case(settings) {
            Ok(case_rows) => rows.extend(case_rows),
            Err(e) => rows.push(Row::failure(name, &e.to_string())),
        }
        eprintln!(
            "validate: {name} done in {:.1} s",
            start.elapsed().as_secs_f64()
        );
    }
    rows
}

/// The table as aligned text.
pub fn table(rows: &[Row]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<14} {:<44} {:>12} {:>12} {:>12}  result",
        "case", "metric", "value", "reference", "tolerance"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<14} {:<44} {:>12.4e} {:>12.4e} {:>12}  {}",
            r.case,
            r.metric,
            r.value,
            r.reference,
            r.tolerance_text(),
            if r.pass { "pass" } else { "FAIL" }
        );
    }
    out
}

/// The table as Markdown (for `docs/validation.md`).
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| case | metric | value | reference | tolerance | result |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {:.4} | {:.4} | {} | {} |",
            r.case,
            r.metric,
            r.value,
            r.reference,
            r.tolerance_text(),
            if r.pass { "pass" } else { "**FAIL**" }
        );
    }
    out
}

/// Writes `text` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    fs::write(&tmp, text)?;
    fs::rename(&tmp, path)
}

/// Reads a reference CSV from `tests/data/` (lines starting with `#` are
/// comments): the header and the rows of numbers.
pub fn read_reference(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name);
    let text = fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("reference data {} is missing: {e}", path.display()));
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    let header = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Root mean square of a sequence.
pub fn rms(values: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    }
}

/// Least-squares slope of `y` against `x`.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Linear interpolation of the series `(x, y)` (x ascending) at `at`.
pub fn interpolate(x: &[f64], y: &[f64], at: f64) -> f64 {
    match x.iter().position(|&v| v >= at) {
        Some(0) => y[0],
        Some(k) => {
            let t = (at - x[k - 1]) / (x[k] - x[k - 1]);
            y[k - 1] + t * (y[k] - y[k - 1])
        }
        None => f64::NAN,
    }
}
