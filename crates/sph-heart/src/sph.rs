//! SPH blood in the beating ventricle (docs/heart.md §5): [`HeartSimulation`]
//! builds an [`sph_solver::Scene`] from the 0-D + cable model's wall and
//! advances model, cable, wall and SPH together.
//!
//! # Walls (solver wall indices)
//! Both walls are one-sided ([`FluidSide`]): dummy layers on the solid side
//! only, corners filled as a closed container's are.
//! 0. The ventricle: a [`WallMotion::Kinematic`] polyline, left hinge →
//!    apex → right hinge (blood on its left), set every step with
//!    [`Solver::set_wall_state`] to the model's wall at the start of the
//!    step, with vertex velocities `(x(t + dt) − x(t))/dt` (finite difference
//!    over the step, so the solver's own vertex motion lands exactly on the
//!    next wall).
//! 1. The valve plane and stubs, static (blood on its right): the plane
//!    y = 0 from −2.7 to +2.7 cm with the two ports cut out, the atrial stub
//!    (2 cm) above the mitral port and the aortic root (3 cm) above the
//!    aortic port, both capped at the top. The four port lips are rounded
//!    ([`SphParameters::outer_lip_radius`], [`SphParameters::inner_lip_radius`]):
//!    at a square lip the blood entering the aortic port turns around a
//!    corner whose potential flow is singular, and the density peaked there.
//!
//! # Valves: held plugs (solver hold indices)
//! A shut port is **its stub's blood held still** ([`Hold`]): the plugs
//! [`MITRAL_PLUG`] and [`AORTIC_PLUG`] cover the atrial stub and the aortic
//! root (over the rounded lips) and are active exactly while the 0-D valve is
//! shut. To the chamber's blood a plug is liquid that stands still, so its
//! pressure closes the port, and nothing appears inside anyone's kernel
//! support when a valve shuts or opens (a wall segment switched across the
//! port did, and the density jumped by up to 45 %). A chamber particle that
//! entered a plug would be held there: [`HeartSimulation::closed_port_crossings`]
//! counts them (0).
//!
//! # Openings
//! An [`Inflow`] across the atrial stub dx/2 below its cap (where a lattice's
//! first row sits next to a wall), open exactly in the steps when the 0-D
//! mitral flow is positive, emitting at velocity `(dA/dt)/width` downward
//! (its rows are spaced so that each particle stands for dx², so the emitted
//! area rate equals the chamber's area rate exactly); its buffer strip moves
//! kinematically. An [`Outflow`] box in the top 4 dx of the aortic root,
//! open exactly when the aortic flow is positive, below it the outlet buffer
//! [`AORTIC_OUTLET`], 4 dx of the root moving up kinematically at
//! `−(dA/dt)/width`: a velocity outlet that takes exactly what the wall
//! pushes out, with no sink pulling on the root's blood. Inlet and outlet
//! both prescribe the flow, so the blood is confined: negative pressure is
//! allowed, and the transport velocity (Adami et al. 2013, background
//! pressure ρ0 c0²) keeps the particles evenly spread where the jets shear.
//!
//! # Start
//! Every lattice cell whose centre is inside the chamber gets a particle (so
//! `N dx²` matches the area without bias); the curved wall cuts cells, and
//! the centres closer than `fill_clearance` dx to it are moved out to that
//! distance. Each stub gets a lattice that fits its walls (`round(width/dx)`
//! columns, the inflow's lanes, rows spaced so each particle stands for
//! dx²). [`RELAXATION_STEPS`] damped steps with the wall still and the stubs
//! held then relax the chamber, [`RELAXATION_PORT_STEPS`] more with the
//! valves as they are at the start relax the ports (an open mitral stub's
//! top, where the inflow buffer takes over, stays held), and the solver's
//! clock restarts at 0.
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
//! particle occupies dx², and the dummy walls keep the first row dx/2 from
//! the wall, so the fluid fills the polygon up to the wall. The relaxed
//! start's offset `N(0) dx² − A(0)` is reported
//! ([`HeartSimulation::fill_offset`]; a few particles) and the tracking
//! error is that of the change: `|N(t) dx² − offset − A(t)|/A(t)`.

