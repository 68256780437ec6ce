//! Whole GPU runs: the same bits run to run and after a resume, the first
//! steps as the CPU takes them, no particle through a wall, and every scene
//! the backend cannot run refused by name.

mod common;

use common::{by_id, device, gpu, worst};
use sph_gpu::{GpuError, GpuSolver};
use sph_solver::boundary::WallMotion;
use sph_solver::scene::{self, Container, DamBreak};
use sph_solver::{Integrator, Scene, Simulation, Solver, Vec2};

fn dam_break(dx: f32) -> Scene {
    DamBreak {
        particle_spacing: dx,
        ..DamBreak::default()
    }
    .build()
}

#[test]
fn the_same_adapter_gives_the_same_bits() {
    let Some(ctx) = device() else { return };
    let mut a = gpu(dam_break(0.04), ctx.clone());
    let mut b = gpu(dam_break(0.04), ctx);
    for _ in 0..3 {
        a.advance(40).expect("steps");
    }
    for _ in 0..120 {
        b.step().expect("step");
    }
    assert_eq!(a.step_count(), 120);
    assert_eq!(a.time().to_bits(), b.time().to_bits());
    assert_eq!(
        a.snapshot(),
        b.snapshot(),
        "batched and single steps, bit for bit"
    );
}

#[test]
fn a_restored_snapshot_continues_bit_for_bit() {
    let Some(ctx) = device() else { return };
    let mut a = gpu(dam_break(0.04), ctx.clone());
    a.advance(50).expect("steps");
    let snapshot = a.snapshot();
    a.advance(50).expect("steps");
    let mut b = gpu(dam_break(0.04), ctx);
    b.restore(&snapshot).expect("same scene");
    assert_eq!(b.step_count(), 50);
    b.advance(50).expect("steps");
    assert_eq!(a.snapshot(), b.snapshot());
    // A snapshot of another scene does not fit, and changes nothing.
    let other = gpu(dam_break(0.05), b.context().clone()).snapshot();
    let before = b.snapshot();
    assert!(b.restore(&other).is_err());
    assert_eq!(b.snapshot(), before);
}

#[test]
fn the_first_steps_follow_the_cpu() {
    let Some(ctx) = device() else { return };
    let scene = dam_break(0.04);
    let mut cpu = Solver::new(scene.clone()).expect("valid");
    let mut g = gpu(scene, ctx);
    for k in 0..100 {
        let (c, s) = (cpu.step().expect("cpu"), g.step().expect("gpu"));
        assert_eq!(c.limit, s.limit, "step {k}: the same binding limit");
        assert!(
            (c.dt - s.dt).abs() <= 1e-3 * c.dt,
            "step {k}: dt {} on the CPU, {} on the GPU",
            c.dt,
            s.dt
        );
        assert_eq!(c.particle_count, s.particle_count);
    }
    assert!((cpu.time() - g.time()).abs() < 1e-3 * cpu.time());
    let gp = g.snapshot().particles;
    let order = by_id(&gp, cpu.particles());
    let (diff, _) = worst(gp.positions(), cpu.particles().positions(), &order);
    // 100 steps of a breaking column: positions within a thousandth of dx.
    assert!(diff < 0.04 * 1e-3, "positions differ by {diff} m");
}

#[test]
fn sloshing_particles_never_cross_a_wall() {
    let Some(ctx) = device() else { return };
    // A violent drop in a heptagon (a closed polygon with sharp corners):
    // every particle stays inside it.
    let mut scene = scene::sloshing(
        Container::Polygon {
            sides: 7,
            radius: 0.3,
        },
        0.5,
        0.0,
        0.0,
        0.02,
    );
    scene.walls[0] = scene.walls[0].clone().with_motion(WallMotion::Static);
    for v in &mut scene.velocities {
        *v = Vec2::new(3.0, -2.0);
    }
    scene.fluid.sound_speed = 40.0;
    let mut g = gpu(scene, ctx);
    let wall: Vec<Vec2> = g.walls()[0].vertices.to_vec();
    for _ in 0..10 {
        g.advance(60).expect("steps");
        for x in g.particles().positions {
            assert!(
                sph_solver::boundary::geometry::polygon_contains(&wall, *x),
                "a particle at {x} left the container"
            );
        }
    }
}

#[test]
fn what_the_gpu_lacks_is_refused_by_name() {
    let Some(ctx) = device() else { return };
    let refused = |scene: Scene, expect: &str| {
        let host = Solver::new(scene).expect("valid on the CPU");
        match GpuSolver::from_solver(host, ctx.clone()) {
            Err(GpuError::Unsupported { what }) => {
                assert!(what.contains(expect), "`{what}` does not name `{expect}`");
            }
            other => panic!("expected a refusal naming {expect}, got {other:?}"),
        }
    };
    let mut dfsph = dam_break(0.05);
    dfsph.fluid.scheme = sph_solver::FluidScheme::Dfsph;
    refused(dfsph, "dfsph");
    let mut driven = dam_break(0.05);
    driven.walls[0] = driven.walls[0].clone().with_motion(WallMotion::Kinematic);
    refused(driven, "wall 0 driven by the caller");
    let message = GpuError::Unsupported { what: "x".into() }.to_string();
    assert!(message.contains("--backend cpu"), "{message}");
}

