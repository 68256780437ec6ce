//! Dam break: surge-front position against Martin & Moyce (1952), Table 2.
//!
//! `Z = z/a` with `z` the front (largest x + dx/2) and `a` the column width;
//! `T = t √(2g/a)`. Only reference points with `Z < 3.8` are used: the tank
//! wall stands at `Z = 4` (4 m tank, 1 m column), where the front stops.

use std::fmt::Write as _;

use sph_solver::scene::DamBreak;

use super::plot::{Series, line_plot};
use super::{
    Backend, CaseError, Row, Settings, Tolerance, interpolate, invariants, read_reference, rms,
    simulation, slope, write_atomic,
};

/// Largest usable Z: the far wall is at Z = 4.
const MAX_Z: f64 = 3.8;
/// Shifts searched (in T units) for the best constant time shift.
const MAX_SHIFT: f64 = 0.6;
/// The GPU run against the CPU run: over this simulated time (s) ...
const COMPARE_SECONDS: f64 = 1.0;
/// ... with the front sampled every this many T units (the GPU steps in
/// batches between samples; the CPU samples every step).
const GPU_SAMPLE_T: f64 = 0.02;
/// Largest relative difference of the GPU front from the CPU front.
const GPU_TOLERANCE: f64 = 0.02;

struct Run {
    times: Vec<f64>,
    fronts: Vec<f64>,
}

/// `T` per second: `√(2g/a)`, a = 1 m.
fn time_scale() -> f64 {
    (2.0 * 9.81 / 1.0f64).sqrt()
}

/// Runs the dam break at `dx` until `T ≥ end_t`: the front after every step
/// (`sample_t` `None`), or at the first step at or past each multiple of
/// `sample_t` (the steps between in batches on the GPU). The invariant rows
/// are named for `case`.
fn simulate(
    case: &str,
    backend: Backend<'_>,
    dx: f64,
    end_t: f64,
    sample_t: Option<f64>,
) -> Result<(Run, Vec<Row>), CaseError> {
    let column: f64 = 1.0;
    let scene = DamBreak {
        particle_spacing: dx as f32,
        ..DamBreak::default()
    }
    .build();
    let mut solver = simulation(scene, backend)?;
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    let time_scale = time_scale();
    let mut run = Run {
        times: vec![0.0],
        fronts: vec![1.0],
    };
    let mut next = 0.0;
    while solver.time() * time_scale < end_t {
        match sample_t {
            None => {
                solver.step()?;
            }
            Some(every) => {
                next += every;
                solver.step_until(next.min(end_t) / time_scale)?;
            }
        }
        let front = solver
            .particles()
            .positions
            .iter()
            .map(|p| f64::from(p.x))
            .fold(0.0, f64::max)
            + 0.5 * dx;
        run.times.push(solver.time() * time_scale);
        run.fronts.push(front / column);
    }
    let rows = invariants(case, &*solver, count, mass);
    Ok((run, rows))
}

/// The GPU front against the CPU front at the GPU's samples up to
/// `end_t`: the largest `|Z_gpu − Z_cpu| / Z_cpu` (the CPU's front, sampled
/// every step, interpolated), and the T where it is.
fn gpu_against_cpu(gpu: &Run, cpu: &Run, end_t: f64) -> (f64, f64) {
    gpu.times
        .iter()
        .zip(&gpu.fronts)
        .filter(|(t, _)| **t <= end_t)
        .map(|(&t, &z)| {
            let reference = interpolate(&cpu.times, &cpu.fronts, t);
            ((z - reference).abs() / reference, t)
        })
        .fold((0.0, 0.0), |worst, c| if c.0 > worst.0 { c } else { worst })
}

/// RMS relative error of `Z_sim(T + shift)` against the reference points.
fn error_at_shift(run: &Run, reference: &[(f64, f64)], shift: f64) -> f64 {
    rms(reference
        .iter()
        .map(|&(t, z)| (interpolate(&run.times, &run.fronts, t + shift) - z) / z))
}

