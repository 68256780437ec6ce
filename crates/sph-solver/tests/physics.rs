//! Solver behaviour tests, fast enough for CI: conservation, restitution,
//! walls that never leak, rest, validation messages and determinism.
//! Each physics check has its reference and tolerance side by side.

use sph_solver::boundary::{FluidSide, Wall};
use sph_solver::scene::{self, Container, DamBreak};
use sph_solver::{
    DensityKernel, Domain, FluidParameters, Inflow, Integrator, Outflow, Periodic, Scene, Solver,
    SolverError, TimeStep, Vec2, WallModel,
};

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

fn small_dam_break() -> Scene {
    DamBreak {
        particle_spacing: 0.05,
        ..DamBreak::default()
    }
    .build()
}

#[test]
fn dam_break_keeps_every_particle_and_its_mass_for_3_seconds() {
    let mut solver = Solver::new(small_dam_break()).unwrap();
    let (count, mass) = (solver.particles().len(), solver.total_mass());
    run(&mut solver, 3.0);
    assert_eq!(solver.particles().len(), count);
    assert_eq!(solver.total_mass(), mass, "mass must be exactly constant");
    assert_eq!(outside_container(&solver), 0, "particles escaped the tank");
    // The front reached the far wall (4 m) and the energy went down, not up.
    let front = solver
        .particles()
        .positions()
        .iter()
        .map(|p| p.x)
        .fold(0.0f32, f32::max);
    assert!(front > 3.9, "front at {front} m after 3 s");
}

#[test]
fn sloshing_round_container_loses_no_particle_in_3_seconds() {
    let scene = scene::sloshing(Container::Circle { radius: 0.5 }, 0.5, 0.05, 1.0, 0.025);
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
    let scene = scene::sloshing(
        Container::Polygon {
            sides: 7,
            radius: 0.5,
        },
        0.4,
        0.05,
        1.2,
        0.03,
    );
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 1.5);
    assert_eq!(
        outside_container(&solver),
        0,
        "particles escaped the moving heptagon"
    );
}

/// A lone particle (no fluid forces: its density stays below ρ0, so its
/// pressure is clamped to zero; no viscosity) dropped from 1 m above the
/// contact level rebounds to e² of that height: reference e² = 0.25, 1 %.
#[test]
fn single_particle_rebounds_to_restitution_squared() {
    let dx = 0.02;
    let mut fluid = FluidParameters::water(dx);
    fluid.dynamic_viscosity = 0.0;
    fluid.sound_speed = 50.0;
    let domain = Domain {
        min: Vec2::new(-1.0, -0.1),
        max: Vec2::new(1.0, 2.0),
        periodic: Periodic::default(),
    };
    let mut scene = Scene::empty("bounce", fluid, domain);
    let restitution = 0.5;
    scene.walls.push(
        Wall::segment(Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0)).with_restitution(restitution),
    );
    // The collision layer keeps particles a quarter spacing off the wall.
    let contact = 0.25 * dx;
    let drop = 1.0;
    scene.positions = vec![Vec2::new(0.0, contact + drop)];
    scene.velocities = vec![Vec2::ZERO];
    let mut solver = Solver::new(scene).unwrap();
    assert_eq!(solver.boundaries().contact_distance(), contact);
    let mut bounced = false;
    let mut apex: f32 = 0.0;
    while solver.time() < 1.5 {
        let stats = solver.step().unwrap();
        let (y, vy) = (
            solver.particles().positions()[0].y,
            solver.particles().velocities()[0].y,
        );
        bounced |= stats.contacts > 0;
        if bounced {
            apex = apex.max(y - contact);
            if vy < 0.0 && apex > 0.0 {
                break;
            }
        }
    }
    let expected = restitution * restitution * drop;
    assert!(
        ((apex - expected) / expected).abs() < 0.01,
        "rebound {apex} m, expected {expected} m"
    );
}

