//! The coupled run's whole evolving state as plain data, for checkpoints:
//! [`HeartSnapshot`] is the solver's [`SolverSnapshot`] plus a [`HeartState`]
//! (the 0-D model with its SA node, cable, tension, elastance, valves,
//! Windkessel and the beat under way; the wall; the running figures and the
//! samples). [`HeartSimulation::resume`] rebuilds the scene around it, with
//! no warm-up, fill or relaxation, and the run continues bit for bit.

use glam::{DVec2, Vec2};
use serde::{Deserialize, Serialize};
use sph_solver::{Solver, SolverError, SolverSnapshot};

use super::{HeartSimulation, SphParameters, SphSample, assembly, ports};
use crate::error::HeartError;
use crate::geometry::WallShape;
use crate::model::{HeartModel, HeartParameters};

/// Everything of a [`HeartSimulation`] that evolves, besides the solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeartState {
    model: HeartModel,
    sph: SphParameters,
    /// The ventricle's vertices the scene was built with (the solver's
    /// wall particles are laid out from them once).
    scene_wall: Vec<DVec2>,
    shape: WallShape,
    velocities: Vec<Vec2>,
    area_rate: f64,
    initial_particles: usize,
    start_time: f64,
    start_beats: usize,
    fill_offset: f64,
    samples: Vec<SphSample>,
    next_sample: f64,
    min_dt: f64,
    bookkeeping_ok: bool,
    max_density_error: f64,
    step_density_errors: Vec<f32>,
    plug_counts: [Option<usize>; 2],
    closed_port_crossings: usize,
    min_hinge_clearance: f64,
}

impl HeartState {
    /// The 0-D + cable model at the snapshot.
    pub fn model(&self) -> &HeartModel {
        &self.model
    }
}

/// The whole evolving state of a [`HeartSimulation`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeartSnapshot {
    /// The SPH solver's state.
    pub solver: SolverSnapshot,
    /// The rest: model, wall, running figures.
    pub heart: HeartState,
}

impl HeartSimulation {
    /// The whole evolving state ([`HeartSimulation::resume`] continues from it).
    pub fn snapshot(&self) -> HeartSnapshot {
        HeartSnapshot {
            solver: self.solver.snapshot(),
            heart: self.state(),
        }
    }

    /// The evolving state besides the solver's.
    pub fn state(&self) -> HeartState {
        HeartState {
            model: self.model.clone(),
            sph: self.sph,
            scene_wall: self.scene_wall.clone(),
            shape: self.shape.clone(),
            velocities: self.velocities.clone(),
            area_rate: self.area_rate,
            initial_particles: self.initial_particles,
            start_time: self.start_time,
            start_beats: self.start_beats,
            fill_offset: self.fill_offset,
            samples: self.samples.clone(),
            next_sample: self.next_sample,
            min_dt: self.min_dt,
            bookkeeping_ok: self.bookkeeping_ok,
            max_density_error: self.max_density_error,
            step_density_errors: self.step_density_errors.clone(),
            plug_counts: self.plug_counts,
            closed_port_crossings: self.closed_port_crossings,
            min_hinge_clearance: self.min_hinge_clearance,
        }
    }

