//! The DFSPH scheme (`fluid.scheme = "dfsph"`): walls that never leak (dam
//! break, sloshing circle and heptagon, piston), determinism across thread
//! counts, bit-identical resume, the density it holds, its stats and its
//! parameter checks. Each physics check has its reference and tolerance side
//! by side.

use sph_solver::scene::{self, Container, DamBreak};
use sph_solver::{
    DensityKernel, DfsphSolve, FluidScheme, Hold, Integrator, Scene, Solver, SolverError,
    TimeStepLimit, Vec2, WallModel,
};

fn dfsph(mut scene: Scene) -> Scene {
    scene.fluid.scheme = FluidScheme::Dfsph;
    scene
}

fn small_dam_break() -> Scene {
    dfsph(
        DamBreak {
            particle_spacing: 0.05,
            ..DamBreak::default()
        }
        .build(),
    )
}

fn run(solver: &mut Solver, end_time: f64) {
    solver.run_until(end_time).unwrap_or_else(|e| panic!("{e}"));
}

/// Particles not strictly inside the (first) container wall.
fn outside_container(solver: &Solver) -> usize {
    let wall = &solver.boundaries().walls()[0];
    solver
        .particles()
        .positions()
        .iter()
        .filter(|x| !wall.contains(**x))
        .count()
}

#[test]
fn the_scheme_is_chosen_by_the_parameters_and_wcsph_stays_the_default() {
    let wcsph = Solver::new(
        DamBreak {
            particle_spacing: 0.1,
            ..DamBreak::default()
        }
        .build(),
    )
    .unwrap();
    assert_eq!(wcsph.scheme_name(), "wcsph");
    assert_eq!(
        sph_solver::FluidParameters::paper(0.1).scheme,
        FluidScheme::Wcsph
    );
    let solver = Solver::new(small_dam_break()).unwrap();
    assert_eq!(solver.scheme_name(), "dfsph");
}

#[test]
fn dam_break_keeps_every_particle_and_its_mass_for_3_seconds() {
    let mut solver = Solver::new(small_dam_break()).unwrap();
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    let mut worst = 0.0f32;
    let mut iterations = 0u64;
    let mut steps = 0u64;
    while solver.time() < 3.0 {
        let stats = solver.step().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(outside_container(&solver), 0, "a particle left the tank");
        worst = worst.max(stats.max_density_error);
        iterations += u64::from(stats.density_iterations);
        steps += 1;
        assert!(stats.density_iterations >= 2, "at least min_iterations");
        assert!(matches!(
            stats.limit,
            TimeStepLimit::ParticleSpeed | TimeStepLimit::Force | TimeStepLimit::Maximum
        ));
    }
    assert_eq!(solver.particles().len(), count);
    assert_eq!(solver.total_mass(), mass, "mass must be exactly constant");
    let front = solver
        .particles()
        .positions()
        .iter()
        .map(|p| p.x)
        .fold(0.0f32, f32::max);
    assert!(front > 3.9, "front at {front} m after 3 s");
    // Reference: the density solve's 0.1 % mean; the largest single particle
    // stays within 5 % (WCSPH with c0 = 10 √(2gH) allows about 1 %–3 %).
    assert!(worst < 0.05, "largest density error {worst}");
    assert!(iterations >= 2 * steps);
}

#[test]
fn sloshing_round_container_loses_no_particle_in_3_seconds() {
    let scene = dfsph(scene::sloshing(
        Container::Circle { radius: 0.5 },
        0.5,
        0.05,
        1.0,
        0.025,
    ));
    let mut solver = Solver::new(scene).unwrap();
    let count = solver.particles().len();
    run(&mut solver, 3.0);
    assert_eq!(solver.particles().len(), count);
    assert_eq!(
        outside_container(&solver),
        0,
        "particles escaped the moving circle"
    );
}

#[test]
fn sloshing_polygon_container_loses_no_particle() {
    let scene = dfsph(scene::sloshing(
        Container::Polygon {
            sides: 7,
            radius: 0.5,
        },
        0.4,
        0.05,
        1.2,
        0.03,
    ));
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 1.5);
    assert_eq!(
        outside_container(&solver),
        0,
        "particles escaped the moving heptagon"
    );
}

/// The piston pushes the column 0.3 m along the channel; no particle gets
/// past it at any step.
#[test]
fn piston_compresses_without_any_particle_crossing() {
    let scene = dfsph(scene::piston(2.0, 0.3, 1.0, 0.5, 0.3, 0.03));
    let mut solver = Solver::new(scene).unwrap();
    let count = solver.particles().len();
    while solver.time() < 1.0 {
        solver.step().unwrap_or_else(|e| panic!("{e}"));
        let plate = solver.boundaries().walls()[1].vertices()[0].x;
        let behind = solver
            .particles()
            .positions()
            .iter()
            .filter(|x| x.x <= plate)
            .count();
        assert_eq!(
            behind,
            0,
            "particles behind the piston at t = {}",
            solver.time()
        );
    }
    assert_eq!(solver.particles().len(), count);
}

