//! The built-in scenes (each a commented TOML file in `scenes/`, compiled in)
//! and the step from a checked [`SceneFile`] to a solver [`Scene`].

use glam::Vec2;
use sph_solver::scene::{self, Container, DamBreak};
use sph_solver::{
    EquationOfState, Field, FluidParameters, Owner, Preset, Scene, SolverError, TimeStep,
};

use crate::config::{ContainerShape, SceneFile, SceneKind, input_error};

/// A built-in scene: its name, one line about it and its scene file.
pub struct BuiltIn {
    /// The name `sph run NAME` accepts.
    pub name: &'static str,
    /// One line for `sph scenes`.
    pub summary: &'static str,
    /// The commented TOML (the same text as `scenes/NAME.toml`).
    pub toml: &'static str,
}

/// Every built-in scene; the first is the default of `sph run`.
pub const BUILT_IN: &[BuiltIn] = &[
    BuiltIn {
        name: "dam_break",
        summary: "a 1 × 2 m water column collapses in a 4 m tank (Martin & Moyce 1952); about a minute",
        toml: include_str!("../../../scenes/dam_break.toml"),
    },
    BuiltIn {
        name: "hydrostatic_tank",
        summary: "still water settles in a box: pressure against ρ0 g (H − y)",
        toml: include_str!("../../../scenes/hydrostatic_tank.toml"),
    },
    BuiltIn {
        name: "drop_into_pool",
        summary: "a round drop falls into a pool and splashes",
        toml: include_str!("../../../scenes/drop_into_pool.toml"),
    },
    BuiltIn {
        name: "sloshing",
        summary: "water in a round (or polygonal) container shaken sideways",
        toml: include_str!("../../../scenes/sloshing.toml"),
    },
    BuiltIn {
        name: "piston",
        summary: "a piston pushes into a water block and raises a wave",
        toml: include_str!("../../../scenes/piston.toml"),
    },
    BuiltIn {
        name: "poiseuille",
        summary: "start-up of body-force-driven flow between plates (Morris et al. 1997), periodic",
        toml: include_str!("../../../scenes/poiseuille.toml"),
    },
    BuiltIn {
        name: "couette",
        summary: "start-up of flow under a sliding lid (Morris et al. 1997), periodic",
        toml: include_str!("../../../scenes/couette.toml"),
    },
    BuiltIn {
        name: "taylor_green",
        summary: "the decaying Taylor–Green vortex at Re = 100 in the periodic unit square",
        toml: include_str!("../../../scenes/taylor_green.toml"),
    },
    BuiltIn {
        name: "heart",
        summary: "a FitzHugh–Nagumo-paced left ventricle pumping SPH blood (docs/heart.md)",
        toml: include_str!("../../../scenes/heart.toml"),
    },
];

/// The built-in scene called `name`.
pub fn built_in(name: &str) -> Option<&'static BuiltIn> {
    BUILT_IN.iter().find(|b| b.name == name)
}

/// The particle spacing the scene kind uses when `fluid.dx` is absent (m).
pub fn default_spacing(kind: &SceneKind) -> f32 {
    match kind {
        SceneKind::DamBreak(_) => 0.02,
        SceneKind::HydrostaticTank(_) => 0.02,
        SceneKind::DropIntoPool(_) => 0.01,
        SceneKind::Sloshing(_) => 0.01,
        SceneKind::Piston(_) => 0.01,
        SceneKind::Poiseuille(p) => p.width / 20.0,
        SceneKind::Couette(c) => c.width / 20.0,
        SceneKind::TaylorGreen(_) => 1.0 / 50.0,
        SceneKind::Heart(_) => 1e-3,
        SceneKind::Custom(_) => crate::custom::DEFAULT_SPACING,
    }
}

