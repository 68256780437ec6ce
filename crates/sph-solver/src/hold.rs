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
//! An impermeable hold (the default of [`Hold::still`]) also keeps free
//! particles out: one that would end a step inside stays where it started
//! it (under DFSPH it slides along the face it crossed instead). An [`Inflow`](crate::Inflow)'s buffer strip is held the same way at the
//! inflow velocity (and is fed by its rows).
//!
//! Under DFSPH's confined solve a held particle is a boundary to the free
//! liquid, except where it will turn free later and its density then
//! matters: an inflow buffer's particles, and a hold's with
//! [`Hold::density_rows`], are rows of the density solve next to the free
//! liquid (docs/physics.md, "Held rows").

use glam::Vec2;

use crate::error::{Field, Owner, SolverError, invalid_field};

/// An axis-aligned box whose particles move at `velocity` while `active`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hold {
    /// Lower corner (m).
    pub min: Vec2,
    /// Upper corner (m).
    pub max: Vec2,
    /// Velocity of the held particles (m/s); zero holds them still.
    pub velocity: Vec2,
    /// Whether the hold acts now (a valve's is active while it is shut).
    pub active: bool,
    /// Whether free particles are kept out of the box while it is active: one
    /// that would end a step inside is left where it started the step (under
    /// DFSPH only across the faces it crossed: it slides along them), its
    /// velocity into the box removed. A shut valve's plug is impermeable; a
    /// hold fed by the flow (an outlet buffer) is permeable.
    pub impermeable: bool,
    /// Under DFSPH's confined solve ([`DfsphSolve::Confined`](crate::DfsphSolve)),
    /// whether its particles next to the free liquid are rows of the density
    /// solve, as an inflow buffer's always are: the free liquid is moved until
    /// they meet ρ0, so they turn free again at the density they should have
    /// (a plug whose release matters). Off (the default), they are a
    /// boundary the liquid meets.
    pub density_rows: bool,
}

impl Hold {
    /// An active, impermeable hold that keeps its particles still.
    pub fn still(min: Vec2, max: Vec2) -> Self {
        Self {
            min,
            max,
            velocity: Vec2::ZERO,
            active: true,
            impermeable: true,
            density_rows: false,
        }
    }

    /// An active, permeable hold moving its particles at `velocity`.
    pub fn moving(min: Vec2, max: Vec2, velocity: Vec2) -> Self {
        Self {
            velocity,
            impermeable: false,
            ..Self::still(min, max)
        }
    }

    /// For a free particle that moved from `previous` (outside) to `x`
    /// inside this active, impermeable hold. Without `SLIDE` (WCSPH) it goes
    /// back to `previous` and the part of `v` into every face whose outside
    /// `previous` lies on is removed. With `SLIDE` (DFSPH) only the face it
    /// crossed counts (of two, the one whose slab it entered last): its
    /// coordinate across that face goes back to `previous`'s and the part of
    /// `v` into it is removed, so it moves on along the face. A DFSPH step's
    /// density solve counts on every particle moving by its velocity: put
    /// back whole, a particle pressed against the heart's aortic plug kept
    /// its velocity along the face (1.9 m/s) without moving, and the solve,
    /// counting on that motion, left its neighbour at 1.0–1.35 % for 66
    /// steps (docs/heart.md §8). WCSPH's pressure answers over many steps,
    /// and its heart was measured with the stop (with the slide its peak at
    /// dx = 1.2 mm moved from 2.76 % to 3.04 %, a scratch build). The slid
    /// point is the caller's to check against walls and other holds (the
    /// integration step does). A `previous` inside the box
    /// (which `integrate` never passes: a particle that starts a step inside
    /// an active hold is held) goes back to `previous`. Returns whether the
    /// particle was stopped.
    #[inline]
    pub(crate) fn keep_out<const SLIDE: bool>(
        &self,
        x: &mut Vec2,
        v: &mut Vec2,
        previous: Vec2,
    ) -> bool {
        if !(self.impermeable && self.contains(*x)) {
            return false;
        }
        if !SLIDE {
            v.x = outward(v.x, previous.x, self.min.x, self.max.x);
            v.y = outward(v.y, previous.y, self.min.y, self.max.y);
            *x = previous;
            return true;
        }
        // The fraction of the step at which the path enters each axis' slab
        // (none where `previous` lies within it).
        let entry = |p: f32, q: f32, lo: f32, hi: f32| {
            let face = if p < lo {
                lo
            } else if p > hi {
                hi
            } else {
                return None;
            };
            Some((face - p) / (q - p))
        };
        let across_x = entry(previous.x, x.x, self.min.x, self.max.x);
        let across_y = entry(previous.y, x.y, self.min.y, self.max.y);
        let crossed_x = match (across_x, across_y) {
            (None, None) => {
                *x = previous;
                return true;
            }
            (Some(tx), Some(ty)) => tx >= ty,
            (tx, _) => tx.is_some(),
        };
        if crossed_x {
            v.x = outward(v.x, previous.x, self.min.x, self.max.x);
            x.x = previous.x;
        } else {
            v.y = outward(v.y, previous.y, self.min.y, self.max.y);
            x.y = previous.y;
        }
        true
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
            return Err(invalid_field(
                Field::new(Owner::Hold, "velocity"),
                self.velocity,
                "finite components",
            ));
        }
        Ok(())
    }
}