/// The Akinci sheet takes part too (as volume in α and the density).
#[test]
fn the_akinci_sheet_keeps_a_dam_break_in() {
    let mut scene = small_dam_break();
    scene.fluid.wall_model = WallModel::Akinci;
    scene.fluid.density_kernel = DensityKernel::Poly6;
    let mut solver = Solver::new(scene).unwrap();
    let count = solver.particles().len();
    run(&mut solver, 1.5);
    assert_eq!(solver.particles().len(), count);
    assert_eq!(outside_container(&solver), 0, "particles escaped the tank");
}

fn state_bits(solver: &Solver) -> Vec<u32> {
    let p = solver.particles();
    p.ids()
        .iter()
        .copied()
        .chain(
            p.positions()
                .iter()
                .flat_map(|x| [x.x.to_bits(), x.y.to_bits()]),
        )
        .chain(
            p.velocities()
                .iter()
                .flat_map(|v| [v.x.to_bits(), v.y.to_bits()]),
        )
        .chain(p.pressures().iter().map(|p| p.to_bits()))
        .collect()
}

/// Both solves are gathers: 1 and 2 threads give the same bits, iteration
/// counts included.
#[test]
fn results_are_bit_identical_for_1_and_2_threads() {
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            // 0.02 m: 5000 particles, more than one parallel chunk.
            let mut solver = Solver::new(dfsph(
                DamBreak {
                    particle_spacing: 0.02,
                    ..DamBreak::default()
                }
                .build(),
            ))
            .unwrap();
            let mut iterations = Vec::new();
            for _ in 0..60 {
                let s = solver.step().unwrap();
                iterations.push((
                    s.divergence_iterations,
                    s.density_iterations,
                    s.density_error.to_bits(),
                    s.dt.to_bits(),
                ));
            }
            (state_bits(&solver), iterations, solver.energies())
        })
    };
    let (one, two) = (run_with(1), run_with(2));
    assert!(one == two, "1 and 2 threads differ");
}

/// The warm starts travel in the snapshot: a restored solver continues bit
/// for bit, with holds switched by the caller.
#[test]
fn a_restored_dfsph_run_continues_bit_identically() {
    let mut scene = small_dam_break();
    scene
        .holds
        .push(Hold::still(Vec2::ZERO, Vec2::new(0.3, 0.3)));
    let mut a = Solver::new(scene.clone()).unwrap();
    for _ in 0..30 {
        a.step().unwrap();
    }
    a.holds_mut()[0].active = false;
    let snapshot = a.snapshot();
    assert!(snapshot.particles.kappas().iter().any(|k| *k > 0.0));
    let mut b = Solver::new(scene).unwrap();
    b.restore(&snapshot).unwrap();
    for _ in 0..30 {
        assert_eq!(a.step().unwrap(), b.step().unwrap());
    }
    assert_eq!(a.snapshot(), b.snapshot());
}

/// A held block stays where it is told and the fluid next to it stays out.
#[test]
fn held_particles_move_as_told() {
    let mut scene = small_dam_break();
    scene
        .holds
        .push(Hold::still(Vec2::ZERO, Vec2::new(0.3, 0.3)));
    let mut solver = Solver::new(scene).unwrap();
    let held: Vec<(u32, Vec2)> = solver
        .particles()
        .ids()
        .iter()
        .zip(solver.particles().positions())
        .filter(|(_, x)| solver.holds()[0].contains(**x))
        .map(|(id, x)| (*id, *x))
        .collect();
    assert!(!held.is_empty());
    run(&mut solver, 0.5);
    let p = solver.particles();
    for (id, x) in held {
        let k = p.ids().iter().position(|i| *i == id).unwrap();
        assert_eq!(p.positions()[k], x, "held particle {id} moved");
    }
}

