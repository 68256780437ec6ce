//! Declared openings: the only places where the particle count may change.
//!
//! An [`Outflow`] removes every particle that enters its region; an
//! [`Inflow`] emits rows of particles across a segment at a set velocity.
//! Every removal and creation is counted in [`Counters`].

use glam::Vec2;
use rayon::prelude::*;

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
    ///
    /// "The last row" is the particle nearest the segment within its span,
    /// from a spacing upstream of it to `depth` downstream, where there is
    /// one: the next row is laid a spacing behind the liquid actually there
    /// (after an emitter reopens, its buffer's particles may sit anywhere), so
    /// a new row never lands inside the one before. With no particle there,
    /// the distance travelled is counted on.
    pub(crate) fn emit(
        &mut self,
        dt: f32,
        spacing: f32,
        depth: f32,
        positions: &[Vec2],
        out: &mut Vec<(Vec2, Vec2)>,
    ) {
        if !self.open {
            return;
        }
        let (tangent, normal, length) = self.frame();
        if self.velocity.dot(normal) == 0.0 {
            return; // no flow: nothing enters
        }
        self.travelled += dt * self.velocity.dot(normal);
        let nearest = positions
            .par_iter()
            .filter_map(|p| {
                let offset = *p - self.start;
                let (s, n) = (offset.dot(tangent), offset.dot(normal));
                ((0.0..=length).contains(&s) && n > -spacing && n < depth).then_some(n)
            })
            .reduce_with(f32::min);
        if let Some(nearest) = nearest {
            self.travelled = nearest;
        }
        let count = (length / spacing).round().max(1.0) as usize;
        while self.travelled >= spacing {
            self.travelled -= spacing;
            // The new row has already moved `travelled` past the segment.
            let offset = normal * self.travelled;
            for k in 0..count {
                let p = self.start + tangent * (length * (k as f32 + 0.5) / count as f32) + offset;
                out.push((p, self.velocity));
            }
        }
    }

    /// The unit tangent, the unit normal pointing downstream (to the left of
    /// the segment while the velocity is zero) and the length of the segment.
    fn frame(&self) -> (Vec2, Vec2, f32) {
        let along = self.end - self.start;
        let length = along.length();
        let tangent = along / length;
        let mut normal = tangent.perp();
        if normal.dot(self.velocity) < 0.0 {
            normal = -normal;
        }
        (tangent, normal, length)
    }

    /// Whether `p` lies in the buffer strip `depth` deep downstream of the segment.
    #[inline]
    pub(crate) fn in_buffer(&self, p: Vec2, depth: f32) -> bool {
        if !self.open {
            return false;
        }
        let (tangent, normal, length) = self.frame();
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
            inflow.emit(0.001, 0.1, 0.2, &[], &mut out);
        }
        // 0.1 m travelled at 0.1 m spacing: one row of 10 (f32 rounding may hold it back a hair).
        assert!(out.len() == 10 || out.is_empty(), "{}", out.len());
        inflow.emit(0.001, 0.1, 0.2, &[], &mut out);
        assert_eq!(out.len(), 10);
        assert!(
            out.iter()
                .all(|(p, v)| p.x >= 0.0 && p.x < 0.01 && *v == Vec2::X)
        );
    }

    #[test]
    fn a_new_row_is_laid_a_spacing_behind_the_liquid_there() {
        // Downward flow from a segment at y = 1; the buffer's top particle
        // sits 0.03 above the segment (a reopened emitter): nothing comes
        // until it is a spacing downstream, whatever was travelled before.
        let mut inflow = Inflow::new(
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, -1.0),
        );
        inflow.travelled = 0.09;
        let mut out = Vec::new();
        let mut liquid = vec![Vec2::new(0.5, 1.03), Vec2::new(0.25, 0.95)];
        inflow.emit(0.001, 0.1, 0.2, &liquid, &mut out);
        assert!(out.is_empty(), "{out:?}");
        for y in &mut liquid {
            y.y -= 0.075;
        }
        inflow.emit(0.075, 0.1, 0.2, &liquid, &mut out);
        assert!(out.is_empty(), "{out:?}");
        for y in &mut liquid {
            y.y -= 0.06;
        }
        inflow.emit(0.06, 0.1, 0.2, &liquid, &mut out);
        assert_eq!(out.len(), 10);
        // The top particle is at y = 0.895: the row is 0.1 above it.
        assert!(
            out.iter().all(|(p, _)| (p.y - 0.995).abs() < 1e-5),
            "{out:?}"
        );
        // Particles outside the span or far downstream do not count.
        let mut out = Vec::new();
        let mut empty = Inflow::new(
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, -1.0),
        );
        empty.emit(
            0.05,
            0.1,
            0.2,
            &[Vec2::new(1.5, 0.99), Vec2::new(0.5, 0.5)],
            &mut out,
        );
        assert!(out.is_empty());
        empty.emit(0.06, 0.1, 0.2, &[], &mut out);
        assert_eq!(out.len(), 10);
    }

    #[test]
    fn a_still_inflow_emits_nothing() {
        let mut inflow = Inflow::new(Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::ZERO);
        let mut out = Vec::new();
        inflow.travelled = 0.5;
        inflow.emit(1.0, 0.1, 0.2, &[Vec2::new(0.5, 0.15)], &mut out);
        assert!(out.is_empty());
    }
}