/// The velocity component `v` with its part into the slab `lo..=hi` removed,
/// for a particle that came from `p` (unchanged where `p` lies within it).
#[inline]
fn outward(v: f32, p: f32, lo: f32, hi: f32) -> f32 {
    if p < lo {
        v.min(0.0)
    } else if p > hi {
        v.max(0.0)
    } else {
        v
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

    #[test]
    fn an_impermeable_hold_stops_a_particle_at_its_face() {
        let hold = Hold::still(Vec2::ZERO, Vec2::ONE);
        let previous = Vec2::new(0.4, -0.1);
        let (mut x, mut v) = (Vec2::new(0.5, 0.1), Vec2::new(0.3, 2.0));
        assert!(hold.keep_out::<false>(&mut x, &mut v, previous));
        assert_eq!(x, previous, "stopped where it started");
        assert_eq!(
            v,
            Vec2::new(0.3, 0.0),
            "only the velocity into the face goes"
        );
        let (mut x, mut v) = (Vec2::new(0.5, 0.1), Vec2::new(0.3, 2.0));
        assert!(hold.keep_out::<true>(&mut x, &mut v, previous));
        assert_eq!(
            x,
            Vec2::new(0.5, -0.1),
            "it slides along the face it crossed"
        );
        assert_eq!(v, Vec2::new(0.3, 0.0));
        // In from beyond a corner (outside both slabs): the face crossed is
        // the one whose slab the path entered last, here the bottom (the
        // left at 0.29 of the step, the bottom at 0.67); the stop removes
        // both velocities.
        let corner = Vec2::new(-0.02, -0.1);
        let (mut x, mut v) = (Vec2::new(0.05, 0.05), Vec2::new(1.0, 2.0));
        assert!(hold.keep_out::<true>(&mut x, &mut v, corner));
        assert_eq!((x, v), (Vec2::new(0.05, -0.1), Vec2::new(1.0, 0.0)));
        assert!(!hold.contains(x));
        let (mut x, mut v) = (Vec2::new(0.05, 0.05), Vec2::new(1.0, 2.0));
        assert!(hold.keep_out::<false>(&mut x, &mut v, corner));
        assert_eq!((x, v), (corner, Vec2::ZERO));
        // Through the right face, from the right.
        let (mut x, mut v) = (Vec2::new(0.95, 0.5), Vec2::new(-1.0, 0.5));
        assert!(hold.keep_out::<true>(&mut x, &mut v, Vec2::new(1.05, 0.45)));
        assert_eq!((x, v), (Vec2::new(1.05, 0.5), Vec2::new(0.0, 0.5)));
        // A `previous` inside (defensive: a particle that starts a step
        // inside an active hold is held, not kept out): put back.
        let (mut x, mut v) = (Vec2::new(0.6, 0.6), Vec2::new(1.0, 0.0));
        assert!(hold.keep_out::<true>(&mut x, &mut v, Vec2::new(0.5, 0.6)));
        assert_eq!((x, v), (Vec2::new(0.5, 0.6), Vec2::new(1.0, 0.0)));
        let open = Hold::moving(Vec2::ZERO, Vec2::ONE, Vec2::Y);
        let mut y = Vec2::new(0.5, 0.1);
        assert!(!open.keep_out::<true>(&mut y, &mut v, Vec2::new(0.5, -0.1)));
        assert_eq!(y, Vec2::new(0.5, 0.1));
    }

    #[test]
    fn falling_liquid_does_not_enter_an_impermeable_hold() {
        // A still, empty hold under the dam-break column: nothing gets in.
        let mut scene = crate::scene::DamBreak {
            particle_spacing: 0.05,
            ..crate::scene::DamBreak::default()
        }
        .build();
        let hold = Hold::still(Vec2::new(1.6, 0.0), Vec2::new(2.2, 0.15));
        assert!(!scene.positions.iter().any(|x| hold.contains(*x)));
        scene.holds.push(hold);
        let mut solver = crate::Solver::new(scene).expect("valid scene");
        let mut reached_at_some_point = false;
        while solver.time() < 1.0 {
            solver.step().expect("step");
            reached_at_some_point |= solver.particles().positions().iter().any(|x| x.x > 1.5);
            assert!(
                !solver
                    .particles()
                    .positions()
                    .iter()
                    .any(|x| hold.contains(*x))
            );
        }
        assert!(reached_at_some_point, "the surge reaches the hold");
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
        hold.impermeable = false;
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

    #[test]
    fn a_crowded_held_particle_takes_the_free_liquids_pressure_and_is_not_its_density_error() {
        // An extra particle squeezed onto the face of the held corner of the
        // column, 0.7 dx from its neighbours: held, it keeps its place, so by
        // its own equation of state it would push the free liquid beside it
        // with many times their pressure. As a boundary particle it takes
        // their pressure (Shepard, poly6, plus the head across the gap), and
        // its compression is not the liquid's density error.
        let (solver, _) = held_dam_break(Vec2::ZERO);
        let mut scene = crate::scene::DamBreak {
            particle_spacing: 0.05,
            ..crate::scene::DamBreak::default()
        }
        .build();
        scene.holds = solver.holds().to_vec();
        scene.positions.push(Vec2::new(0.2, 0.1));
        scene.velocities.push(Vec2::ZERO);
        let mut solver = crate::Solver::new(scene).expect("valid scene");
        let mut stats = solver.step().expect("step");
        // Until the column's weight has built its pressure (0.05 s).
        while solver.time() < 0.05 {
            stats = solver.step().expect("step");
        }
        // Densities and pressures at the positions the check reads.
        solver.evaluate().expect("evaluate");
        let p = solver.particles();
        let held = solver.holds()[0];
        let params = *solver.parameters();
        let (rest, h) = (params.rest_density, params.support_radius());
        assert!(params.clamp_negative_pressure);
        let is_held: Vec<bool> = p.positions().iter().map(|x| held.contains(*x)).collect();
        let squeezed = Vec2::new(0.2, 0.1);
        let crowded = (0..p.len())
            .min_by(|a, b| {
                let d = |i: usize| p.positions()[i].distance(squeezed);
                d(*a).total_cmp(&d(*b))
            })
            .expect("particles");
        assert!(is_held[crowded]);
        let x = p.positions()[crowded];
        let kernel = sph_kernels::Kernel::<sph_kernels::Poly6, f32, 2>::new(h);
        let (mut weight, mut sum) = (0.0f32, 0.0f32);
        for j in (0..p.len()).filter(|j| !is_held[*j]) {
            let r = x - p.positions()[j];
            if r.length() < h {
                let w = kernel.value(r.length());
                weight += w;
                sum += w * (p.pressures()[j] + p.densities()[j] * params.gravity.dot(r));
            }
        }
        assert!(weight > 0.0, "the squeezed particle has free neighbours");
        let expected = (sum / weight).max(0.0);
        assert!(
            expected > 50.0,
            "the column presses on the corner: {expected} Pa"
        );
        let got = p.pressures()[crowded];
        let own = params.pressure(p.densities()[crowded]);
        assert!(
            (got - expected).abs() <= 1e-3 * expected.abs().max(1.0),
            "held pressure {got} Pa, Shepard of the free liquid {expected} Pa"
        );
        assert!(own > 2.0 * got.abs(), "its own EOS would give {own} Pa");
        let squeezed_error = p.densities()[crowded] / rest - 1.0;
        assert!(
            stats.max_density_error < 0.5 * squeezed_error,
            "the step reports the free liquid's error {}, not the held particle's {squeezed_error}",
            stats.max_density_error
        );
    }
}
