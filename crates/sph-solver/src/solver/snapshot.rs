//! The complete evolving state of a [`Solver`] as plain data, for
//! checkpoints: a solver rebuilt from the same scene and given a snapshot
//! continues bit for bit as the original would have.
//!
//! Everything a step reads from the previous one is here: the particles in
//! their current order (sorted by cell at the last evaluation), time and step
//! count, ids, counters, the opening and hold states, wall vertices, the
//! scheme's advection corrections, and the flags of the Verlet integrator and
//! the once-only warnings. Scratch buffers and the grids are rebuilt every
//! step and are not.
//!
//! The snapshot types derive `Serialize`/`Deserialize` (vectors as `[x, y]`
//! pairs of `f32`); a binary serde format that stores floats by their bits
//! (the runner's checkpoint uses postcard) round-trips them exactly.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::Solver;
use crate::error::SolverError;
use crate::hold::Hold;
use crate::openings::Counters;
use crate::state::Particles;

/// One wall's moving state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallSnapshot {
    /// Vertex positions (m).
    pub vertices: Vec<Vec2>,
    /// Vertex velocities (m/s).
    pub velocities: Vec<Vec2>,
    /// Vertex accelerations of a caller-driven wall (m/s²).
    pub accelerations: Vec<Vec2>,
    /// Time of the caller's last `set_wall_state` (s), if any.
    pub state_time: Option<f64>,
}

/// One inflow's state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InflowSnapshot {
    /// Whether it emits.
    pub open: bool,
    /// Downstream distance of the last particle laid in an empty lane (m).
    pub travelled: f32,
    /// Velocity of new particles (m/s).
    pub velocity: Vec2,
}

/// The evolving state of a solver (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverSnapshot {
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// The id the next created particle gets.
    pub next_id: u32,
    /// Particles created and removed so far.
    pub counters: Counters,
    /// Whether the stored accelerations belong to the stored positions (Verlet).
    pub accelerations_valid: bool,
    /// Largest |ρ/ρ0 − 1| of the last density pass.
    pub max_density_error: f32,
    /// Whether the fixed-step warning has been given.
    pub warned_fixed_step: bool,
    /// Every per-particle field (positions, velocities, accelerations,
    /// densities, pressures, ids).
    pub particles: Particles,
    /// The XSPH drift of the last force pass (empty when XSPH is off); the
    /// Verlet integrator reuses it in the next step.
    pub drift: Vec<Vec2>,
    /// The transport-velocity shift of the last force pass (empty when off).
    pub shift: Vec<Vec2>,
    /// Every wall's vertices, in scene order.
    pub walls: Vec<WallSnapshot>,
    /// Whether each outflow is open, in scene order.
    pub outflows_open: Vec<bool>,
    /// Every inflow's state, in scene order.
    pub inflows: Vec<InflowSnapshot>,
    /// Every hold, in scene order (the caller may switch or move them).
    pub holds: Vec<Hold>,
}

impl Solver {
    /// The evolving state, for a checkpoint ([`Solver::restore`] undoes it).
    pub fn snapshot(&self) -> SolverSnapshot {
        let p = &self.world.particles;
        SolverSnapshot {
            time: self.world.time,
            steps: self.world.steps,
            next_id: self.world.next_id,
            counters: self.world.counters,
            accelerations_valid: self.world.accelerations_valid,
            max_density_error: self.world.max_density_error,
            warned_fixed_step: self.world.warned_fixed_step,
            particles: p.clone(),
            drift: self.scheme.advection().0.to_vec(),
            shift: self.scheme.advection().1.to_vec(),
            walls: self
                .world
                .boundaries
                .walls()
                .iter()
                .map(|w| {
                    let (vertices, velocities, accelerations, state_time) = w.moving_state();
                    WallSnapshot {
                        vertices,
                        velocities,
                        accelerations,
                        state_time,
                    }
                })
                .collect(),
            outflows_open: self.world.outflows.iter().map(|o| o.open).collect(),
            inflows: self
                .world
                .inflows
                .iter()
                .map(|i| InflowSnapshot {
                    open: i.open,
                    travelled: i.travelled,
                    velocity: i.velocity,
                })
                .collect(),
            holds: self.world.holds.clone(),
        }
    }

