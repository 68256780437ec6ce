//! Scenes: everything a solver starts from, and builders for the standard ones.
//!
//! A [`Scene`] is plain data (fluid parameters, domain, particles, walls,
//! openings); [`Solver::new`](crate::Solver::new) validates it. The builders
//! below make the standard scenes of the validation suite and the examples;
//! the runner loads the same scenes from TOML files.

use std::f32::consts::{PI, TAU};

use glam::Vec2;
use sph_spatial::Periodic;

use crate::boundary::{FluidSide, Wall, WallMotion};
use crate::hold::Hold;
use crate::openings::{Inflow, Outflow};
use crate::params::FluidParameters;

/// Monaghan α used by the free-surface scenes with impacts (dam break, drop,
/// sloshing) and to damp the settling of a still tank.
pub const IMPACT_ARTIFICIAL_VISCOSITY: f32 = 0.05;

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY: f32 = 9.81;

/// The simulated region: particles must stay inside it (on non-periodic
/// axes) unless an opening removes them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    /// Lower corner (m).
    pub min: Vec2,
    /// Upper corner (m).
    pub max: Vec2,
    /// Periodic axes (the domain is then exactly one period long on them).
    pub periodic: Periodic,
}

/// Everything a [`Solver`](crate::Solver) starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// Short name (`dam_break`, …).
    pub name: String,
    /// Fluid and method.
    pub fluid: FluidParameters,
    /// The simulated region.
    pub domain: Domain,
    /// Initial particle positions (m).
    pub positions: Vec<Vec2>,
    /// Initial particle velocities (m/s).
    pub velocities: Vec<Vec2>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Outflow regions.
    pub outflows: Vec<Outflow>,
    /// Inflow emitters.
    pub inflows: Vec<Inflow>,
    /// Holds: boxes whose particles move at a prescribed velocity ([`Hold`]).
    pub holds: Vec<Hold>,
    /// Body force per unit mass added to gravity (m/s²), e.g. the pressure
    /// gradient that drives Poiseuille flow in a periodic channel.
    pub body_force: Vec2,
    /// Largest flow speed the scene expects (m/s), used to check the sound speed.
    pub expected_speed: f32,
}

impl Scene {
    /// A scene with no particles, walls or openings in `domain`.
    pub fn empty(name: &str, fluid: FluidParameters, domain: Domain) -> Self {
        Self {
            name: name.into(),
            fluid,
            domain,
            positions: Vec::new(),
            velocities: Vec::new(),
            walls: Vec::new(),
            outflows: Vec::new(),
            inflows: Vec::new(),
            holds: Vec::new(),
            body_force: Vec2::ZERO,
            expected_speed: 0.0,
        }
    }

    /// Adds particles on a square lattice of the fluid's spacing filling the
    /// rectangle `min..max` (cell-centred: the first row sits dx/2 inside),
    /// all with velocity `velocity`.
    pub fn fill_rectangle(&mut self, min: Vec2, max: Vec2, velocity: Vec2) {
        self.fill(min, max, |_| true, |_| velocity);
    }

    /// Adds lattice particles in `min..max` where `inside(x)` holds, with
    /// velocity `velocity(x)`.
    pub fn fill(
        &mut self,
        min: Vec2,
        max: Vec2,
        inside: impl Fn(Vec2) -> bool,
        velocity: impl Fn(Vec2) -> Vec2,
    ) {
        let dx = self.fluid.particle_spacing;
        let nx = ((max.x - min.x) / dx).round().max(0.0) as usize;
        let ny = ((max.y - min.y) / dx).round().max(0.0) as usize;
        for j in 0..ny {
            for i in 0..nx {
                let x = min + dx * Vec2::new(i as f32 + 0.5, j as f32 + 0.5);
                if inside(x) {
                    self.positions.push(x);
                    self.velocities.push(velocity(x));
                }
            }
        }
    }

    fn with_margin(min: Vec2, max: Vec2, margin: f32) -> Domain {
        Domain {
            min: min - Vec2::splat(margin),
            max: max + Vec2::splat(margin),
            periodic: Periodic::default(),
        }
    }
}

/// Sound speed for an expected flow speed: 10 × (density variation ~1 %).
fn sound_speed_for(expected_speed: f32) -> f32 {
    10.0 * expected_speed
}