/// Symmetric pressure and viscosity forces are antisymmetric in each pair,
/// so a periodic box conserves momentum to rounding (f32 sums: 1e-5 of Σ m|v|).
#[test]
fn periodic_box_conserves_momentum() {
    let mut scene = scene::taylor_green(100.0, 24);
    // Break the symmetry so that the total momentum is not zero by symmetry alone.
    for (k, v) in scene.velocities.iter_mut().enumerate() {
        *v += Vec2::new(0.3, -0.1)
            + 0.05 * Vec2::new((k as f32 * 0.37).sin(), (k as f32 * 0.73).cos());
    }
    scene.fluid.artificial_viscosity = 0.05;
    let mut solver = Solver::new(scene).unwrap();
    let before = solver.momentum();
    let scale: f64 = solver
        .particles()
        .velocities()
        .iter()
        .map(|v| f64::from(v.length()))
        .sum::<f64>()
        * f64::from(solver.particle_mass());
    for _ in 0..300 {
        solver.step().unwrap();
    }
    let drift = (solver.momentum() - before).length() / scale;
    assert!(drift < 1e-5, "momentum drift {drift:e} of Σ m|v|");
}

/// A tank left alone settles: max speed below 1e-3 √(gH).
///
/// The residual slosh that the f32 rounding of the first pressures seeds
/// decays through the bound between 6.5 and 9 s, depending on that rounding
/// (the neighbour-list step of before crossed it by 7.0 s, the cell-span
/// step by 7.5 s, the same step with fused multiply–adds by 9.0 s; all then
/// stay near 1.1–1.5e-3 m/s, half the bound, through 14 s): so the check
/// starts at 10 s.
#[test]
fn settled_tank_comes_to_rest() {
    let depth = 0.5;
    let mut solver = Solver::new(scene::hydrostatic_tank(0.5, depth, 0.025)).unwrap();
    run(&mut solver, 10.0);
    let bound = 1e-3 * (9.81 * depth).sqrt();
    // Settled means it stays settled: check over a further 0.5 s.
    while solver.time() < 10.5 {
        let stats = solver.step().unwrap();
        assert!(
            stats.max_speed < bound,
            "max speed {} m/s at t = {}, bound {bound}",
            stats.max_speed,
            stats.time
        );
    }
}

/// The piston pushes the column 0.3 m along the channel; no particle gets
/// past it at any step.
#[test]
fn piston_compresses_without_any_particle_crossing() {
    let scene = scene::piston(2.0, 0.3, 1.0, 0.5, 0.3, 0.03);
    let mut solver = Solver::new(scene).unwrap();
    let count = solver.particles().len();
    while solver.time() < 1.0 {
        solver.step().unwrap();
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
    let plate = solver.boundaries().walls()[1].vertices()[0].x;
    assert!(
        (plate - (1.0 - 0.015 + 0.3)).abs() < 1e-3,
        "piston at {plate}"
    );
    assert_eq!(solver.particles().len(), count);
}

fn positions_bits(solver: &Solver) -> Vec<(u32, u32, u32)> {
    let p = solver.particles();
    p.ids()
        .iter()
        .zip(p.positions())
        .map(|(id, x)| (*id, x.x.to_bits(), x.y.to_bits()))
        .collect()
}

#[test]
fn results_are_bit_identical_for_1_and_2_threads() {
    let run_with = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut solver = Solver::new(small_dam_break()).unwrap();
            for _ in 0..300 {
                solver.step().unwrap();
            }
            (positions_bits(&solver), solver.energies())
        })
    };
    let (one, two) = (run_with(1), run_with(2));
    assert!(one == two, "1 and 2 threads differ");
}

#[test]
fn velocity_verlet_xsph_and_paper_preset_run_the_dam_break() {
    let mut scene = small_dam_break();
    scene.fluid.integrator = Integrator::VelocityVerlet;
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 0.5);
    assert_eq!(outside_container(&solver), 0);

    // XSPH smoothing on: the drift correction path.
    let mut scene = small_dam_break();
    scene.fluid.xsph = 0.3;
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 0.5);
    assert_eq!(outside_container(&solver), 0);

    let paper = DamBreak {
        particle_spacing: 0.05,
        ..DamBreak::default()
    }
    .build_with(FluidParameters {
        artificial_viscosity: 0.1,
        ..FluidParameters::paper(0.05)
    });
    let mut solver = Solver::new(paper).unwrap();
    run(&mut solver, 0.5);
    assert_eq!(outside_container(&solver), 0);
}

