//! Declared openings: the only places where the particle count may change.
//!
//! An [`Outflow`] removes every particle that enters its region; an
//! [`Inflow`] emits rows of particles across a segment at a set velocity.
//! Every removal and creation is counted in [`Counters`].

use glam::Vec2;

use crate::error::{SolverError, invalid};

/// A region (axis-aligned box) where particles leave the simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outflow {
    /// Lower corner (m).
    pub min: Vec2,
    /// Upper corner (m).
    pub max: Vec2,
    /// Whether the opening is open now (the heart's valves close).
    pub open: bool,
}

impl Outflow {
    /// An open outflow box.
    pub fn new(min: Vec2, max: Vec2) -> Self {
        Self {
            min,
            max,
            open: true,
        }
    }

    /// Whether `p` lies inside the region.
    #[inline]
    pub fn contains(&self, p: Vec2) -> bool {
        self.open && p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// An emitter: a segment from `start` to `end` across which particles enter
/// with `velocity`, one row every time the last row has moved a particle
/// spacing away.
///
/// Particles in the buffer zone (the strip one support radius deep
/// downstream of the segment) are held at the inflow velocity, as a
/// [`Hold`](crate::Hold) holds its particles (moved kinematically: no force,
/// no collision, no say in the time step), so the pressure of the fluid
/// ahead cannot push new rows back onto each other.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inflow {
    /// One end of the emitting segment (m).
    pub start: Vec2,
    /// The other end (m).
    pub end: Vec2,
    /// Velocity of the new particles (m/s); must not be parallel to the segment.
    pub velocity: Vec2,
    /// Whether the emitter is on.
    pub open: bool,
    /// Distance (m) the last row has travelled since it was emitted.
    pub(crate) travelled: f32,
}

impl Inflow {
    /// An open emitter.
    pub fn new(start: Vec2, end: Vec2, velocity: Vec2) -> Self {
        Self {
            start,
            end,
            velocity,
            open: true,
            travelled: 0.0,
        }
    }

    /// The positions of the particles to create after the last row travelled
    /// a further `dt·|v_n|`, spaced `spacing` along the segment (none most steps).
    pub(crate) fn emit(&mut self, dt: f32, spacing: f32, out: &mut Vec<(Vec2, Vec2)>) {
        if !self.open {
            return;
        }
        let along = self.end - self.start;
        let normal = along.perp().normalize_or_zero();
        let normal_speed = self.velocity.dot(normal).abs();
        self.travelled += dt * normal_speed;
        let count = (along.length() / spacing).round().max(1.0) as usize;
        while self.travelled >= spacing {
            self.travelled -= spacing;
            // The new row has already moved `travelled` past the segment.
            let offset = self.velocity / normal_speed * self.travelled;
            for k in 0..count {
                let p = self.start + along * ((k as f32 + 0.5) / count as f32) + offset;
                out.push((p, self.velocity));
            }
        }
    }

    /// Whether `p` lies in the buffer strip `depth` deep downstream of the segment.
    #[inline]
    pub(crate) fn in_buffer(&self, p: Vec2, depth: f32) -> bool {
        if !self.open {
            return false;
        }
        let along = self.end - self.start;
        let length = along.length();
        let tangent = along / length;
        let mut normal = tangent.perp();
        if normal.dot(self.velocity) < 0.0 {
            normal = -normal;
        }
        let offset = p - self.start;
        let (s, n) = (offset.dot(tangent), offset.dot(normal));
        (0.0..=length).contains(&s) && (0.0..depth).contains(&n)
    }

    pub(crate) fn validate(&self, index: usize) -> Result<(), SolverError> {
        let along = self.end - self.start;
        if !(self.start.is_finite() && self.end.is_finite() && self.velocity.is_finite())
            || along.length() <= 0.0
        {
            return Err(SolverError::InvalidScene(format!(
                "inflow {index} needs a finite segment of positive length and a finite velocity"
            )));
        }
        if self.velocity.dot(along.perp().normalize()).abs()
            <= 1e-6 * self.velocity.length().max(1e-30)
        {
            return Err(invalid(
                "inflow.velocity",
                self.velocity,
                "a velocity with a component across the emitting segment",
            ));
        }
        Ok(())
    }
}

/// Particle bookkeeping: every change of the particle count is counted here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Particles created by inflows since the start.
    pub created: u64,
    /// Particles removed by outflows since the start.
    pub removed: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inflow_emits_one_row_per_spacing_travelled() {
        let mut inflow = Inflow::new(Vec2::ZERO, Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.0));
        let mut out = Vec::new();
        for _ in 0..100 {
            inflow.emit(0.001, 0.1, &mut out);
        }
        // 0.1 m travelled at 0.1 m spacing: one row of 10 (f32 rounding may hold it back a hair).
        assert!(out.len() == 10 || out.is_empty(), "{}", out.len());
        inflow.emit(0.001, 0.1, &mut out);
        assert_eq!(out.len(), 10);
        assert!(
            out.iter()
                .all(|(p, v)| p.x >= 0.0 && p.x < 0.01 && *v == Vec2::X)
        );
    }
}
