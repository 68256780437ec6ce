//! Derived per-particle fields for output (not used by the time step).

use glam::Vec2;
use rayon::prelude::*;
use sph_spatial::Grid;

use super::Solver;

impl Solver {
    /// Vorticity `ω = ∂v/∂x − ∂u/∂y` per particle (1/s), in particle order:
    /// the SPH estimate `ω_i = Σ_j (m/ρ_j) (v_j − v_i) × ∇W_ij` with the
    /// density kernel, from a neighbour search on the current positions.
    /// Walls are not included, so it is one-sided next to them.
    pub fn vorticity(&self) -> Vec<f32> {
        let positions = &self.particles.positions;
        let velocities = &self.particles.velocities;
        let densities = &self.particles.densities;
        let mut grid = match Grid::new(*self.grid.config()) {
            Ok(grid) => grid,
            Err(_) => return vec![0.0; positions.len()],
        };
        if grid.rebuild(positions).is_err() {
            return vec![0.0; positions.len()];
        }
        let kernel = self.kernels.density;
        let h = kernel.support_radius();
        let mass = self.mass;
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

#[cfg(test)]
mod tests {
    use crate::Solver;
    use crate::scene::taylor_green;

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