/// Fluid particles the scene will start with, estimated from its geometry
/// before anything is allocated (for the memory check).
pub fn estimated_particles(file: &SceneFile) -> f64 {
    let dx = f64::from(file.fluid.dx.unwrap_or_else(|| default_spacing(&file.kind)));
    let area = match &file.kind {
        SceneKind::DamBreak(s) => f64::from(s.column_width * s.column_height),
        SceneKind::HydrostaticTank(s) => f64::from(s.width * s.depth),
        SceneKind::DropIntoPool(s) => {
            f64::from(s.width * s.depth) + std::f64::consts::PI * f64::from(s.radius).powi(2)
        }
        SceneKind::Sloshing(s) => 4.0 * f64::from(s.radius * s.radius * s.fill),
        SceneKind::Piston(s) => f64::from(s.water_length * s.height),
        SceneKind::Poiseuille(s) => f64::from(s.width * s.width),
        SceneKind::Couette(s) => f64::from(s.width * s.width),
        SceneKind::TaylorGreen(_) => 1.0,
        // The ventricle: about 40 cm² of blood at end-diastole.
        SceneKind::Heart(_) => 40e-4,
        SceneKind::Custom(c) => crate::custom::estimate(c).0,
    };
    area / (dx * dx)
}

/// Peak memory per fluid particle (bytes): measured 193–209 B (BENCHMARKS.md)
/// plus the frame data the runner holds.
const BYTES_PER_PARTICLE: f64 = 260.0;

/// The container of a scene kind: its width and height (m) and the
/// scene-file fields that set them, where the kind has one box.
fn container(kind: &SceneKind) -> Option<(f64, f64, &'static str)> {
    match kind {
        SceneKind::DamBreak(s) => Some((
            f64::from(s.tank_width),
            f64::from(s.tank_height),
            "`scene.tank_width` and `scene.tank_height`",
        )),
        SceneKind::HydrostaticTank(s) => Some((
            f64::from(s.width),
            f64::from(s.depth),
            "`scene.width` and `scene.depth`",
        )),
        SceneKind::DropIntoPool(s) => Some((
            f64::from(s.width),
            f64::from(s.depth + s.height + 2.0 * s.radius),
            "`scene.width`, `scene.depth` and `scene.height`",
        )),
        _ => None,
    }
}

/// Bytes a wall particle costs (position, velocity, volumes, sides, state).
const BYTES_PER_WALL_PARTICLE: f64 = 80.0;

/// Wall particles and neighbour-grid cells of a scene's container, as the
/// solver will lay them out (the sheet at dx/2, the dummy layers at dx; one
/// cell per support radius, over the container with a margin).
pub fn estimated_walls_and_cells(file: &SceneFile) -> (f64, f64) {
    if let SceneKind::Custom(custom) = &file.kind {
        let dx = file.fluid.dx.unwrap_or(crate::custom::DEFAULT_SPACING);
        let ratio = file.fluid.support_ratio.unwrap_or(2.0);
        let h = f64::from(ratio * dx);
        let (_, length) = crate::custom::estimate(custom);
        let walls = sph_solver::boundary::estimated_wall_particles(length, f64::from(dx), ratio);
        let domain = crate::custom::domain(custom, dx);
        let extent = (domain.max - domain.min).as_dvec2();
        let cells = ((extent.x + 4.0 * h) / h).ceil() * ((extent.y + 4.0 * h) / h).ceil();
        return (walls, cells);
    }
    let Some((width, height, _)) = container(&file.kind) else {
        return (0.0, 0.0);
    };
    let dx = f64::from(file.fluid.dx.unwrap_or_else(|| default_spacing(&file.kind)));
    let ratio = file.fluid.support_ratio.unwrap_or(2.0);
    let h = f64::from(ratio) * dx;
    let walls = sph_solver::boundary::estimated_wall_particles(2.0 * (width + height), dx, ratio);
    let cells = ((width + 4.0 * h) / h).ceil() * ((height + 4.0 * h) / h).ceil();
    (walls, cells)
}

/// Peak memory estimate of a run (bytes): fluid, walls and grid.
pub fn estimated_bytes(file: &SceneFile) -> f64 {
    let (walls, cells) = estimated_walls_and_cells(file);
    let particles = estimated_particles(file);
    particles * BYTES_PER_PARTICLE
        + walls * BYTES_PER_WALL_PARTICLE
        + sph_solver::cell_store_bytes(cells, particles + walls)
}