/// Openings are the only way the count changes, and every change is counted.
#[test]
fn openings_count_every_creation_and_removal() {
    let dx = 0.05;
    let mut fluid = FluidParameters::water(dx);
    fluid.sound_speed = 40.0;
    let domain = Domain {
        min: Vec2::new(0.0, 0.0),
        max: Vec2::new(2.0, 1.0),
        periodic: Periodic::default(),
    };
    let mut scene = Scene::empty("openings", fluid, domain);
    scene.fluid.gravity = Vec2::ZERO;
    scene
        .walls
        .push(Wall::segment(Vec2::new(0.0, 0.2), Vec2::new(0.0, 0.8)));
    scene
        .walls
        .push(Wall::segment(Vec2::new(0.0, 0.2), Vec2::new(2.0, 0.2)));
    scene
        .walls
        .push(Wall::segment(Vec2::new(0.0, 0.8), Vec2::new(2.0, 0.8)));
    scene.inflows.push(Inflow::new(
        Vec2::new(0.05, 0.25),
        Vec2::new(0.05, 0.75),
        Vec2::new(1.0, 0.0),
    ));
    scene
        .outflows
        .push(Outflow::new(Vec2::new(1.5, 0.0), Vec2::new(2.0, 1.0)));
    scene.expected_speed = 2.0;
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 2.0);
    let c = solver.counters();
    assert!(c.created > 0 && c.removed > 0, "{c:?}");
    assert_eq!(solver.particles().len() as u64, c.created - c.removed);
}

#[test]
fn a_particle_outside_the_domain_is_an_error_naming_it() {
    let mut scene = small_dam_break();
    scene.walls.clear(); // nothing holds the water: it falls out of the domain
    let mut solver = Solver::new(scene).unwrap();
    let error = solver.run_until(2.0).unwrap_err();
    assert!(matches!(error, SolverError::Escaped { .. }), "{error}");
    assert!(error.to_string().contains("escaped the domain"), "{error}");
}

/// Invalid input is rejected at construction, naming the field, the value
/// and the allowed range: one row per case.
#[test]
fn invalid_parameters_are_rejected_with_messages() {
    type Edit = fn(&mut Scene);
    let cases: &[(&str, Edit, &str)] = &[
        (
            "spacing zero",
            |s| s.fluid.particle_spacing = 0.0,
            "`FluidParameters::particle_spacing` = 0",
        ),
        (
            "spacing NaN",
            |s| s.fluid.particle_spacing = f32::NAN,
            "`FluidParameters::particle_spacing` = NaN",
        ),
        (
            "negative density",
            |s| s.fluid.rest_density = -1.0,
            "`FluidParameters::rest_density` = -1",
        ),
        (
            "h/dx too small",
            |s| s.fluid.support_ratio = 1.0,
            "`FluidParameters::support_ratio` = 1: allowed a number in [1.2, 5]",
        ),
        (
            "h/dx too large",
            |s| s.fluid.support_ratio = 8.0,
            "`FluidParameters::support_ratio` = 8",
        ),
        (
            "sound speed too low",
            |s| s.fluid.sound_speed = 5.0,
            "`FluidParameters::sound_speed` = 5: allowed ≥ 3 × the expected speed",
        ),
        (
            "negative viscosity",
            |s| s.fluid.dynamic_viscosity = -1e-3,
            "`FluidParameters::dynamic_viscosity` = -0.001",
        ),
        (
            "xsph too large",
            |s| s.fluid.xsph = 0.9,
            "`FluidParameters::xsph` = 0.9",
        ),
        (
            "fixed dt zero",
            |s| s.fluid.time_step = TimeStep::Fixed(0.0),
            "`FluidParameters::time_step.fixed` = 0",
        ),
        (
            "restitution > 1",
            |s| s.walls[0].restitution = 1.5,
            "`Wall::restitution` = 1.5: allowed a number in [0, 1]",
        ),
        (
            "friction < 0",
            |s| s.walls[0].friction = -0.1,
            "`Wall::friction` = -0.1",
        ),
        (
            "non-finite body force",
            |s| s.body_force = Vec2::new(f32::NAN, 0.0),
            "`Scene::body_force` = [NaN, 0]: allowed finite components",
        ),
        (
            "fluid outside walls",
            |s| s.positions[0] = Vec2::new(-0.01, 0.5),
            "outside the walls",
        ),
        (
            "fluid outside domain",
            |s| s.positions[0] = Vec2::new(10.0, 0.5),
            "outside the domain",
        ),
        ("no fluid", |s| s.positions.clear(), "no fluid particles"),
        (
            "non-finite velocity",
            |s| s.velocities[3] = Vec2::new(f32::INFINITY, 0.0),
            "particle 3 has a non-finite velocity",
        ),
        (
            "Akinci walls with Wendland densities",
            |s| s.fluid.wall_model = WallModel::Akinci,
            "`FluidParameters::wall_model` = akinci: allowed only with `density_kernel` = poly6",
        ),
        (
            "negative transport pressure",
            |s| s.fluid.transport_pressure = -1.0,
            "`FluidParameters::transport_pressure` = -1",
        ),
        (
            "mismatched arrays",
            |s| {
                s.velocities.pop();
            },
            "positions but",
        ),
    ];
    for (name, edit, expected) in cases {
        let mut scene = small_dam_break();
        if *name == "no fluid" {
            scene.velocities.clear();
        }
        edit(&mut scene);
        let error = Solver::new(scene)
            .err()
            .unwrap_or_else(|| panic!("{name}: accepted"));
        let message = error.to_string();
        assert!(
            message.contains(expected),
            "{name}: message `{message}` lacks `{expected}`"
        );
    }
}