/// Dam break (Martin & Moyce 1952): a water column `column_width × column_height`
/// against the left wall of a closed tank `tank_width × tank_height`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DamBreak {
    /// Column width W (m). Default 1.
    pub column_width: f32,
    /// Column height H (m). Default 2.
    pub column_height: f32,
    /// Tank width (m). Default 4.
    pub tank_width: f32,
    /// Tank height (m). Default 3 (1.5 H: the splash up the far wall stays inside).
    pub tank_height: f32,
    /// Particle spacing dx (m). Default 0.02.
    pub particle_spacing: f32,
    /// Wall restitution e. Default 0.5.
    pub restitution: f32,
}

impl Default for DamBreak {
    fn default() -> Self {
        Self {
            column_width: 1.0,
            column_height: 2.0,
            tank_width: 4.0,
            tank_height: 3.0,
            particle_spacing: 0.02,
            restitution: 0.5,
        }
    }
}

impl DamBreak {
    /// Builds the scene with the corrected default model.
    pub fn build(&self) -> Scene {
        let mut fluid = FluidParameters::water(self.particle_spacing);
        // A little artificial viscosity tames the impact on the far wall.
        fluid.artificial_viscosity = IMPACT_ARTIFICIAL_VISCOSITY;
        self.build_with(fluid)
    }

    /// Builds the scene with the given fluid (its sound speed is set from the
    /// expected front speed √(2gH)).
    pub fn build_with(&self, mut fluid: FluidParameters) -> Scene {
        let expected = (2.0 * STANDARD_GRAVITY * self.column_height).sqrt();
        fluid.sound_speed = sound_speed_for(expected);
        let (min, max) = (Vec2::ZERO, Vec2::new(self.tank_width, self.tank_height));
        let mut scene = Scene::empty(
            "dam_break",
            fluid,
            Scene::with_margin(min, max, 2.0 * self.particle_spacing),
        );
        scene.fill_rectangle(
            min,
            Vec2::new(self.column_width, self.column_height),
            Vec2::ZERO,
        );
        scene
            .walls
            .push(Wall::rectangle(min, max, FluidSide::Inside).with_restitution(self.restitution));
        scene.expected_speed = expected;
        scene
    }
}

/// A tank of still water of `depth` in a box `width` wide: the hydrostatic test.
pub fn hydrostatic_tank(width: f32, depth: f32, particle_spacing: f32) -> Scene {
    let mut fluid = FluidParameters::water(particle_spacing);
    let expected = (2.0 * STANDARD_GRAVITY * depth).sqrt();
    fluid.sound_speed = sound_speed_for(expected);
    // Damps the acoustic transient of the lattice settling under gravity;
    // neither changes the equilibrium. With h/dx = 2 the square lattice keeps
    // rearranging (max speed 1e-3–1e-2 m/s after 10 s); with h/dx = 2.5 a
    // 0.5 m tank is below 2e-4 m/s from 7 s on.
    fluid.artificial_viscosity = 0.1;
    fluid.support_ratio = 3.0;
    let (min, max) = (Vec2::ZERO, Vec2::new(width, 1.5 * depth));
    let mut scene = Scene::empty(
        "hydrostatic_tank",
        fluid,
        Scene::with_margin(min, max, 2.0 * particle_spacing),
    );
    scene.fill_rectangle(min, Vec2::new(width, depth), Vec2::ZERO);
    scene
        .walls
        .push(Wall::rectangle(min, max, FluidSide::Inside));
    scene.expected_speed = expected;
    scene
}

/// A round drop of `radius` released at `height` (centre) above a pool of
/// `depth` in a tank `width` wide.
pub fn drop_into_pool(
    width: f32,
    depth: f32,
    radius: f32,
    height: f32,
    particle_spacing: f32,
) -> Scene {
    let mut fluid = FluidParameters::water(particle_spacing);
    let expected = (2.0 * STANDARD_GRAVITY * height.max(depth)).sqrt();
    fluid.sound_speed = sound_speed_for(expected);
    fluid.artificial_viscosity = IMPACT_ARTIFICIAL_VISCOSITY;
    let top = (height + 2.0 * radius).max(1.5 * depth);
    let (min, max) = (Vec2::ZERO, Vec2::new(width, top));
    let mut scene = Scene::empty(
        "drop_into_pool",
        fluid,
        Scene::with_margin(min, max, 2.0 * particle_spacing),
    );
    scene.fill_rectangle(min, Vec2::new(width, depth), Vec2::ZERO);
    let centre = Vec2::new(0.5 * width, height);
    scene.fill(
        centre - Vec2::splat(radius),
        centre + Vec2::splat(radius),
        |x| x.distance(centre) < radius,
        |_| Vec2::ZERO,
    );
    scene
        .walls
        .push(Wall::rectangle(min, max, FluidSide::Inside));
    scene.expected_speed = expected;
    scene
}