    /// Puts this solver into the state `snapshot` was taken in. The solver
    /// must have been built from the same scene; shapes that do not match
    /// (array lengths, wall, outflow and inflow counts) are an error and
    /// leave the solver unchanged.
    pub fn restore(&mut self, snapshot: &SolverSnapshot) -> Result<(), SolverError> {
        let s = snapshot;
        let n = s.particles.len();
        let mismatch = |what: &str| {
            Err(SolverError::InvalidScene(format!(
                "checkpoint does not fit this scene: {what}"
            )))
        };
        if !s.particles.is_consistent()
            || !(s.drift.is_empty() || s.drift.len() == n)
            || !(s.shift.is_empty() || s.shift.len() == n)
        {
            return mismatch("particle arrays of different lengths");
        }
        if s.walls.len() != self.world.boundaries.walls().len() {
            return mismatch("a different number of walls");
        }
        for (k, (w, wall)) in s
            .walls
            .iter()
            .zip(self.world.boundaries.walls())
            .enumerate()
        {
            if w.vertices.len() != wall.vertices().len() || w.velocities.len() != w.vertices.len() {
                return mismatch(&format!("wall {k} has a different vertex count"));
            }
        }
        if s.outflows_open.len() != self.world.outflows.len()
            || s.inflows.len() != self.world.inflows.len()
        {
            return mismatch("a different number of openings");
        }
        if s.holds.len() != self.world.holds.len() {
            return mismatch("a different number of holds");
        }
        for (k, hold) in s.holds.iter().enumerate() {
            hold.validate(k)?;
        }
        if let Some(k) = s
            .particles
            .positions
            .iter()
            .chain(&s.particles.velocities)
            .chain(&s.particles.accelerations)
            .position(|v| !v.is_finite())
        {
            return mismatch(&format!("non-finite particle state (entry {k})"));
        }
        if s.walls
            .iter()
            .flat_map(|w| {
                w.vertices
                    .iter()
                    .chain(&w.velocities)
                    .chain(&w.accelerations)
            })
            .any(|v| !v.is_finite())
        {
            return mismatch("non-finite wall state");
        }
        self.world.boundaries.restore_walls(&s.walls, s.time)?;
        self.world.particles = s.particles.clone();
        self.scheme.set_advection(s.drift.clone(), s.shift.clone());
        self.world.time = s.time;
        self.world.steps = s.steps;
        self.world.next_id = s.next_id;
        self.world.counters = s.counters;
        self.world.accelerations_valid = s.accelerations_valid;
        self.world.max_density_error = s.max_density_error;
        self.world.warned_fixed_step = s.warned_fixed_step;
        for (outflow, &open) in self.world.outflows.iter_mut().zip(&s.outflows_open) {
            outflow.open = open;
        }
        self.world.holds.clone_from(&s.holds);
        for (inflow, state) in self.world.inflows.iter_mut().zip(&s.inflows) {
            inflow.open = state.open;
            inflow.travelled = state.travelled;
            inflow.velocity = state.velocity;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::Solver;
    use crate::scene::{Container, DamBreak, piston, sloshing, taylor_green};

    /// Runs `a` for `split` steps, snapshots, restores into a fresh solver `b`
    /// and checks both end bit-identical after `split + rest` steps.
    fn resumes_bit_identically(scene: crate::Scene, split: usize, rest: usize) {
        let mut a = Solver::new(scene.clone()).expect("valid scene");
        for _ in 0..split {
            a.step().expect("step");
        }
        let snapshot = a.snapshot();
        let mut b = Solver::new(scene).expect("valid scene");
        b.restore(&snapshot).expect("same scene");
        for _ in 0..rest {
            a.step().expect("step");
            b.step().expect("step");
        }
        assert_eq!(a.snapshot(), b.snapshot());
        assert_eq!(a.time().to_bits(), b.time().to_bits());
    }

    #[test]
    fn dam_break_resumes_bit_identically() {
        let scene = DamBreak {
            particle_spacing: 0.05,
            ..DamBreak::default()
        }
        .build();
        // 37 steps: not a multiple of the reorder interval.
        resumes_bit_identically(scene, 37, 40);
    }

    #[test]
    fn moving_walls_resume_bit_identically() {
        let scene = sloshing(Container::Circle { radius: 0.3 }, 0.5, 0.02, 1.5, 0.02);
        resumes_bit_identically(scene, 25, 30);
        let scene = piston(1.0, 0.2, 0.6, 0.5, 0.2, 0.02);
        resumes_bit_identically(scene, 25, 30);
    }

    #[test]
    fn verlet_with_xsph_and_transport_velocity_resumes_bit_identically() {
        let mut scene = taylor_green(100.0, 24);
        scene.fluid.integrator = crate::Integrator::VelocityVerlet;
        scene.fluid.xsph = 0.1;
        resumes_bit_identically(scene, 21, 20);
    }

    #[test]
    fn holds_switched_by_the_caller_resume_bit_identically() {
        let mut scene = DamBreak {
            particle_spacing: 0.05,
            ..DamBreak::default()
        }
        .build();
        scene.holds.push(crate::Hold::still(
            glam::Vec2::ZERO,
            glam::Vec2::new(0.3, 0.3),
        ));
        let mut a = Solver::new(scene.clone()).expect("valid scene");
        for _ in 0..10 {
            a.step().expect("step");
        }
        a.holds_mut()[0].active = false;
        a.holds_mut()[0].velocity = glam::Vec2::new(0.0, 0.01);
        let mut b = Solver::new(scene).expect("valid scene");
        b.restore(&a.snapshot()).expect("same scene");
        assert_eq!(a.holds(), b.holds());
        for _ in 0..15 {
            a.step().expect("step");
            b.step().expect("step");
        }
        assert_eq!(a.snapshot(), b.snapshot());
    }

    #[test]
    fn a_snapshot_of_another_scene_is_refused() {
        let small = DamBreak {
            particle_spacing: 0.05,
            ..DamBreak::default()
        }
        .build();
        let snapshot = Solver::new(small).expect("valid").snapshot();
        let mut other = Solver::new(piston(1.0, 0.2, 0.6, 0.5, 0.2, 0.02)).expect("valid");
        let before = other.snapshot();
        assert!(other.restore(&snapshot).is_err());
        assert_eq!(other.snapshot(), before);
    }
}