/// A tank at rest: the density solve holds the mean compression within its
/// tolerance, the mean density error stays below 0.2 %, and the κ pressure,
/// averaged over the last 0.5 s, follows ρ0 g (H − y) within 10 % of ρ0 g H
/// in bands 2h above the floor to 2h below the surface.
#[test]
fn a_settling_tank_holds_its_density() {
    let mut scene = dfsph(scene::hydrostatic_tank(0.5, 0.5, 0.025));
    scene.fluid.time_step = sph_solver::TimeStep::adaptive(2e-3);
    let mut solver = Solver::new(scene).unwrap();
    let h = solver.parameters().support_radius();
    let mut last = None;
    while solver.time() < 1.5 {
        last = Some(solver.step().unwrap());
    }
    let bands = 4;
    let (mut sums, mut references) = (vec![0.0f64; bands], vec![0.0f64; bands]);
    let mut counts = vec![0usize; bands];
    let mut next = 1.5;
    while solver.time() < 2.0 {
        last = Some(solver.step().unwrap());
        if solver.time() < next {
            continue;
        }
        next += 0.02;
        let p = solver.particles();
        for (x, pressure) in p.positions().iter().zip(p.pressures()) {
            let band = ((x.y - 2.0 * h) / 0.05).floor();
            if band >= 0.0 && (band as usize) < bands && x.x > 2.0 * h && x.x < 0.5 - 2.0 * h {
                let b = band as usize;
                sums[b] += f64::from(*pressure);
                references[b] += 1000.0 * 9.81 * (0.5 - f64::from(x.y));
                counts[b] += 1;
            }
        }
    }
    let stats = last.unwrap();
    assert!(stats.density_error <= 1e-3, "{}", stats.density_error);
    let p = solver.particles();
    let mean_error: f64 = p
        .densities()
        .iter()
        .map(|d| f64::from((d / 1000.0 - 1.0).max(0.0)))
        .sum::<f64>()
        / p.len() as f64;
    assert!(mean_error < 2e-3, "mean density error {mean_error}");
    for b in 0..bands {
        assert!(counts[b] > 0);
        let error = (sums[b] - references[b]) / (1000.0 * 9.81 * 0.5 * counts[b] as f64);
        eprintln!("band {b}: p/p_ref = {:.4}", sums[b] / references[b]);
        assert!(error.abs() < 0.1, "band {b}: |p − ρ0g(H−y)|/ρ0gH = {error}");
    }
}

/// A change to a scene.
type Edit = fn(&mut Scene);

/// Bad settings name their field.
#[test]
fn invalid_dfsph_parameters_are_rejected_naming_the_field() {
    let cases: [(Edit, &str); 10] = [
        (
            |s| s.fluid.dfsph.density_tolerance = 0.0,
            "dfsph.density_tolerance",
        ),
        (
            |s| s.fluid.dfsph.density_peak_tolerance = Some(0.0),
            "dfsph.density_peak_tolerance",
        ),
        (
            |s| s.fluid.dfsph.density_peak_tolerance = Some(0.2),
            "dfsph.density_peak_tolerance",
        ),
        (
            |s| s.fluid.dfsph.density_relaxation = 0.0,
            "dfsph.density_relaxation",
        ),
        (
            |s| s.fluid.dfsph.density_relaxation = 1.5,
            "dfsph.density_relaxation",
        ),
        (
            |s| s.fluid.dfsph.density_tolerance = 0.1,
            "dfsph.density_tolerance",
        ),
        (
            |s| s.fluid.dfsph.divergence_tolerance = -1e-3,
            "dfsph.divergence_tolerance",
        ),
        (
            |s| {
                s.fluid.dfsph.min_iterations = 5;
                s.fluid.dfsph.max_iterations = 4;
            },
            "dfsph.max_iterations",
        ),
        (
            |s| s.fluid.integrator = Integrator::VelocityVerlet,
            "integrator",
        ),
        (|s| s.fluid.xsph = 0.1, "xsph"),
    ];
    for (edit, field) in cases {
        let mut scene = small_dam_break();
        edit(&mut scene);
        match Solver::new(scene) {
            Err(SolverError::InvalidParameter { field: f, .. }) => {
                assert_eq!(f.name, field);
            }
            other => panic!("{field}: expected InvalidParameter, got {other:?}"),
        }
    }
}

/// A cap of one iteration is reached, counted and said once.
#[test]
fn a_solve_at_its_cap_warns_once_with_a_count() {
    let mut scene = small_dam_break();
    scene.fluid.dfsph.min_iterations = 0;
    scene.fluid.dfsph.max_iterations = 1;
    let mut solver = Solver::new(scene).unwrap();
    for _ in 0..20 {
        solver.step().unwrap();
    }
    let warnings: Vec<&String> = solver
        .warnings()
        .iter()
        .filter(|w| w.contains("max_iterations"))
        .collect();
    assert!(!warnings.is_empty() && warnings.len() <= 2, "{warnings:?}");
    assert!(warnings.iter().all(|w| w.contains("step(s) so far")));
}