use std::fmt::Write as _;

use glam::{DVec2, Vec2};
use sph_solver::boundary::{FluidSide, Wall, WallMotion};
use sph_solver::{
    Domain, FluidParameters, Hold, Inflow, Outflow, Periodic, Scene, Solver, TimeStep,
};

use crate::error::{HeartError, invalid, positive};
use crate::geometry::WallShape;
use crate::model::{BeatMetrics, HeartModel, HeartParameters};
use crate::units::{to_ml, to_mmhg};

/// Solver wall index of the ventricle.
pub const VENTRICLE_WALL: usize = 0;
/// Solver wall index of the valve plane and stubs.
pub const VALVE_PLANE_WALL: usize = 1;
/// Hold index of the mitral plug (the atrial stub's blood, held while the valve is shut).
pub const MITRAL_PLUG: usize = 0;
/// Hold index of the aortic plug (the aortic root's blood, held while the valve is shut).
pub const AORTIC_PLUG: usize = 1;
/// Hold index of the outlet buffer below the aortic sink.
pub const AORTIC_OUTLET: usize = 2;

/// Damped steps that relax the initial particle arrangement in the chamber
/// (stubs held) before the coupled run starts ([`HeartSimulation::new`]).
pub const RELAXATION_STEPS: usize = 600;

/// Further damped steps with the valves as they are at the start.
pub const RELAXATION_PORT_STEPS: usize = 300;

/// Velocity factor applied after each relaxation step.
const RELAXATION_DAMPING: f32 = 0.9;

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
    /// Numerical sound speed c0 (m/s). Default 15: the ejection jet reaches
    /// about 2 m/s at the aortic lips, and at 10 m/s its density peaks were
    /// 1.5–2× higher (`docs/validation.md`).
    pub sound_speed: f64,
    /// Largest flow speed expected (m/s), for the time step. Default 1.5.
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
    /// Radius (m) of the rounded lips where the valve plane meets the outer
    /// stub walls (mitral x = −1.6 cm, aortic x = 1.5 cm). Default 1e-3
    /// (the hinges come within 2.6 mm of the ports at end-systole).
    pub outer_lip_radius: f64,
    /// Radius (m) of the lips of the 4 mm septum between the ports (the
    /// aorto-mitral continuity). Default 2e-3 (half the septum).
    pub inner_lip_radius: f64,
    /// Kernel support over particle spacing, h/dx (Wendland C2); `None`
    /// (the default) takes [`SphParameters::default_support_ratio`]: 3 at
    /// dx = 1 mm (at 2 the jet's shear layer in the aortic root clumped to
    /// 4.5 %, `docs/validation.md`).
    pub support_ratio: Option<f64>,
}

