//! `validate [--quick] [--out DIR] [--case NAME] [--skip NAME,…] [--backend cpu|gpu|both] [--scheme wcsph|dfsph|both]`: runs every
//! validation case (or one), prints the table, writes CSVs, plots and `results.md` under DIR (default
//! `target/validation`), and exits non-zero when a metric fails.
//!
//! `--scheme both` runs the same five cases under DFSPH too (rows `NAME [dfsph]`, on the CPU, the
//! same metrics and tolerances), `--scheme dfsph` under DFSPH only.
//!
//! `--backend gpu` runs the cases the GPU backend can run (hydrostatic, dam_break, poiseuille,
//! couette, taylor_green) on `sph-gpu`, `both` on both (rows `NAME` and `NAME [gpu]`, same metrics
//! and tolerances); the others run on the CPU, said so under the table. `--skip NAME[gpu]` leaves out
//! only the GPU run of NAME; `--gpu-ci` sizes the GPU runs for CI's software adapter (the hydrostatic
//! tank settled on the CPU and probed on the GPU, symmetric force only). Without an adapter the GPU
//! runs are skipped, unless `SPH_RENDER_REQUIRE_GPU` is set (CI): then each is a failed row.

use std::path::PathBuf;
use std::process::ExitCode;

use sph_tests::validation::{Backends, Schemes, Settings, markdown, run_all, table, write_atomic};

fn main() -> ExitCode {
    let mut quick = false;
    let mut only: Option<String> = None;
    let mut skip: Vec<String> = Vec::new();
    let mut backends = Backends::Cpu;
    let mut gpu_ci = false;
    let mut schemes = Schemes::Wcsph;
    let mut out = PathBuf::from("target/validation");
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--quick" => quick = true,
            "--gpu-ci" => gpu_ci = true,
            "--out" => match args.next() {
                Some(dir) => out = PathBuf::from(dir),
                None => {
                    eprintln!("validate: --out needs a directory");
                    return ExitCode::from(2);
                }
            },
            "--case" => match args.next() {
                Some(name) => only = Some(name),
                None => {
                    eprintln!(
                        "validate: --case needs a name (hydrostatic, dam_break, poiseuille, couette, taylor_green, dfsph, heart, heart_sph)"
                    );
                    return ExitCode::from(2);
                }
            },
            "--skip" => match args.next() {
                Some(names) => skip.extend(names.split(',').map(String::from)),
                None => {
                    eprintln!("validate: --skip needs a case name (or several, comma-separated)");
                    return ExitCode::from(2);
                }
            },
            "--backend" => match args.next().as_deref().and_then(Backends::parse) {
                Some(b) => backends = b,
                None => {
                    eprintln!("validate: --backend needs cpu, gpu or both");
                    return ExitCode::from(2);
                }
            },
            "--scheme" => match args.next().as_deref().and_then(Schemes::parse) {
                Some(s) => schemes = s,
                None => {
                    eprintln!("validate: --scheme needs wcsph, dfsph or both");
                    return ExitCode::from(2);
                }
            },
            "-h" | "--help" => {
                println!(
                    "usage: validate [--quick] [--out DIR] [--case NAME] [--skip NAME[,NAME…]] [--backend cpu|gpu|both] [--scheme wcsph|dfsph|both] [--gpu-ci]\n  --scheme both runs hydrostatic, dam_break, poiseuille, couette and taylor_green under DFSPH too (rows NAME [dfsph], on the CPU, same metrics and tolerances), and the heart's blood in heart_sph and heart_sweep (its density target 1 % under DFSPH)\n  --skip NAME[gpu] leaves out only the GPU run of NAME\n  --gpu-ci sizes the GPU runs for CI's software adapter (hydrostatic [gpu]: settled on the CPU, probed on the GPU, symmetric force only)"
                );
                return ExitCode::SUCCESS;
            }
            other => {
                eprintln!(
                    "validate: unknown argument `{other}` (expected --quick, --out DIR, --case NAME, --skip NAMES, --backend cpu|gpu|both or --scheme wcsph|dfsph|both)"
                );
                return ExitCode::from(2);
            }
        }
    }
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!(
            "validate: cannot create output directory {}: {e}",
            out.display()
        );
        return ExitCode::from(2);
    }
    let settings = Settings {
        quick,
        out: out.clone(),
        only,
        skip,
        backends,
        gpu_ci,
        schemes,
    };
    let start = std::time::Instant::now();
    let outcome = run_all(&settings);
    let rows = &outcome.rows;
    let text = table(rows);
    println!("{text}");
    let notes: String = outcome.notes.iter().map(|n| format!("- {n}\n")).collect();
    if !notes.is_empty() {
        println!("{notes}");
    }
    let failed = rows.iter().filter(|r| !r.pass).count();
    let mode = if quick { "quick" } else { "full" };
    let report = format!(
        "Validation ({mode}), {:.0} s, {} metrics, {failed} failed.\n\n{}{}",
        start.elapsed().as_secs_f64(),
        rows.len(),
        markdown(rows),
        if notes.is_empty() {
            String::new()
        } else {
            format!("\n{notes}")
        }
    );
    if let Err(e) = write_atomic(&out.join("results.md"), &report) {
        eprintln!("validate: cannot write results.md: {e}");
    }
    println!(
        "validate ({mode}): {} metrics, {failed} failed, {:.0} s; outputs in {}",
        rows.len(),
        start.elapsed().as_secs_f64(),
        out.display()
    );
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
