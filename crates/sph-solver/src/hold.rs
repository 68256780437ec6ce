//! Holds: boxes in which fluid particles move with a prescribed velocity.
//!
//! A particle inside an active [`Hold`] at the start of a step is moved
//! kinematically, `x ← x + dt u`, `v ← u`: forces, the XSPH and transport
//! corrections and the wall collision do not act on it, and its acceleration
//! does not limit the time step. It still takes part in density, pressure and
//! viscosity like any fluid particle, so to the fluid around it a held
//! region is liquid that happens to stand still (or move as told): a plug
//! of blood standing in for a closed valve, with no wall particles suddenly
//! appearing inside anyone's support when the valve shuts.
//!
//! An [`Inflow`](crate::Inflow)'s buffer strip is held the same way at the
//! inflow velocity.

use glam::Vec2;

use crate::error::{SolverError, invalid};

/// An axis-aligned box whose particles move at `velocity` while `active`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold {
    /// Lower corner (m).
    pub min: Vec2,
    /// Upper corner (m).
    pub max: Vec2,
    /// Velocity of the held particles (m/s); zero holds them still.
    pub velocity: Vec2,
    /// Whether the hold acts now (a valve's is active while it is shut).
    pub active: bool,
}

impl Hold {
    /// An active hold that keeps its particles still.
    pub fn still(min: Vec2, max: Vec2) -> Self {
        Self {
            min,
            max,
            velocity: Vec2::ZERO,
            active: true,
        }
    }

    /// Whether the hold is active and `p` lies inside its box.
    #[inline]
    pub fn contains(&self, p: Vec2) -> bool {
        self.active && p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    pub(crate) fn validate(&self, index: usize) -> Result<(), SolverError> {
        if !(self.min.is_finite() && self.max.is_finite() && self.min.cmplt(self.max).all()) {
            return Err(SolverError::InvalidScene(format!(
                "hold {index} needs finite corners with min < max, got {}..{}",
                self.min, self.max
            )));
        }
        if !self.velocity.is_finite() {
            return Err(invalid("hold.velocity", self.velocity, "finite components"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contains_only_while_active() {
        let mut hold = Hold::still(Vec2::ZERO, Vec2::ONE);
        assert!(hold.contains(Vec2::splat(0.5)));
        assert!(!hold.contains(Vec2::new(1.5, 0.5)));
        hold.active = false;
        assert!(!hold.contains(Vec2::splat(0.5)));
        assert!(hold.validate(0).is_ok());
        assert!(Hold::still(Vec2::ONE, Vec2::ZERO).validate(0).is_err());
    }

    /// A dam break whose lower-left corner of the column is held: still, or
    /// moving right at 1 cm/s.
    fn held_dam_break(velocity: Vec2) -> (crate::Solver, Vec<(u32, Vec2)>) {
        let mut scene = crate::scene::DamBreak {
            particle_spacing: 0.05,
            ..crate::scene::DamBreak::default()
        }
        .build();
        let mut hold = Hold::still(Vec2::ZERO, Vec2::new(0.2, 0.2));
        hold.velocity = velocity;
        scene.holds.push(hold);
        let inside: Vec<(u32, Vec2)> = scene
            .positions
            .iter()
            .enumerate()
            .filter(|(_, x)| hold.contains(**x))
            .map(|(i, x)| (i as u32, *x))
            .collect();
        assert!(inside.len() > 4, "the hold covers part of the column");
        (crate::Solver::new(scene).expect("valid scene"), inside)
    }

    fn position_of(solver: &crate::Solver, id: u32) -> Vec2 {
        let p = solver.particles();
        let k = p
            .ids()
            .iter()
            .position(|i| *i == id)
            .expect("particle kept");
        p.positions()[k]
    }

    #[test]
    fn held_particles_stand_still_while_the_rest_falls() {
        let (mut solver, inside) = held_dam_break(Vec2::ZERO);
        let start: Vec<Vec2> = solver.particles().positions().to_vec();
        for _ in 0..40 {
            solver.step().expect("step");
        }
        for (id, x0) in &inside {
            assert_eq!(position_of(&solver, *id), *x0, "held particle {id} moved");
        }
        let moved = solver
            .particles()
            .positions()
            .iter()
            .zip(&start)
            .filter(|(x, x0)| x.distance(**x0) > 1e-4)
            .count();
        assert!(moved > 0, "the free liquid falls");
        let held = solver.holds()[0];
        for (x, v) in solver
            .particles()
            .positions()
            .iter()
            .zip(solver.particles().velocities())
        {
            if held.contains(*x) {
                assert_eq!(*v, Vec2::ZERO);
            }
        }
    }

    #[test]
    fn a_moving_hold_carries_its_particles_at_its_velocity() {
        let velocity = Vec2::new(0.01, 0.0);
        let (mut solver, inside) = held_dam_break(velocity);
        for _ in 0..20 {
            solver.step().expect("step");
        }
        let elapsed = solver.time() as f32;
        // Particles that stayed inside moved exactly with the hold.
        let mut checked = 0;
        for (id, x0) in &inside {
            let x = position_of(&solver, *id);
            if solver.holds()[0].contains(x) && x0.x + 0.02 < 0.2 {
                assert!(
                    (x - (*x0 + velocity * elapsed)).length() < 1e-5,
                    "{x} vs {x0}"
                );
                checked += 1;
            }
        }
        assert!(checked > 0);
        // Switched off, the particles are free again.
        solver.holds_mut()[0].active = false;
        for _ in 0..20 {
            solver.step().expect("step");
        }
        let v = solver.particles().velocities();
        assert!(v.iter().any(|v| v.y < -0.01), "they fall once released");
    }
}