/// Refuses a scene that would need more memory than the machine has free:
/// fluid particles, wall particles and the neighbour grid together.
pub fn check_memory(file: &SceneFile) -> anyhow::Result<()> {
    let (walls, cells) = estimated_walls_and_cells(file);
    let container_bytes = walls * BYTES_PER_WALL_PARTICLE
        + sph_solver::cell_store_bytes(cells, estimated_particles(file) + walls);
    if let Some((width, height, fields)) = container(&file.kind) {
        let available = available_memory().unwrap_or(f64::INFINITY);
        if container_bytes > 0.5 * available || walls > 1e8 {
            return Err(input_error(format!(
                "{fields} = {width} m × {height} m give about {walls:.2e} wall particles and a \
                 neighbour grid of {cells:.2e} cells, which need about {:.1} GiB ({:.1} GiB \
                 available); choose a smaller container or a larger `fluid.dx`",
                container_bytes / 1024f64.powi(3),
                available / 1024f64.powi(3)
            )));
        }
    }
    if let SceneKind::Custom(custom) = &file.kind {
        let available = available_memory().unwrap_or(f64::INFINITY);
        if container_bytes > 0.5 * available || walls > 1e8 || cells > 4e9 {
            let dx = file.fluid.dx.unwrap_or(crate::custom::DEFAULT_SPACING);
            let domain = crate::custom::domain(custom, dx);
            return Err(input_error(format!(
                "the walls ({:.3e} m long) and the domain {}..{} give about {walls:.2e} wall \
                 particles and a neighbour grid of {cells:.2e} cells at `fluid.dx` = {dx} m, which \
                 need about {:.1} GiB ({:.1} GiB available); choose a smaller domain (`[domain]`, \
                 the walls) or a larger `fluid.dx`",
                crate::custom::estimate(custom).1,
                domain.min,
                domain.max,
                container_bytes / 1024f64.powi(3),
                available / 1024f64.powi(3)
            )));
        }
    }
    let particles = estimated_particles(file);
    let needed = particles * BYTES_PER_PARTICLE + container_bytes;
    let available = available_memory().unwrap_or(f64::INFINITY);
    if needed > 0.8 * available || particles > 1.0e9 {
        let dx = file.fluid.dx.unwrap_or_else(|| default_spacing(&file.kind));
        return Err(input_error(format!(
            "`fluid.dx` = {dx} m gives about {particles:.3e} particles, which need about {:.1} GiB; this machine has {:.1} GiB available. Choose a larger `fluid.dx`.",
            needed / 1024f64.powi(3),
            available / 1024f64.powi(3)
        )));
    }
    Ok(())
}

/// `MemAvailable` from /proc/meminfo (bytes), where there is one.
fn available_memory() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024.0)
}