/// The Taylor–Green vortex under DFSPH (`n × n`, Re = 100, no walls, tension
/// allowed: the two-sided solve by conjugate gradients).
fn taylor_green(n: usize) -> Scene {
    let mut scene = dfsph(scene::taylor_green(100.0, n));
    scene.fluid.transport_pressure = 0.0;
    scene
}

/// A liquid that fills a periodic box cannot relieve a uniform compression;
/// the one-sided Jacobi solve chased it and blew up at t ≈ 0.05 s. The
/// two-sided, zero-mean solve follows the exact decay while the particles
/// are still ordered.
#[test]
fn taylor_green_follows_the_exact_energy_decay_over_its_first_fifth_of_a_second() {
    let mut solver = Solver::new(taylor_green(40)).unwrap();
    let e0 = solver.energies().0;
    let mut worst = 0.0f64;
    while solver.time() < 0.2 {
        let stats = solver.step().unwrap_or_else(|e| panic!("{e}"));
        let exact = (-16.0 * std::f64::consts::PI.powi(2) / 100.0 * stats.time).exp();
        worst = worst.max((stats.kinetic_energy / e0 / exact - 1.0).abs());
        // Measured: 0.1 % at 0.1 s, 1.4 % at the last step (0.21 s), the
        // energy falling ever faster below the exact decay as the particles
        // lose their order; reference exp(−16π² t/Re).
        assert!(
            worst < 0.02,
            "t = {:.3} s: E/E0 off the exact decay by {worst:.4}",
            stats.time
        );
    }
}

/// The conjugate-gradient solve's dot products are summed in fixed chunks:
/// 1 and 2 threads give the same bits (2500 particles: two chunks).
#[test]
fn the_enclosed_solve_is_bit_identical_for_1_and_2_threads() {
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut solver = Solver::new(taylor_green(50)).unwrap();
            let mut iterations = Vec::new();
            for _ in 0..12 {
                let s = solver.step().unwrap();
                assert!(s.divergence_iterations >= 2);
                iterations.push((
                    s.divergence_iterations,
                    s.divergence_error.to_bits(),
                    s.density_iterations,
                    s.density_error.to_bits(),
                ));
            }
            (state_bits(&solver), iterations)
        })
    };
    let (one, two) = (run_with(1), run_with(2));
    assert!(one == two, "1 and 2 threads differ");
}

/// The transport velocity shifts DFSPH's particles too (a positions-only
/// correction): the same vortex with a background pressure ends elsewhere,
/// and stays finite.
#[test]
fn the_transport_velocity_shifts_dfsph_particles() {
    let run = |background: f32| {
        let mut scene = taylor_green(20);
        scene.fluid.transport_pressure = background;
        let mut solver = Solver::new(scene).unwrap();
        for _ in 0..10 {
            solver.step().unwrap_or_else(|e| panic!("{e}"));
        }
        solver.particles().positions().to_vec()
    };
    let (plain, shifted) = (run(0.0), run(1e3));
    let moved = plain
        .iter()
        .zip(&shifted)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert!(moved > 0.0 && moved.is_finite(), "largest shift {moved}");
}

/// The scene's own background pressure (`ρ0 c0²`, set for WCSPH's acoustic
/// steps) moves DFSPH's particles as far per second as WCSPH's, in
/// sub-steps of the acoustic length that follow the particles: measured,
/// the 40² vortex ends 1 s at 0.88 of the exact energy `exp(−16π² t/Re)`
/// (sub-steps on the step's first positions 0.86); WCSPH's shift once per
/// DFSPH step left 0.69, none 0.62, and the background pressure applied
/// once per step unscaled blew up at step 4.
#[test]
fn the_transport_velocity_keeps_up_with_the_flow_per_second() {
    let scene = dfsph(scene::taylor_green(100.0, 40));
    assert!(scene.fluid.transport_pressure > 1e4);
    let mut solver = Solver::new(scene).unwrap();
    let e0 = solver.energies().0;
    let mut last = (0.0, 1.0);
    while solver.time() < 1.0 {
        let stats = solver.step().unwrap_or_else(|e| panic!("{e}"));
        last = (stats.time, stats.kinetic_energy / e0);
    }
    let exact = (-16.0 * std::f64::consts::PI.powi(2) / 100.0 * last.0).exp();
    let kept = last.1 / exact;
    assert!(
        (0.8..1.05).contains(&kept),
        "t = {:.3} s: E/E0 = {:.4} is {kept:.3} of the exact decay",
        last.0,
        last.1
    );
}