#[test]
fn moving_walls_follow_the_cpu() {
    let Some(ctx) = device() else { return };
    // An oscillating circle and a translating piston: the walls move by
    // their laws on both backends, and the particles follow them.
    for (name, scene) in [
        (
            "sloshing",
            scene::sloshing(Container::Circle { radius: 0.3 }, 0.5, 0.02, 1.5, 0.02),
        ),
        ("piston", scene::piston(1.0, 0.2, 0.6, 0.5, 0.2, 0.02)),
    ] {
        let mut cpu = Solver::new(scene.clone()).expect("valid");
        let mut g = gpu(scene, ctx.clone());
        for k in 0..200 {
            let (c, s) = (cpu.step().expect("cpu"), g.step().expect("gpu"));
            assert!(
                (c.dt - s.dt).abs() <= 1e-3 * c.dt,
                "{name} step {k}: dt {} on the CPU, {} on the GPU",
                c.dt,
                s.dt
            );
        }
        let walls = g.walls();
        for (a, b) in walls.iter().zip(cpu.boundaries().walls()) {
            for (x, y) in a.vertices.iter().zip(b.vertices()) {
                assert!(x.distance(*y) < 1e-5, "{name}: wall vertex {x} vs {y}");
            }
        }
        let gp = g.snapshot().particles;
        let order = by_id(&gp, cpu.particles());
        let (diff, _) = worst(gp.positions(), cpu.particles().positions(), &order);
        assert!(
            diff < 1e-4,
            "{name}: positions differ by {diff} m after 200 steps"
        );
    }
}

#[test]
fn a_moving_wall_scene_resumes_bit_for_bit() {
    let Some(ctx) = device() else { return };
    let scene = scene::piston(1.0, 0.2, 0.6, 0.5, 0.2, 0.04);
    let mut a = gpu(scene.clone(), ctx.clone());
    a.advance(40).expect("steps");
    let snapshot = a.snapshot();
    a.advance(40).expect("steps");
    let mut b = gpu(scene, ctx);
    b.restore(&snapshot).expect("same scene");
    b.advance(40).expect("steps");
    assert_eq!(a.snapshot(), b.snapshot());
}

#[test]
fn velocity_verlet_follows_the_cpu_and_resumes_bit_for_bit() {
    let Some(ctx) = device() else { return };
    let mut scene = scene::taylor_green(100.0, 24);
    scene.fluid.integrator = Integrator::VelocityVerlet;
    scene.fluid.xsph = 0.1;
    let mut cpu = Solver::new(scene.clone()).expect("valid");
    let mut a = gpu(scene.clone(), ctx.clone());
    // The vortex amplifies rounding (symplectic Euler diverges from the CPU
    // as fast: 1e-4 m after 60 steps), so compare after 10 steps.
    for _ in 0..10 {
        cpu.step().expect("cpu");
    }
    a.advance(5).expect("steps");
    let snapshot = a.snapshot();
    assert!(snapshot.accelerations_valid);
    a.advance(5).expect("steps");
    let gp = a.snapshot().particles;
    let order = by_id(&gp, cpu.particles());
    let (diff, _) = worst(gp.positions(), cpu.particles().positions(), &order);
    assert!(diff < 1e-6, "positions differ by {diff} m after 10 steps");
    let (dv, scale) = worst(gp.velocities(), cpu.particles().velocities(), &order);
    assert!(dv < 1e-4 * scale, "velocities differ by {dv} m/s");
    let mut b = gpu(scene, ctx);
    b.restore(&snapshot).expect("same scene");
    b.advance(5).expect("steps");
    assert_eq!(a.snapshot(), b.snapshot());
}

#[test]
fn wall_loads_match_the_cpu() {
    let Some(ctx) = device() else { return };
    // A settling tank: the GPU's loads (its state, the CPU's load formulas)
    // against the CPU's after the same steps.
    let scene = scene::hydrostatic_tank(0.3, 0.2, 0.025);
    let mut cpu = Solver::new(scene.clone()).expect("valid");
    let mut g = gpu(scene, ctx);
    for _ in 0..50 {
        cpu.step().expect("cpu");
        g.step().expect("gpu");
    }
    let (c, l) = (cpu.wall_loads(), g.wall_loads());
    assert_eq!(c.len(), l.len());
    for (a, b) in c.iter().zip(&l) {
        let scale = a.force().length().max(1e-3);
        assert!(
            (a.force() - b.force()).length() < 1e-3 * scale,
            "CPU {:?}, GPU {:?}",
            a.force(),
            b.force()
        );
        assert!(
            (a.torque - b.torque).abs() < 1e-3 * scale,
            "torques {} {}",
            a.torque,
            b.torque
        );
    }
}