/// Builds the solver scene of a (non-heart) scene file: the builder of its
/// kind at its `fluid.dx`, then every given `[fluid]` and `[boundary]` field.
pub fn build(file: &SceneFile) -> anyhow::Result<Scene> {
    let dx = file.fluid.dx.unwrap_or_else(|| default_spacing(&file.kind));
    let mut scene = match &file.kind {
        SceneKind::DamBreak(s) => DamBreak {
            column_width: s.column_width,
            column_height: s.column_height,
            tank_width: s.tank_width,
            tank_height: s.tank_height,
            particle_spacing: dx,
            ..DamBreak::default()
        }
        .build(),
        SceneKind::HydrostaticTank(s) => scene::hydrostatic_tank(s.width, s.depth, dx),
        SceneKind::DropIntoPool(s) => {
            scene::drop_into_pool(s.width, s.depth, s.radius, s.height, dx)
        }
        SceneKind::Sloshing(s) => {
            let container = match s.container {
                ContainerShape::Polygon => Container::Polygon {
                    sides: s.sides,
                    radius: s.radius,
                },
                ContainerShape::Circle => Container::Circle { radius: s.radius },
            };
            scene::sloshing(container, s.fill, s.amplitude, s.frequency, dx)
        }
        SceneKind::Piston(s) => {
            scene::piston(s.length, s.height, s.water_length, s.speed, s.stroke, dx)
        }
        SceneKind::Poiseuille(s) => scene::channel(s.width, dx, s.body_force, 0.0),
        SceneKind::Couette(s) => scene::channel(s.width, dx, 0.0, s.lid_speed),
        SceneKind::TaylorGreen(s) => {
            let n = (1.0 / dx).round().max(4.0) as usize;
            scene::taylor_green(s.reynolds, n)
        }
        SceneKind::Heart(_) => {
            return Err(input_error(
                "the heart scene is run by its own driver, not as a plain solver scene",
            ));
        }
        SceneKind::Custom(custom) => crate::custom::build(custom, file, dx)?,
    };
    if scene.positions.is_empty() && scene.inflows.is_empty() {
        return Err(input_error(format!(
            "the scene has no fluid particles: its water region is smaller than `fluid.dx` = {dx} m"
        )));
    }
    match file.fluid.preset {
        // The scene builders start from the water model.
        None | Some(Preset::Water) => {}
        Some(preset @ Preset::Paper) => {
            // Its model choices; the scene keeps its own c0, μ, g and step.
            let chosen = preset.parameters(dx);
            let fluid = &mut scene.fluid;
            fluid.equation_of_state = chosen.equation_of_state;
            fluid.pressure_force = chosen.pressure_force;
            fluid.pressure_kernel = chosen.pressure_kernel;
            fluid.density_kernel = chosen.density_kernel;
            fluid.clamp_negative_pressure = chosen.clamp_negative_pressure;
            fluid.max_density_ratio = chosen.max_density_ratio;
        }
    }
    follow_gravity(&mut scene, file);
    apply_fluid(&mut scene.fluid, file);
    let b = &file.boundary;
    // A custom scene's walls took `[boundary]` as the default of what each
    // does not set itself.
    let walls = if matches!(file.kind, SceneKind::Custom(_)) {
        &mut [][..]
    } else {
        &mut scene.walls[..]
    };
    for wall in walls {
        if let Some(e) = b.restitution {
            wall.restitution = e;
        }
        if let Some(f) = b.friction {
            wall.friction = f;
        }
        if let Some(n) = b.no_slip {
            wall.no_slip = n;
        }
    }
    Ok(scene)
}

/// The height whose fall sets a built-in scene's expected speed
/// `√(2 g head)` (plus what its moving walls add), as its builder takes it:
/// the column, the water depth, the drop's height, the filled height of the
/// sloshing tank, half the piston's water depth (its wave speed `√(g h)`).
/// None for the scenes without a gravity head.
fn gravity_head(kind: &SceneKind) -> Option<f32> {
    match kind {
        SceneKind::DamBreak(s) => Some(s.column_height),
        SceneKind::HydrostaticTank(s) => Some(s.depth),
        SceneKind::DropIntoPool(s) => Some(s.height.max(s.depth)),
        SceneKind::Sloshing(s) => Some(2.0 * s.radius * s.fill),
        SceneKind::Piston(s) => Some(0.5 * s.height),
        _ => None,
    }
}

/// With `fluid.gravity` given and `fluid.sound_speed` not, the built-in
/// scene's expected speed and default c0 (10 ×) follow that gravity, not
/// the standard gravity its builder assumed.
fn follow_gravity(scene: &mut Scene, file: &SceneFile) {
    let (Some(gravity), None, Some(head)) = (
        file.fluid.gravity,
        file.fluid.sound_speed,
        gravity_head(&file.kind),
    ) else {
        return;
    };
    let g = Vec2::from(gravity).length();
    if !(g.is_finite() && g > 0.0) {
        return; // no head to fall: the builder's c0 stays
    }
    let standard = (2.0 * scene::STANDARD_GRAVITY * head).sqrt();
    let expected = scene.expected_speed - standard + (2.0 * g * head).sqrt();
    if expected > 0.0 {
        scene.expected_speed = expected;
        scene.fluid.sound_speed = 10.0 * expected;
    }
}

