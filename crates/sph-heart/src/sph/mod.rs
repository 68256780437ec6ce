//! SPH blood in the beating ventricle (docs/heart.md §5): [`HeartSimulation`]
//! builds an [`sph_solver::Scene`] from the 0-D + cable model's wall and
//! advances model, cable, wall and SPH together.
//!
//! # Walls ([`SceneHandles::ventricle`], [`SceneHandles::valve_plane`])
//! Both walls are one-sided ([`FluidSide`](sph_solver::boundary::FluidSide)): dummy layers on the solid side
//! only, corners filled as a closed container's are.
//! - The ventricle: a [`WallMotion::Kinematic`](sph_solver::boundary::WallMotion::Kinematic) polyline, left hinge →
//!   apex → right hinge (blood on its left), set every step with
//!   [`Solver::set_wall_state`] to the model's wall at the start of the
//!   step, with vertex velocities `(x(t + dt) − x(t))/dt` (finite difference
//!   over the step, so the solver's own vertex motion lands exactly on the
//!   next wall).
//! - The valve plane and stubs, static (blood on its right): the plane
//!   y = 0 from −2.7 to +2.7 cm with the two ports cut out, the atrial stub
//!   (2 cm) above the mitral port and the aortic root (3 cm) above the
//!   aortic port, both capped at the top. The four port lips are rounded
//!   ([`SphParameters::outer_lip_radius`], [`SphParameters::inner_lip_radius`]):
//!   at a square lip the blood entering the aortic port turns around a
//!   corner whose potential flow is singular, and the density peaked there.
//!
//! # Valves: held plugs ([`SceneHandles`])
//! A shut port is **its stub's blood held still** ([`Hold`](sph_solver::Hold)): the plugs
//! [`SceneHandles::mitral_plug`] and [`SceneHandles::aortic_plug`] cover the atrial stub and the aortic
//! root (over the rounded lips) and are active exactly while the 0-D valve is
//! shut. To the chamber's blood a plug is liquid that stands still, so its
//! pressure closes the port, and nothing appears inside anyone's kernel
//! support when a valve shuts or opens (a wall segment switched across the
//! port did, and the density jumped by up to 45 %). A chamber particle that
//! entered a plug would be held there: [`HeartSimulation::closed_port_crossings`]
//! counts them (0).
//!
//! # Openings
//! An [`Inflow`](sph_solver::Inflow) across the atrial stub dx/2 below its cap (where a lattice's
//! first row sits next to a wall), open exactly in the steps when the 0-D
//! mitral flow is positive, emitting at velocity `(dA/dt)/width` downward
//! (its rows are spaced so that each particle stands for dx², so the emitted
//! area rate equals the chamber's area rate exactly); its buffer strip moves
//! kinematically. An [`Outflow`](sph_solver::Outflow) box in the top 2 dx of the aortic root,
//! open exactly when the aortic flow is positive, below it the outlet buffer
//! [`SceneHandles::aortic_outlet`], ⌈h/dx⌉ rows of the root moving up kinematically at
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
//!
//! # Modules
//! - `parameters`: [`SphParameters`] and their checks;
//! - `ports`: the valve plane, lips, plugs, inflow and outlet
//!   ([`SceneHandles`] names them in the solver);
//! - `assembly`: the fit checks, the blood's solver parameters, the scene;
//! - `fill`: the lattices and the relaxation;
//! - `stepping`: one coupled step;
//! - `checks`: samples, running figures, CSV and [`sph_checks`];
//! - `snapshot`: the whole state as plain data ([`HeartSnapshot`]) and
//!   [`HeartSimulation::resume`].

mod assembly;
mod checks;
mod fill;
mod parameters;
mod ports;
mod snapshot;
mod stepping;

use glam::{DVec2, Vec2};
use sph_solver::Solver;

use crate::error::HeartError;
use crate::geometry::WallShape;
use crate::model::{BeatMetrics, HeartModel, HeartParameters};

