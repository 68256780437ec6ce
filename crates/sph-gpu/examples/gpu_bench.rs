//! The GPU step's cost on the dam break, per pass and in all, against the
//! bars: 1M particles ≤ 2 ms per step on an H100, 4M ≤ 4 ms (goal). Runs
//! unattended within a time budget; `cargo xtask gpu-bench` runs it.
//!
//! Run: `cargo run --release -p sph-gpu --example gpu_bench -- [options]`
//!
//! - `--sizes N,N,...`: fluid particle counts (default 100000, plus 1000000
//!   and 4000000 on a real GPU or with `--large`);
//! - `--large`: the 1M and 4M sizes on a software adapter too;
//! - `--no-cpu`: skip the CPU reference step at 100k;
//! - `--budget S`: seconds per size (default 60), `--total S`: seconds for
//!   the whole run (default 240); a size that would overrun reports what it
//!   measured so far, and sizes with no time left are skipped.
//!
//! For each size: the per-pass mean device times from timestamp queries
//! (where the adapter has them), then the mean full step from batched
//! [`GpuSolver::advance`] calls timed on the host (wall clock, after a
//! warm-up; the one readback per batch included), and particle-steps/s.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use sph_gpu::{GpuContext, GpuSolver, MAX_BATCH};
use sph_solver::{Solver, scene::DamBreak};

/// Host time one timed batch aims at (fewer steps where a step is slower).
const BATCH_TARGET: Duration = Duration::from_secs(1);
/// Most steps timed per size (a real GPU reaches it in seconds).
const MAX_TIMED_STEPS: u64 = 4000;
/// Most steps of the timestamp-query pass split.
const MAX_TIMING_STEPS: u32 = 100;
/// Below this much time left for the whole run, a size is skipped.
const MIN_SIZE_TIME: Duration = Duration::from_secs(10);

struct Options {
    sizes: Option<Vec<usize>>,
    large: bool,
    cpu: bool,
    budget: Duration,
    total: Duration,
}

const USAGE: &str =
    "usage: gpu_bench [--sizes N,N,...] [--large] [--no-cpu] [--budget SECS] [--total SECS]";

fn seconds(value: Option<String>, flag: &str) -> Result<Duration, String> {
    let v = value.ok_or_else(|| format!("{flag} needs a number of seconds"))?;
    let s: f64 = v
        .parse()
        .map_err(|_| format!("{flag}: `{v}` is not a number"))?;
    if s.is_finite() && s > 0.0 {
        Ok(Duration::from_secs_f64(s))
    } else {
        Err(format!("{flag}: `{v}` is not a positive number"))
    }
}