/// Every given `[fluid]` field onto `fluid`.
fn apply_fluid(fluid: &mut FluidParameters, file: &SceneFile) {
    let f = &file.fluid;
    let set = |target: &mut f32, value: Option<f32>| {
        if let Some(v) = value {
            *target = v;
        }
    };
    set(&mut fluid.support_ratio, f.support_ratio);
    set(&mut fluid.rest_density, f.rest_density);
    set(&mut fluid.sound_speed, f.sound_speed);
    set(&mut fluid.dynamic_viscosity, f.dynamic_viscosity);
    set(&mut fluid.artificial_viscosity, f.artificial_viscosity);
    set(&mut fluid.xsph, f.xsph);
    set(&mut fluid.max_density_ratio, f.max_density_ratio);
    if let Some([x, y]) = f.gravity {
        fluid.gravity = Vec2::new(x, y);
    }
    if let Some(clamp) = f.clamp_negative_pressure {
        fluid.clamp_negative_pressure = clamp;
    }
    if let Some(kind) = f.equation_of_state {
        fluid.equation_of_state = kind.with_defaults();
    }
    if let (Some(gamma), EquationOfState::Tait { .. }) = (f.gamma, fluid.equation_of_state) {
        fluid.equation_of_state = EquationOfState::Tait { gamma };
    }
    if let Some(force) = f.pressure_force {
        fluid.pressure_force = force;
    }
    if let Some(kernel) = f.pressure_kernel {
        fluid.pressure_kernel = kernel;
    }
    if let Some(kernel) = f.density_kernel {
        fluid.density_kernel = kernel;
    }
    if let Some(model) = f.wall_model {
        fluid.wall_model = model;
    }
    set(&mut fluid.transport_pressure, f.transport_pressure);
    if let Some(integrator) = f.integrator {
        fluid.integrator = integrator;
    }
    if let Some(scheme) = f.scheme {
        fluid.scheme = scheme;
    }
    let d = &f.dfsph;
    set(&mut fluid.dfsph.density_tolerance, d.density_tolerance);
    set(
        &mut fluid.dfsph.divergence_tolerance,
        d.divergence_tolerance,
    );
    if let Some(n) = d.min_iterations {
        fluid.dfsph.min_iterations = n;
    }
    if let Some(n) = d.max_iterations {
        fluid.dfsph.max_iterations = n;
    }
    let t = &f.time_step;
    if let Some(dt) = t.fixed {
        fluid.time_step = TimeStep::Fixed(dt);
    } else if let TimeStep::Adaptive {
        courant,
        force,
        viscous,
        max,
    } = fluid.time_step
    {
        fluid.time_step = TimeStep::Adaptive {
            courant: t.courant.unwrap_or(courant),
            force: t.force.unwrap_or(force),
            viscous: t.viscous.unwrap_or(viscous),
            max: t.max.unwrap_or(max),
        };
    }
}

/// The scene-file path that sets each solver field: one row for every field
/// the solver validates that a scene file sets ([`apply_fluid`], the
/// `[boundary]` section, the channel scenes' body force).
const FILE_PATHS: &[(Field, &str)] = &[
    (Field::fluid("rest_density"), "fluid.rest_density"),
    (Field::fluid("sound_speed"), "fluid.sound_speed"),
    (Field::fluid("particle_spacing"), "fluid.dx"),
    (Field::fluid("support_ratio"), "fluid.support_ratio"),
    (Field::fluid("dynamic_viscosity"), "fluid.dynamic_viscosity"),
    (Field::fluid("gravity"), "fluid.gravity"),
    (Field::fluid("equation_of_state.gamma"), "fluid.gamma"),
    (
        Field::fluid("artificial_viscosity"),
        "fluid.artificial_viscosity",
    ),
    (Field::fluid("xsph"), "fluid.xsph"),
    (
        Field::fluid("transport_pressure"),
        "fluid.transport_pressure",
    ),
    (Field::fluid("max_density_ratio"), "fluid.max_density_ratio"),
    (Field::fluid("wall_model"), "fluid.wall_model"),
    (Field::fluid("integrator"), "fluid.integrator"),
    (
        Field::fluid("dfsph.density_tolerance"),
        "fluid.dfsph.density_tolerance",
    ),
    (
        Field::fluid("dfsph.divergence_tolerance"),
        "fluid.dfsph.divergence_tolerance",
    ),
    (
        Field::fluid("dfsph.max_iterations"),
        "fluid.dfsph.max_iterations",
    ),
    (Field::fluid("time_step.courant"), "fluid.time_step.courant"),
    (Field::fluid("time_step.force"), "fluid.time_step.force"),
    (Field::fluid("time_step.viscous"), "fluid.time_step.viscous"),
    (Field::fluid("time_step.max"), "fluid.time_step.max"),
    (Field::fluid("time_step.fixed"), "fluid.time_step.fixed"),
    (
        Field::new(Owner::Wall, "restitution"),
        "boundary.restitution",
    ),
    (Field::new(Owner::Wall, "friction"), "boundary.friction"),
    (Field::new(Owner::Wall, "no_slip"), "boundary.no_slip"),
    (Field::scene("body_force"), "scene.body_force"),
];

