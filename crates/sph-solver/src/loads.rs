//! The force and torque the fluid exerts on each wall, computed on demand
//! from the current state ([`Solver::wall_loads`]) with the wall force
//! pass's own pair formulas, outside the step: nothing in the hot passes
//! changes.
//!
//! For each fluid particle `i` and wall particle `b` within the support
//! radius, the pair adds `a_ib` to the particle's acceleration (pressure,
//! viscosity and artificial viscosity, as the wall pass adds them); the wall
//! particle takes `−m_i a_ib`. A wall's force is the sum over its particles,
//! its torque `Σ (x_b − c) × F_b` about `c`, the mean of the wall's current
//! vertices. Units are per metre of depth: N/m, and N·m/m for the torque.

use glam::Vec2;

use crate::passes::{WallLoadInputs, select_wall_load_pass};
use crate::solver::Solver;

/// The load on one wall.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallLoad {
    /// The pressure part of the force (N/m).
    pub pressure: Vec2,
    /// The viscous part (viscosity and artificial viscosity, N/m).
    pub viscous: Vec2,
    /// The torque about [`WallLoad::about`] (N·m/m, counter-clockwise positive).
    pub torque: f32,
    /// The point the torque is taken about: the mean of the wall's vertices (m).
    pub about: Vec2,
}

impl WallLoad {
    /// Pressure plus viscous force (N/m).
    pub fn force(&self) -> Vec2 {
        self.pressure + self.viscous
    }
}

impl Solver {
    /// The force and torque the fluid exerts on each wall now, one per wall
    /// in [`crate::boundary::Boundaries::walls`] order. It uses the densities and
    /// pressures of the last evaluation and the current positions and
    /// velocities; costs about one wall force pass.
    pub fn wall_loads(&self) -> Vec<WallLoad> {
        self.loads_on(self.particles(), self.boundaries())
    }

    /// [`Solver::wall_loads`] of another backend's state on this solver's
    /// walls: its particles, and for dummy walls their pressures, densities
    /// and ghost velocities (one per wall particle, in
    /// [`crate::boundary::Boundaries`] order) from its last evaluation.
    /// Slices of the wrong length leave this solver's own wall state.
    pub fn wall_loads_of(
        &self,
        particles: &crate::Particles,
        dummy_state: Option<(&[f32], &[f32], &[Vec2])>,
    ) -> Vec<WallLoad> {
        let n = self.boundaries().particle_count();
        match dummy_state {
            Some((pressures, densities, ghosts))
                if pressures.len() == n && densities.len() == n && ghosts.len() == n =>
            {
                let mut walls = self.boundaries().clone();
                if let Some(dummy) = walls.dummy_mut() {
                    dummy.pressures.copy_from_slice(pressures);
                    dummy.densities.copy_from_slice(densities);
                    dummy.ghost_velocities.copy_from_slice(ghosts);
                }
                self.loads_on(particles, &walls)
            }
            _ => self.loads_on(particles, self.boundaries()),
        }
    }

    fn loads_on(
        &self,
        particles: &crate::Particles,
        boundaries: &crate::boundary::Boundaries,
    ) -> Vec<WallLoad> {
        let p = self.parameters();
        let h = p.support_radius();
        let inputs = WallLoadInputs {
            boundaries,
            positions: particles.positions(),
            velocities: particles.velocities(),
            densities: particles.densities(),
            pressures: particles.pressures(),
            mass: self.particle_mass(),
            rest_density: p.rest_density,
            viscosity: p.dynamic_viscosity * p.viscosity_calibration(),
            artificial: p.artificial_viscosity * p.sound_speed,
            constants: crate::pairs::PairConstants::new(h),
            smoothing: 0.5 * h,
        };
        let per_particle = select_wall_load_pass(p)(&inputs);
        let mut loads: Vec<WallLoad> = boundaries
            .walls()
            .iter()
            .map(|w| {
                let v = w.vertices();
                let about = v.iter().copied().sum::<Vec2>() / (v.len().max(1) as f32);
                WallLoad {
                    about,
                    ..WallLoad::default()
                }
            })
            .collect();
        let positions = boundaries.positions();
        for (b, [pressure, viscous]) in per_particle.into_iter().enumerate() {
            let Some(load) = loads.get_mut(boundaries.particle_wall(b)) else {
                continue;
            };
            load.pressure += pressure;
            load.viscous += viscous;
            load.torque += (positions[b] - load.about).perp_dot(pressure + viscous);
        }
        loads
    }
}

#[cfg(test)]
mod tests {
    use crate::Solver;
    use crate::scene::hydrostatic_tank;

    /// In a settled tank the walls carry the liquid's weight: the vertical
    /// force on the tank (its floor; the sides push sideways) equals M g
    /// within 2 %, and the sideways forces cancel.
    #[test]
    fn a_settled_tank_carries_the_weight_of_its_liquid() {
        let mut solver = Solver::new(hydrostatic_tank(0.3, 0.2, 0.025)).unwrap();
        solver.run_until(3.0).unwrap();
        let weight = solver.total_mass() * f64::from(-solver.parameters().gravity.y);
        let (mut fy, mut fx, mut samples) = (0.0f64, 0.0f64, 0usize);
        while solver.time() < 3.5 {
            solver.step().unwrap();
            let loads = solver.wall_loads();
            assert_eq!(loads.len(), 1);
            fy += f64::from(loads[0].force().y);
            fx += f64::from(loads[0].force().x);
            samples += 1;
        }
        let (fy, fx) = (fy / samples as f64, fx / samples as f64);
        eprintln!("fy {fy} N/m, fx {fx} N/m, weight {weight} N/m");
        // The fluid pushes the floor down: −fy is the load it carries.
        assert!(
            ((-fy) / weight - 1.0).abs() < 0.02,
            "vertical force {fy} N/m against the weight {weight} N/m"
        );
        assert!(fx.abs() < 0.02 * weight, "sideways force {fx} N/m");
    }
}