/// The container of a sloshing scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Container {
    /// A circle of this radius (m).
    Circle {
        /// Radius (m).
        radius: f32,
    },
    /// A regular polygon with this many sides and circumradius (m), one edge
    /// flat at the bottom, so most walls are not axis-aligned.
    Polygon {
        /// Number of sides (≥ 3).
        sides: u32,
        /// Circumradius (m).
        radius: f32,
    },
}

/// Water filling the lower `fill` fraction (by height) of a round or
/// polygonal container that oscillates horizontally with `amplitude` (m) at
/// `frequency` (Hz).
pub fn sloshing(
    container: Container,
    fill: f32,
    amplitude: f32,
    frequency: f32,
    particle_spacing: f32,
) -> Scene {
    let mut fluid = FluidParameters::water(particle_spacing);
    let (radius, wall) = match container {
        Container::Circle { radius } => (
            radius,
            Wall::circle(
                Vec2::ZERO,
                radius,
                FluidSide::Inside,
                0.5 * particle_spacing,
            ),
        ),
        Container::Polygon { sides, radius } => {
            let sides = sides.max(3);
            let start = -PI / 2.0 - PI / sides as f32;
            let points = (0..sides)
                .map(|k| {
                    let angle = start + TAU * k as f32 / sides as f32;
                    radius * Vec2::new(angle.cos(), angle.sin())
                })
                .collect();
            (radius, Wall::polygon(points, FluidSide::Inside))
        }
    };
    let motion = WallMotion::Oscillate {
        amplitude: Vec2::new(amplitude, 0.0),
        frequency,
    };
    let wall = wall.with_motion(motion).with_restitution(0.3);
    let wall_speed = TAU * frequency * amplitude;
    let expected = (2.0 * STANDARD_GRAVITY * 2.0 * radius * fill).sqrt() + 2.0 * wall_speed;
    fluid.sound_speed = sound_speed_for(expected);
    fluid.artificial_viscosity = IMPACT_ARTIFICIAL_VISCOSITY;
    let margin = 2.0 * particle_spacing + amplitude.abs();
    let domain = Scene::with_margin(Vec2::splat(-radius), Vec2::splat(radius), margin);
    let mut scene = Scene::empty("sloshing", fluid, domain);
    let surface = -radius + 2.0 * radius * fill;
    // Keep the first particles a half spacing off the wall, as in a box.
    let clearance = 0.5 * particle_spacing;
    scene.fill(
        Vec2::splat(-radius),
        Vec2::new(radius, surface),
        |x| wall.signed_distance(x).distance >= clearance,
        |_| Vec2::ZERO,
    );
    scene.walls.push(wall);
    scene.expected_speed = expected;
    scene
}

/// A closed channel `length × height` with water filling `water_length` at
/// its right end and a piston (a vertical plate) at its left edge that moves
/// right at `speed` from t = 0 until it has travelled `stroke`.
pub fn piston(
    length: f32,
    height: f32,
    water_length: f32,
    speed: f32,
    stroke: f32,
    particle_spacing: f32,
) -> Scene {
    let mut fluid = FluidParameters::water(particle_spacing);
    let expected = (STANDARD_GRAVITY * height).sqrt() + 2.0 * speed;
    fluid.sound_speed = sound_speed_for(expected);
    let (min, max) = (Vec2::ZERO, Vec2::new(length, 2.0 * height));
    let mut scene = Scene::empty(
        "piston",
        fluid,
        Scene::with_margin(min, max, 2.0 * particle_spacing),
    );
    let start = length - water_length;
    scene.fill_rectangle(Vec2::new(start, 0.0), Vec2::new(length, height), Vec2::ZERO);
    scene
        .walls
        .push(Wall::rectangle(min, max, FluidSide::Inside));
    let plate_x = start - 0.5 * particle_spacing;
    let motion = WallMotion::Translate {
        velocity: Vec2::new(speed, 0.0),
        start: 0.0,
        stop: stroke / speed,
    };
    scene.walls.push(
        Wall::segment(Vec2::new(plate_x, 0.0), Vec2::new(plate_x, 2.0 * height))
            .with_motion(motion),
    );
    scene.expected_speed = expected;
    scene
}