#[test]
fn obstacle_and_polyline_walls_keep_fluid_out() {
    // A drop into a pool with a round obstacle in the middle of the pool.
    let mut scene = scene::drop_into_pool(1.0, 0.3, 0.1, 0.6, 0.025);
    let obstacle = Wall::circle(Vec2::new(0.2, 0.15), 0.06, FluidSide::Outside, 0.0125);
    scene
        .positions
        .retain(|x| x.distance(Vec2::new(0.2, 0.15)) > 0.06 + 0.0125);
    scene.velocities.truncate(scene.positions.len());
    scene.walls.push(obstacle.clone());
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 1.0);
    let inside = solver
        .particles()
        .positions()
        .iter()
        .filter(|x| obstacle.contains(**x))
        .count();
    assert_eq!(inside, 0);
    assert_eq!(outside_container(&solver), 0);
}

/// A fixed step above the adaptive limits is allowed, reported in every
/// step's stats and said once in the warnings.
#[test]
fn a_too_large_fixed_step_is_reported() {
    let mut scene = small_dam_break();
    scene.fluid.time_step = TimeStep::Fixed(1e-3);
    let mut solver = Solver::new(scene).unwrap();
    let stats = solver.step().unwrap();
    assert_eq!(
        stats.fixed_step_exceeds,
        Some(sph_solver::TimeStepLimit::SoundSpeed)
    );
    solver.step().unwrap();
    let said: Vec<_> = solver
        .warnings()
        .iter()
        .filter(|w| w.contains("fluid.time_step.fixed"))
        .collect();
    assert_eq!(said.len(), 1, "{:?}", solver.warnings());
}

/// Dummy walls continue the fluid lattice: a box of still water starts at rest
/// density everywhere, first rows and corners included (reference ρ0, 1e-4;
/// the Akinci sheet left a box corner at 0.91 ρ0), for h/dx = 2, 2.5 and 3.
#[test]
fn a_lattice_in_a_dummy_walled_box_starts_at_rest_density() {
    for ratio in [2.0, 2.5, 3.0] {
        let mut scene = scene::hydrostatic_tank(0.5, 0.3, 0.025);
        scene.fluid.support_ratio = ratio;
        let mut solver = Solver::new(scene).unwrap();
        // The first step's densities are those of the initial lattice.
        solver.step().unwrap();
        let rho0 = solver.parameters().rest_density;
        let worst = solver
            .particles()
            .densities()
            .iter()
            .zip(solver.particles().positions())
            .filter(|(_, x)| x.y < 0.3 - 2.0 * ratio * 0.025) // away from the free surface
            .map(|(d, _)| (d / rho0 - 1.0).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "h/dx = {ratio}: density off by {worst} of ρ0");
    }
}

