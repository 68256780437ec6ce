//! Stepping the coupled run: each SPH step sets the wall, the valves and
//! the openings from the model, takes the solver's adaptive step, then
//! advances the model by the step the solver took and keeps the running
//! checks (bookkeeping, density, shut-port crossings, hinge guard, samples).

use glam::Vec2;

use super::HeartSimulation;
use crate::error::HeartError;
use crate::geometry::WallShape;
use crate::model::HeartModel;

/// The wall's vertex velocities at the start and the rate of change of the
/// cavity area (m²/s), by a forward difference over a short step of a copy
/// of the model (the coupled run has no previous step yet).
pub(super) fn initial_wall_motion(model: &HeartModel, shape: &WallShape) -> (Vec<Vec2>, f64) {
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
    (velocities, area_rate)
}

impl HeartSimulation {
    /// Advances SPH, model, cable and wall by one SPH step (adaptive dt)
    /// and returns the solver's stats.
    ///
    /// The wall is set to the model's wall at the start of the step with
    /// the vertex velocities of the previous step (backward difference), the
    /// valves and the inflow velocity likewise; after the step the model is
    /// advanced by the step the solver took, and the next step starts from
    /// the model's wall again, so the O(dt²) lag never accumulates.
    pub fn step(&mut self) -> Result<sph_solver::StepStats, HeartError> {
        let positions: Vec<Vec2> = self.shape.points.iter().map(|p| p.as_vec2()).collect();
        self.solver
            .set_wall_state(self.handles.ventricle, &positions, &self.velocities)?;
        let (mitral_open, aortic_open) = self.model.valves_open();
        let g = self.model.parameters().geometry;
        let h = self.handles;
        let holds = self.solver.holds_mut();
        holds[h.mitral_plug].active = !mitral_open;
        holds[h.aortic_plug].active = !aortic_open;
        holds[h.aortic_outlet].active = aortic_open;
        holds[h.aortic_outlet].velocity =
            Vec2::new(0.0, (-self.area_rate).max(0.0) as f32 / self.outlet_width);
        let inflow = &mut self.solver.inflows_mut()[h.mitral_inflow];
        inflow.open = mitral_open;
        inflow.velocity = Vec2::new(0.0, -(self.area_rate.max(0.0) / self.emitted_width) as f32);
        self.solver.outflows_mut()[h.aortic_outflow].open = aortic_open;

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
    pub(super) fn count_plug_crossings(&mut self) {
        let g = self.model.parameters().geometry;
        let ports = [g.mitral_port, g.aortic_port];
        let positions = self.solver.particles().positions();
        for (k, plug) in [self.handles.mitral_plug, self.handles.aortic_plug]
            .into_iter()
            .enumerate()
        {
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
}