impl Default for SphParameters {
    fn default() -> Self {
        Self {
            particle_spacing: 1e-3,
            kinematic_viscosity: 2e-5,
            rest_density: 1060.0,
            sound_speed: 15.0,
            expected_speed: 1.5,
            gravity: DVec2::ZERO,
            warmup_beats: 5,
            start_offset: 0.0,
            fill_clearance: 0.4,
            outer_lip_radius: 1e-3,
            inner_lip_radius: 2e-3,
            support_ratio: None,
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
        crate::error::within("sph.fill_clearance", self.fill_clearance, 0.25, 1.0)?;
        crate::error::within("sph.outer_lip_radius", self.outer_lip_radius, 0.0, 2e-3)?;
        crate::error::within("sph.inner_lip_radius", self.inner_lip_radius, 0.0, 2e-3)?;
        match self.support_ratio {
            Some(ratio) => crate::error::within("sph.support_ratio", ratio, 1.5, 4.0),
            None => Ok(()),
        }
    }

    /// The default h/dx for spacing `dx` (m): 3, as long as the support
    /// h = 3 dx stays within 3 mm, else h = 3 mm, but never under 2 dx (so 2
    /// from dx = 1.5 mm on). The support must stay well under the ports
    /// (13–14 mm) and the 4 mm septum: at dx = 2 mm, h = 6 mm blew up in
    /// filling.
    pub fn default_support_ratio(dx: f64) -> f64 {
        (3e-3 / dx).clamp(2.0, 3.0)
    }

    /// The h/dx in use: the chosen one or [`SphParameters::default_support_ratio`].
    pub fn support_ratio(&self) -> f64 {
        self.support_ratio
            .unwrap_or_else(|| Self::default_support_ratio(self.particle_spacing))
    }

    /// The largest SPH time step (s): `min(0.125 ℓ²/ν, 0.4 ℓ/(c0 + u))`,
    /// ℓ = h/2 (the smoothing length); the solver's adaptive step may take smaller ones.
    pub fn time_step(&self) -> f64 {
        let smoothing = 0.5 * self.support_ratio() * self.particle_spacing;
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
    /// The largest density error of every step since the start.
    step_density_errors: Vec<f32>,
    /// Particles in each plug's box when it last was active (None: open).
    plug_counts: [Option<usize>; 2],
    closed_port_crossings: usize,
    min_hinge_clearance: f64,
    emitted_width: f64,
    outlet_width: f32,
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

/// The valve-plane polyline with its four port lips (the vertices on y = 0
/// where the plane meets a stub wall) rounded to quarter circles (four
/// segments), of radius `r_inner` at the septum between the ports (x = `m1`,
/// `a0`) and `r_outer` at the outer lips; a radius 0 leaves the corner.
fn round_port_lips(plane: &[DVec2], r_outer: f64, r_inner: f64, m1: f64, a0: f64) -> Vec<DVec2> {
    let mut out = Vec::with_capacity(plane.len() + 16);
    for (k, &corner) in plane.iter().enumerate() {
        let lip = k > 0 && k + 1 < plane.len() && corner.y == 0.0;
        if !lip {
            out.push(corner);
            continue;
        }
        let r = if corner.x == m1 || corner.x == a0 {
            r_inner
        } else {
            r_outer
        };
        if r <= 0.0 {
            out.push(corner);
            continue;
        }
        let d_in = (corner - plane[k - 1]).normalize();
        let d_out = (plane[k + 1] - corner).normalize();
        let centre = corner - r * d_in + r * d_out;
        let segments = 4;
        for i in 0..=segments {
            let phi = std::f64::consts::FRAC_PI_2 * i as f64 / segments as f64;
            let p = centre + r * (-d_out * phi.cos() + d_in * phi.sin());
            // Two lips meeting (the septum's at full radius) share a point.
            if out.last().is_none_or(|q: &DVec2| q.distance(p) > 1e-9) {
                out.push(p);
            }
        }
    }
    out
}

/// `p` moved away from the nearest point of `polyline` to distance
/// `clearance` if it is closer (unchanged otherwise).
fn clear_of(polyline: &[DVec2], p: DVec2, clearance: f64) -> DVec2 {
    let mut best = (f64::INFINITY, p);
    for s in polyline.windows(2) {
        let ab = s[1] - s[0];
        let t = ((p - s[0]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        let c = s[0] + t * ab;
        let d = p.distance(c);
        if d < best.0 {
            best = (d, c);
        }
    }
    let (d, c) = best;
    if d >= clearance || d <= 0.0 {
        p
    } else {
        c + (p - c) * (clearance / d)
    }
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
    /// instant (chamber and stubs filled at rest) and the solver, relaxes the
    /// blood ([`RELAXATION_STEPS`] + [`RELAXATION_PORT_STEPS`] damped steps
    /// with the wall still) and restarts the solver's clock at 0.
    pub fn new(heart: HeartParameters, sph: SphParameters) -> Result<Self, HeartError> {
        sph.validate()?;
        let g = heart.geometry;
        for (field, height) in [
            ("geometry.atrial_stub_height", g.atrial_stub_height),
            ("geometry.aortic_stub_height", g.aortic_stub_height),
        ] {
            let least = 10.0 * sph.particle_spacing;
            // (A relative hair below, so 2 cm at 2 mm from an f32 spacing passes.)
            if height < least * (1.0 - 1e-6) {
                return Err(invalid(
                    field,
                    height,
                    format!(
                        "≥ 10 dx = {least} m (the inflow buffer, or the outlet buffer and sink, sit in the stub)"
                    ),
                ));
            }
        }
        let septum = g.aortic_port[0] - g.mitral_port[1];
        if 2.0 * sph.inner_lip_radius > septum {
            return Err(invalid(
                "sph.inner_lip_radius",
                sph.inner_lip_radius,
                format!("≤ half the septum between the ports, {} m", 0.5 * septum),
            ));
        }
        // Each stub wall's dummy layers, ceil(h/dx) of them at depths
        // (k + ½) dx, must stay inside the septum: a deeper one would stand
        // in the other stub's blood (where the two walls' layers overlap
        // inside the septum, each point is counted once).
        let ratio = sph.support_ratio();
        let layers = sph_solver::boundary::dummy_layer_count(ratio as f32) as f64;
        let spacing = sph.particle_spacing;
        if (layers - 0.5) * spacing >= septum {
            let most = (septum / spacing + 0.5).ceil() - 1.0;
            return Err(invalid(
                "sph.support_ratio",
                ratio,
                format!(
                    "≤ {most} at dx = {spacing} m (the walls' dummy layers, (⌈h/dx⌉ − ½) dx deep, must stay inside the {septum} m septum between the ports; at least 1.5, so dx ≤ {} m)",
                    septum / 1.5
                ),
            ));
        }
        let room = (g.valve_plane_half_width + g.mitral_port[0])
            .min(g.valve_plane_half_width - g.aortic_port[1]);
        if sph.outer_lip_radius > room {
            return Err(invalid(
                "sph.outer_lip_radius",
                sph.outer_lip_radius,
                format!("≤ the valve plane outside the ports, {room} m"),
            ));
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
        fluid.support_ratio = sph.support_ratio() as f32;
        fluid.gravity = sph.gravity.as_vec2();
        // Confined blood (no free surface): negative pressure is allowed, and
        // the transport velocity (Adami et al. 2013) keeps the particles
        // evenly spread where the jets shear them.
        fluid.clamp_negative_pressure = false;
        fluid.transport_pressure = fluid.rest_density * fluid.sound_speed * fluid.sound_speed;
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
        let (outer, inner) = (sph.outer_lip_radius, sph.inner_lip_radius);
        let plane = round_port_lips(&plane, outer, inner, m1, a0);
        let (mitral_open, aortic_open) = model.valves_open();
        // Both walls are one-sided (layers on the solid side only, corners
        // filled as a closed container's): the ventricle has the blood on its
        // left walking from the left hinge over the apex, the plane on its right.
        scene.walls.push(
            Wall::one_sided(
                shape.points.iter().copied().map(to_f32).collect(),
                FluidSide::Left,
            )
            .with_motion(WallMotion::Kinematic),
        );
        scene.walls.push(Wall::one_sided(
            plane.iter().copied().map(to_f32).collect(),
            FluidSide::Right,
        ));
        // A shut port is its stub's blood held still: a plug whose pressure
        // closes the port to the chamber's fluid, with no wall particles
        // appearing inside anyone's support when the valve shuts. The plug
        // reaches over the rounded lips and starts a contact distance (dx/4,
        // the collision layer's) above the port line, so that blood pressed
        // against it is pushed back rather than caught.
        for (x0, x1, top, open) in [
            (m0 - outer, m1 + inner, ha, mitral_open),
            (a0 - inner, a1 + outer, hao, aortic_open),
        ] {
            let mut hold = Hold::still(
                Vec2::new(x0 as f32, (0.25 * dx) as f32),
                Vec2::new(x1 as f32, (top + dx) as f32),
            );
            hold.active = !open;
            scene.holds.push(hold);
        }

        // Inflow dx/2 below the atrial cap, where a lattice's first row sits
        // next to a wall; its buffer strip moves kinematically, so no particle
        // gets above the emitting line. Outflow in the top 4 dx of the aortic root.
        let inflow_y = ha - 0.5 * dx;
        // Laid right to left, so that its left (the side an inflow without
        // velocity holds its buffer on) is downstream, into the stub.
        let mut inflow = Inflow::new(
            Vec2::new(m1 as f32, inflow_y as f32),
            Vec2::new(m0 as f32, inflow_y as f32),
            Vec2::new(0.0, -1e-3),
        );
        inflow.open = false;
        scene.inflows.push(inflow);
        let outflow_bottom = hao - 4.0 * dx;
        // The outlet buffer: the 4 dx below the outflow box (at least a support, h ≤ 4 dx) move up at the
        // chamber's area rate over the port width, so what leaves is exactly
        // what the wall pushes out (a velocity outlet, as the inflow is an
        // inlet), with no sink pulling on the root's blood.
        let mut outlet = Hold::moving(
            Vec2::new(a0 as f32, (outflow_bottom - 4.0 * dx) as f32),
            Vec2::new(a1 as f32, outflow_bottom as f32),
            Vec2::ZERO,
        );
        outlet.active = aortic_open;
        scene.holds.push(outlet);
        let mut outflow = Outflow::new(
            Vec2::new(a0 as f32, outflow_bottom as f32),
            Vec2::new(a1 as f32, (hao + dx) as f32),
        );
        outflow.open = false;
        scene.outflows.push(outflow);
        let emitted_width = m1 - m0;

        // Fill: lattice points inside the chamber or a stub, clear of every wall.
        let clearance = sph.fill_clearance * dx;
        // Every cell whose centre is inside the chamber is filled (N dx² then
        // matches the area without bias), a centre closer than the clearance
        // to the curved ventricle moved out to it along the normal. Each stub
        // gets a lattice that fits its walls: `n = round(width/dx)` columns
        // `width/n` apart (the atrial stub's are the inflow's lanes) and rows
        // `dx²/(width/n)` apart, so every particle stands for dx². The small
        // bays of the rounded lips start empty: the relaxation and the fill
        // offset take care of them.
        let near_wall = |p: DVec2| {
            plane
                .windows(2)
                .any(|s| segment_distance(p, s[0], s[1]) < clearance)
        };
        let (nx0, nx1) = ((-w / dx).floor() as i64, (w / dx).ceil() as i64);
        let ny0 = (-deepest / dx).floor() as i64;
        for j in ny0..0 {
            for i in nx0..nx1 {
                let p = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                if polygon_contains(&shape.points, p) && !near_wall(p) {
                    scene
                        .positions
                        .push(to_f32(clear_of(&shape.points, p, clearance)));
                    scene.velocities.push(Vec2::ZERO);
                }
            }
        }
        // The atrial stub's rows run down from the inflow's line (its top row
        // is the inflow's last), the aortic stub's up from the port line.
        for (x0, x1, atrial) in [(m0, m1, true), (a0, a1, false)] {
            let columns = ((x1 - x0) / dx).round().max(1.0);
            let lateral = (x1 - x0) / columns;
            let row = dx * dx / lateral;
            // Whole rows that fit: below the inflow's line down to half a row
            // above the port line, or from there up to half a row under the
            // outflow box.
            let (rows, bottom) = if atrial {
                let below = ((inflow_y - 0.5 * row) / row + 1e-6).floor();
                (below as usize + 1, inflow_y - row * below)
            } else {
                (((outflow_bottom / row) + 1e-6).floor() as usize, 0.5 * row)
            };
            for j in 0..rows {
                for k in 0..columns as usize {
                    let p = DVec2::new(x0 + (k as f64 + 0.5) * lateral, bottom + j as f64 * row);
                    if !near_wall(p) {
                        scene.positions.push(to_f32(p));
                        scene.velocities.push(Vec2::ZERO);
                    }
                }
            }
        }
        let initial_particles = scene.positions.len();
        let mut solver = Solver::new(scene)?;
        // Relax the cells the curved wall cut (their centres were moved out
        // to the clearance): steps with the wall still, the inflow shut and
        // every velocity stopped after each, before the clock starts.
        // The stubs' lattice fits their straight walls and the inflow's rows
        // exactly: they are held meanwhile.
        let plugs = [
            solver.holds_mut()[MITRAL_PLUG].active,
            solver.holds_mut()[AORTIC_PLUG].active,
        ];
        solver.holds_mut()[MITRAL_PLUG].active = true;
        solver.holds_mut()[AORTIC_PLUG].active = true;
        for _ in 0..RELAXATION_STEPS {
            solver.step()?;
            solver.scale_velocities(RELAXATION_DAMPING)?;
        }
        // Then the ports' interfaces, with the valves as they are at the start.
        // An open mitral port keeps the top of its stub held, where the
        // inflow's buffer takes over at the start: the buffer starts as the
        // fill's rows (which fit the stub's walls and the inflow's lanes),
        // not as blood relaxed against the cap.
        let plug = solver.holds()[MITRAL_PLUG];
        if !plugs[0] {
            let buffer_bottom = inflow_y - f64::from(solver.parameters().support_radius()) - dx;
            solver.holds_mut()[MITRAL_PLUG].min.y = buffer_bottom as f32;
        }
        solver.holds_mut()[AORTIC_PLUG].active = plugs[1];
        for _ in 0..RELAXATION_PORT_STEPS {
            solver.step()?;
            solver.scale_velocities(RELAXATION_DAMPING)?;
        }
        solver.holds_mut()[MITRAL_PLUG] = Hold {
            active: plugs[0],
            ..plug
        };
        solver.scale_velocities(0.0)?;
        // The relaxation is not part of the run: the solver's clock restarts.
        let mut relaxed = solver.snapshot();
        relaxed.time = 0.0;
        relaxed.steps = 0;
        solver.restore(&relaxed)?;
        let chamber_count = solver
            .particles()
            .positions()
            .iter()
            .filter(|p| p.y < 0.0)
            .count();
        let fill_offset = chamber_count as f64 * dx * dx - shape.area;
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
            step_density_errors: Vec::new(),
            plug_counts: [None; 2],
            closed_port_crossings: 0,
            min_hinge_clearance: clearance,
            emitted_width,
            outlet_width: (a1 - a0) as f32,
            velocities,
        };
        simulation.count_plug_crossings();
        simulation.record_sample(0.0);
        Ok(simulation)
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
        let holds = self.solver.holds_mut();
        holds[MITRAL_PLUG].active = !mitral_open;
        holds[AORTIC_PLUG].active = !aortic_open;
        holds[AORTIC_OUTLET].active = aortic_open;
        holds[AORTIC_OUTLET].velocity =
            Vec2::new(0.0, (-self.area_rate).max(0.0) as f32 / self.outlet_width);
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
        self.step_density_errors.push(stats.max_density_error);
        self.count_plug_crossings();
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

    /// A particle entering a stub while its plug is active is held there (a
    /// plug stands still, so nothing leaves it): counts the changes of the
    /// particle count in each shut port's stub, `x` within the port, `y` at
    /// least a contact distance above the port line (0: no particle crossed
    /// a shut port). The plug also holds the small
    /// bays of the rounded lips beside the port; a particle entering those
    /// from the chamber has not crossed the port and is not counted.
    fn count_plug_crossings(&mut self) {
        let g = self.model.parameters().geometry;
        let ports = [g.mitral_port, g.aortic_port];
        let positions = self.solver.particles().positions();
        for (k, plug) in [MITRAL_PLUG, AORTIC_PLUG].into_iter().enumerate() {
            let hold = self.solver.holds()[plug];
            if !hold.active {
                self.plug_counts[k] = None;
                continue;
            }
            let [x0, x1] = ports[k].map(|x| x as f32);
            let count = positions
                .iter()
                .filter(|p| hold.contains(**p) && p.x >= x0 && p.x <= x1)
                .count();
            if let Some(before) = self.plug_counts[k] {
                self.closed_port_crossings += count.abs_diff(before);
            }
            self.plug_counts[k] = Some(count);
        }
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
    /// as one polygon (m): the ventricle from hinge to hinge, then the valve
    /// plane with its stubs and rounded lips back from right to left.
    pub fn container_polygon(&self) -> Vec<DVec2> {
        let walls = self.solver.boundaries().walls();
        let mut polygon: Vec<DVec2> = walls[VENTRICLE_WALL]
            .vertices()
            .iter()
            .map(|v| v.as_dvec2())
            .collect();
        let plane = walls[VALVE_PLANE_WALL].vertices();
        // Without the ends at ±(w + 2 dx), beyond the hinges.
        polygon.extend(plane[1..plane.len() - 1].iter().rev().map(|v| v.as_dvec2()));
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

    /// `N_chamber(0) dx² − A(0)` (m²) of the relaxed start.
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

    /// The largest compression of each step since the start, in step order.
    pub fn step_density_errors(&self) -> &[f32] {
        &self.step_density_errors
    }

    /// The `q`-quantile (0–1) of the per-step largest compression (0 before
    /// the first step).
    pub fn density_error_quantile(&self, q: f64) -> f64 {
        let mut sorted = self.step_density_errors.clone();
        if sorted.is_empty() {
            return 0.0;
        }
        sorted.sort_by(f32::total_cmp);
        let k = ((q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64).round()) as usize;
        f64::from(sorted[k])
    }

    /// Particles that entered or left a plug while its valve was shut (0).
    pub fn closed_port_crossings(&self) -> usize {
        self.closed_port_crossings
    }

    /// Smallest hinge-to-port distance so far (m).
    pub fn min_hinge_clearance(&self) -> f64 {
        self.min_hinge_clearance
    }

    /// Whether a hinge came closer than 1.5 dx to a port edge (the guard of docs/heart.md §4).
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

/// The SPH checks of docs/heart.md §7 on a coarse run: `duration` seconds
/// starting `start_offset` seconds after an SA upstroke, at spacing
/// `particle_spacing` (m). Leaks, exact bookkeeping, shut-port crossings,
/// area tracking (2 %) and density error (3 %), each as a
/// [`Check`](crate::validation::Check), plus two reported rows ([`REPORT`]):
/// the steps whose density error reaches 3 % and its 99th percentile.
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
            name: format!("SPH particles crossing a shut port ({label})"),
            value: sim.closed_port_crossings() as f64,
            reference: "0".into(),
            passed: sim.closed_port_crossings() == 0,
        },
        Check {
            name: format!("SPH max density error ({label})"),
            value: density,
            reference: "< 0.03".into(),
            passed: density < 0.03,
        },
        Check {
            name: format!("SPH steps whose largest density error is ≥ 0.03 ({label})"),
            value: sim
                .step_density_errors()
                .iter()
                .filter(|e| **e >= 0.03)
                .count() as f64,
            reference: format!("{REPORT} (of {} steps)", sim.step_density_errors().len()),
            passed: true,
        },
        Check {
            name: format!("SPH per-step largest density error, 99th percentile ({label})"),
            value: sim.density_error_quantile(0.99),
            reference: REPORT.into(),
            passed: true,
        },
    ]
}

/// The reference of a [`Check`](crate::validation::Check) that is reported,
/// not judged (its `passed` is always true).
pub const REPORT: &str = "report";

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
        assert_eq!(
            sim.closed_port_crossings(),
            0,
            "the mitral plug keeps its blood"
        );
        assert!(sim.solver().holds()[MITRAL_PLUG].active);
        assert!(!sim.solver().holds()[AORTIC_PLUG].active);
        assert!(sim.solver().holds()[AORTIC_OUTLET].velocity.y > 0.0);
        assert_eq!(
            sim.step_density_errors().len() as u64,
            sim.solver().step_count()
        );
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
        // At dx = 2 mm, h/dx = 2.5 lays a third dummy layer 5 mm deep, past
        // the 4 mm septum into the other stub's blood.
        let sph = SphParameters {
            particle_spacing: 2e-3,
            support_ratio: Some(2.5),
            ..SphParameters::default()
        };
        match HeartSimulation::new(HeartParameters::default(), sph) {
            Err(HeartError::InvalidParameter { field, allowed, .. }) => {
                assert_eq!(field, "sph.support_ratio");
                assert!(allowed.starts_with("≤ 2 at dx"), "{allowed}");
            }
            other => panic!("{:?}", other.map(|_| ())),
        }
        assert_eq!(SphParameters::default_support_ratio(1e-3), 3.0);
        assert_eq!(SphParameters::default_support_ratio(2e-3), 2.0);
        assert!((SphParameters::default_support_ratio(1.2e-3) - 2.5).abs() < 1e-12);
    }
}
