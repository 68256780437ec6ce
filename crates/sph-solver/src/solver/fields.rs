//! Derived per-particle fields for output (not used by the time step).

use glam::Vec2;
use rayon::prelude::*;
use sph_spatial::Grid;

use super::Solver;
use crate::error::{Field, Owner, SolverError, invalid_field};

impl Solver {
    /// Vorticity `ω = ∂v/∂x − ∂u/∂y` per particle (1/s), in particle order:
    /// the SPH estimate `ω_i = Σ_j (m/ρ_j) (v_j − v_i) × ∇W_ij` with the
    /// density kernel, from a neighbour search on the current positions.
    /// Walls are not included, so it is one-sided next to them.
    pub fn vorticity(&self) -> Vec<f32> {
        self.vorticity_of(
            self.world.particles.positions(),
            self.world.particles.velocities(),
            self.world.particles.densities(),
        )
    }

    /// [`Solver::vorticity`] of other particles in this solver's domain and
    /// fluid (another backend's read-back state): positions, velocities and
    /// densities, one entry per particle in each.
    pub fn vorticity_of(
        &self,
        positions: &[Vec2],
        velocities: &[Vec2],
        densities: &[f32],
    ) -> Vec<f32> {
        if velocities.len() != positions.len() || densities.len() != positions.len() {
            return vec![0.0; positions.len()];
        }
        let mut grid = match Grid::new(*self.world.grid.config()) {
            Ok(grid) => grid,
            Err(_) => return vec![0.0; positions.len()],
        };
        if grid.rebuild(positions).is_err() {
            return vec![0.0; positions.len()];
        }
        let kernel = sph_kernels::Kernel::<sph_kernels::Poly6, f32, 2>::new(
            self.world.parameters.support_radius(),
        );
        let h = kernel.support_radius();
        let mass = self.world.mass;
        (0..positions.len())
            .into_par_iter()
            .map(|i| {
                let mut curl = 0.0;
                grid.for_each_neighbor(positions, i, h, |j, r, _| {
                    if j == i {
                        return;
                    }
                    // r = x_i − x_j; ∇_i W_ij.
                    let g = kernel.gradient([r.x, r.y]);
                    let dv: Vec2 = velocities[j] - velocities[i];
                    curl += mass / densities[j] * (dv.y * g[0] - dv.x * g[1]);
                });
                curl
            })
            .collect()
    }
}

impl Solver {
    /// Adds `delta_v · (1 − r/radius)²` to the velocity of every particle
    /// within `radius` of `center` (an interactive push, e.g. a mouse drag).
    /// Returns how many particles were pushed. Non-finite input does nothing.
    pub fn push_particles(&mut self, center: Vec2, radius: f32, delta_v: Vec2) -> usize {
        if !(center.is_finite() && delta_v.is_finite() && radius.is_finite() && radius > 0.0) {
            return 0;
        }
        let positions = &self.world.particles.positions;
        self.world
            .particles
            .velocities
            .par_iter_mut()
            .zip(positions.par_iter())
            .map(|(v, x)| {
                let r = x.distance(center);
                if r < radius {
                    let w = 1.0 - r / radius;
                    *v += delta_v * (w * w);
                    1
                } else {
                    0
                }
            })
            .sum()
    }

    /// Multiplies every particle's velocity by `factor` ≥ 0 (0 stops them
    /// all: damped relaxation of an initial arrangement between steps). The
    /// next step re-evaluates the forces (they depend on the velocities).
    pub fn scale_velocities(&mut self, factor: f32) -> Result<(), SolverError> {
        if !(factor.is_finite() && factor >= 0.0) {
            return Err(invalid_field(
                Field::new(Owner::Solver, "scale_velocities.factor"),
                factor,
                "a finite number ≥ 0",
            ));
        }
        self.world
            .particles
            .velocities
            .par_iter_mut()
            .for_each(|v| *v *= factor);
        self.world.accelerations_valid = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::Solver;
    use crate::scene::{DamBreak, taylor_green};
    use glam::Vec2;

    #[test]
    fn scaling_velocities_stops_the_liquid() {
        let scene = DamBreak {
            particle_spacing: 0.1,
            ..DamBreak::default()
        }
        .build();
        let mut solver = Solver::new(scene).expect("valid scene");
        for _ in 0..5 {
            solver.step().expect("step");
        }
        let moving = |s: &Solver| {
            s.particles()
                .velocities()
                .iter()
                .filter(|v| **v != Vec2::ZERO)
                .count()
        };
        let before = moving(&solver);
        assert!(before > 0);
        assert!(solver.scale_velocities(f32::NAN).is_err());
        assert_eq!(moving(&solver), before, "a bad factor changes nothing");
        solver.scale_velocities(0.0).expect("a valid factor");
        assert_eq!(moving(&solver), 0);
    }

    #[test]
    fn a_push_moves_only_the_particles_near_the_centre() {
        let scene = DamBreak {
            particle_spacing: 0.1,
            ..DamBreak::default()
        }
        .build();
        let mut solver = Solver::new(scene).expect("valid");
        let pushed = solver.push_particles(Vec2::new(0.5, 1.0), 0.25, Vec2::new(1.0, 0.0));
        assert!(pushed > 0 && pushed < 30, "{pushed}");
        let moving = solver
            .particles()
            .velocities()
            .iter()
            .filter(|v| v.x > 0.0)
            .count();
        assert!(moving <= pushed);
        assert_eq!(solver.push_particles(Vec2::NAN, 0.25, Vec2::X), 0);
    }

    #[test]
    fn taylor_green_vorticity_matches_the_analytic_field() {
        // u = −cos 2πx sin 2πy, v = sin 2πx cos 2πy: ω = 4π cos 2πx cos 2πy.
        let solver = Solver::new(taylor_green(100.0, 40)).expect("valid");
        let omega = solver.vorticity();
        let positions = solver.particles().positions();
        let tau = std::f32::consts::TAU;
        let mut error = 0.0f32;
        for (x, w) in positions.iter().zip(&omega) {
            let exact = 2.0 * tau * (tau * x.x).cos() * (tau * x.y).cos();
            error = error.max((w - exact).abs());
        }
        // The lattice SPH gradient of a smooth field at h/dx = 2: a few per cent of 4π.
        assert!(error < 0.1 * 2.0 * tau, "max error {error}");
    }
}