/// A liquid allowed to pull among walls is not what DFSPH solves (it only
/// pushes there): the solver says so instead of ignoring the setting.
#[test]
fn tension_among_walls_is_reported_as_unsupported() {
    let warned = |clamp: bool| {
        let mut scene = small_dam_break();
        scene.fluid.clamp_negative_pressure = clamp;
        let solver = Solver::new(scene).unwrap();
        solver
            .warnings()
            .iter()
            .any(|w| w.contains("fluid.clamp_negative_pressure = false"))
    };
    assert!(warned(false));
    assert!(!warned(true));
    // Without walls (the periodic vortex) the two-sided solve runs: no warning.
    let solver = Solver::new(taylor_green(20)).unwrap();
    assert!(
        solver
            .warnings()
            .iter()
            .all(|w| !w.contains("clamp_negative_pressure"))
    );
}

/// From rest the step is the start-up limit `√(η dx/|g|)` (η the density
/// tolerance): the body force moves a particle by at most η of a spacing in a
/// step while the solves build the column's pressure, and no later step is
/// longer (at dx = 0.05 m the particle speed never binds before it).
#[test]
fn a_column_at_rest_starts_with_the_start_up_step() {
    let scene = small_dam_break();
    let (eta, dx, g) = (
        scene.fluid.dfsph.density_tolerance,
        scene.fluid.particle_spacing,
        scene.fluid.gravity.length(),
    );
    let mut solver = Solver::new(scene).unwrap();
    let first = solver.step().unwrap();
    let expected = (eta * dx / g).sqrt();
    assert_eq!(first.limit, TimeStepLimit::Force);
    assert!(
        (first.dt - expected).abs() <= 1e-6 * expected,
        "{} against {expected}",
        first.dt
    );
    for _ in 0..100 {
        let stats = solver.step().unwrap();
        assert!(stats.dt <= expected * (1.0 + 1e-6), "{stats:?}");
    }
}

/// The divergence solve stops at its tolerance counted per step: the error it
/// reports is the mean compression rate times the step estimate, at most
/// `divergence_tolerance` whenever it stopped before its cap; a much finer
/// tolerance takes more iterations.
#[test]
fn the_divergence_tolerance_is_a_change_per_step() {
    let iterations = |tolerance: f32| {
        let mut scene = small_dam_break();
        scene.fluid.dfsph.divergence_tolerance = tolerance;
        let max = scene.fluid.dfsph.max_iterations;
        let mut solver = Solver::new(scene).unwrap();
        let mut total = 0u64;
        for _ in 0..60 {
            let stats = solver.step().unwrap();
            if stats.divergence_iterations < max {
                assert!(
                    stats.divergence_error <= tolerance,
                    "{} > {tolerance}",
                    stats.divergence_error
                );
            }
            total += u64::from(stats.divergence_iterations);
        }
        total
    };
    let (coarse, fine) = (iterations(1e-4), iterations(1e-6));
    assert!(fine > coarse, "{fine} ≤ {coarse}");
}

/// RMS speed over all particles (m/s).
fn rms_speed(solver: &Solver) -> f32 {
    let v = solver.particles().velocities();
    (v.iter().map(|v| v.length_squared()).sum::<f32>() / v.len() as f32).sqrt()
}

/// A tank at rest with no artificial viscosity stays calm: the dummy layers
/// carry the Shepard average of the fluid's κ. Mirroring each fluid
/// particle's own κ onto them instead pumped energy in: the same tank held an
/// RMS speed of 6.5 cm/s with the artificial viscosity and splashed to the lid
/// (40 J/m, about 0.5 m/s) within 2 s without it. Measured with the
/// extrapolated κ: 2.5 cm/s at 3 s; the tolerance is twice that.
#[test]
fn a_tank_without_artificial_viscosity_stays_calm() {
    let mut scene = dfsph(scene::hydrostatic_tank(0.5, 0.5, 0.025));
    scene.fluid.artificial_viscosity = 0.0;
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 3.0);
    let speed = rms_speed(&solver);
    let top = solver
        .particles()
        .positions()
        .iter()
        .map(|x| x.y)
        .fold(f32::NEG_INFINITY, f32::max);
    assert!(speed < 0.05, "RMS speed {speed} m/s at 3 s (≤ 0.05)");
    assert!(
        top < 0.5,
        "highest particle at {top} m (the surface sits at 0.49 m)"
    );
}

