//! `cargo xtask`: the project's automation, with no dependencies so it builds in seconds.
//!
//! - `cargo xtask ci`: every check CI runs (fmt, clippy, tests, docs, integrals, quick validation, benches compile).
//! - `cargo xtask integrals`: the kernel moment table, then the kernel property tests at 4096 cases.
//! - `cargo xtask gpu-bench`: the GPU step per pass and in all (100k; 1M, 4M on a real GPU) against the bars, and the CPU step.

use std::env;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

mod golden;
mod tidy;

const USAGE: &str = "\
usage: cargo xtask <command>

commands:
  ci          run every check CI runs: fmt --check, clippy -D warnings, tests,
              docs (warnings denied), integrals, validate --quick (without
              heart_sweep; heart_sph under both schemes), benches compile
  integrals   print the kernel moment table (f64 and f32, 2D and 3D), then run
              the kernel property tests with PROPTEST_CASES=4096 (at least)
  validate    run the validation suite (hydrostatic, dam break, Poiseuille,
              Couette, Taylor-Green, heart, heart_sph, heart_sweep) and print
              the table
              [--quick] [--out DIR] [--case NAME] [--skip NAME,...]
  golden      sph-render golden images, GPU and CPU, FLIP-compared with
              tests/golden/*.png [--bless: rewrite them] [--require-gpu]
  gpu-bench   the GPU step on the dam break: adapter, per-pass device times,
              the full step and particle-steps/s at 100k (and 1M, 4M on a
              real GPU), the bars, the CPU step at 100k for the ratio; within
              a time budget (under 5 minutes)
              [--large] [--sizes N,N,...] [--no-cpu] [--budget SECS] [--total SECS]
";

/// Property-test case count for `integrals` (the issue asks for at least 4096).
const INTEGRAL_CASES: u32 = 4096;

fn main() -> ExitCode {
    let args: Vec<String> = env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("integrals") => integrals(),
        Some("validate") => validate(&args[1..]),
        Some("golden") => golden::run(&args[1..]),
        Some("gpu-bench") => gpu_bench(&args[1..]),
        Some("-h" | "--help" | "help") | None => {
            print!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Some(other) => Err(format!("unknown command `{other}`\n\n{USAGE}")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("xtask: {message}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root (the parent of this crate's manifest directory).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}

fn cargo() -> Command {
    let mut command = Command::new(env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    command.current_dir(root());
    command
}

/// `validate --quick` with `args`, built with the test profile (the test
/// build's artifacts), its outputs in `target/<out>`; a GPU adapter is
/// required where a case asks for one.
fn quick_validation(args: &[&str], out: &str) -> Command {
    let mut command = cargo();
    command
        .args([
            "run",
            "--quiet",
            "--profile",
            "test",
            "-p",
            "sph-tests",
            "--bin",
            "validate",
            "--",
            "--quick",
        ])
        .args(args)
        .arg("--out")
        .arg(root().join("target").join(out))
        .env("SPH_RENDER_REQUIRE_GPU", "1");
    command
}

/// Runs one named step, printing its duration; an error names the step.
fn step(name: &str, mut command: Command) -> Result<(), String> {
    println!("\n==> {name}");
    let start = Instant::now();
    let status = command
        .status()
        .map_err(|e| format!("{name}: could not start {command:?}: {e}"))?;
    println!("<== {name}: {:.1} s", start.elapsed().as_secs_f64());
    if status.success() {
        Ok(())
    } else {
        Err(format!("{name} failed ({status})"))
    }
}

fn ci() -> Result<(), String> {
    let start = Instant::now();

    let mut fmt = cargo();
    fmt.args(["fmt", "--all", "--check"]);
    step("fmt", fmt)?;

    let mut clippy = cargo();
    clippy.args([
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ]);
    step("clippy", clippy)?;

    let mut test = cargo();
    // The golden-image test runs here, inside the workspace test (one build of
    // the wgpu stack), and must find a GPU adapter: CI installs lavapipe.
    test.args(["test", "--workspace"])
        .env("SPH_RENDER_REQUIRE_GPU", "1");
    step("test", test)?;

    let mut doc = cargo();
    doc.args(["doc", "--workspace", "--no-deps"])
        .env("RUSTDOCFLAGS", "-D warnings");
    step("doc", doc)?;

    integrals()?;

    // The quick validation suite, built with the test profile (opt-level 2,
    // the test build's artifacts). `heart_sweep` is left out (one beat at
    // each of ten spacings, about 8 minutes in release; `cargo xtask
    // validate --case heart_sweep` runs it); `heart_sph` runs its quick beat
    // at the coarsest validated spacing, 1.5 mm. The GPU-capable
    // cases also run on sph-gpu (rows `NAME [gpu]`), sized for the software
    // adapter (`--gpu-ci`: the hydrostatic tank settled on the CPU; no
    // Taylor–Green), about 2 minutes on lavapipe; no adapter is a failure.
    let validation = quick_validation(
        &[
            "--backend",
            "both",
            "--gpu-ci",
            "--skip",
            "heart_sweep,taylor_green[gpu]",
        ],
        "validation-quick",
    );
    step("validate --quick", validation)?;

    // The heart's quick beat again with its blood under DFSPH (rows
    // `heart_sph [dfsph]`, its 1 % density target), about a minute: the
    // other cases' DFSPH rows (`--scheme both`) are left to `validate`.
    let heart_dfsph = quick_validation(
        &["--case", "heart_sph", "--scheme", "dfsph"],
        "validation-quick-dfsph",
    );
    step(
        "validate --quick --case heart_sph --scheme dfsph",
        heart_dfsph,
    )?;

    let mut bench = cargo();
    // Built with the test profile: CI only checks that the benches compile,
    // and this reuses the test build instead of compiling the wgpu stack a
    // second time in release.
    bench.args(["bench", "--workspace", "--no-run", "--profile", "test"]);
    step("bench --no-run", bench)?;

    println!(
        "\nci: all checks passed in {:.0} s",
        start.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Runs the validation suite (the `validate` binary of the `tests/` package)
/// in release; its exit status says whether every metric passed.
fn validate(args: &[String]) -> Result<(), String> {
    let mut run = cargo();
    run.args([
        "run",
        "--release",
        "--quiet",
        "-p",
        "sph-tests",
        "--bin",
        "validate",
        "--",
    ])
    .args(args);
    step("validate", run)
}

/// Runs the GPU benchmark (the `gpu_bench` example of `sph-gpu`) in
/// release; xtask itself stays free of wgpu, it only spawns cargo.
fn gpu_bench(args: &[String]) -> Result<(), String> {
    let mut run = cargo();
    run.args([
        "run",
        "--release",
        "--quiet",
        "-p",
        "sph-gpu",
        "--example",
        "gpu_bench",
        "--",
    ])
    .args(args);
    step("gpu-bench", run)
}

fn integrals() -> Result<(), String> {
    let mut table = cargo();
    table.args([
        "run",
        "--quiet",
        "-p",
        "sph-kernels",
        "--example",
        "integrals",
    ]);
    step("integrals: moment table", table)?;

    let cases = env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
        .map_or(INTEGRAL_CASES, |n| n.max(INTEGRAL_CASES));
    let mut properties = cargo();
    properties
        .args(["test", "-p", "sph-kernels", "--test", "properties"])
        .env("PROPTEST_CASES", cases.to_string());
    step(
        &format!("integrals: kernel property tests ({cases} cases)"),
        properties,
    )
}
