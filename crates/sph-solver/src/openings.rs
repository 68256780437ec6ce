//! Declared openings: the only places where the particle count may change.
//!
//! An [`Outflow`] removes every particle that enters its region; an
//! [`Inflow`] emits rows of particles across a segment at a set velocity.
//! Every removal and creation is counted in [`Counters`].

use glam::Vec2;

use crate::error::{Field, Owner, SolverError, invalid_field};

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
/// with `velocity`, in `n = round(length/dx)` lanes `length/n` wide: a lane
/// gets a new particle every time its last one has moved a row spacing away
/// (so a reopened emitter never lays one inside the liquid already there).
///
/// Rows are `dx²/(length/n)` apart, so that every particle
/// stands for the area `dx²` its mass is made for; the area entering per
/// second is `|v_n| length`.
///
/// Lanes and distances are measured across and along the segment's normal,
/// and new particles are laid along the normal: meant for a velocity normal
/// to the segment (an oblique one is accepted, but its particles drift
/// across lanes).
///
/// Particles in the buffer zone (the strip one support radius deep
/// downstream of the segment; with no velocity, on the segment's left) are
/// held at the inflow velocity, as a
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
    /// Distance (m) downstream of the segment of the last particle laid in an
    /// empty lane (negative upstream): the lanes with no particle near the
    /// segment follow it (see [`Inflow::emit`]).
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
    /// a further `dt·|v_n|`, for particle spacing `spacing` (none most steps).
    ///
    /// Each of a row's `n` places is fed on its own: the nearest particle
    /// to the segment in its lane (the strip `length/n` wide across the
    /// segment), from a row spacing upstream to `depth` downstream, stands
    /// for the last row there, and a new particle is laid a row spacing
    /// behind it once it has moved that far. So after an emitter reopens
    /// (its buffer's particles may then sit anywhere) no new particle lands
    /// inside one already there, and no lane waits on another. A lane with
    /// no particle in it follows the distance travelled since the last row.
    pub(crate) fn emit(
        &mut self,
        dt: f32,
        spacing: f32,
        depth: f32,
        positions: &[Vec2],
        nearest: &mut Vec<f32>,
        out: &mut Vec<(Vec2, Vec2)>,
    ) {
        if !self.open {
            return;
        }
        let (tangent, normal, length) = self.frame();
        let speed = self.velocity.dot(normal);
        if !(speed > 0.0 && speed.is_finite() && dt.is_finite()) {
            return; // no flow: nothing enters
        }
        if !self.travelled.is_finite() {
            self.travelled = 0.0;
        }
        self.travelled += dt * speed;
        let count = (length / spacing).round().max(1.0) as usize;
        let lateral = length / count as f32;
        let row = spacing * spacing / lateral;
        nearest.clear();
        nearest.resize(count, f32::INFINITY);
        for p in positions {
            let offset = *p - self.start;
            let (s, n) = (offset.dot(tangent), offset.dot(normal));
            if (0.0..=length).contains(&s) && n > -row && n < depth {
                let lane = ((s / lateral) as usize).min(count - 1);
                nearest[lane] = nearest[lane].min(n);
            }
        }
        let mut last = f32::INFINITY;
        for (k, &nearest) in nearest.iter().enumerate() {
            let mut travelled = if nearest.is_finite() {
                nearest
            } else {
                self.travelled
            };
            while travelled >= row {
                travelled -= row;
                // The new particle has already moved `travelled` past the segment.
                let p = self.start + tangent * (lateral * (k as f32 + 0.5)) + normal * travelled;
                out.push((p, self.velocity));
            }
            last = last.min(travelled);
        }
        // The lane furthest upstream: where the empty lanes' next particle goes.
        self.travelled = last;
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
            return Err(invalid_field(
                Field::new(Owner::Inflow, "velocity"),
                self.velocity,
                "a velocity with a component across the emitting segment",
            ));
        }
        Ok(())
    }
}

