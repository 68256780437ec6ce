//! Hydrostatic tank: the settled pressure profile against `ρ0 g (H − y)`,
//! with the default (symmetric) pressure force and with the paper's.

use std::fmt::Write as _;

use sph_solver::scene::hydrostatic_tank;
use sph_solver::{FluidParameters, PressureForce, Scene, Solver};

use super::plot::{Series, line_plot};
use super::{
    Backend, CaseError, Row, Settings, Sim, Tolerance, invariants, prepare, simulation,
    write_atomic,
};

/// A probe: mean height (m), SPH pressure (Pa), reference pressure (Pa).
type Probe = (f64, f64, f64);

/// The settled simulation, its probes, and the initial particle count and mass.
type Settled = (Sim, Vec<Probe>, usize, f64);

/// Probe bins: `(y, p_sim, p_ref)` averaged over the last `window` seconds.
/// `settle_on_cpu`: the settling runs on the CPU, and the probe window on
/// `backend` from the CPU's settled state (CI's software GPU adapter).
fn settle_and_probe(
    scene: Scene,
    backend: Backend<'_>,
    settle: f64,
    window: f64,
    settle_on_cpu: bool,
) -> Result<Settled, CaseError> {
    let (mut solver, count, mass) = if settle_on_cpu {
        let mut cpu = Solver::new(prepare(scene, backend))?;
        let (count, mass) = (cpu.particles().len(), cpu.total_mass());
        cpu.run_until(settle)?;
        (Sim::from_solver(cpu, backend)?, count, mass)
    } else {
        let mut solver = simulation(scene, backend)?;
        let (count, mass) = (solver.particles().len(), solver.total_mass());
        solver.run_until(settle)?;
        (solver, count, mass)
    };
    let p = *solver.parameters();
    let (dx, h, rho0, g) = (
        f64::from(p.particle_spacing),
        f64::from(p.support_radius()),
        f64::from(p.rest_density),
        f64::from(-p.gravity.y),
    );
    let walls = solver.walls();
    let width = f64::from(walls[0].vertices[1].x);
    // Bins two lattice rows high, so that each holds whole rows.
    let bin_height = 2.0 * dx;
    let bins = (f64::from(walls[0].vertices[2].y) / bin_height).ceil() as usize;
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); bins];
    let mut surface_sum = 0.0;
    let mut samples = 0usize;
    let end = settle + window;
    let mut next = settle;
    // The CPU samples every step of the window: DFSPH's pressure is the
    // step's impulse and moves by ±20 % from one step to the next (its
    // iteration counts do), so 50 snapshots of the full tank averaged to
    // 6.4 % off against 0.77 % over every step; WCSPH's settled pressure is
    // steady (2.53 % either way). The GPU, which steps in batches, keeps 50
    // snapshots.
    let interval = if backend.is_gpu() { window / 50.0 } else { 0.0 };
    while solver.time() < end {
        // Exactly the steps of a step-by-step loop that samples at the first
        // step at or past `next` (the GPU in batches).
        solver.step_until(next.min(end))?;
        if solver.time() < next {
            continue;
        }
        next += interval;
        let particles = solver.particles();
        // The free surface: mean height of the top row of particles plus dx/2.
        let top = particles
            .positions
            .iter()
            .map(|x| f64::from(x.y))
            .fold(f64::NEG_INFINITY, f64::max);
        let (row_sum, row_count) = particles
            .positions
            .iter()
            .map(|x| f64::from(x.y))
            .filter(|y| *y > top - 0.5 * dx)
            .fold((0.0, 0usize), |(s, n), y| (s + y, n + 1));
        let surface = row_sum / row_count as f64 + 0.5 * dx;
        surface_sum += surface;
        samples += 1;
        for (x, pressure) in particles.positions.iter().zip(particles.pressures) {
            let (x, y) = (f64::from(x.x), f64::from(x.y));
            if x < h || x > width - h || y < h || y > surface - h {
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
    let surface = surface_sum / samples.max(1) as f64;
    let probes = sums
        .iter()
        .filter(|s| s.2 > 0)
        .map(|&(y, p, n)| {
            let y = y / n as f64;
            (y, p / n as f64, rho0 * g * (surface - y))
        })
        .collect();
    Ok((solver, probes, count, mass))
}

/// Runs the hydrostatic case.
pub(super) fn run(settings: &Settings, backend: Backend<'_>) -> Result<Vec<Row>, CaseError> {
    let case = &backend.case("hydrostatic");
    let dir = settings.case_dir(&backend.folder("hydrostatic"));
    // Settled means settled: the quick tank's worst probe still falls by
    // about 0.03 % of ρ0gH per 0.1 s at 6 s (5.13 % at 5.8 s, 5.07 % at 6 s,
    // 4.81 % at 7 s) and levels off by 8 s (4.73 % at 8 s, 4.77 % at 10 s),
    // so it settles as long as the full tank does.
    let (width, depth, dx, settle) = if settings.quick {
        (0.5, 0.5, 0.025, 8.0)
    } else {
        (1.0, 1.0, 0.02, 8.0)
    };
    let mut rows = Vec::new();
    // CI on a software adapter: settle on the CPU, probe on the GPU.
    let gpu_ci = settings.gpu_ci && backend.is_gpu();

    let scene = hydrostatic_tank(width, depth, dx);
    let (solver, probes, count, mass) =
        settle_and_probe(scene.clone(), backend, settle, 1.0, gpu_ci)?;
    let p = *solver.parameters();
    let scale = f64::from(p.rest_density) * f64::from(-p.gravity.y) * f64::from(depth);
    let worst = probes
        .iter()
        .map(|(_, sim, reference)| (sim - reference).abs() / scale)
        .fold(0.0, f64::max);
    rows.push(Row::new(
        case,
        "max |p − ρ0g(H−y)| / ρ0gH, symmetric",
        worst,
        0.0,
        Tolerance::AtMost(0.05),
    ));
    // Where the error sits: the same metric without the probes within 2h of the floor.
    let h = f64::from(p.support_radius());
    let interior = probes
        .iter()
        .filter(|(y, _, _)| *y >= 2.0 * h)
        .map(|(_, sim, reference)| (sim - reference).abs() / scale)
        .fold(0.0, f64::max);
    rows.push(Row::new(
        case,
        "same, probes ≥ 2h above the floor",
        interior,
        0.0,
        Tolerance::Report,
    ));
    rows.extend(invariants(case, &*solver, count, mass));

    // The paper's force form (Eq. 12/17), everything else as the default,
    // so the difference is the force form alone (`--skip
    // hydrostatic/paper[gpu]` or `--gpu-ci` leave it out on the GPU).
    let mut paper_probes = Vec::new();
    // The paper's force gives about half the pressure gradient, which the
    // equation of state doubles back: a WCSPH property, not DFSPH's (its
    // pressure comes from the solve, whatever the force form).
    let paper = !gpu_ci && !matches!(backend, Backend::Dfsph);
    if settings.runs("hydrostatic/paper", backend.is_gpu()) && paper {
        let paper = Scene {
            fluid: FluidParameters {
                pressure_force: PressureForce::Muller2003,
                ..p
            },
            ..scene
        };
        let (paper_solver, probes, paper_count, paper_mass) =
            settle_and_probe(paper, backend, settle, 1.0, false)?;
        paper_probes = probes;
        // Pressure ratio in the lower half of the tank, where the hydrostatic part dominates.
        let ratios: Vec<f64> = paper_probes
            .iter()
            .filter(|(y, _, _)| *y < 0.5 * f64::from(depth))
            .map(|(_, sim, reference)| sim / reference)
            .collect();
        let ratio = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
        rows.push(Row::new(
            case,
            "p_sim/p_ref, paper force (≈2 expected)",
            ratio,
            2.0,
            Tolerance::Range(1.6, 2.5),
        ));
        rows.extend(
            invariants(case, &*paper_solver, paper_count, paper_mass)
                .into_iter()
                .map(|mut r| {
                    r.metric = format!("paper: {}", r.metric);
                    r
                }),
        );
    }

    let mut csv = String::from(
        "# hydrostatic tank: probe height (m), SPH pressure (Pa) symmetric and paper force, reference rho0 g (H - y) (Pa)\ny,p_symmetric,p_reference,y_paper,p_paper,p_reference_paper\n",
    );
    for k in 0..probes.len().max(paper_probes.len()) {
        let a = probes
            .get(k)
            .copied()
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let b = paper_probes
            .get(k)
            .copied()
            .unwrap_or((f64::NAN, f64::NAN, f64::NAN));
        let _ = writeln!(
            csv,
            "{:.5},{:.3},{:.3},{:.5},{:.3},{:.3}",
            a.0, a.1, a.2, b.0, b.1, b.2
        );
    }
    let _ = write_atomic(&dir.join("profile.csv"), &csv);
    line_plot(
        &dir.join("profile.png"),
        &format!(
            "Hydrostatic tank, dx = {dx} m: pressure vs height{}",
            backend.plot_label()
        ),
        "height y (m)",
        "pressure (Pa)",
        &[
            Series::line(
                "reference ρ0 g (H − y)",
                probes.iter().map(|(y, _, r)| (*y, *r)).collect(),
            ),
            Series::markers(
                "SPH, symmetric force (default)",
                probes.iter().map(|(y, s, _)| (*y, *s)).collect(),
            ),
            Series::markers(
                "SPH, paper force (Müller 2003)",
                paper_probes.iter().map(|(y, s, _)| (*y, *s)).collect(),
            ),
        ],
    );
    Ok(rows)
}