/// Plane channel flow between plates at y = 0 and y = `width`, periodic in x
/// (Morris, Fox & Zhu 1997). `body_force` drives Poiseuille flow; `lid_speed`
/// moves the upper plate for Couette flow. Water-like ν = 1e-6 m²/s.
pub fn channel(width: f32, particle_spacing: f32, body_force: f32, lid_speed: f32) -> Scene {
    let mut fluid = FluidParameters::water(particle_spacing);
    fluid.gravity = Vec2::ZERO;
    fluid.dynamic_viscosity = 1e-3;
    let nu = fluid.kinematic_viscosity();
    let poiseuille_peak = body_force * width * width / (8.0 * nu);
    let expected = poiseuille_peak.max(lid_speed.abs());
    fluid.sound_speed = sound_speed_for(expected).max(1e-6);
    fluid.time_step = crate::params::TimeStep::adaptive(1.0);
    let period = (width / particle_spacing).round().max(4.0) * particle_spacing;
    let domain = Domain {
        min: Vec2::new(0.0, -2.0 * particle_spacing),
        max: Vec2::new(period, width + 2.0 * particle_spacing),
        periodic: Periodic { x: true, y: false },
    };
    let name = if lid_speed != 0.0 {
        "couette"
    } else {
        "poiseuille"
    };
    let mut scene = Scene::empty(name, fluid, domain);
    scene.fill_rectangle(Vec2::ZERO, Vec2::new(period, width), Vec2::ZERO);
    scene
        .walls
        .push(Wall::segment(Vec2::new(0.0, 0.0), Vec2::new(period, 0.0)));
    let lid = Wall::segment(Vec2::new(0.0, width), Vec2::new(period, width));
    scene.walls.push(if lid_speed != 0.0 {
        lid.with_motion(WallMotion::Slide {
            velocity: Vec2::new(lid_speed, 0.0),
        })
    } else {
        lid
    });
    scene.body_force = Vec2::new(body_force, 0.0);
    scene.expected_speed = expected;
    scene
}

/// Start-up Poiseuille flow after Morris et al. (1997), as in VALIDATION.md:
/// L = 1 mm, F = 2e-4 m/s², u_max = F L²/(8ν) = 2.5e-5 m/s.
pub fn poiseuille(particle_spacing: f32) -> Scene {
    channel(1e-3, particle_spacing, 2e-4, 0.0)
}

/// Start-up Couette flow after Morris et al. (1997): L = 1 mm, lid at 2.5e-5 m/s.
pub fn couette(particle_spacing: f32) -> Scene {
    channel(1e-3, particle_spacing, 0.0, 2.5e-5)
}

/// The Taylor–Green vortex in the periodic unit square with peak speed 1 m/s
/// and Reynolds number `reynolds` (ν = 1/Re), `n × n` particles:
/// `u = −cos(2πx) sin(2πy)`, `v = sin(2πx) cos(2πy)`. Negative pressure is
/// essential here, so it is not clamped.
pub fn taylor_green(reynolds: f32, n: usize) -> Scene {
    let dx = 1.0 / n.max(4) as f32;
    let mut fluid = FluidParameters::water(dx);
    fluid.gravity = Vec2::ZERO;
    fluid.clamp_negative_pressure = false;
    fluid.dynamic_viscosity = fluid.rest_density / reynolds;
    fluid.sound_speed = sound_speed_for(1.0);
    fluid.support_ratio = 3.0;
    fluid.transport_pressure = fluid.rest_density * fluid.sound_speed * fluid.sound_speed;
    let domain = Domain {
        min: Vec2::ZERO,
        max: Vec2::ONE,
        periodic: Periodic { x: true, y: true },
    };
    let mut scene = Scene::empty("taylor_green", fluid, domain);
    scene.fill(
        Vec2::ZERO,
        Vec2::ONE,
        |_| true,
        |x| {
            let (a, b) = (TAU * x.x, TAU * x.y);
            Vec2::new(-a.cos() * b.sin(), a.sin() * b.cos())
        },
    );
    // The vortex's pressure p = −ρ0 U²/4 (cos 4πx + cos 4πy) from the start:
    // densities follow positions (summation), so the lattice is displaced by
    // ξ with −∇·ξ = p/(ρ0 c0²), ξ = U²/(16π c0²) (sin 4πx, sin 4πy). Without it
    // the unbalanced start sends sound waves through the box that stay in the
    // peak speed.
    let amplitude = 1.0 / (8.0 * TAU * fluid.sound_speed * fluid.sound_speed);
    for x in &mut scene.positions {
        *x += amplitude * Vec2::new((2.0 * TAU * x.x).sin(), (2.0 * TAU * x.y).sin());
    }
    scene.expected_speed = 1.0;
    scene
}