/// A sealed channel (no free surface) solves for the deviations from its mean
/// density: the Poiseuille start-up stays on the series solution to 1 s.
/// Against the plain sources its summation density crept up and the centre
/// ran 19 % slow at 1 s; measured now: 0.3 % RMS of u_max (the tolerance, as
/// in the validation case, is 5 %).
#[test]
fn a_sealed_channel_follows_the_poiseuille_start_up() {
    let (width, force, nu) = (1e-3f64, 2e-4f64, 1e-6f64);
    let rows = 20usize;
    let dx = (width / rows as f64) as f32;
    let mut solver = Solver::new(dfsph(scene::poiseuille(dx))).unwrap();
    run(&mut solver, 1.0);
    let t = solver.time();
    let exact = |y: f64| {
        let steady = force / (2.0 * nu) * y * (width - y);
        let transient: f64 = (0..100)
            .map(|k| f64::from(2 * k + 1))
            .map(|n| {
                4.0 * force * width * width / (nu * std::f64::consts::PI.powi(3) * n.powi(3))
                    * (n * std::f64::consts::PI * y / width).sin()
                    * (-n * n * std::f64::consts::PI.powi(2) * nu * t / (width * width)).exp()
            })
            .sum();
        steady - transient
    };
    let u_max = force * width * width / (8.0 * nu);
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); rows];
    let particles = solver.particles();
    for (x, v) in particles.positions().iter().zip(particles.velocities()) {
        let row = (f64::from(x.y) / f64::from(dx)).floor();
        if (0.0..rows as f64).contains(&row) {
            let s = &mut sums[row as usize];
            s.0 += f64::from(x.y);
            s.1 += f64::from(v.x);
            s.2 += 1;
        }
    }
    let squares: f64 = sums
        .iter()
        .filter(|s| s.2 > 0)
        .map(|&(y, u, n)| {
            let (y, u) = (y / n as f64, u / n as f64);
            ((u - exact(y)) / u_max).powi(2)
        })
        .sum();
    let error = (squares / rows as f64).sqrt();
    assert!(
        error < 0.05,
        "RMS(u − u_exact)/u_max = {error} at t = {t} s (≤ 0.05)"
    );
}

/// A closed 0.4 m box filled with water at spacing `dx` under DFSPH with
/// `solve`, no gravity, c0 = 10 m/s, pull allowed, each particle at
/// `velocity(x − centre)`.
fn closed_box(name: &str, solve: DfsphSolve, dx: f32, velocity: fn(Vec2) -> Vec2) -> Scene {
    use sph_solver::boundary::{FluidSide, Wall};
    let (min, max) = (Vec2::ZERO, Vec2::new(0.4, 0.4));
    let mut fluid = sph_solver::FluidParameters::water(dx);
    fluid.gravity = Vec2::ZERO;
    fluid.sound_speed = 10.0;
    fluid.scheme = FluidScheme::Dfsph;
    fluid.clamp_negative_pressure = false;
    fluid.dfsph.solve = solve;
    let domain = sph_solver::Domain {
        min: min - Vec2::splat(4.0 * dx),
        max: max + Vec2::splat(4.0 * dx),
        periodic: sph_solver::Periodic::default(),
    };
    let mut scene = Scene::empty(name, fluid, domain);
    let centre = 0.5 * (min + max);
    scene.fill(min, max, |_| true, |x| velocity(x - centre));
    scene
        .walls
        .push(Wall::rectangle(min, max, FluidSide::Inside));
    scene
}

/// Runs `steps` steps of `scene`.
fn run_steps(scene: Scene, steps: usize) -> Solver {
    let mut solver = Solver::new(scene).unwrap();
    for _ in 0..steps {
        solver.step().unwrap_or_else(|e| panic!("{e}"));
    }
    solver
}

/// The closed box of [`closed_box`] with every particle given a uniform
/// expansion `v = rate (x − centre)` (0.1 m/s at the walls), run `steps`
/// steps: no motion of a filled container can take the expansion, so the
/// solves must take it back.
fn expanded_box(solve: DfsphSolve, steps: usize, dx: f32) -> Solver {
    let mut scene = closed_box("expanded_box", solve, dx, |r| 0.5 * r);
    scene.expected_speed = 0.1;
    run_steps(scene, steps)
}

/// The largest `ρ/ρ0 − 1` of the closed box of [`closed_box`] at rest, its
/// middle particle pushed 0.3 dx towards its right-hand neighbour, after
/// `steps` steps of the confined solve with density relaxation
/// `relaxation` (the densities a step reports are those it started from).
fn squeezed_box_error(relaxation: f32, steps: usize) -> f32 {
    let dx = 0.02;
    let mut scene = closed_box("squeezed_box", DfsphSolve::Confined, dx, |_| Vec2::ZERO);
    scene.fluid.dfsph.density_relaxation = relaxation;
    scene.fluid.time_step = sph_solver::TimeStep::adaptive(1e-3);
    let centre = Vec2::splat(0.2);
    let middle = (0..scene.positions.len())
        .min_by(|&a, &b| {
            let (da, db) = (
                scene.positions[a].distance(centre),
                scene.positions[b].distance(centre),
            );
            da.total_cmp(&db)
        })
        .unwrap();
    scene.positions[middle].x += 0.3 * dx;
    let solver = run_steps(scene, steps);
    let p = solver.particles();
    p.densities()
        .iter()
        .fold(0.0f32, |m, d| m.max(d / 1000.0 - 1.0))
}

