//! SPH blood in the beating ventricle (HEART.md §5): [`HeartSimulation`]
//! builds an [`sph_solver::Scene`] from the 0-D + cable model's wall and
//! advances model, cable, wall and SPH together.
//!
//! # Walls (solver wall indices)
//! 0. The ventricle: a [`WallMotion::Kinematic`] polyline, left hinge →
//!    apex → right hinge, set every step with
//!    [`Solver::set_wall_state`] to the model's wall at the start of the
//!    step, with vertex velocities `(x(t + dt) − x(t))/dt` (finite difference
//!    over the step, so the solver's own vertex motion lands exactly on the
//!    next wall).
//! 1. The valve plane and stubs, static: the plane y = 0 from −2.7 to
//!    +2.7 cm with the two ports cut out, the atrial stub (2 cm) above the
//!    mitral port and the aortic root (3 cm) above the aortic port, both
//!    capped at the top.
//! 2. and 3. The port "doors" (mitral, aortic), kinematic segments. Walls
//!    cannot be added or removed after construction, so a **closed port is a
//!    segment across the port** at y = 0 and an **open port is the same
//!    segment swung up to lie on the stub's side wall** (from the port's
//!    outer edge upward; both are moved in one step, with zero velocity).
//!    (It starts 2.5 dx above the plane, see `door_positions`.) Lying on the side wall it changes nothing: the Akinci volumes of
//!    overlapping wall particles share the wall's density contribution, and
//!    the collision layer sees the same surface twice.
//!
//! # Openings
//! An [`Inflow`] across the atrial stub dx/4 (the contact distance) below its cap, open exactly in
//! the steps when the 0-D mitral flow is positive, emitting at velocity
//! `(dA/dt)/(n dx)` downward, with `n = round(port width/dx)` particles per
//! row (so the emitted area rate equals the chamber's area rate exactly);
//! an [`Outflow`] box in the top 4 dx of the aortic root, open exactly when
//! the aortic flow is positive.
//!
//! # Time step
//! The solver's adaptive step (acoustic, force and viscous limits), capped
//! at [`SphParameters::time_step`]. The step is only known after it is
//! taken, so the wall velocities of a step are those of the previous one
//! (backward difference) and the model follows the solver by the step it
//! took; the wall is reset to the model's wall before every step. (A fixed
//! step would let the velocities be exact finite differences over the step,
//! but the force limit near wall corners is far below the viscous one at
//! the start, so a fixed step moves particles more than h/2.)
//!
//! # Chamber area
//! The SPH chamber area is `A_SPH = N_chamber dx²` with `N_chamber` the
//! fluid particles below the valve plane (y < 0): at rest density each
//! particle of the lattice occupies dx², and the wall particles are
//! calibrated so the first row sits dx/2 from the wall, i.e. the fluid
//! fills the polygon up to the wall. The initial lattice cannot fit a curved
//! wall exactly (particles are kept ≥ `fill_clearance`·dx from it), so the
//! initial offset `N(0) dx² − A(0)` is reported
//! ([`HeartSimulation::fill_offset`]) and the tracking error is that of the
//! change: `|N(t) dx² − offset − A(t)|/A(t)`.

use std::fmt::Write as _;

use glam::{DVec2, Vec2};
use sph_solver::boundary::{Wall, WallMotion};
use sph_solver::{Domain, FluidParameters, Inflow, Outflow, Periodic, Scene, Solver, TimeStep};

use crate::error::{HeartError, invalid, positive};
use crate::geometry::WallShape;
use crate::model::{BeatMetrics, HeartModel, HeartParameters};
use crate::units::{to_ml, to_mmhg};

/// Solver wall index of the ventricle.
pub const VENTRICLE_WALL: usize = 0;
/// Solver wall index of the valve plane and stubs.
pub const VALVE_PLANE_WALL: usize = 1;
/// Solver wall index of the mitral door.
pub const MITRAL_DOOR: usize = 2;
/// Solver wall index of the aortic door.
pub const AORTIC_DOOR: usize = 3;