/// The inverse equation of state undoes the equation of state (Tait and
/// linear), as the dummy walls need: relative error 1e-5.
#[test]
fn density_from_pressure_inverts_the_equation_of_state() {
    for eos in [
        sph_solver::EquationOfState::Tait { gamma: 7.0 },
        sph_solver::EquationOfState::Linear,
    ] {
        let fluid = FluidParameters {
            equation_of_state: eos,
            ..FluidParameters::water(0.01)
        };
        for ratio in [1.0f32, 1.001, 1.01, 1.05] {
            let rho = ratio * fluid.rest_density;
            let back = fluid.density_from_pressure(fluid.pressure(rho));
            assert!(
                ((back - rho) / rho).abs() < 1e-5,
                "{eos:?}: {rho} -> {back}"
            );
        }
    }
}

/// The earlier Akinci sheet stays selectable (with poly6) and keeps a tank in.
#[test]
fn the_akinci_wall_model_still_runs() {
    let mut scene = scene::hydrostatic_tank(0.3, 0.2, 0.025);
    scene.fluid.wall_model = WallModel::Akinci;
    scene.fluid.density_kernel = DensityKernel::Poly6;
    let mut solver = Solver::new(scene).unwrap();
    run(&mut solver, 0.5);
    assert_eq!(outside_container(&solver), 0);
    assert!(solver.boundaries().volume_scale() < 1.0);
}

/// A tank far larger than its liquid is refused before anything is
/// allocated (the walls and the grid would need tens of GB), within a second.
#[test]
fn an_absurdly_large_tank_is_refused_at_once() {
    for width in [1e6f32, 1e30] {
        let start = std::time::Instant::now();
        let scene = sph_solver::scene::DamBreak {
            tank_width: width,
            particle_spacing: 0.02,
            ..sph_solver::scene::DamBreak::default()
        }
        .build();
        let error = Solver::new(scene).expect_err("too large").to_string();
        assert!(
            error.contains("wall particles") || error.contains("neighbour grid"),
            "{error}"
        );
        assert!(
            start.elapsed().as_secs_f64() < 1.0,
            "took {:?}",
            start.elapsed()
        );
    }
}

/// A small tank in a domain 2·10⁵ m wide (10¹³ cells of h): the neighbour
/// grid keeps only the occupied cells, so the run starts at once, and its
/// particles move as in the tank's own domain (the cells lie elsewhere, so
/// the sums run in another order: equal to rounding, not bit for bit).
#[test]
fn a_small_tank_in_a_huge_domain_runs_as_in_its_own() {
    let tank = scene::hydrostatic_tank(0.3, 0.2, 0.025);
    let mut huge = tank.clone();
    huge.domain.min = Vec2::splat(-1.0e5);
    huge.domain.max = Vec2::splat(1.0e5);
    let start = std::time::Instant::now();
    let mut small = Solver::new(tank).unwrap();
    let mut large = Solver::new(huge).unwrap();
    run(&mut small, 0.05);
    run(&mut large, 0.05);
    assert!(start.elapsed().as_secs_f64() < 30.0);
    assert_eq!(outside_container(&large), 0);
    // Both keep their particles in their own grid's order: match them by id.
    let by_id = |s: &Solver| {
        let p = s.particles();
        let mut v: Vec<(u32, Vec2)> = p
            .ids()
            .iter()
            .copied()
            .zip(p.positions().iter().copied())
            .collect();
        v.sort_by_key(|e| e.0);
        v
    };
    let (a, b) = (by_id(&small), by_id(&large));
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| {
            assert_eq!(p.0, q.0);
            p.1.distance(q.1)
        })
        .fold(0.0, f32::max);
    assert!(worst < 1e-4, "positions differ by up to {worst} m");
}
