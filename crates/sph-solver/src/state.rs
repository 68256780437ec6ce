//! Particle state as a struct of arrays, and the per-step report.

use glam::Vec2;

use crate::params::TimeStepLimit;

/// Fluid particle state, one entry per particle in every array (struct of arrays).
///
/// The solver reorders particles by grid cell now and then for memory
/// locality, so an index is not stable across steps; [`Particles::ids`] is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    pub(crate) positions: Vec<Vec2>,
    pub(crate) velocities: Vec<Vec2>,
    pub(crate) accelerations: Vec<Vec2>,
    pub(crate) densities: Vec<f32>,
    pub(crate) pressures: Vec<f32>,
    pub(crate) ids: Vec<u32>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Positions (m).
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }

    /// Velocities (m/s).
    pub fn velocities(&self) -> &[Vec2] {
        &self.velocities
    }

    /// Accelerations of the last force evaluation (m/s²).
    pub fn accelerations(&self) -> &[Vec2] {
        &self.accelerations
    }

    /// Densities of the last density evaluation (kg/m³).
    pub fn densities(&self) -> &[f32] {
        &self.densities
    }

    /// Pressures of the last density evaluation (Pa).
    pub fn pressures(&self) -> &[f32] {
        &self.pressures
    }

    /// Stable particle ids (unique; kept through reordering).
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    pub(crate) fn push(
        &mut self,
        position: Vec2,
        velocity: Vec2,
        id: u32,
        gravity: Vec2,
        rest_density: f32,
    ) {
        self.positions.push(position);
        self.velocities.push(velocity);
        self.accelerations.push(gravity);
        self.densities.push(rest_density);
        self.pressures.push(0.0);
        self.ids.push(id);
    }

    /// Keeps the particles for which `keep[i]` is true, in order.
    pub(crate) fn retain(&mut self, keep: &[bool]) {
        fn filter<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        filter(&mut self.positions, keep);
        filter(&mut self.velocities, keep);
        filter(&mut self.accelerations, keep);
        filter(&mut self.densities, keep);
        filter(&mut self.pressures, keep);
        filter(&mut self.ids, keep);
    }
}

/// What one step did, for diagnostics and output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepStats {
    /// Steps completed (1 after the first step).
    pub step: u64,
    /// Simulated time after the step (s).
    pub time: f64,
    /// The step taken (s).
    pub dt: f32,
    /// Which limit set `dt`.
    pub limit: TimeStepLimit,
    /// With a fixed step: the adaptive limit it exceeded, if any.
    pub fixed_step_exceeds: Option<TimeStepLimit>,
    /// Largest particle speed after the step (m/s).
    pub max_speed: f32,
    /// Largest compression `max(ρ/ρ0) − 1` of the step's density evaluation.
    pub max_density_error: f32,
    /// Kinetic energy `Σ ½ m v²` after the step (J per metre of depth).
    pub kinetic_energy: f64,
    /// Gravitational potential energy `−Σ m g·x` after the step (J per metre of depth).
    pub potential_energy: f64,
    /// Fluid particles after the step.
    pub particle_count: usize,
    /// Particles created by inflows since the start.
    pub created: u64,
    /// Particles removed by outflows since the start.
    pub removed: u64,
    /// Fluid particles that touched a wall (collision layer) in this step.
    pub contacts: usize,
}