fn parse() -> Result<Options, String> {
    let mut options = Options {
        sizes: None,
        large: false,
        cpu: true,
        budget: Duration::from_secs(60),
        total: Duration::from_secs(240),
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--sizes" => {
                let list = args
                    .next()
                    .ok_or("--sizes needs a list, e.g. 100000,1000000")?;
                let sizes = list
                    .split(',')
                    .map(|s| match s.trim().replace('_', "").parse::<usize>() {
                        Ok(n) if n > 0 => Ok(n),
                        _ => Err(format!("--sizes: `{s}` is not a positive particle count")),
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                options.sizes = Some(sizes);
            }
            "--large" => options.large = true,
            "--no-cpu" => options.cpu = false,
            "--budget" => options.budget = seconds(args.next(), "--budget")?,
            "--total" => options.total = seconds(args.next(), "--total")?,
            "-h" | "--help" => {
                println!("{USAGE}");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument `{other}`\n{USAGE}")),
        }
    }
    Ok(options)
}

/// The default dam break (column 1 m × 2 m, tank 4 m) with about
/// `particles` fluid particles: `n = 2/dx²`.
fn dam_break(particles: usize) -> Result<Solver, sph_solver::SolverError> {
    Solver::new(
        DamBreak {
            particle_spacing: (2.0 / particles as f32).sqrt(),
            ..DamBreak::default()
        }
        .build(),
    )
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// What one size measured.
struct Measured {
    particles: usize,
    /// Mean host time of a step over batched `advance` calls, and the steps.
    step: Option<(Duration, u64)>,
}

fn run_size(ctx: &GpuContext, requested: usize, deadline: Instant) -> Result<Measured, String> {
    let start = Instant::now();
    let host = dam_break(requested).map_err(|e| e.to_string())?;
    let walls = host.boundaries().particle_count();
    let mut gpu = GpuSolver::from_solver(host, ctx.clone()).map_err(|e| e.to_string())?;
    let n = gpu.len();
    println!(
        "\n== {n} fluid + {walls} wall particles (dam break, dx = {:.3} mm; requested {requested}); set up in {:.1} s",
        1e3 * (2.0 / requested as f64).sqrt(),
        start.elapsed().as_secs_f64()
    );
    let step_error = |e: sph_solver::SolverError| e.to_string();
    let left = |now: Instant| deadline.saturating_duration_since(now);

    // Warm-up: one step (the first submission), then, where it fits, one
    // more for an estimate and a few more in one batch for a better one.
    let t = Instant::now();
    gpu.advance(1).map_err(step_error)?;
    let mut estimate = t.elapsed();
    let mut warm = 1;
    if Instant::now() + 2 * estimate > deadline {
        println!(
            "first step: {:.3} ms; no time left in this size's budget for more",
            ms(estimate)
        );
        return Ok(Measured {
            particles: n,
            step: None,
        });
    }
    let t = Instant::now();
    gpu.advance(1).map_err(step_error)?;
    estimate = t.elapsed();
    warm += 1;
    let more = (left(Instant::now()).as_secs_f64() * 0.1 / estimate.as_secs_f64()).floor() as u32;
    let more = more.min(16);
    if more >= 2 {
        let t = Instant::now();
        gpu.advance(more).map_err(step_error)?;
        estimate = t.elapsed() / more;
        warm += more;
    }
    println!(
        "warm-up: {warm} steps, about {:.3} ms per step",
        ms(estimate)
    );

    // The pass split, from timestamp queries: at most a quarter of what is left.
    if ctx.timestamps {
        let steps = (left(Instant::now()).as_secs_f64() * 0.25 / estimate.as_secs_f64()).floor();
        let steps = (steps as u32).min(MAX_TIMING_STEPS);
        if steps == 0 {
            println!("pass timings: skipped (no time left in this size's budget)");
        } else {
            match gpu.pass_timings(steps).map_err(|e| e.to_string())? {
                Some(passes) => {
                    let total: f64 = passes.iter().map(|(_, t)| t).sum();
                    println!(
                        "device time per pass (timestamp queries, mean of {steps} steps, one submission each):"
                    );
                    println!("  {:<16} {:>10} {:>7}", "pass", "ms", "share");
                    for (name, t) in &passes {
                        println!(
                            "  {name:<16} {t:>10.4} {:>6.1}%",
                            if total > 0.0 { 100.0 * t / total } else { 0.0 }
                        );
                    }
                    println!("  {:<16} {total:>10.4} {:>6.1}%", "sum", 100.0);
                }
                None => println!("pass timings: the adapter has no timestamp queries"),
            }
        }
    } else {
        println!("pass timings: the adapter has no timestamp queries");
    }

    // The full step: batches of `advance`, timed on the host, until half of
    // what is left is spent (the rest is headroom for a slower state).
    let until = Instant::now() + left(Instant::now()) / 2;
    let batch = (BATCH_TARGET.as_secs_f64() / estimate.as_secs_f64()).floor() as u32;
    let batch = batch.clamp(1, MAX_BATCH);
    let mut steps = 0u64;
    let mut spent = Duration::ZERO;
    while steps < MAX_TIMED_STEPS {
        // The steps that fit before the line, at the rate measured so far.
        let per = if steps == 0 {
            estimate
        } else {
            spent / steps as u32
        };
        let room = until.saturating_duration_since(Instant::now());
        let fit = (room.as_secs_f64() / per.as_secs_f64().max(1e-9)).floor() as u64;
        let mut k = fit.min(u64::from(batch)).min(MAX_TIMED_STEPS - steps) as u32;
        if k == 0 && steps == 0 && Instant::now() + per < deadline {
            // At least one timed step, if it fits the size's deadline.
            k = 1;
        }
        if k == 0 {
            break;
        }
        let t = Instant::now();
        gpu.advance(k).map_err(step_error)?;
        spent += t.elapsed();
        steps += u64::from(k);
    }
    let step = (steps > 0).then(|| (spent / steps as u32, steps));
    match step {
        Some((per_step, steps)) => println!(
            "full step (host wall clock, {steps} step{} in batches of up to {batch}): {:.3} ms per step, {:.3e} particle-steps/s",
            if steps == 1 { "" } else { "s" },
            ms(per_step),
            n as f64 / per_step.as_secs_f64()
        ),
        None => println!("full step: not timed (no time left in this size's budget)"),
    }
    Ok(Measured { particles: n, step })
}

/// The CPU solver's step at 100k (its own threads), for the ratio.
fn cpu_reference(budget: Duration) -> Result<(usize, Duration, u64), String> {
    let mut cpu = dam_break(100_000).map_err(|e| e.to_string())?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    for _ in 0..5 {
        cpu.step().map_err(|e| e.to_string())?;
    }
    let start = Instant::now();
    let mut steps = 0u64;
    while steps < 2000 && start.elapsed() < budget {
        cpu.step().map_err(|e| e.to_string())?;
        steps += 1;
    }
    let per_step = start.elapsed() / steps as u32;
    let n = cpu.particles().len();
    println!(
        "\n== CPU reference (sph_solver::Solver::step, {threads} hardware threads): {n} fluid particles, {steps} steps after 5 warm-up: {:.3} ms per step, {:.3e} particle-steps/s",
        ms(per_step),
        n as f64 / per_step.as_secs_f64()
    );
    Ok((n, per_step, steps))
}

fn main() -> ExitCode {
    let options = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("gpu_bench: {e}");
            return ExitCode::FAILURE;
        }
    };
    let begin = Instant::now();
    let end = begin + options.total;
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("gpu_bench: {e}");
            return ExitCode::FAILURE;
        }
    };
    let software = ctx.is_software();
    println!("adapter: {}", ctx.description());
    println!(
        "software adapter: {}; timestamp queries: {}",
        if software {
            "yes (a CPU rasteriser, not a GPU: these are not GPU figures)"
        } else {
            "no"
        },
        if ctx.timestamps { "yes" } else { "no" }
    );
    let sizes = options.sizes.clone().unwrap_or_else(|| {
        if software && !options.large {
            println!("sizes: 100000 only on a software adapter (--large adds 1M and 4M)");
            vec![100_000]
        } else {
            vec![100_000, 1_000_000, 4_000_000]
        }
    });
    // Keep time for the CPU reference out of the GPU sizes' share.
    let cpu_budget = Duration::from_secs(10);
    let cpu_reserve = if options.cpu {
        cpu_budget * 2
    } else {
        Duration::ZERO
    };

    let mut results: Vec<(usize, Measured)> = Vec::new();
    let mut failed = false;
    for (k, &n) in sizes.iter().enumerate() {
        let now = Instant::now();
        let left = end
            .saturating_duration_since(now)
            .saturating_sub(cpu_reserve);
        if left < MIN_SIZE_TIME {
            println!("\n== {n}: skipped (the run's --total budget is spent)");
            continue;
        }
        // Share what is left among the sizes still to run, at most --budget each.
        let share = left / (sizes.len() - k) as u32;
        let deadline = now + share.max(MIN_SIZE_TIME).min(options.budget).min(left);
        match run_size(&ctx, n, deadline) {
            Ok(m) => results.push((n, m)),
            Err(e) => {
                println!("\n== {n}: failed: {e}");
                failed = true;
            }
        }
    }

    let cpu = if options.cpu {
        let left = end.saturating_duration_since(Instant::now());
        match cpu_reference(cpu_budget.min(left / 2).max(Duration::from_secs(1))) {
            Ok(c) => Some(c),
            Err(e) => {
                println!("\n== CPU reference failed: {e}");
                failed = true;
                None
            }
        }
    } else {
        None
    };

    println!("\n== summary ({})", ctx.description());
    if software {
        println!("   software adapter: the bars are for an H100 and are not judged here");
    }
    for (requested, m) in &results {
        if let Some((per_step, steps)) = m.step {
            println!(
                "   {} particles: {:.3} ms per step ({steps} step{}), {:.3e} particle-steps/s",
                m.particles,
                ms(per_step),
                if steps == 1 { "" } else { "s" },
                m.particles as f64 / per_step.as_secs_f64()
            );
        } else {
            println!(
                "   {} particles (requested {requested}): not timed",
                m.particles
            );
        }
    }
    let bar = |requested: usize, label: &str, limit: &str| match results
        .iter()
        .find(|(r, _)| *r == requested)
        .and_then(|(_, m)| m.step)
    {
        Some((per_step, _)) => println!(
            "{label}: {:.3} ms per step ({limit}){}",
            ms(per_step),
            if software {
                "; on a software adapter, not a GPU"
            } else {
                ""
            }
        ),
        None => println!(
            "{label}: not measured ({limit}){}",
            if software && !options.large {
                "; --large runs it on a software adapter"
            } else {
                ""
            }
        ),
    };
    bar(1_000_000, "1M particles", "bar ≤ 2 ms on an H100");
    bar(4_000_000, "4M", "goal ≤ 4 ms");
    if let Some((n, cpu_step, _)) = cpu {
        match results
            .iter()
            .find(|(r, _)| *r == 100_000)
            .and_then(|(_, m)| m.step)
        {
            Some((gpu_step, _)) => println!(
                "100k ({n} particles): CPU {:.3} ms, GPU {:.3} ms per step: the GPU step takes {:.2}× the CPU's time ({:.2}× the speed)",
                ms(cpu_step),
                ms(gpu_step),
                gpu_step.as_secs_f64() / cpu_step.as_secs_f64(),
                cpu_step.as_secs_f64() / gpu_step.as_secs_f64()
            ),
            None => println!(
                "100k: CPU {:.3} ms per step (no GPU figure at 100k for the ratio)",
                ms(cpu_step)
            ),
        }
    }
    println!("total {:.1} s", begin.elapsed().as_secs_f64());
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
