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

use sph_gpu::{GpuContext, GpuError, GpuSolver};
use sph_solver::{Scene, Simulation, Solver, SolverError, StepStats};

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
    /// Which backends run the cases the GPU backend can run.
    pub backends: Backends,
    /// The GPU runs sized for CI's software adapter (`--gpu-ci`): the
    /// hydrostatic tank settles on the CPU and only its probe window runs
    /// on the GPU, with the symmetric force only.
    pub gpu_ci: bool,
    /// Which pressure schemes run those cases (`--scheme`): DFSPH's rows
    /// are `NAME [dfsph]`, on the CPU, with the same metrics and tolerances.
    pub schemes: Schemes,
}

/// Which pressure schemes `validate --scheme` runs the cases of both on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Schemes {
    /// WCSPH only (the default).
    #[default]
    Wcsph,
    /// DFSPH only.
    Dfsph,
    /// Both, the DFSPH rows after the WCSPH rows of each metric.
    Both,
}

impl Schemes {
    /// From its name on the command line.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "wcsph" => Some(Self::Wcsph),
            "dfsph" => Some(Self::Dfsph),
            "both" => Some(Self::Both),
            _ => None,
        }
    }

    fn wcsph(self) -> bool {
        self != Self::Dfsph
    }

    fn dfsph(self) -> bool {
        self != Self::Wcsph
    }
}

/// Which backends `validate --backend` runs the GPU-capable cases on; the
/// others (DFSPH, the heart) always run on the CPU.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Backends {
    /// The CPU solver only (the default).
    #[default]
    Cpu,
    /// The GPU solver only.
    Gpu,
    /// Both, the GPU rows after the CPU rows of each case.
    Both,
}

impl Backends {
    /// From its name on the command line.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "cpu" => Some(Self::Cpu),
            "gpu" => Some(Self::Gpu),
            "both" => Some(Self::Both),
            _ => None,
        }
    }

    fn cpu(self) -> bool {
        self != Self::Gpu
    }

    fn gpu(self) -> bool {
        self != Self::Cpu
    }
}

/// The backend one run of a case steps on.
#[derive(Clone, Copy, Debug)]
pub enum Backend<'a> {
    /// [`Solver`].
    Cpu,
    /// [`Solver`] with the scene's scheme set to DFSPH ([`prepare`]).
    Dfsph,
    /// [`GpuSolver`] on this device.
    Gpu(&'a GpuContext),
}

/// The scene a run on `backend` starts from: as built, or with DFSPH as its
/// pressure scheme for [`Backend::Dfsph`] (every other setting kept; DFSPH
/// sub-steps the transport velocity to WCSPH's acoustic step).
pub fn prepare(mut scene: Scene, backend: Backend<'_>) -> Scene {
    if let Backend::Dfsph = backend {
        scene.fluid.scheme = sph_solver::FluidScheme::Dfsph;
    }
    scene
}

impl Backend<'_> {
    /// The case's name in the table: `hydrostatic`, `hydrostatic [gpu]`.
    pub fn case(self, case: &str) -> String {
        match self {
            Self::Cpu => case.into(),
            Self::Dfsph => format!("{case} [dfsph]"),
            Self::Gpu(_) => format!("{case} [gpu]"),
        }
    }

    /// The output folder's name of a case: `hydrostatic`, `hydrostatic_gpu`.
    pub fn folder(self, case: &str) -> String {
        match self {
            Self::Cpu => case.into(),
            Self::Dfsph => format!("{case}_dfsph"),
            Self::Gpu(_) => format!("{case}_gpu"),
        }
    }

    /// What a plot's title adds: ` (GPU)`, ` (DFSPH)`, or nothing.
    pub fn plot_label(self) -> &'static str {
        match self {
            Self::Cpu => "",
            Self::Dfsph => " (DFSPH)",
            Self::Gpu(_) => " (GPU)",
        }
    }

    /// Whether this is the GPU.
    pub fn is_gpu(self) -> bool {
        matches!(self, Self::Gpu(_))
    }
}