/// Runs the dam-break case at one or two resolutions; on the GPU also the
/// CPU at the same resolution over [`COMPARE_SECONDS`], and the GPU front
/// against it.
pub(super) fn run(settings: &Settings, backend: Backend<'_>) -> Result<Vec<Row>, CaseError> {
    let case = &backend.case("dam_break");
    let dir = settings.case_dir(&backend.folder("dam_break"));
    let (_, data) = read_reference("mm1952_n2eq2_a2p25in_front_table2.csv");
    let reference: Vec<(f64, f64)> = data
        .iter()
        .map(|r| (r[0], r[1]))
        .filter(|&(_, z)| z < MAX_Z)
        .collect();
    let end_t = reference.last().map_or(3.0, |r| r.0) + MAX_SHIFT + 0.05;
    let resolutions: &[f64] = if settings.quick {
        &[0.04]
    } else {
        &[0.02, 0.01]
    };
    let late: Vec<(f64, f64)> = reference
        .iter()
        .copied()
        .filter(|&(t, _)| t >= 2.5)
        .collect();
    let late_t: Vec<f64> = late.iter().map(|r| r.0).collect();
    let reference_slope = slope(&late_t, &late.iter().map(|r| r.1).collect::<Vec<_>>());

    let mut rows = Vec::new();
    let mut series = vec![Series::markers(
        "Martin & Moyce 1952, Table 2",
        reference.clone(),
    )];
    let mut csv =
        String::from("# dam break front: T = t sqrt(2g/a), Z = (max x + dx/2)/a, a = 1 m\n");
    let compare_t = COMPARE_SECONDS * time_scale();
    for &dx in resolutions {
        let (run, invariant_rows, cpu) = if backend.is_gpu() {
            let (run, rows) =
                simulate(case, backend, dx, end_t.max(compare_t), Some(GPU_SAMPLE_T))?;
            let (cpu, _) = simulate(case, Backend::Cpu, dx, compare_t, None)?;
            (run, rows, Some(cpu))
        } else {
            let (run, rows) = simulate(case, backend, dx, end_t, None)?;
            (run, rows, None)
        };
        let unshifted = error_at_shift(&run, &reference, 0.0);
        let (best_shift, best) = (-120..=120)
            .map(|k| k as f64 * MAX_SHIFT / 120.0)
            .map(|s| (s, error_at_shift(&run, &reference, s)))
            .fold((0.0, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
        let sim_late: Vec<f64> = late_t
            .iter()
            .map(|&t| interpolate(&run.times, &run.fronts, t + best_shift))
            .collect();
        let sim_slope = slope(&late_t, &sim_late);
        let tag = format!("dx={dx}");
        rows.push(Row::new(
            case,
            &format!("{tag}: RMS rel. error, no shift"),
            unshifted,
            0.0,
            Tolerance::Report,
        ));
        rows.push(Row::new(
            case,
            &format!("{tag}: RMS rel. error, best shift"),
            best,
            0.0,
            Tolerance::AtMost(0.10),
        ));
        rows.push(Row::new(
            case,
            &format!("{tag}: best time shift (T units)"),
            best_shift,
            0.0,
            Tolerance::Within(0.4),
        ));
        rows.push(Row::new(
            case,
            &format!("{tag}: late slope dZ/dT (T ≥ 2.5)"),
            sim_slope,
            reference_slope,
            Tolerance::Relative(0.15),
        ));
        if let Some(cpu) = &cpu {
            let (worst, at) = gpu_against_cpu(&run, cpu, compare_t);
            rows.push(Row::new(
                case,
                &format!("{tag}: max |Z_gpu − Z_cpu|/Z_cpu, t ≤ {COMPARE_SECONDS} s"),
                worst,
                0.0,
                Tolerance::AtMost(GPU_TOLERANCE),
            ));
            rows.push(Row::new(
                case,
                &format!("{tag}: T of that largest difference"),
                at,
                0.0,
                Tolerance::Report,
            ));
            let _ = writeln!(
                csv,
                "# dx = {dx} m, the GPU front against the CPU front\nT,Z_gpu,Z_cpu"
            );
            for (t, z) in run.times.iter().zip(&run.fronts) {
                let _ = writeln!(
                    csv,
                    "{t:.4},{z:.4},{:.4}",
                    interpolate(&cpu.times, &cpu.fronts, *t)
                );
            }
            let stride = (cpu.times.len() / 400).max(1);
            series.push(Series::line(
                format!("CPU dx = {dx} m"),
                cpu.times
                    .iter()
                    .copied()
                    .zip(cpu.fronts.iter().copied())
                    .step_by(stride)
                    .collect(),
            ));
        }
        rows.extend(invariant_rows.into_iter().map(|mut r| {
            r.metric = format!("{tag}: {}", r.metric);
            r
        }));
        let _ = writeln!(csv, "# dx = {dx} m, best shift {best_shift:.3}\nT,Z");
        let stride = (run.times.len() / 400).max(1);
        for k in (0..run.times.len()).step_by(stride) {
            let _ = writeln!(csv, "{:.4},{:.4}", run.times[k], run.fronts[k]);
        }
        series.push(Series::line(
            format!("SPH{} dx = {dx} m", backend.plot_label()),
            run.times
                .iter()
                .copied()
                .zip(run.fronts.iter().copied())
                .step_by(stride)
                .collect(),
        ));
        series.push(Series::line(
            format!("SPH dx = {dx} m, shifted by {best_shift:+.2}"),
            run.times
                .iter()
                .map(|t| t - best_shift)
                .zip(run.fronts.iter().copied())
                .step_by(stride)
                .collect(),
        ));
    }
    let _ = write_atomic(&dir.join("front.csv"), &csv);
    line_plot(
        &dir.join("front.png"),
        if backend.is_gpu() {
            "Dam break on the GPU: surge front Z(T)"
        } else {
            "Dam break: surge front Z(T)"
        },
        "T = t √(2g/a)",
        "Z = z/a",
        &series,
    );
    Ok(rows)
}