    /// The simulation of `heart` and `sph` in the state of `snapshot`,
    /// without replaying anything: the scene is assembled around the wall
    /// it was built with, the solver restored, the model and the running
    /// figures taken over. `heart` and `sph` must be those of the run that
    /// wrote the snapshot (else an error, as for a snapshot that does not fit
    /// the scene).
    pub fn resume(
        heart: HeartParameters,
        sph: SphParameters,
        snapshot: &HeartSnapshot,
    ) -> Result<Self, HeartError> {
        sph.validate()?;
        let g = heart.geometry;
        assembly::check_fits(&g, &sph)?;
        let s = &snapshot.heart;
        let refuse = |what: &str| {
            Err(HeartError::Solver(SolverError::InvalidScene(format!(
                "the heart snapshot does not fit this scene: {what}"
            ))))
        };
        if *s.model.parameters() != heart {
            return refuse("other heart parameters");
        }
        if s.sph != sph {
            return refuse("other SPH parameters");
        }
        if s.velocities.len() != s.scene_wall.len() || s.shape.points.len() != s.scene_wall.len() {
            return refuse("wall vertex counts differ");
        }
        let ports = ports::PortLayout::new(&g, &sph);
        let (mut scene, handles) =
            assembly::scene(&g, &sph, &ports, &s.scene_wall, s.model.valves_open());
        // The particles are the snapshot's (the solver's checks and sizes see
        // the run as it is); restore puts in every field.
        scene.positions = snapshot.solver.particles.positions().to_vec();
        scene.velocities = vec![Vec2::ZERO; scene.positions.len()];
        let mut solver = Solver::new(scene)?;
        solver.restore(&snapshot.solver)?;
        Ok(Self {
            model: s.model.clone(),
            solver,
            dt: sph.time_step(),
            sph,
            handles,
            scene_wall: s.scene_wall.clone(),
            shape: s.shape.clone(),
            initial_particles: s.initial_particles,
            start_time: s.start_time,
            start_beats: s.start_beats,
            fill_offset: s.fill_offset,
            samples: s.samples.clone(),
            next_sample: s.next_sample,
            min_dt: s.min_dt,
            area_rate: s.area_rate,
            bookkeeping_ok: s.bookkeeping_ok,
            max_density_error: s.max_density_error,
            step_density_errors: s.step_density_errors.clone(),
            plug_counts: s.plug_counts,
            closed_port_crossings: s.closed_port_crossings,
            min_hinge_clearance: s.min_hinge_clearance,
            emitted_width: g.mitral_port[1] - g.mitral_port[0],
            outlet_width: (g.aortic_port[1] - g.aortic_port[0]) as f32,
            velocities: s.velocities.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use std::time::Instant;

    use super::*;

    /// Coarse (dx = 2 mm) and short: two 0-D warm-up beats, the SPH starting
    /// 0.72 s into the third beat (late filling), so that the third beat
    /// ends after about 0.08 s of SPH.
    fn late_in_beat_3() -> (HeartParameters, SphParameters) {
        let sph = SphParameters {
            particle_spacing: 2e-3,
            warmup_beats: 2,
            start_offset: 0.72,
            ..SphParameters::default()
        };
        (HeartParameters::default(), sph)
    }

    #[test]
    fn a_resumed_run_continues_bit_for_bit_without_the_warm_up() {
        let (heart, sph) = late_in_beat_3();
        let started = Instant::now();
        let mut whole = HeartSimulation::new(heart, sph).expect("scene");
        whole.run_for(0.04).expect("run");
        // Interrupted mid-beat: the beat under way has filling behind it.
        let cut = whole.snapshot();
        assert_eq!(cut.heart.model().beats().len(), 2);
        whole.run_beat().expect("run");
        let to_beat_3 = started.elapsed();
        assert_eq!(whole.model().beats().len(), 3);
        let at_beat_3 = whole.snapshot();
        whole.run_for(0.01).expect("run");

        let mut resumed = HeartSimulation::resume(heart, sph, &cut).expect("resumes");
        assert_eq!(resumed.snapshot(), cut, "the snapshot comes back whole");
        resumed.run_beat().expect("run");
        resumed.run_for(0.01).expect("run");
        assert_eq!(resumed.beats().len(), 1, "the SPH run's first beat ended");
        assert_eq!(resumed.snapshot(), whole.snapshot());
        assert_eq!(resumed.timeseries_csv(), whole.timeseries_csv());
        assert_eq!(resumed.beats_csv(), whole.beats_csv());
        assert_eq!(
            resumed.model().activation_map_csv(),
            whole.model().activation_map_csv()
        );

        // Resuming at the end of beat 3 rebuilds the scene and restores the
        // state: far less than the warm-up, fill, relaxation and SPH steps
        // that got there.
        let started = Instant::now();
        let at = HeartSimulation::resume(heart, sph, &at_beat_3).expect("resumes");
        let resume = started.elapsed();
        assert_eq!(at.snapshot(), at_beat_3);
        println!("running to beat 3 took {to_beat_3:?}, resuming there {resume:?}");
        assert!(
            resume.as_secs_f64() < 0.2 * to_beat_3.as_secs_f64(),
            "resuming took {resume:?}, running to beat 3 {to_beat_3:?}"
        );
    }

    #[test]
    fn a_snapshot_of_another_scene_is_refused() {
        let (heart, sph) = late_in_beat_3();
        let sim = HeartSimulation::new(heart, sph).expect("scene");
        let snapshot = sim.snapshot();
        let other = SphParameters {
            sound_speed: 20.0,
            ..sph
        };
        let e = HeartSimulation::resume(heart, other, &snapshot).expect_err("refused");
        assert!(e.to_string().contains("other SPH parameters"), "{e}");
        let mut beating = heart;
        beating.timing.sample_interval = 2e-3;
        let e = HeartSimulation::resume(beating, sph, &snapshot).expect_err("refused");
        assert!(e.to_string().contains("other heart parameters"), "{e}");
    }
}