/// The density solve asks a particle to lose the fraction β
/// (`density_relaxation`) of its density error in a step: β = 1 removes most
/// of a local 13 % compression in one step (measured: 17 % of it left, the
/// solve stopping on its mean error), β = 0.25 leaves about three quarters
/// (measured 78 %) after one step and 0.75¹⁰ ≈ 6 % after ten (measured 6.5 %).
#[test]
fn a_relaxed_density_solve_removes_an_error_over_steps() {
    let initial = squeezed_box_error(1.0, 1);
    assert!(initial > 0.05, "the squeeze compresses: {initial}");
    let full = squeezed_box_error(1.0, 2) / initial;
    let relaxed = squeezed_box_error(0.25, 2) / initial;
    let later = squeezed_box_error(0.25, 11) / initial;
    assert!(full < 0.3, "β = 1: {full} of the error left after a step");
    assert!(
        (0.6..0.9).contains(&relaxed),
        "β = 0.25: {relaxed} of the error left after a step"
    );
    assert!(
        later < 0.15,
        "β = 0.25: {later} of the error left after ten steps"
    );
}

/// The largest `|ρ/ρ0 − 1|` and the largest speed.
fn density_error_and_speed(solver: &Solver) -> (f32, f32) {
    let p = solver.particles();
    let error = p
        .densities()
        .iter()
        .fold(0.0f32, |m, d| m.max((d / 1000.0 - 1.0).abs()));
    let speed = p.velocities().iter().fold(0.0f32, |m, v| m.max(v.length()));
    (error, speed)
}

/// A confined liquid ([`DfsphSolve::Confined`]: it fills its container and
/// may pull) takes back an expansion its walls forbid and keeps its density;
/// the open solve, which only pushes among walls, lets the box's middle
/// thin out (measured after 5 steps: confined 0.10 %, open 0.86 %).
#[test]
fn a_confined_liquid_takes_back_an_expansion_its_walls_forbid() {
    let (confined, _) = density_error_and_speed(&expanded_box(DfsphSolve::Confined, 5, 0.02));
    let (open, _) = density_error_and_speed(&expanded_box(DfsphSolve::Open, 5, 0.02));
    assert!(
        confined < 2e-3,
        "confined: largest density error {confined}"
    );
    assert!(open > 5e-3, "open: largest density error {open}");
}

/// The confined solve keeps a closed box bounded over 5 s (500 steps of
/// 10 ms): its largest speed stays under half the initial 0.1 m/s
/// (measured 0.015 m/s, density within 0.01 %; the open solve settles to
/// 0.0013 m/s: the confined liquid keeps a slow stirring, docs/physics.md).
#[test]
fn a_confined_liquid_stays_bounded_in_a_closed_box() {
    let solver = expanded_box(DfsphSolve::Confined, 500, 0.02);
    let (error, speed) = density_error_and_speed(&solver);
    assert!(
        (solver.time() - 5.0).abs() < 1e-3,
        "t = {} s",
        solver.time()
    );
    assert!(speed < 0.05, "largest speed {speed} m/s after 5 s");
    assert!(error < 5e-3, "largest density error {error} after 5 s");
}

/// The confined solve (BiCGSTAB, the held extrapolation) gives the same bits
/// for 1 and 2 threads. The box is 50 × 50 particles, more than one chunk,
/// so the chunked dot products and passes split across both threads.
#[test]
fn the_confined_solve_is_bit_identical_for_1_and_2_threads() {
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| state_bits(&expanded_box(DfsphSolve::Confined, 20, 0.008)))
    };
    assert!(run_with(1) == run_with(2), "1 and 2 threads differ");
}