pub use checks::{REPORT, SphSample, checks_of, density_target, sph_checks, sph_run, sph_run_with};
pub use fill::{RELAXATION_PORT_STEPS, RELAXATION_STEPS};
pub use parameters::SphParameters;
pub use ports::SceneHandles;
pub use snapshot::{HeartSnapshot, HeartState};

/// The coupled simulation: 0-D model + cable + wall + SPH.
#[derive(Debug)]
pub struct HeartSimulation {
    model: HeartModel,
    solver: Solver,
    sph: SphParameters,
    /// Where the walls, holds and openings sit in the solver.
    handles: SceneHandles,
    /// The ventricle's vertices the scene was built with.
    scene_wall: Vec<DVec2>,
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

impl HeartSimulation {
    /// Runs the 0-D model through `sph.warmup_beats` beats plus
    /// `sph.start_offset`, then builds the SPH scene from the wall at that
    /// instant (chamber and stubs filled at rest) and the solver, relaxes the
    /// blood ([`RELAXATION_STEPS`] + [`RELAXATION_PORT_STEPS`] damped steps
    /// with the wall still) and restarts the solver's clock at 0.
    pub fn new(heart: HeartParameters, sph: SphParameters) -> Result<Self, HeartError> {
        sph.validate()?;
        let g = heart.geometry;
        assembly::check_fits(&g, &sph)?;
        let model = warm_up(heart, &sph)?;
        let shape = model.wall_shape();
        let ports = ports::PortLayout::new(&g, &sph);
        let (mut scene, handles) =
            assembly::scene(&g, &sph, &ports, &shape.points, model.valves_open());
        fill::fill(&mut scene, &g, &sph, &ports, &shape);
        let initial_particles = scene.positions.len();
        let mut solver = Solver::new(scene)?;
        fill::relax(&mut solver, &handles, &ports, sph.particle_spacing)?;
        let (velocities, area_rate) = stepping::initial_wall_motion(&model, &shape);
        let dx = sph.particle_spacing;
        let fill_offset = chamber_particles(&solver) as f64 * dx * dx - shape.area;
        let start_time = model.time();
        let mut simulation = Self {
            start_beats: model.beats().len(),
            min_hinge_clearance: shape.hinge_clearance(&g),
            model,
            solver,
            dt: sph.time_step(),
            sph,
            handles,
            scene_wall: shape.points.clone(),
            shape,
            initial_particles,
            start_time,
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
            emitted_width: g.mitral_port[1] - g.mitral_port[0],
            outlet_width: (g.aortic_port[1] - g.aortic_port[0]) as f32,
            velocities,
        };
        simulation.count_plug_crossings();
        simulation.record_sample(0.0);
        Ok(simulation)
    }

    /// Where the scene's walls, holds and openings sit in the solver.
    pub fn handles(&self) -> &SceneHandles {
        &self.handles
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
}

/// The 0-D model after its warm-up: `sph.warmup_beats` beats and then
/// `sph.start_offset` seconds, the instant the SPH starts.
fn warm_up(heart: HeartParameters, sph: &SphParameters) -> Result<HeartModel, HeartError> {
    let mut model = HeartModel::new(heart)?;
    model.run_beats(sph.warmup_beats);
    model.advance(sph.start_offset);
    Ok(model)
}

/// Fluid particles below the valve plane (y < 0).
fn chamber_particles(solver: &Solver) -> usize {
    solver
        .particles()
        .positions()
        .iter()
        .filter(|p| p.y < 0.0)
        .count()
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
        assert_eq!(
            sim.closed_port_crossings(),
            0,
            "the mitral plug keeps its blood"
        );
        assert!(sim.solver().holds()[sim.handles().mitral_plug].active);
        assert!(!sim.solver().holds()[sim.handles().aortic_plug].active);
        assert!(sim.solver().holds()[sim.handles().aortic_outlet].velocity.y > 0.0);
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
        assert_eq!(SphParameters::default_support_ratio(1.5e-3), 3.0);
        assert_eq!(SphParameters::default_support_ratio(2e-3), 2.0);
    }
}