/// Particle bookkeeping: every change of the particle count is counted here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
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
            inflow.emit(0.001, 0.1, 0.2, &[], &mut Vec::new(), &mut out);
        }
        // 0.1 m travelled at 0.1 m spacing: one row of 10 (f32 rounding may hold it back a hair).
        assert!(out.len() == 10 || out.is_empty(), "{}", out.len());
        inflow.emit(0.001, 0.1, 0.2, &[], &mut Vec::new(), &mut out);
        assert_eq!(out.len(), 10);
        assert!(
            out.iter()
                .all(|(p, v)| p.x >= 0.0 && p.x < 0.01 && *v == Vec2::X)
        );
    }

    #[test]
    fn each_lane_is_fed_a_spacing_behind_the_liquid_in_it() {
        // Downward flow from a segment at y = 1, ten lanes 0.1 wide. Lane 5's
        // last particle sits 0.03 above the segment (a reopened emitter), lane
        // 2's is 0.25 below it, the other lanes are empty.
        let mut inflow = Inflow::new(
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, -1.0),
        );
        inflow.travelled = 0.09;
        let liquid = [Vec2::new(0.55, 1.03), Vec2::new(0.25, 0.75)];
        let mut out = Vec::new();
        inflow.emit(0.001, 0.1, 0.3, &liquid, &mut Vec::new(), &mut out);
        // Lane 2 gets two particles, 0.1 apart behind its liquid; lane 5 waits;
        // the empty lanes follow the distance travelled, 0.091.
        assert_eq!(out.len(), 2, "{out:?}");
        for ((p, v), y) in out.iter().zip([0.85, 0.95]) {
            assert!((p.x - 0.25).abs() < 1e-6 && (p.y - y).abs() < 1e-5, "{p}");
            assert_eq!(*v, Vec2::new(0.0, -1.0));
        }
        // The empty lanes now follow the most upstream lane (5, at −0.03).
        assert!(
            (inflow.travelled + 0.03).abs() < 1e-5,
            "{}",
            inflow.travelled
        );
        // Particles outside the span or beyond the depth do not count.
        let mut empty = Inflow::new(
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, -1.0),
        );
        let mut out = Vec::new();
        let far = [Vec2::new(1.5, 0.99), Vec2::new(0.5, 0.5)];
        empty.emit(0.05, 0.1, 0.2, &far, &mut Vec::new(), &mut out);
        assert!(out.is_empty());
        empty.emit(0.06, 0.1, 0.2, &far, &mut Vec::new(), &mut out);
        assert_eq!(out.len(), 10);
        assert!(out.iter().all(|(p, _)| (p.y - 0.99).abs() < 1e-5));
    }

    #[test]
    fn rows_are_spaced_so_each_particle_has_the_area_of_its_mass() {
        // 0.96 m at dx = 0.1: 10 particles 0.096 apart, rows 0.1042 apart.
        let mut inflow = Inflow::new(Vec2::ZERO, Vec2::new(0.96, 0.0), Vec2::new(0.0, 1.0));
        let mut out = Vec::new();
        inflow.emit(0.1, 0.1, 0.3, &[], &mut Vec::new(), &mut out);
        assert!(out.is_empty(), "0.1 < one row spacing");
        inflow.emit(0.005, 0.1, 0.3, &[], &mut Vec::new(), &mut out);
        assert_eq!(out.len(), 10);
        let lateral = out[1].0.x - out[0].0.x;
        assert!((lateral - 0.096).abs() < 1e-6);
        let row = 0.01 / lateral;
        assert!((out[0].0.y - (0.105 - row)).abs() < 1e-5, "{:?}", out[0]);
    }

    #[test]
    fn a_still_inflow_emits_nothing() {
        let mut inflow = Inflow::new(Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::ZERO);
        let mut out = Vec::new();
        inflow.travelled = 0.5;
        inflow.emit(
            1.0,
            0.1,
            0.2,
            &[Vec2::new(0.5, 0.15)],
            &mut Vec::new(),
            &mut out,
        );
        assert!(out.is_empty());
    }
}