/// The largest `|ρ/ρ0 − 1|` of the bottom held row of an inflow buffer
/// after `steps` steps of the confined solve: the closed box of
/// [`closed_box`] at rest, an open inflow across its top at zero velocity
/// (its buffer, h = 2 dx deep, holds the top two rows) and the free
/// particles in the 2 h below the buffer moved by up to 0.15 dx each way
/// (a fixed pseudo-random pattern), so that the row next to the buffer is
/// out of order as the blood below a heart's inflow is.
fn jittered_buffer_error(steps: usize) -> f32 {
    use sph_solver::Inflow;
    let dx = 0.02;
    let mut scene = closed_box("jittered_buffer", DfsphSolve::Confined, dx, |_| Vec2::ZERO);
    scene.fluid.time_step = sph_solver::TimeStep::adaptive(1e-3);
    let h = scene.fluid.support_radius();
    let line = 0.4 - 0.25 * dx;
    let mut seed = 12345u32;
    let mut jitter = || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        0.15 * dx * ((seed >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0)
    };
    for x in scene.positions.iter_mut() {
        if (line - 3.0 * h..line - h).contains(&x.y) {
            *x += Vec2::new(jitter(), jitter());
        }
    }
    // Laid right to left: with no velocity its buffer is on its left, below.
    scene.inflows.push(Inflow::new(
        Vec2::new(0.4, line),
        Vec2::new(0.0, line),
        Vec2::new(0.0, -1e-3),
    ));
    let mut solver = Solver::new(scene).unwrap();
    solver.inflows_mut()[0].velocity = Vec2::ZERO;
    for _ in 0..steps {
        solver.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let p = solver.particles();
    p.positions()
        .iter()
        .zip(p.densities())
        .filter(|(x, _)| (x.y - (line - 1.25 * dx)).abs() < 0.1 * dx)
        .fold(0.0f32, |m, (_, d)| m.max((d / 1000.0 - 1.0).abs()))
}

/// An inflow buffer's row next to the free liquid is a row of the confined
/// density solve: the free particles below move until it meets ρ0, so a row
/// leaves the buffer at the density it should have. Measured (the row asks
/// for 5 % of its error a step): the jittered row's error falls from 4.4 %
/// to 1.35 % in 60 steps; held as a plain boundary, with no buffer rows, it
/// grew to 5.2 % as the free liquid below settled.
#[test]
fn an_inflow_buffer_row_is_brought_to_the_rest_density() {
    let initial = jittered_buffer_error(1);
    let later = jittered_buffer_error(61);
    assert!(initial > 0.01, "the jitter disturbs the row: {initial}");
    assert!(
        later < 0.5 * initial,
        "the row's error after 60 steps: {later} (from {initial})"
    );
}

/// A lone particle heading up and to the right into an empty, impermeable
/// hold, pressed into it by gravity pointing up (as the heart's blood is
/// pressed into a shut valve's plug), under `scheme`, for 0.1 s: where it
/// ends, and when.
fn kept_out_of_a_hold(scheme: FluidScheme) -> (Vec2, f64) {
    let dx = 0.02;
    let mut fluid = sph_solver::FluidParameters::water(dx);
    fluid.gravity = Vec2::new(0.0, 9.81);
    fluid.scheme = scheme;
    let domain = sph_solver::Domain {
        min: Vec2::splat(-0.5),
        max: Vec2::splat(0.5),
        periodic: sph_solver::Periodic::default(),
    };
    let mut scene = Scene::empty("kept_out", fluid, domain);
    scene.positions.push(Vec2::new(-0.3, -0.1 * dx));
    scene.velocities.push(Vec2::new(1.0, 0.5));
    scene.expected_speed = 1.2;
    let hold = sph_solver::Hold::still(Vec2::new(-0.4, 0.0), Vec2::new(0.4, 0.3));
    scene.holds.push(hold);
    let mut solver = Solver::new(scene).unwrap();
    while solver.time() < 0.1 {
        solver.step().unwrap_or_else(|e| panic!("{e}"));
        let x = solver.particles().positions()[0];
        assert!(!hold.contains(x), "{scheme:?}: inside the hold at {x}");
    }
    (solver.particles().positions()[0], solver.time())
}

/// A particle kept out of an impermeable hold slides along the face under
/// DFSPH, whose density solve counts on every particle moving by its
/// velocity, and is stopped where it was under WCSPH (docs/physics.md,
/// holds; in the heart a particle put back whole beside the aortic plug
/// kept 1.9 m/s along the face without moving, docs/heart.md §8).
#[test]
fn a_particle_kept_out_of_a_hold_slides_along_it_under_dfsph() {
    // 1 m/s along the face from x = −0.3 m; it reaches the face (0.2 mm
    // up at 0.5 m/s) in the first step or two.
    let (slid, t) = kept_out_of_a_hold(FluidScheme::Dfsph);
    let along = -0.3 + t as f32;
    assert!(
        (slid.x - along).abs() < 0.005 && slid.y < 0.0,
        "DFSPH: slid to {slid} by {t} s (free: x = {along})"
    );
    let (stopped, _) = kept_out_of_a_hold(FluidScheme::Wcsph);
    assert!(
        stopped.x < -0.29 && stopped.y < 0.0,
        "WCSPH: stopped at {stopped}"
    );
}
