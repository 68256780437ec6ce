//! A scene of your own from Rust: the elements a `kind = "custom"` scene
//! file describes (walls with their own contact law and motion, fluid
//! blocks with an initial velocity, an inflow, an outflow, a domain), put
//! together with the solver's API. Here: water entering a channel at its
//! left end, past a cylinder and a square turning behind it, out at the
//! right end (the same elements as `scenes/examples/cylinder_flow.toml`).
//!
//! Run: `cargo run --release -p sph-solver --example custom_scene -- [dx] [end_time]`

use sph_solver::boundary::{FluidSide, Wall, WallMotion};
use sph_solver::{Domain, FluidParameters, Inflow, Outflow, Periodic, Scene, Solver, Vec2};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dx: f32 = args.next().map_or(Ok(0.02), |a| a.parse())?;
    let end_time: f64 = args.next().map_or(Ok(1.0), |a| a.parse())?;
    let (length, height, speed) = (2.0, 0.6, 0.5);

    let mut fluid = FluidParameters::water(dx);
    fluid.gravity = Vec2::ZERO; // a horizontal slice
    fluid.dynamic_viscosity = 1.0; // Re = U D ρ/μ = 100
    fluid.clamp_negative_pressure = false; // no free surface
    fluid.sound_speed = 10.0 * speed;
    let domain = Domain {
        min: Vec2::splat(-2.0 * dx),
        max: Vec2::new(length, height) + Vec2::splat(2.0 * dx),
        periodic: Periodic::default(),
    };
    let mut scene = Scene::empty("custom_scene", fluid, domain);

    // The floor (solid below: the fluid on the left walking +x) and the
    // ceiling (solid above), both free slip; a no-slip cylinder; a square
    // obstacle turning about its middle at 1 rad/s from t = 0.2 s.
    scene.walls.push(
        Wall::one_sided(vec![Vec2::ZERO, Vec2::new(length, 0.0)], FluidSide::Left)
            .with_no_slip(0.0),
    );
    scene.walls.push(
        Wall::one_sided(
            vec![Vec2::new(0.0, height), Vec2::new(length, height)],
            FluidSide::Right,
        )
        .with_no_slip(0.0),
    );
    let (center, radius) = (Vec2::new(0.6, 0.3), 0.1);
    scene
        .walls
        .push(Wall::circle(center, radius, FluidSide::Outside, 0.5 * dx));
    let hub = Vec2::new(1.2, 0.3);
    let half = Vec2::splat(0.05);
    scene.walls.push(
        Wall::rectangle(hub - half, hub + half, FluidSide::Outside).with_motion(
            WallMotion::Rotate {
                center: hub,
                angular_velocity: 1.0,
                start: 0.2,
                stop: f32::MAX,
            },
        ),
    );

    // The channel full of moving water from the start, except inside the
    // cylinder and the square; an inflow across the left end and an
    // outflow box over the right end.
    let walls = scene.walls.clone();
    scene.fill(
        Vec2::ZERO,
        Vec2::new(1.8, height),
        |x| {
            walls
                .iter()
                .all(|w| w.signed_distance(x).distance >= 0.5 * dx)
        },
        |_| Vec2::new(speed, 0.0),
    );
    scene.inflows.push(Inflow::new(
        Vec2::ZERO,
        Vec2::new(0.0, height),
        Vec2::new(speed, 0.0),
    ));
    scene.outflows.push(Outflow::new(
        Vec2::new(1.8, -0.1),
        Vec2::new(length + 0.2, height + 0.1),
    ));
    scene.expected_speed = speed;

    let mut solver = Solver::new(scene)?;
    for warning in solver.warnings() {
        eprintln!("warning: {warning}");
    }
    println!(
        "{} particles, {} wall particles",
        solver.particles().len(),
        solver.boundaries().particle_count()
    );
    println!(
        "{:>6} {:>9} {:>8} {:>8} {:>8}",
        "t", "particles", "created", "removed", "vmax"
    );
    let mut next_report = 0.0;
    while solver.time() < end_time {
        let stats = solver.step()?;
        if stats.time >= next_report {
            next_report += 0.1;
            let counters = solver.counters();
            println!(
                "{:>6.2} {:>9} {:>8} {:>8} {:>8.3}",
                stats.time,
                stats.particle_count,
                counters.created,
                counters.removed,
                stats.max_speed
            );
        }
    }
    Ok(())
}