/// Why a case could not run.
#[derive(Debug)]
pub enum CaseError {
    /// The scene or a step failed.
    Solver(SolverError),
    /// The GPU backend could not be set up.
    Gpu(GpuError),
}

impl std::fmt::Display for CaseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Solver(e) => e.fmt(f),
            Self::Gpu(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for CaseError {}

impl From<SolverError> for CaseError {
    fn from(e: SolverError) -> Self {
        Self::Solver(e)
    }
}

impl From<GpuError> for CaseError {
    fn from(e: GpuError) -> Self {
        match e {
            GpuError::Solver(e) => Self::Solver(e),
            e => Self::Gpu(e),
        }
    }
}

/// A simulation on either backend, driven through [`Simulation`] (it
/// dereferences to `dyn Simulation`), with batched stepping where the
/// backend has it.
pub struct Sim {
    inner: Inner,
}

enum Inner {
    Cpu(Box<Solver>),
    Gpu(Box<GpuSolver>),
}

/// Builds `scene` on `backend`.
///
/// # Errors
/// The scene's errors, or what the GPU backend lacks.
pub fn simulation(scene: Scene, backend: Backend<'_>) -> Result<Sim, CaseError> {
    Sim::from_solver(Solver::new(prepare(scene, backend))?, backend)
}

impl Sim {
    /// A built solver, on `backend` (copied to the device for the GPU).
    ///
    /// # Errors
    /// What the GPU backend lacks, or a pipeline the device refuses.
    pub fn from_solver(solver: Solver, backend: Backend<'_>) -> Result<Self, CaseError> {
        let inner = match backend {
            Backend::Cpu | Backend::Dfsph => Inner::Cpu(Box::new(solver)),
            Backend::Gpu(ctx) => Inner::Gpu(Box::new(GpuSolver::from_solver(solver, ctx.clone())?)),
        };
        Ok(Self { inner })
    }

    /// Steps while `time < end` (the CPU solver's `run_until`); the GPU in
    /// batches sized so as not to pass `end`.
    ///
    /// # Errors
    /// A failed step.
    pub fn run_until(&mut self, end: f64) -> Result<Option<StepStats>, SolverError> {
        if self.time() < end {
            self.step_until(end).map(Some)
        } else {
            Ok(None)
        }
    }

    /// One step, then more while `time < end`; returns the last step's stats.
    /// The CPU steps one at a time (exactly `run_until`); the GPU runs
    /// batches of up to [`sph_gpu::MAX_BATCH`] steps, each one step fewer
    /// than the last step's dt says are left, then single steps, so it ends
    /// on the step a step-by-step loop would (one later where dt grows within
    /// a batch by more than the fraction of a step that was left over).
    ///
    /// # Errors
    /// A failed step.
    pub fn step_until(&mut self, end: f64) -> Result<StepStats, SolverError> {
        match &mut self.inner {
            Inner::Cpu(solver) => {
                let mut last = solver.step()?;
                while solver.time() < end {
                    last = solver.step()?;
                }
                Ok(last)
            }
            Inner::Gpu(gpu) => {
                let mut last = gpu.step()?;
                while gpu.time() < end {
                    let left = (end - gpu.time()) / f64::from(last.dt);
                    let batch = (left.ceil() - 1.0).clamp(1.0, f64::from(sph_gpu::MAX_BATCH));
                    last = gpu.advance(batch as u32)?;
                }
                Ok(last)
            }
        }
    }
}

impl std::ops::Deref for Sim {
    type Target = dyn Simulation;

    fn deref(&self) -> &Self::Target {
        match &self.inner {
            Inner::Cpu(solver) => solver.as_ref(),
            Inner::Gpu(gpu) => gpu.as_ref(),
        }
    }
}

impl std::ops::DerefMut for Sim {
    fn deref_mut(&mut self) -> &mut Self::Target {
        match &mut self.inner {
            Inner::Cpu(solver) => solver.as_mut(),
            Inner::Gpu(gpu) => gpu.as_mut(),
        }
    }
}

impl Settings {
    /// Whether the case or part `name` (`hydrostatic`, `hydrostatic/paper`)
    /// runs on the GPU (`gpu`) or the CPU: `--case` selects by the case's
    /// name, `--skip NAME` leaves it out on both backends, `--skip NAME[gpu]`
    /// only on the GPU.
    pub fn runs(&self, name: &str, gpu: bool) -> bool {
        let case = name.split('/').next().unwrap_or(name);
        let tagged = format!("{name}[gpu]");
        self.only.as_deref().is_none_or(|only| only == case)
            && !self.skip.iter().any(|s| s == name || (gpu && *s == tagged))
    }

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
    solver: &dyn Simulation,
    initial_count: usize,
    initial_mass: f64,
) -> Vec<Row> {
    let p = solver.particles();
    let finite = p
        .positions
        .iter()
        .chain(p.velocities)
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

/// A validation case: settings and backend in, table rows out.
type CaseFn = fn(&Settings, Backend<'_>) -> Result<Vec<Row>, CaseError>;

/// A case that runs on the CPU only, and why.
type CpuCaseFn = fn(&Settings) -> Result<Vec<Row>, SolverError>;

/// What [`run_all`] ran: the table rows, and notes for under the table
/// (the device, cases that ran on the CPU only, GPU runs skipped).
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// The table rows.
    pub rows: Vec<Row>,
    /// One line each.
    pub notes: Vec<String>,
}

/// Whether a missing GPU adapter is a failure (CI) rather than a skip.
pub fn gpu_required() -> bool {
    ["SPH_RENDER_REQUIRE_GPU", "SPH_GPU_REQUIRE"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty() && s != "0"))
}

/// The GPU-capable cases, in table order.
const CASES: [(&str, CaseFn); 5] = [
    ("hydrostatic", hydrostatic::run),
    ("dam_break", dam_break::run),
    ("poiseuille", channel::run_poiseuille),
    ("couette", channel::run_couette),
    ("taylor_green", taylor_green::run),
];

/// The cases the GPU backend cannot run, and why.
const CPU_CASES: [(&str, CpuCaseFn, &str); 4] = [
    ("dfsph", dfsph::run, "the GPU backend lacks DFSPH"),
    (
        "heart",
        heart::run,
        "the 0-D and cable models, no SPH step to run elsewhere",
    ),
    (
        "heart_sph",
        heart::run_sph,
        "the GPU backend lacks openings, holds and moving walls",
    ),
    (
        "heart_sweep",
        heart::run_sweep,
        "the GPU backend lacks openings, holds and moving walls",
    ),
];

/// Runs one case on one backend, timed, its error a failed row.
fn run_case(settings: &Settings, name: &str, backend: Backend<'_>, case: CaseFn) -> Vec<Row> {
    let label = backend.case(name);
    let start = std::time::Instant::now();
    eprintln!("validate: {label} …");
    let rows = match case(settings, backend) {
        Ok(rows) => rows,
        Err(e) => vec![Row::failure(&label, &e.to_string())],
    };
    eprintln!(
        "validate: {label} done in {:.1} s",
        start.elapsed().as_secs_f64()
    );
    rows
}

/// The GPU rows after the CPU rows of the same metric, the rest after them.
fn interleave(cpu: Vec<Row>, gpu: Vec<Row>) -> Vec<Row> {
    let mut gpu: Vec<Option<Row>> = gpu.into_iter().map(Some).collect();
    let mut rows = Vec::new();
    for row in cpu {
        let twin = gpu
            .iter_mut()
            .find(|g| g.as_ref().is_some_and(|g| g.metric == row.metric))
            .and_then(Option::take);
        rows.push(row);
        rows.extend(twin);
    }
    rows.extend(gpu.into_iter().flatten());
    rows
}

/// Runs every case (or the one named in `settings.only`) on the backends of
/// `settings.backends`.
pub fn run_all(settings: &Settings) -> Outcome {
    let mut out = Outcome::default();
    let wants_gpu =
        settings.backends.gpu() && CASES.iter().any(|(name, _)| settings.runs(name, true));
    let context = if wants_gpu {
        match GpuContext::new() {
            Ok(ctx) => {
                out.notes.push(format!(
                    "GPU rows ([gpu]) on {}{}",
                    ctx.description(),
                    if ctx.is_software() {
                        ", a software adapter"
                    } else {
                        ""
                    }
                ));
                Some(Ok(ctx))
            }
            Err(e) if gpu_required() => Some(Err(e.to_string())),
            Err(e) => {
                eprintln!("validate: GPU runs skipped: {e}");
                out.notes
                    .push(format!("GPU runs skipped (no adapter, not required): {e}"));
                None
            }
        }
    } else {
        None
    };
    for (name, case) in CASES {
        let mut rows = Vec::new();
        if settings.backends.cpu() && settings.schemes.wcsph() && settings.runs(name, false) {
            rows = run_case(settings, name, Backend::Cpu, case);
        }
        if settings.schemes.dfsph() && settings.runs(name, false) {
            let dfsph_rows = run_case(settings, name, Backend::Dfsph, case);
            rows = interleave(rows, dfsph_rows);
        }
        if settings.backends.gpu() && settings.runs(name, true) {
            let gpu_rows = match &context {
                Some(Ok(ctx)) => run_case(settings, name, Backend::Gpu(ctx), case),
                Some(Err(e)) => vec![Row::failure(
                    &format!("{name} [gpu]"),
                    &format!("no GPU adapter, and SPH_RENDER_REQUIRE_GPU is set: {e}"),
                )],
                None => Vec::new(),
            };
            rows = interleave(rows, gpu_rows);
        }
        out.rows.extend(rows);
    }
    if settings.gpu_ci && context.as_ref().is_some_and(Result::is_ok) {
        out.notes.push(
            "--gpu-ci: hydrostatic [gpu] settled on the CPU, probed on the GPU (the window only), symmetric force only"
                .into(),
        );
    }
    if !settings.skip.is_empty() {
        out.notes
            .push(format!("left out (--skip): {}", settings.skip.join(", ")));
    }
    for (name, case, why) in CPU_CASES {
        if !settings.runs(name, false) {
            continue;
        }
        if settings.backends.gpu() {
            out.notes.push(format!("{name}: on the CPU only ({why})"));
        }
        let start = std::time::Instant::now();
        eprintln!("validate: {name} …");
        match case(settings) {
            Ok(case_rows) => out.rows.extend(case_rows),
            Err(e) => out.rows.push(Row::failure(name, &e.to_string())),
        }
        eprintln!(
            "validate: {name} done in {:.1} s",
            start.elapsed().as_secs_f64()
        );
    }
    out
}

/// The table as aligned text.
pub fn table(rows: &[Row]) -> String {
    let mut out = String::new();
    // 14 wide, wider for the GPU runs' names (`taylor_green [gpu]`).
    let width = rows
        .iter()
        .map(|r| r.case.chars().count())
        .fold(14, usize::max);
    let _ = writeln!(
        out,
        "{:<width$} {:<44} {:>12} {:>12} {:>12}  result",
        "case", "metric", "value", "reference", "tolerance"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:<width$} {:<44} {:>12.4e} {:>12.4e} {:>12}  {}",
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

#[cfg(test)]
mod tests {
    use super::*;
    use sph_solver::scene::DamBreak;

    fn settings(only: Option<&str>, skip: &[&str]) -> Settings {
        Settings {
            quick: true,
            out: PathBuf::from("unused"),
            only: only.map(String::from),
            skip: skip.iter().map(|s| String::from(*s)).collect(),
            backends: Backends::Both,
            gpu_ci: false,
            schemes: Schemes::Wcsph,
        }
    }

    fn scene() -> Scene {
        DamBreak {
            particle_spacing: 0.1,
            ..DamBreak::default()
        }
        .build()
    }

    #[test]
    fn backends_parse_and_select() {
        assert_eq!(Backends::parse("cpu"), Some(Backends::Cpu));
        assert_eq!(Backends::parse("gpu"), Some(Backends::Gpu));
        assert_eq!(Backends::parse("both"), Some(Backends::Both));
        assert_eq!(Backends::parse("GPU"), None);
        assert!(Backends::Cpu.cpu() && !Backends::Cpu.gpu());
        assert!(!Backends::Gpu.cpu() && Backends::Gpu.gpu());
        assert!(Backends::Both.cpu() && Backends::Both.gpu());
        assert_eq!(Backends::default(), Backends::Cpu);
    }

    #[test]
    fn skip_by_name_or_by_gpu_run() {
        let s = settings(None, &["dfsph", "couette[gpu]", "hydrostatic/paper[gpu]"]);
        assert!(!s.runs("dfsph", false) && !s.runs("dfsph", true));
        assert!(s.runs("couette", false) && !s.runs("couette", true));
        assert!(s.runs("hydrostatic", true) && s.runs("hydrostatic/paper", false));
        assert!(!s.runs("hydrostatic/paper", true));
        let only = settings(Some("hydrostatic"), &[]);
        assert!(only.runs("hydrostatic", true) && only.runs("hydrostatic/paper", true));
        assert!(!only.runs("couette", false));
    }

    #[test]
    fn gpu_rows_follow_the_cpu_rows_of_the_same_metric() {
        let row = |case: &str, metric: &str| Row::new(case, metric, 1.0, 0.0, Tolerance::Report);
        let rows = interleave(
            vec![row("a", "x"), row("a", "y")],
            vec![
                row("a [gpu]", "y"),
                row("a [gpu]", "z"),
                row("a [gpu]", "x"),
            ],
        );
        let names: Vec<String> = rows
            .iter()
            .map(|r| format!("{}:{}", r.case, r.metric))
            .collect();
        assert_eq!(names, ["a:x", "a [gpu]:x", "a:y", "a [gpu]:y", "a [gpu]:z"]);
        // The case column widens for the longer names, and only then.
        let narrow = table(&[row("hydrostatic", "x")]);
        assert!(narrow.starts_with(&format!("{:<14} ", "case")));
        let wide = table(&[row("taylor_green [gpu]", "x")]);
        assert!(wide.starts_with(&format!("{:<18} ", "case")));
    }

    /// On the CPU `step_until` and `run_until` take exactly the solver's
    /// steps: the same state as stepping the solver itself.
    #[test]
    fn the_cpu_sim_takes_the_solvers_steps() {
        let mut solver = Solver::new(scene()).expect("valid");
        let mut sim = simulation(scene(), Backend::Cpu).expect("valid");
        solver.run_until(0.01).expect("steps");
        sim.run_until(0.01).expect("steps");
        assert_eq!(sim.step_count(), solver.step_count());
        let mut next = 0.0;
        while solver.time() < 0.03 {
            next += 0.002;
            let a = sim.step_until(next).expect("steps");
            let mut b = solver.step().expect("steps");
            while solver.time() < next {
                b = solver.step().expect("steps");
            }
            assert_eq!(a, b);
        }
        assert_eq!(sim.snapshot(), solver.snapshot());
        assert!(sim.run_until(0.0).expect("nothing to do").is_none());
    }

    /// On the GPU the batches of `step_until` end on the step a
    /// step-by-step loop ends on, with the same state (batched and single
    /// steps give the same bits). No adapter: a skip, or a failure where
    /// one is required (CI).
    #[test]
    fn the_gpu_batches_end_where_single_steps_end() {
        let ctx = match GpuContext::new() {
            Ok(ctx) => ctx,
            Err(e) => {
                assert!(!gpu_required(), "no GPU adapter, and one is required: {e}");
                eprintln!("skipped: {e}");
                return;
            }
        };
        let mut batched = simulation(scene(), Backend::Gpu(&ctx)).expect("supported");
        let mut single = simulation(scene(), Backend::Gpu(&ctx)).expect("supported");
        for end in [0.02, 0.05] {
            batched.step_until(end).expect("steps");
            single.step().expect("steps");
            while single.time() < end {
                single.step().expect("steps");
            }
            assert_eq!(batched.step_count(), single.step_count());
            assert_eq!(batched.time().to_bits(), single.time().to_bits());
        }
        assert_eq!(batched.particles(), single.particles());
    }
}