/// SPH settings of the heart scene (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphParameters {
    /// Particle spacing dx (m). Default 1e-3 (about 3,400 chamber particles).
    pub particle_spacing: f64,
    /// Kinematic viscosity ν (m²/s). Default 2e-5 (physiological 3.3e-6 is
    /// Re ≈ 6000, too high for 2-D SPH).
    pub kinematic_viscosity: f64,
    /// Blood density ρ0 (kg/m³). Default 1060.
    pub rest_density: f64,
    /// Numerical sound speed c0 (m/s). Default 10.
    pub sound_speed: f64,
    /// Largest flow speed expected (m/s), for the time step. Default 1.
    pub expected_speed: f64,
    /// Gravity (m/s²). Default zero (2-D long-axis, supine).
    pub gravity: DVec2,
    /// Beats of the 0-D model run before the SPH starts (periodic steady
    /// state in about 5). Default 5.
    pub warmup_beats: usize,
    /// Time after the SA upstroke that ends the warm-up at which the SPH
    /// starts (s). Default 0.
    pub start_offset: f64,
    /// Smallest distance of initial particles from a wall, in dx. Default 0.4.
    pub fill_clearance: f64,
}

impl Default for SphParameters {
    fn default() -> Self {
        Self {
            particle_spacing: 1e-3,
            kinematic_viscosity: 2e-5,
            rest_density: 1060.0,
            sound_speed: 10.0,
            expected_speed: 1.0,
            gravity: DVec2::ZERO,
            warmup_beats: 5,
            start_offset: 0.0,
            fill_clearance: 0.4,
        }
    }
}

impl SphParameters {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), HeartError> {
        positive("sph.particle_spacing", self.particle_spacing)?;
        if self.particle_spacing > 5e-3 {
            return Err(invalid(
                "sph.particle_spacing",
                self.particle_spacing,
                "≤ 5e-3 m (the ports are 13–14 mm wide)",
            ));
        }
        positive("sph.kinematic_viscosity", self.kinematic_viscosity)?;
        positive("sph.rest_density", self.rest_density)?;
        positive("sph.sound_speed", self.sound_speed)?;
        positive("sph.expected_speed", self.expected_speed)?;
        if !self.gravity.is_finite() {
            return Err(invalid("sph.gravity", self.gravity, "finite components"));
        }
        if !(self.start_offset.is_finite() && self.start_offset >= 0.0) {
            return Err(invalid(
                "sph.start_offset",
                self.start_offset,
                "a finite time ≥ 0 s",
            ));
        }
        crate::error::within("sph.fill_clearance", self.fill_clearance, 0.25, 1.0)
    }

    /// The largest SPH time step (s): `min(0.125 ℓ²/ν, 0.4 ℓ/(c0 + u))`,
    /// ℓ = dx (h = 2 dx); the solver's adaptive step may take smaller ones.
    pub fn time_step(&self) -> f64 {
        let smoothing = self.particle_spacing;
        let viscous = 0.125 * smoothing * smoothing / self.kinematic_viscosity;
        let acoustic = 0.4 * smoothing / (self.sound_speed + self.expected_speed);
        viscous.min(acoustic)
    }
}

/// One row of the coupled time series (every 1 ms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphSample {
    /// Time since the model started (s).
    pub time: f64,
    /// SA membrane variable v.
    pub v_sa: f64,
    /// Mean activation e.
    pub activation: f64,
    /// 0-D volume (m³).
    pub volume: f64,
    /// Prescribed cavity area (m²), the wall polygon's.
    pub area: f64,
    /// SPH chamber area `N_chamber dx²` (m²).
    pub sph_area: f64,
    /// LV pressure of the 0-D model (Pa).
    pub p_lv: f64,
    /// Aortic pressure (Pa).
    pub p_ao: f64,
    /// Mitral and aortic flows (m³/s).
    pub flows: (f64, f64),
    /// Valve states (mitral, aortic).
    pub open: (bool, bool),
    /// Fluid particles in total.
    pub particles: usize,
    /// Fluid particles below the valve plane.
    pub chamber_particles: usize,
    /// Particles created and removed so far.
    pub created: u64,
    /// Particles removed so far.
    pub removed: u64,
    /// Kinetic energy (J per metre of depth).
    pub kinetic_energy: f64,
    /// Largest compression max(ρ/ρ0) − 1 of the last step.
    pub max_density_error: f64,
    /// Mean SPH pressure of the chamber particles (Pa).
    pub mean_pressure: f64,
    /// Fluid particles outside the chamber + stubs polygon (leaks; 0).
    pub outside: usize,
}