/// The scene-file path of a solver field, or the solver's own name for it
/// (`Wall::motion`) where no scene-file field sets it.
pub fn file_path(field: Field) -> String {
    FILE_PATHS
        .iter()
        .find(|(f, _)| *f == field)
        .map_or_else(|| field.to_string(), |(_, path)| (*path).to_string())
}

/// A solver error in the scene file's terms: an invalid parameter named by
/// its scene-file path ([`file_path`]), anything else as the solver says it.
pub fn solver_message(error: &SolverError) -> String {
    match error {
        SolverError::InvalidParameter {
            field,
            value,
            allowed,
        } => format!(
            "invalid parameter `{}` = {value}: allowed {allowed}",
            file_path(*field)
        ),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load;

    #[test]
    fn every_built_in_scene_file_loads_and_builds() {
        for b in BUILT_IN {
            let file =
                load(b.toml, b.name, &[]).unwrap_or_else(|e| panic!("scenes/{}.toml: {e}", b.name));
            assert_eq!(file.kind.name(), b.name);
            if b.name != "heart" {
                // A coarse version, so that the test stays fast.
                let coarse = load(b.toml, b.name, &[]).expect("valid");
                let scene = build(&coarse).expect("builds");
                assert!(!scene.positions.is_empty(), "{}", b.name);
                let estimate = estimated_particles(&coarse);
                let actual = scene.positions.len() as f64;
                assert!(
                    (0.5..2.0).contains(&(actual / estimate)),
                    "{}: estimate {estimate} vs {actual}",
                    b.name
                );
            }
        }
    }

    #[test]
    fn fluid_fields_override_the_builder() {
        let file = load(
            "[scene]\nkind = \"dam_break\"\n[fluid]\ndx = 0.1\nsound_speed = 55.0\nequation_of_state = \"linear\"\n[fluid.time_step]\nfixed = 1e-4\n[boundary]\nrestitution = 0.9\n",
            "t",
            &[],
        )
        .expect("valid");
        let scene = build(&file).expect("builds");
        assert_eq!(scene.fluid.sound_speed, 55.0);
        assert_eq!(scene.fluid.equation_of_state, EquationOfState::Linear);
        assert_eq!(scene.fluid.time_step, TimeStep::Fixed(1e-4));
        assert!(scene.walls.iter().all(|w| w.restitution == 0.9));
    }

    /// Every field the solver validates is reported under the scene-file
    /// path that sets it, never under the solver's own name.
    #[test]
    fn solver_errors_name_the_scene_file_path() {
        type Edit = fn(&mut Scene);
        let cases: &[(Edit, &str)] = &[
            (|s| s.fluid.rest_density = 0.0, "`fluid.rest_density` = 0"),
            (|s| s.fluid.sound_speed = -1.0, "`fluid.sound_speed` = -1"),
            (
                |s| s.fluid.sound_speed = 1.0,
                "`fluid.sound_speed` = 1: allowed ≥ 3 ×",
            ),
            (|s| s.fluid.particle_spacing = 0.0, "`fluid.dx` = 0"),
            (|s| s.fluid.support_ratio = 9.0, "`fluid.support_ratio` = 9"),
            (
                |s| s.fluid.dynamic_viscosity = -1.0,
                "`fluid.dynamic_viscosity` = -1",
            ),
            (
                |s| s.fluid.gravity.x = f32::NAN,
                "`fluid.gravity` = [NaN, -9.81]",
            ),
            (
                |s| s.fluid.equation_of_state = EquationOfState::Tait { gamma: 20.0 },
                "`fluid.gamma` = 20",
            ),
            (
                |s| s.fluid.artificial_viscosity = 2.0,
                "`fluid.artificial_viscosity` = 2",
            ),
            (|s| s.fluid.xsph = 0.7, "`fluid.xsph` = 0.7"),
            (
                |s| s.fluid.transport_pressure = -1.0,
                "`fluid.transport_pressure` = -1",
            ),
            (
                |s| s.fluid.max_density_ratio = 1.0,
                "`fluid.max_density_ratio` = 1",
            ),
            (
                |s| s.fluid.wall_model = sph_solver::WallModel::Akinci,
                "`fluid.wall_model` = akinci: allowed only with `density_kernel` = poly6",
            ),
            (
                |s| s.fluid.time_step = TimeStep::Fixed(0.0),
                "`fluid.time_step.fixed` = 0",
            ),
            (
                |s| s.walls[0].restitution = 2.0,
                "`boundary.restitution` = 2",
            ),
            (|s| s.walls[0].friction = 2.0, "`boundary.friction` = 2"),
            (|s| s.walls[0].no_slip = 2.0, "`boundary.no_slip` = 2"),
            (
                |s| s.body_force = Vec2::NAN,
                "`scene.body_force` = [NaN, NaN]",
            ),
        ];
        for courant in ["courant", "force", "viscous", "max"] {
            let mut scene = DamBreak {
                particle_spacing: 0.1,
                ..DamBreak::default()
            }
            .build();
            let TimeStep::Adaptive {
                courant: c,
                force,
                viscous,
                max,
            } = &mut scene.fluid.time_step
            else {
                panic!("adaptive")
            };
            *match courant {
                "courant" => c,
                "force" => force,
                "viscous" => viscous,
                _ => max,
            } = 0.0;
            let e = crate::run::Plain::new(scene)
                .err()
                .expect("rejected")
                .to_string();
            assert!(
                e.contains(&format!("`fluid.time_step.{courant}` = 0")),
                "{e}"
            );
        }
        for (edit, expected) in cases {
            let mut scene = DamBreak {
                particle_spacing: 0.1,
                ..DamBreak::default()
            }
            .build();
            edit(&mut scene);
            let e = crate::run::Plain::new(scene)
                .err()
                .unwrap_or_else(|| panic!("{expected}: accepted"))
                .to_string();
            assert!(e.contains(expected), "expected `{expected}` in: {e}");
            assert!(!e.contains("::"), "a solver name leaked: {e}");
        }
        // A field no scene file sets keeps the solver's name.
        let field = Field::new(Owner::Wall, "motion");
        assert_eq!(file_path(field), "Wall::motion");
    }

    /// The comments of the scene files list every name the enums accept
    /// (and only those): the methods and output choices in
    /// `scenes/dam_break.toml`, the container in `scenes/sloshing.toml`.
    #[test]
    fn the_scene_file_comments_list_the_enum_names() {
        use crate::config::{ColorBy, ColormapName, DrawMode, ParticleData, RendererChoice};
        use sph_solver::{
            DensityKernel, EquationOfStateKind, Integrator, PressureForce, PressureKernel,
            WallModel, variant_names,
        };
        for (scene, field, names) in [
            ("dam_break", "preset", variant_names::<Preset>()),
            (
                "dam_break",
                "equation_of_state",
                variant_names::<EquationOfStateKind>(),
            ),
            (
                "dam_break",
                "pressure_force",
                variant_names::<PressureForce>(),
            ),
            (
                "dam_break",
                "pressure_kernel",
                variant_names::<PressureKernel>(),
            ),
            (
                "dam_break",
                "density_kernel",
                variant_names::<DensityKernel>(),
            ),
            ("dam_break", "wall_model", variant_names::<WallModel>()),
            ("dam_break", "integrator", variant_names::<Integrator>()),
            ("dam_break", "mode", variant_names::<DrawMode>()),
            ("dam_break", "color_by", variant_names::<ColorBy>()),
            ("dam_break", "colormap", variant_names::<ColormapName>()),
            ("dam_break", "particles", variant_names::<ParticleData>()),
            ("dam_break", "renderer", variant_names::<RendererChoice>()),
            ("sloshing", "container", variant_names::<ContainerShape>()),
        ] {
            let text = built_in(scene).expect("built in").toml;
            let line = text
                .lines()
                .find(|l| {
                    l.trim_start_matches(['#', ' '])
                        .starts_with(&format!("{field} ="))
                })
                .unwrap_or_else(|| panic!("{scene}: no `{field}` line"));
            let mut quoted: Vec<&str> = line.split('"').skip(1).step_by(2).collect();
            quoted.sort_unstable();
            quoted.dedup();
            let mut expected = names.to_vec();
            expected.sort_unstable();
            assert_eq!(quoted, expected, "{scene}: {line}");
        }
    }

    #[test]
    fn the_default_sound_speed_follows_the_scenes_gravity() {
        for name in [
            "dam_break",
            "hydrostatic_tank",
            "drop_into_pool",
            "sloshing",
            "piston",
        ] {
            let toml = built_in(name).expect("built in").toml;
            let standard = build(&load(toml, name, &["fluid.dx=0.05".into()]).expect("valid"))
                .expect("builds");
            // Standard gravity given explicitly: nothing changes.
            let same = build(
                &load(
                    toml,
                    name,
                    &["fluid.dx=0.05".into(), "fluid.gravity=[0, -9.81]".into()],
                )
                .expect("valid"),
            )
            .expect("builds");
            assert!(
                (same.fluid.sound_speed - standard.fluid.sound_speed).abs()
                    <= 1e-5 * standard.fluid.sound_speed,
                "{name}"
            );
            // The Moon: the head's part of the expected speed scales by √(1.62/9.81).
            let moon = build(
                &load(
                    toml,
                    name,
                    &["fluid.dx=0.05".into(), "fluid.gravity=[0, -1.62]".into()],
                )
                .expect("valid"),
            )
            .expect("builds");
            let head = gravity_head(&load(toml, name, &[]).expect("valid").kind).expect("head");
            let expected =
                standard.expected_speed - (2.0 * 9.81 * head).sqrt() + (2.0 * 1.62 * head).sqrt();
            assert!(
                (moon.fluid.sound_speed - 10.0 * expected).abs() <= 1e-4 * expected,
                "{name}: {} vs {}",
                moon.fluid.sound_speed,
                10.0 * expected
            );
            assert!(
                moon.fluid.sound_speed < standard.fluid.sound_speed,
                "{name}"
            );
            // A sound speed given stays as given.
            let given = build(
                &load(
                    toml,
                    name,
                    &[
                        "fluid.dx=0.05".into(),
                        "fluid.gravity=[0, -1.62]".into(),
                        "fluid.sound_speed=77".into(),
                    ],
                )
                .expect("valid"),
            )
            .expect("builds");
            assert_eq!(given.fluid.sound_speed, 77.0, "{name}");
        }
        // The dam break on the Moon: c0 = 10 √(2 g H).
        let file = load(
            built_in("dam_break").expect("built in").toml,
            "dam_break",
            &["fluid.gravity=[0, -1.62]".into()],
        )
        .expect("valid");
        let c0 = build(&file).expect("builds").fluid.sound_speed;
        assert!(
            (c0 - 10.0 * (2.0f32 * 1.62 * 2.0).sqrt()).abs() < 1e-3,
            "{c0}"
        );
    }

    #[test]
    fn a_scene_too_large_for_memory_is_refused() {
        let file = load(
            "[scene]\nkind = \"dam_break\"\n[fluid]\ndx = 1e-6\n",
            "t",
            &[],
        )
        .expect("valid");
        let e = check_memory(&file).expect_err("too big").to_string();
        assert!(e.contains("fluid.dx") && e.contains("GiB"), "{e}");
    }
}
