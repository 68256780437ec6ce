//! Particle state as a struct of arrays, and the per-step report.

use glam::Vec2;

use crate::params::TimeStepLimit;

/// The per-particle fields, listed once: the struct of arrays, the record of
/// one particle, and every operation over all fields (push, retain, permute;
/// the snapshot and checkpoint serialise the struct by serde) come from this
/// list, so a new field cannot be forgotten in one of them.
macro_rules! particle_fields {
    ($($(#[$doc:meta])* $field:ident / $one:ident : $ty:ty),* $(,)?) => {
        /// Fluid particle state, one entry per particle in every array (struct of arrays).
        ///
        /// The solver keeps particles sorted by grid cell (re-sorted every
        /// step), so an index is not stable across steps; [`Particles::ids`] is.
        /// Serialised as is in a [`SolverSnapshot`](crate::SolverSnapshot).
        #[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
        pub struct Particles {
            $(pub(crate) $field: Vec<$ty>,)*
        }

        /// One particle's values of every field of [`Particles`].
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub(crate) struct Particle {
            $($(#[$doc])* pub(crate) $one: $ty,)*
        }

        impl Particles {
            /// Appends one particle.
            pub(crate) fn push_particle(&mut self, p: Particle) {
                $(self.$field.push(p.$one);)*
            }

            /// Keeps the particles for which `keep[i]` is true, in order.
            pub(crate) fn retain(&mut self, keep: &[bool]) {
                $(filter(&mut self.$field, keep);)*
            }

            /// Reorders every field: `new[k] = old[order[k]]` (`order` a
            /// permutation). `scratch` holds the byte buffers between calls.
            pub(crate) fn permute(&mut self, order: &[u32], scratch: &mut PermuteScratch) {
                $(gather(&mut self.$field, order, &mut scratch.$field);)*
            }

            /// Whether every field has one entry per particle.
            pub(crate) fn is_consistent(&self) -> bool {
                let n = self.positions.len();
                true $(&& self.$field.len() == n)*
            }
        }

        /// Reusable buffers of [`Particles::permute`].
        #[derive(Clone, Debug, Default)]
        pub(crate) struct PermuteScratch {
            $($field: Vec<$ty>,)*
        }
    };
}

particle_fields! {
    /// Position (m).
    positions / position: Vec2,
    /// Velocity (m/s).
    velocities / velocity: Vec2,
    /// Acceleration of the last force evaluation (m/s²).
    accelerations / acceleration: Vec2,
    /// Density of the last density evaluation (kg/m³).
    densities / density: f32,
    /// Pressure of the last density evaluation (Pa).
    pressures / pressure: f32,
    /// Stable id.
    ids / id: u32,
    /// DFSPH: the density solve's stiffness κ of the last step (m²/s², the
    /// warm start of the next; 0 under WCSPH).
    kappas / kappa: f32,
    /// DFSPH: the divergence solve's κ times its step of the last step
    /// (m²/s, the warm start of the next; 0 under WCSPH).
    divergence_kappas / divergence_kappa: f32,
}

/// Particles per task of [`first_index`].
const SCAN_CHUNK: usize = 8192;

/// The smallest `i` with `pred(&a[i], &b[i])`, scanned in parallel chunks
/// (deterministic: the first hit, whatever the thread count). Rayon's
/// `position_first` costs about 20 ns an item here (it checks a shared
/// best-so-far per item); a plain loop per chunk does not.
pub(crate) fn first_index<A: Sync, B: Sync>(
    a: &[A],
    b: &[B],
    pred: impl Fn(&A, &B) -> bool + Sync,
) -> Option<usize> {
    use rayon::prelude::*;
    a.par_chunks(SCAN_CHUNK)
        .zip(b.par_chunks(SCAN_CHUNK))
        .enumerate()
        .filter_map(|(c, (a, b))| {
            a.iter()
                .zip(b)
                .position(|(a, b)| pred(a, b))
                .map(|k| c * SCAN_CHUNK + k)
        })
        .min()
}

fn filter<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = 0;
    v.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

fn gather<T: Copy + Send + Sync>(v: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
    sph_spatial::permute(v, order, scratch);
    std::mem::swap(v, scratch);
}

impl Particles {
    /// Particles with the given WCSPH fields (one entry per particle in
    /// each; the DFSPH stiffnesses start at 0), as another backend reads
    /// them back for a snapshot. `None` if the lengths differ.
    pub fn from_fields(
        positions: Vec<Vec2>,
        velocities: Vec<Vec2>,
        accelerations: Vec<Vec2>,
        densities: Vec<f32>,
        pressures: Vec<f32>,
        ids: Vec<u32>,
    ) -> Option<Self> {
        let n = positions.len();
        let particles = Self {
            positions,
            velocities,
            accelerations,
            densities,
            pressures,
            ids,
            kappas: vec![0.0; n],
            divergence_kappas: vec![0.0; n],
        };
        particles.is_consistent().then_some(particles)
    }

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

    /// The DFSPH density solve's κ of the last step (m²/s²; zero under WCSPH).
    pub fn kappas(&self) -> &[f32] {
        &self.kappas
    }

    /// The DFSPH divergence solve's κ times its step, of the last step (m²/s;
    /// zero under WCSPH).
    pub fn divergence_kappas(&self) -> &[f32] {
        &self.divergence_kappas
    }

    /// Stable particle ids (unique; kept through reordering).
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// Appends a particle at rest density and zero pressure whose
    /// acceleration is `gravity` until the next evaluation.
    pub(crate) fn push(
        &mut self,
        position: Vec2,
        velocity: Vec2,
        id: u32,
        gravity: Vec2,
        rest_density: f32,
    ) {
        self.push_particle(Particle {
            position,
            velocity,
            acceleration: gravity,
            density: rest_density,
            pressure: 0.0,
            id,
            kappa: 0.0,
            divergence_kappa: 0.0,
        });
    }
}

#[cfg(test)]
mod field_tests {
    use super::*;

    #[test]
    fn push_retain_and_permute_keep_every_field_together() {
        let mut p = Particles::default();
        for k in 0..5u32 {
            p.push(
                Vec2::splat(k as f32),
                Vec2::new(0.0, k as f32),
                k,
                Vec2::NEG_Y,
                1000.0 + k as f32,
            );
        }
        assert!(p.is_consistent());
        let mut scratch = PermuteScratch::default();
        p.permute(&[4, 2, 0, 1, 3], &mut scratch);
        assert!(p.is_consistent());
        assert_eq!(p.ids, [4, 2, 0, 1, 3]);
        assert_eq!(p.densities, [1004.0, 1002.0, 1000.0, 1001.0, 1003.0]);
        assert_eq!(p.positions[0], Vec2::splat(4.0));
        p.retain(&[true, false, true, false, true]);
        assert!(p.is_consistent());
        assert_eq!(p.ids, [4, 0, 3]);
        assert_eq!(p.velocities[2], Vec2::new(0.0, 3.0));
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
    /// DFSPH: iterations of the step's divergence solve (0 under WCSPH).
    pub divergence_iterations: u32,
    /// DFSPH: the mean compression rate times the step estimate,
    /// `⟨max(Dρ/Dt, 0)⟩ Δt/ρ0`, the divergence solve reached (in the units of
    /// `fluid.dfsph.divergence_tolerance`; 0 under WCSPH).
    pub divergence_error: f32,
    /// DFSPH: iterations of the step's density solve (0 under WCSPH).
    pub density_iterations: u32,
    /// DFSPH: the mean predicted compression `⟨max(ρ*/ρ0 − 1, 0)⟩` the
    /// density solve reached (0 under WCSPH).
    pub density_error: f32,
}