/// The coupled simulation: 0-D model + cable + wall + SPH.
#[derive(Debug)]
pub struct HeartSimulation {
    model: HeartModel,
    solver: Solver,
    sph: SphParameters,
    dt: f64,
    shape: WallShape,
    doors_open: (bool, bool),
    initial_particles: usize,
    start_time: f64,
    start_beats: usize,
    fill_offset: f64,
    samples: Vec<SphSample>,
    next_sample: f64,
    min_dt: f64,
    area_rate: f64,
    bookkeeping_ok: bool,
    max_density_error: f64,
    min_hinge_clearance: f64,
    emitted_width: f64,
    velocities: Vec<Vec2>,
}

fn to_f32(p: DVec2) -> Vec2 {
    p.as_vec2()
}

/// Distance from `p` to segment `a`–`b`.
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    p.distance(a + t * ab)
}

/// Crossing-number point-in-polygon test.
fn polygon_contains(polygon: &[DVec2], p: DVec2) -> bool {
    let n = polygon.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (polygon[k], polygon[(k + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

impl HeartSimulation {
    /// Runs the 0-D model through `sph.warmup_beats` beats plus
    /// `sph.start_offset`, then builds the SPH scene from the wall at that
    /// instant (chamber and stubs filled at rest) and the solver.
    pub fn new(heart: HeartParameters, sph: SphParameters) -> Result<Self, HeartError> {
        sph.validate()?;
        let g = heart.geometry;
        for (field, width, height) in [
            (
                "geometry.atrial_stub_height",
                g.mitral_port[1] - g.mitral_port[0],
                g.atrial_stub_height,
            ),
            (
                "geometry.aortic_stub_height",
                g.aortic_port[1] - g.aortic_port[0],
                g.aortic_stub_height,
            ),
        ] {
            if height <= width + 2.5 * sph.particle_spacing {
                return Err(invalid(
                    field,
                    height,
                    format!(
                        "> port width {width} m + 2.5 dx (the open door lies along the stub wall)"
                    ),
                ));
            }
        }
        let mut model = HeartModel::new(heart)?;
        model.run_beats(sph.warmup_beats);
        model.advance(sph.start_offset);
        let shape = model.wall_shape();
        let dx = sph.particle_spacing;
        let dt = sph.time_step();

        let mut fluid = FluidParameters::water(dx as f32);
        fluid.rest_density = sph.rest_density as f32;
        fluid.dynamic_viscosity = (sph.rest_density * sph.kinematic_viscosity) as f32;
        fluid.sound_speed = sph.sound_speed as f32;
        fluid.gravity = sph.gravity.as_vec2();
        fluid.time_step = TimeStep::adaptive(dt as f32);

        let (m0, m1) = (g.mitral_port[0], g.mitral_port[1]);
        let (a0, a1) = (g.aortic_port[0], g.aortic_port[1]);
        let (ha, hao, w) = (
            g.atrial_stub_height,
            g.aortic_stub_height,
            g.valve_plane_half_width,
        );
        let deepest = g.long_axis_at(2.0 * g.end_diastolic_volume());
        let margin = 4.0 * dx;
        let domain = Domain {
            min: Vec2::new((-w - margin) as f32, (-deepest - margin) as f32),
            max: Vec2::new((w + margin) as f32, (ha.max(hao) + margin) as f32),
            periodic: Periodic::default(),
        };
        let mut scene = Scene::empty("heart", fluid, domain);
        scene.expected_speed = sph.expected_speed as f32;

        // The plane runs 2 dx past ±w so the hinges always end on it.
        let reach = w + 2.0 * dx;
        let plane: Vec<DVec2> = [
            (-reach, 0.0),
            (m0, 0.0),
            (m0, ha),
            (m1, ha),
            (m1, 0.0),
            (a0, 0.0),
            (a0, hao),
            (a1, hao),
            (a1, 0.0),
            (reach, 0.0),
        ]
        .iter()
        .map(|&(x, y)| DVec2::new(x, y))
        .collect();
        let (mitral_open, aortic_open) = model.valves_open();
        let doors = Self::door_positions(&g, dx);
        scene.walls.push(
            Wall::polyline(shape.points.iter().copied().map(to_f32).collect())
                .with_motion(WallMotion::Kinematic),
        );
        scene
            .walls
            .push(Wall::polyline(plane.iter().copied().map(to_f32).collect()));
        for (door, open) in [(doors.0, mitral_open), (doors.1, aortic_open)] {
            let [a, b] = if open { door.1 } else { door.0 };
            scene
                .walls
                .push(Wall::segment(to_f32(a), to_f32(b)).with_motion(WallMotion::Kinematic));
        }

        // Inflow at the contact distance dx/4 below the atrial cap: no particle
        // can sit above it, so none escapes the buffer upward and is overrun by
        // new rows. Outflow in the top 4 dx of the aortic root.
        let inflow_y = ha - 0.25 * dx;
        let mut inflow = Inflow::new(
            Vec2::new(m0 as f32, inflow_y as f32),
            Vec2::new(m1 as f32, inflow_y as f32),
            Vec2::new(0.0, -1e-3),
        );
        inflow.open = false;
        scene.inflows.push(inflow);
        let outflow_bottom = hao - 4.0 * dx;
        let mut outflow = Outflow::new(
            Vec2::new(a0 as f32, outflow_bottom as f32),
            Vec2::new(a1 as f32, (hao + dx) as f32),
        );
        outflow.open = false;
        scene.outflows.push(outflow);
        let count = ((m1 - m0) / dx).round().max(1.0);
        let emitted_width = count * dx;

        // Fill: lattice points inside the chamber or a stub, clear of every wall.
        let clearance = sph.fill_clearance * dx;
        // No fluid within h − dx/2 above a closed door, so the two sides do
        // not see each other through the single sheet of wall particles.
        let door_clearance = 2.0 * dx - 0.5 * dx;
        let closed_doors = [doors.0.0, doors.1.0];
        let near_wall = |p: DVec2| {
            let polyline = |pts: &[DVec2]| {
                pts.windows(2)
                    .any(|s| segment_distance(p, s[0], s[1]) < clearance)
            };
            polyline(&shape.points)
                || polyline(&plane)
                || closed_doors
                    .iter()
                    .zip([mitral_open, aortic_open])
                    .any(|(d, open)| {
                        let limit = if p.y > 0.0 { door_clearance } else { clearance };
                        !open && segment_distance(p, d[0], d[1]) < limit
                    })
        };
        let inside = |p: DVec2| {
            (p.y < 0.0 && polygon_contains(&shape.points, p))
                || (p.x > m0 && p.x < m1 && p.y > 0.0 && p.y < ha)
                || (p.x > a0 && p.x < a1 && p.y > 0.0 && p.y < outflow_bottom)
        };
        let (nx0, nx1) = ((-w / dx).floor() as i64, (w / dx).ceil() as i64);
        let (ny0, ny1) = (
            (-deepest / dx).floor() as i64,
            (ha.max(hao) / dx).ceil() as i64,
        );
        for j in ny0..ny1 {
            for i in nx0..nx1 {
                let p = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                if inside(p) && !near_wall(p) {
                    scene.positions.push(to_f32(p));
                    scene.velocities.push(Vec2::ZERO);
                }
            }
        }
        let chamber_count = scene.positions.iter().filter(|p| p.y < 0.0).count();
        let fill_offset = chamber_count as f64 * dx * dx - shape.area;
        let initial_particles = scene.positions.len();
        let solver = Solver::new(scene)?;
        // The wall's velocity at the start, by a forward difference on a copy.
        let probe_dt = 1e-5;
        let mut probe = model.clone();
        probe.advance(probe_dt);
        let probe_shape = probe.wall_shape();
        let velocities: Vec<Vec2> = shape
            .points
            .iter()
            .zip(&probe_shape.points)
            .map(|(a, b)| ((*b - *a) / probe_dt).as_vec2())
            .collect();
        let area_rate = (probe_shape.area - shape.area) / probe_dt;
        let start_time = model.time();
        let start_beats = model.beats().len();
        let clearance = shape.hinge_clearance(&g);
        let mut simulation = Self {
            model,
            solver,
            sph,
            dt,
            shape,
            doors_open: (mitral_open, aortic_open),
            initial_particles,
            start_time,
            start_beats,
            fill_offset,
            samples: Vec::new(),
            next_sample: start_time,
            min_dt: f64::INFINITY,
            area_rate,
            bookkeeping_ok: true,
            max_density_error: 0.0,
            min_hinge_clearance: clearance,
            emitted_width,
            velocities,
        };
        simulation.record_sample(0.0);
        Ok(simulation)
    }

    /// Door end points `((closed, open) mitral, (closed, open) aortic)`:
    /// closed across the port; open along the stub's outer side wall,
    /// starting 2.5 dx above the valve plane. (An open segment's side test is
    /// that of its infinite line, also beyond its ends, so an open door
    /// ending at the port corner would flip chamber particles passing under
    /// the corner; 2.5 dx > h keeps its end out of their reach.)
    #[allow(clippy::type_complexity)]
    fn door_positions(
        g: &crate::geometry::GeometryParameters,
        dx: f64,
    ) -> (([DVec2; 2], [DVec2; 2]), ([DVec2; 2], [DVec2; 2])) {
        let lift = 2.5 * dx;
        let door = |x0: f64, x1: f64, hinge: f64| {
            let width = x1 - x0;
            (
                [DVec2::new(x0, 0.0), DVec2::new(x1, 0.0)],
                [DVec2::new(hinge, lift), DVec2::new(hinge, lift + width)],
            )
        };
        (
            door(g.mitral_port[0], g.mitral_port[1], g.mitral_port[0]),
            door(g.aortic_port[0], g.aortic_port[1], g.aortic_port[1]),
        )
    }

    /// Advances SPH, model, cable and wall by one SPH step (adaptive dt)
    /// and returns the solver's stats.
    ///
    /// The wall is set to the model's wall at the start of the step with
    /// the vertex velocities of the previous step (backward difference), the
    /// valves and the inflow velocity likewise; after the step the model is
    /// advanced by the step the solver took, and the next step starts from
    /// the model's wall again, so the O(dt²) lag never accumulates.
    pub fn step(&mut self) -> Result<sph_solver::StepStats, HeartError> {
        let positions: Vec<Vec2> = self.shape.points.iter().copied().map(to_f32).collect();
        self.solver
            .set_wall_state(VENTRICLE_WALL, &positions, &self.velocities)?;
        let (mitral_open, aortic_open) = self.model.valves_open();
        let g = self.model.parameters().geometry;
        let doors = Self::door_positions(&g, self.sph.particle_spacing);
        let zero = [Vec2::ZERO; 2];
        if mitral_open != self.doors_open.0 {
            let d = if mitral_open { doors.0.1 } else { doors.0.0 };
            self.solver
                .set_wall_state(MITRAL_DOOR, &[to_f32(d[0]), to_f32(d[1])], &zero)?;
        }
        if aortic_open != self.doors_open.1 {
            let d = if aortic_open { doors.1.1 } else { doors.1.0 };
            self.solver
                .set_wall_state(AORTIC_DOOR, &[to_f32(d[0]), to_f32(d[1])], &zero)?;
        }
        self.doors_open = (mitral_open, aortic_open);
        let inflow = &mut self.solver.inflows_mut()[0];
        inflow.open = mitral_open;
        inflow.velocity = Vec2::new(0.0, -(self.area_rate.max(0.0) / self.emitted_width) as f32);
        self.solver.outflows_mut()[0].open = aortic_open;

        let stats = self.solver.step()?;
        let dt = f64::from(stats.dt);
        self.min_dt = self.min_dt.min(dt);
        let area_before = self.shape.area;
        self.model.advance(dt);
        let next = self.model.wall_shape();
        self.velocities.clear();
        self.velocities.extend(
            self.shape
                .points
                .iter()
                .zip(&next.points)
                .map(|(a, b)| ((*b - *a) / dt).as_vec2()),
        );
        self.area_rate = (next.area - area_before) / dt;
        let expected = self.initial_particles as i64 + stats.created as i64 - stats.removed as i64;
        if expected != stats.particle_count as i64 {
            self.bookkeeping_ok = false;
        }
        self.max_density_error = self
            .max_density_error
            .max(f64::from(stats.max_density_error));
        self.min_hinge_clearance = self.min_hinge_clearance.min(next.hinge_clearance(&g));
        self.shape = next;
        if self.model.time() + 1e-12 >= self.next_sample {
            self.record_sample(f64::from(stats.max_density_error));
        }
        Ok(stats)
    }

    /// Steps until the model time has advanced by `duration` seconds.
    pub fn run_for(&mut self, duration: f64) -> Result<(), HeartError> {
        let end = self.model.time() + duration;
        while self.model.time() < end {
            self.step()?;
        }
        Ok(())
    }

    /// Steps until one more beat of the model has completed (the next SA
    /// upstroke after the current beat).
    pub fn run_beat(&mut self) -> Result<(), HeartError> {
        let target = self.model.beats().len() + 1;
        while self.model.beats().len() < target {
            self.step()?;
        }
        Ok(())
    }

    fn record_sample(&mut self, max_density_error: f64) {
        let dx = self.sph.particle_spacing;
        let particles = self.solver.particles();
        let positions = particles.positions();
        let pressures = particles.pressures();
        let mut chamber = 0usize;
        let mut pressure_sum = 0.0;
        for (p, pressure) in positions.iter().zip(pressures) {
            if p.y < 0.0 {
                chamber += 1;
                pressure_sum += f64::from(*pressure);
            }
        }
        let container = self.container_polygon();
        let outside = positions
            .iter()
            .filter(|p| !polygon_contains(&container, p.as_dvec2()))
            .count();
        let c = self.model.parameters().circulation;
        let state = self.model.state();
        let counters = self.solver.counters();
        let (kinetic, _) = self.solver.energies();
        self.samples.push(SphSample {
            time: self.model.time(),
            v_sa: self.model.electro().sa_v(),
            activation: self.model.electro().mean_activation(),
            volume: state.volume,
            area: self.shape.area,
            sph_area: chamber as f64 * dx * dx,
            p_lv: state.p_lv(&c),
            p_ao: state.p_ao(&c),
            flows: self.model.last_flows(),
            open: self.model.valves_open(),
            particles: positions.len(),
            chamber_particles: chamber,
            created: counters.created,
            removed: counters.removed,
            kinetic_energy: kinetic,
            max_density_error,
            mean_pressure: if chamber > 0 {
                pressure_sum / chamber as f64
            } else {
                0.0
            },
            outside,
        });
        while self.next_sample <= self.model.time() + 1e-12 {
            self.next_sample += self.model.parameters().timing.sample_interval;
        }
    }

    /// The fluid region: chamber (below the current wall) and both stubs,
    /// as one polygon (m), counter-clockwise.
    pub fn container_polygon(&self) -> Vec<DVec2> {
        let g = self.model.parameters().geometry;
        let mut polygon: Vec<DVec2> = self.solver.boundaries().walls()[VENTRICLE_WALL]
            .vertices()
            .iter()
            .map(|v| v.as_dvec2())
            .collect();
        let (m0, m1) = (g.mitral_port[0], g.mitral_port[1]);
        let (a0, a1) = (g.aortic_port[0], g.aortic_port[1]);
        let (ha, hao) = (g.atrial_stub_height, g.aortic_stub_height);
        polygon.extend(
            [
                (a1, 0.0),
                (a1, hao),
                (a0, hao),
                (a0, 0.0),
                (m1, 0.0),
                (m1, ha),
                (m0, ha),
                (m0, 0.0),
            ]
            .iter()
            .map(|&(x, y)| DVec2::new(x, y)),
        );
        polygon
    }

    /// Reported pressure per particle (Pa): `P_LV(t) + p_SPH − mean(p_SPH)`,
    /// the mean over the chamber particles (the SPH pressure is only the
    /// dynamic part).
    pub fn reported_pressures(&self) -> Vec<f64> {
        let particles = self.solver.particles();
        let mean = self.samples.last().map_or(0.0, |s| s.mean_pressure);
        let p_lv = self.model.p_lv();
        particles
            .pressures()
            .iter()
            .map(|p| p_lv + f64::from(*p) - mean)
            .collect()
    }

    /// The 0-D + cable model driving the wall.
    pub fn model(&self) -> &HeartModel {
        &self.model
    }

    /// The SPH solver.
    pub fn solver(&self) -> &Solver {
        &self.solver
    }

    /// The SPH settings.
    pub fn sph_parameters(&self) -> &SphParameters {
        &self.sph
    }

    /// The largest SPH time step allowed (s), [`SphParameters::time_step`].
    pub fn max_time_step(&self) -> f64 {
        self.dt
    }

    /// The wall now.
    pub fn wall_shape(&self) -> &WallShape {
        &self.shape
    }

    /// Model time when the SPH started (s).
    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    /// Fluid particles at the start.
    pub fn initial_particles(&self) -> usize {
        self.initial_particles
    }

    /// `N_chamber(0) dx² − A(0)` (m²): the initial lattice's misfit to the curved wall.
    pub fn fill_offset(&self) -> f64 {
        self.fill_offset
    }

    /// The coupled 1 ms time series since the SPH started.
    pub fn samples(&self) -> &[SphSample] {
        &self.samples
    }

    /// Beats completed since the SPH started (0-D figures of the driver).
    pub fn beats(&self) -> &[BeatMetrics] {
        &self.model.beats()[self.start_beats..]
    }

    /// The smallest SPH step taken so far (s).
    pub fn min_time_step(&self) -> f64 {
        self.min_dt
    }

    /// Whether `N = N(0) + created − removed` held after every step.
    pub fn bookkeeping_exact(&self) -> bool {
        self.bookkeeping_ok
    }

    /// Largest compression max(ρ/ρ0) − 1 over all steps.
    pub fn max_density_error(&self) -> f64 {
        self.max_density_error
    }

    /// Smallest hinge-to-port distance so far (m).
    pub fn min_hinge_clearance(&self) -> f64 {
        self.min_hinge_clearance
    }

    /// Whether a hinge came closer than 1.5 dx to a port edge (the guard of HEART.md §4).
    pub fn hinge_guard_violated(&self) -> bool {
        self.min_hinge_clearance < 1.5 * self.sph.particle_spacing
    }

    /// Worst area tracking error `|N dx² − offset − A|/A` over the samples.
    pub fn worst_area_tracking(&self) -> f64 {
        self.samples
            .iter()
            .map(|s| (s.sph_area - self.fill_offset - s.area).abs() / s.area)
            .fold(0.0, f64::max)
    }

    /// Largest number of particles outside the fluid region in any sample.
    pub fn worst_leak(&self) -> usize {
        self.samples.iter().map(|s| s.outside).max().unwrap_or(0)
    }

    /// The coupled time series as CSV: `t_s, v_sa, e, volume_ml, area_cm2,
    /// sph_area_cm2, p_lv_mmhg, p_ao_mmhg, q_mv_ml_s, q_av_ml_s, mitral_open,
    /// aortic_open, particles, chamber_particles, created, removed,
    /// kinetic_energy_j_per_m, max_density_error, leaks`.
    pub fn timeseries_csv(&self) -> String {
        let mut out = String::from(
            "t_s,v_sa,e,volume_ml,area_cm2,sph_area_cm2,p_lv_mmhg,p_ao_mmhg,q_mv_ml_s,q_av_ml_s,mitral_open,aortic_open,particles,chamber_particles,created,removed,kinetic_energy_j_per_m,max_density_error,leaks\n",
        );
        for s in &self.samples {
            let _ = writeln!(
                out,
                "{:.4},{:.5},{:.5},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{},{},{},{},{},{},{:.4e},{:.4e},{}",
                s.time,
                s.v_sa,
                s.activation,
                to_ml(s.volume),
                s.area * 1e4,
                s.sph_area * 1e4,
                to_mmhg(s.p_lv),
                to_mmhg(s.p_ao),
                to_ml(s.flows.0),
                to_ml(s.flows.1),
                u8::from(s.open.0),
                u8::from(s.open.1),
                s.particles,
                s.chamber_particles,
                s.created,
                s.removed,
                s.kinetic_energy,
                s.max_density_error,
                s.outside
            );
        }
        out
    }

    /// The beats completed since the SPH started, as CSV ([`crate::model::beats_csv`]).
    pub fn beats_csv(&self) -> String {
        crate::model::beats_csv(self.beats())
    }
}

/// The SPH checks of HEART.md §7 on a coarse run: `duration` seconds
/// starting `start_offset` seconds after an SA upstroke, at spacing
/// `particle_spacing` (m). Leaks, exact bookkeeping, area tracking (2 %) and
/// density error (3 %), each as a [`Check`](crate::validation::Check).
pub fn sph_checks(
    particle_spacing: f64,
    start_offset: f64,
    duration: f64,
) -> Vec<crate::validation::Check> {
    use crate::validation::Check;
    let sph = SphParameters {
        particle_spacing,
        start_offset,
        ..SphParameters::default()
    };
    let outcome = HeartSimulation::new(HeartParameters::default(), sph)
        .and_then(|mut sim| sim.run_for(duration).map(|()| sim));
    let sim = match outcome {
        Ok(sim) => sim,
        Err(e) => {
            return vec![Check {
                name: format!("SPH run ({e})"),
                value: f64::NAN,
                reference: "completes".into(),
                passed: false,
            }];
        }
    };
    let label = format!(
        "dx {:.1} mm, t0 + {:.0} ms, {:.0} ms",
        particle_spacing * 1e3,
        start_offset * 1e3,
        duration * 1e3
    );
    let leaks = sim.worst_leak();
    let tracking = sim.worst_area_tracking();
    let density = sim.max_density_error();
    vec![
        Check {
            name: format!("SPH particles outside chamber + stubs ({label})"),
            value: leaks as f64,
            reference: "0".into(),
            passed: leaks == 0,
        },
        Check {
            name: format!("SPH bookkeeping N = N0 + created − removed ({label})"),
            value: f64::from(u8::from(sim.bookkeeping_exact())),
            reference: "exact every step".into(),
            passed: sim.bookkeeping_exact(),
        },
        Check {
            name: format!("SPH chamber area tracking ({label})"),
            value: tracking,
            reference: "≤ 0.02 (offset-corrected N dx² vs polygon)".into(),
            passed: tracking <= 0.02,
        },
        Check {
            name: format!("SPH max density error ({label})"),
            value: density,
            reference: "< 0.03".into(),
            passed: density < 0.03,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coarse_ejection_keeps_every_particle_and_counts_exactly() {
        // 40 ms of ejection at dx = 2 mm (about 550 steps).
        let sph = SphParameters {
            particle_spacing: 2e-3,
            start_offset: 0.15,
            ..SphParameters::default()
        };
        let mut sim = HeartSimulation::new(HeartParameters::default(), sph).expect("scene");
        assert!(sim.model().valves_open().1, "the run starts in ejection");
        let n0 = sim.initial_particles();
        sim.run_for(0.04).expect("run");
        let counters = sim.solver().counters();
        assert!(counters.removed > 0, "the aortic outflow removed particles");
        assert_eq!(
            counters.created, 0,
            "the mitral port stays shut in ejection"
        );
        assert_eq!(
            sim.solver().particles().len() as i64,
            n0 as i64 + counters.created as i64 - counters.removed as i64
        );
        assert!(sim.bookkeeping_exact());
        assert_eq!(sim.worst_leak(), 0, "no particle outside chamber + stubs");
        assert!(!sim.hinge_guard_violated());
        let s = sim.samples().last().expect("samples");
        println!(
            "area tracking {:.4}, max density error {:.4}, fill offset {:.3} cm², A {:.3} cm², N dx² {:.3} cm²",
            sim.worst_area_tracking(),
            sim.max_density_error(),
            sim.fill_offset() * 1e4,
            s.area * 1e4,
            s.sph_area * 1e4
        );
        // The reported pressure is the 0-D LV pressure plus the dynamic SPH part.
        let reported = sim.reported_pressures();
        let mean: f64 = reported.iter().sum::<f64>() / reported.len() as f64;
        assert!((mean - sim.model().p_lv()).abs() < 0.5 * sim.model().p_lv());
        assert!(sim.timeseries_csv().lines().count() > 30);
    }

    #[test]
    fn coarse_filling_emits_through_the_mitral_port() {
        // 30 ms of rapid filling at dx = 2 mm.
        let sph = SphParameters {
            particle_spacing: 2e-3,
            start_offset: 0.5,
            ..SphParameters::default()
        };
        let mut sim = HeartSimulation::new(HeartParameters::default(), sph).expect("scene");
        assert!(sim.model().valves_open().0, "the run starts in filling");
        sim.run_for(0.03).expect("run");
        let counters = sim.solver().counters();
        assert!(
            counters.created > 0 && counters.removed == 0,
            "{counters:?}"
        );
        assert!(sim.bookkeeping_exact());
        assert_eq!(sim.worst_leak(), 0);
        println!(
            "filling: area tracking {:.4}, max density error {:.4}",
            sim.worst_area_tracking(),
            sim.max_density_error()
        );
    }

    #[test]
    fn bad_sph_parameters_name_the_field() {
        let sph = SphParameters {
            particle_spacing: -1.0,
            ..SphParameters::default()
        };
        match HeartSimulation::new(HeartParameters::default(), sph) {
            Err(HeartError::InvalidParameter { field, .. }) => {
                assert_eq!(field, "sph.particle_spacing");
            }
            other => panic!("{:?}", other.map(|_| ())),
        }
    }
}
