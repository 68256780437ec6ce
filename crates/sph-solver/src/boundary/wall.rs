//! Wall geometry: segments, polylines, closed polygons, boxes and circles as
//! vertex lists, with signed distance, fluid-side normals and prescribed motion.

use std::f32::consts::TAU;
use std::sync::Arc;

use glam::Vec2;

use crate::error::{Field, Owner, SolverError, invalid_field};

/// Which side of a wall the fluid is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FluidSide {
    /// Inside a closed wall (a container).
    Inside,
    /// Outside a closed wall (an obstacle).
    Outside,
    /// Either side of an open wall (a plate or baffle): a particle stays on the
    /// side it came from.
    Both,
    /// The left of an open wall, walking from its first vertex to its last
    /// (dummy layers on the right only; a wall bounding the fluid on one side,
    /// with corners filled as a closed container's are).
    Left,
    /// The right of an open wall, walking from its first vertex to its last.
    Right,
}

/// How a wall moves. Every motion is kinematic: the wall pushes the fluid, the
/// fluid does not push the wall.
#[derive(Clone, Debug, PartialEq)]
pub enum WallMotion {
    /// Does not move.
    Static,
    /// Moved by the caller, who sets vertex positions and velocities before
    /// each step with [`Solver::set_wall_state`](crate::Solver::set_wall_state);
    /// between calls each vertex moves with its velocity.
    Kinematic,
    /// Rigid harmonic translation `x(t) = x₀ + A sin(2π f t)`.
    Oscillate {
        /// Amplitude A (m).
        amplitude: Vec2,
        /// Frequency f (Hz).
        frequency: f32,
    },
    /// The wall surface slides along itself at `velocity` (a conveyor belt or
    /// a plate moving in its own plane across a periodic domain): the
    /// vertices stay put, the wall particles carry the velocity (Couette flow,
    /// a lid-driven cavity).
    Slide {
        /// Surface velocity (m/s).
        velocity: Vec2,
    },
    /// Rigid translation at constant velocity between `start` and `stop` (s).
    Translate {
        /// Velocity (m/s).
        velocity: Vec2,
        /// Time the motion starts (s).
        start: f32,
        /// Time the motion stops (s).
        stop: f32,
    },
    /// Rigid rotation about `center` at `angular_velocity` (rad/s,
    /// counter-clockwise positive) between `start` and `stop` (s): the wall
    /// turns by `angular_velocity (clamp(t, start, stop) − start)`.
    Rotate {
        /// Centre of rotation (m).
        center: Vec2,
        /// Angular velocity ω (rad/s).
        angular_velocity: f32,
        /// Time the rotation starts (s).
        start: f32,
        /// Time the rotation stops (s).
        stop: f32,
    },
    /// Rigid translation by a piecewise-linear table of displacements from
    /// the rest position over time: `offsets[k]` at `times[k]` (strictly
    /// increasing), linear in between, the first before `times[0]` and the
    /// last after the last time. The velocity is each piece's slope (zero
    /// outside the table).
    Table {
        /// Times (s), strictly increasing.
        times: Arc<[f32]>,
        /// Displacements from the rest position (m), one per time.
        offsets: Arc<[Vec2]>,
    },
}

impl WallMotion {
    /// A [`WallMotion::Table`] from `(time, displacement)` pairs.
    pub fn table(points: &[(f32, Vec2)]) -> Self {
        Self::Table {
            times: points.iter().map(|p| p.0).collect(),
            offsets: points.iter().map(|p| p.1).collect(),
        }
    }

    /// Position and velocity at time `t` of the wall point whose rest
    /// position is `rest`.
    pub fn place(&self, rest: Vec2, t: f32) -> (Vec2, Vec2) {
        match *self {
            Self::Rotate {
                center,
                angular_velocity,
                start,
                stop,
            } => {
                let angle = angular_velocity * (t.clamp(start, stop) - start);
                let arm = Vec2::from_angle(angle).rotate(rest - center);
                let moving = (start..stop).contains(&t);
                (
                    center + arm,
                    if moving {
                        angular_velocity * arm.perp()
                    } else {
                        Vec2::ZERO
                    },
                )
            }
            _ => {
                let (offset, velocity) = self.at(t);
                (rest + offset, velocity)
            }
        }
    }

    /// Displacement from the rest position and velocity at time `t` of a
    /// translating motion (a rotation's are per point: [`WallMotion::place`]).
    pub fn at(&self, t: f32) -> (Vec2, Vec2) {
        match *self {
            Self::Static | Self::Kinematic | Self::Rotate { .. } => (Vec2::ZERO, Vec2::ZERO),
            Self::Table {
                ref times,
                ref offsets,
            } => table_at(times, offsets, t),
            Self::Slide { velocity } => (Vec2::ZERO, velocity),
            Self::Oscillate {
                amplitude,
                frequency,
            } => {
                let w = TAU * frequency;
                (amplitude * (w * t).sin(), amplitude * w * (w * t).cos())
            }
            Self::Translate {
                velocity,
                start,
                stop,
            } => {
                let moving = (start..stop).contains(&t);
                (
                    velocity * (t.clamp(start, stop) - start),
                    if moving { velocity } else { Vec2::ZERO },
                )
            }
        }
    }
}

/// The displacement and velocity of a piecewise-linear table at `t`.
fn table_at(times: &[f32], offsets: &[Vec2], t: f32) -> (Vec2, Vec2) {
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return (Vec2::ZERO, Vec2::ZERO);
    };
    if t.is_nan() || t <= first {
        return (offsets[0], Vec2::ZERO);
    }
    if t >= last {
        return (offsets[offsets.len() - 1], Vec2::ZERO);
    }
    // The piece k .. k + 1 holding t (times[k] < t < times[last]).
    let k = times.partition_point(|&s| s <= t) - 1;
    let span = times[k + 1] - times[k];
    let velocity = (offsets[k + 1] - offsets[k]) / span;
    (offsets[k] + velocity * (t - times[k]), velocity)
}

impl WallMotion {
    /// Acceleration at time `t` of a prescribed motion (m/s²) at the wall
    /// point now at `point`: the harmonic oscillation's
    /// `−(2π f)² A sin(2π f t)`, a rotation's centripetal `−ω² (x − c)`; zero
    /// otherwise (the jumps of a translation's start and stop and of a
    /// table's pieces are impulses, and a caller-driven wall's acceleration
    /// is not known).
    pub fn acceleration_at(&self, t: f32, point: Vec2) -> Vec2 {
        match *self {
            Self::Oscillate {
                amplitude,
                frequency,
            } => {
                let w = TAU * frequency;
                -w * w * (w * t).sin() * amplitude
            }
            Self::Rotate {
                center,
                angular_velocity,
                start,
                stop,
            } if (start..stop).contains(&t) => {
                -angular_velocity * angular_velocity * (point - center)
            }
            _ => Vec2::ZERO,
        }
    }

    /// The fastest any point of a wall with vertices `rest` moves (m/s).
    pub fn max_speed(&self, rest: &[Vec2]) -> f32 {
        match *self {
            Self::Static | Self::Kinematic => 0.0,
            Self::Oscillate {
                amplitude,
                frequency,
            } => TAU * frequency * amplitude.length(),
            Self::Slide { velocity } | Self::Translate { velocity, .. } => velocity.length(),
            Self::Rotate {
                center,
                angular_velocity,
                ..
            } => {
                angular_velocity.abs() * rest.iter().map(|x| x.distance(center)).fold(0.0, f32::max)
            }
            Self::Table {
                ref times,
                ref offsets,
            } => times
                .windows(2)
                .zip(offsets.windows(2))
                .map(|(t, x)| x[0].distance(x[1]) / (t[1] - t[0]))
                .fold(0.0, f32::max),
        }
    }
}

/// The distance from a point to a wall, with the side it is on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallDistance {
    /// Signed distance (m): positive on the fluid side, negative inside the solid.
    /// For a [`FluidSide::Both`] wall it is unsigned (≥ 0).
    pub distance: f32,
    /// Unit normal at the closest point, pointing to the fluid side (for a
    /// `Both` wall: towards the point's own side).
    pub normal: Vec2,
    /// Closest point on the wall.
    pub closest: Vec2,
    /// Edge index of the closest point.
    pub edge: usize,
    /// Parameter of the closest point along the edge, in [0, 1].
    pub along: f32,
}

/// A wall: an open polyline or a closed polygon, with its contact law and motion.
///
/// Vertex positions and velocities may change every step (a deforming wall);
/// the vertex count and topology are fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    vertices: Vec<Vec2>,
    velocities: Vec<Vec2>,
    /// Vertex accelerations of a caller-driven wall, by finite difference of
    /// the velocities of successive [`Wall::set_state`] calls.
    accelerations: Vec<Vec2>,
    /// Time of the last [`Wall::set_state`] (s).
    state_time: Option<f64>,
    rest: Vec<Vec2>,
    closed: bool,
    side: FluidSide,
    /// Cached orientation of a closed wall (vertices counter-clockwise).
    counter_clockwise: bool,
    /// Newton's coefficient of restitution e ∈ [0, 1] (normal velocity
    /// relative to the wall becomes −e v_n on contact).
    pub restitution: f32,
    /// Tangential friction μ_f ∈ [0, 1] on contact: `v_t' = (1 − μ_f) v_t`.
    pub friction: f32,
    /// No-slip factor ∈ [0, 1] of the wall particles in the viscosity sum:
    /// 1 = full no-slip, 0 = free slip.
    pub no_slip: f32,
    /// Prescribed motion.
    pub motion: WallMotion,
}

impl Wall {
    fn new(vertices: Vec<Vec2>, closed: bool, side: FluidSide) -> Self {
        let mut wall = Self {
            velocities: vec![Vec2::ZERO; vertices.len()],
            accelerations: vec![Vec2::ZERO; vertices.len()],
            state_time: None,
            rest: vertices.clone(),
            vertices,
            closed,
            side,
            counter_clockwise: true,
            restitution: 0.5,
            friction: 0.0,
            no_slip: 1.0,
            motion: WallMotion::Static,
        };
        wall.counter_clockwise = wall.twice_signed_area() > 0.0;
        wall
    }

    /// A single straight segment from `a` to `b`; fluid may be on either side.
    pub fn segment(a: Vec2, b: Vec2) -> Self {
        Self::new(vec![a, b], false, FluidSide::Both)
    }

    /// An open polyline through `points`; fluid may be on either side.
    pub fn polyline(points: Vec<Vec2>) -> Self {
        Self::new(points, false, FluidSide::Both)
    }

    /// An open polyline through `points` with the fluid on one `side` of it
    /// ([`FluidSide::Left`] or [`FluidSide::Right`], walking from the first
    /// point to the last).
    pub fn one_sided(points: Vec<Vec2>, side: FluidSide) -> Self {
        Self::new(points, false, side)
    }

    /// A closed polygon (either orientation) with the fluid `side` of it
    /// ([`FluidSide::Inside`] for a container).
    pub fn polygon(points: Vec<Vec2>, side: FluidSide) -> Self {
        Self::new(points, true, side)
    }

    /// An axis-aligned box from `min` to `max`.
    pub fn rectangle(min: Vec2, max: Vec2, side: FluidSide) -> Self {
        Self::polygon(
            vec![min, Vec2::new(max.x, min.y), max, Vec2::new(min.x, max.y)],
            side,
        )
    }

    /// A circle as a regular polygon whose edges are at most `max_edge` long
    /// (at least 16 edges), so the polygon deviates from the circle by less
    /// than `max_edge²/(8 radius)`.
    pub fn circle(center: Vec2, radius: f32, side: FluidSide, max_edge: f32) -> Self {
        let count = ((TAU * radius / max_edge).ceil() as usize).max(16);
        let points = (0..count)
            .map(|k| {
                let angle = TAU * k as f32 / count as f32;
                center + radius * Vec2::new(angle.cos(), angle.sin())
            })
            .collect();
        Self::polygon(points, side)
    }

    /// Sets the restitution coefficient e (see [`Wall::restitution`]).
    pub fn with_restitution(mut self, restitution: f32) -> Self {
        self.restitution = restitution;
        self
    }

    /// Sets the contact friction μ_f (see [`Wall::friction`]).
    pub fn with_friction(mut self, friction: f32) -> Self {
        self.friction = friction;
        self
    }

    /// Sets the no-slip factor (see [`Wall::no_slip`]).
    pub fn with_no_slip(mut self, no_slip: f32) -> Self {
        self.no_slip = no_slip;
        self
    }

    /// Sets the prescribed motion (and the vertex velocities at t = 0).
    pub fn with_motion(mut self, motion: WallMotion) -> Self {
        for ((x, v), rest) in self
            .vertices
            .iter_mut()
            .zip(self.velocities.iter_mut())
            .zip(&self.rest)
        {
            (*x, *v) = motion.place(*rest, 0.0);
        }
        self.motion = motion;
        self
    }

    /// The vertices at rest (before any prescribed motion).
    pub fn rest_vertices(&self) -> &[Vec2] {
        &self.rest
    }

    /// Current vertex positions (m).
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// Current vertex velocities (m/s).
    pub fn velocities(&self) -> &[Vec2] {
        &self.velocities
    }

    /// Whether the wall is a closed polygon.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The fluid side.
    pub fn side(&self) -> FluidSide {
        self.side
    }

    /// Number of edges.
    pub fn edge_count(&self) -> usize {
        if self.closed {
            self.vertices.len()
        } else {
            self.vertices.len().saturating_sub(1)
        }
    }

    /// End points of edge `e`.
    #[inline]
    pub fn edge(&self, e: usize) -> (Vec2, Vec2) {
        (
            self.vertices[e],
            self.vertices[(e + 1) % self.vertices.len()],
        )
    }

    /// Velocity of the wall material at parameter `along` of edge `e`.
    #[inline]
    pub fn velocity_at(&self, e: usize, along: f32) -> Vec2 {
        let n = self.vertices.len();
        self.velocities[e].lerp(self.velocities[(e + 1) % n], along)
    }

    /// Acceleration of the wall material at parameter `along` of edge `e` at
    /// time `t`: the prescribed motion's, or for a caller-driven wall the
    /// finite difference of the vertex velocities of its last two states.
    #[inline]
    pub fn acceleration_at(&self, e: usize, along: f32, t: f32) -> Vec2 {
        let n = self.vertices.len();
        match self.motion {
            WallMotion::Kinematic => {
                self.accelerations[e].lerp(self.accelerations[(e + 1) % n], along)
            }
            ref motion => {
                let point = self.vertices[e].lerp(self.vertices[(e + 1) % n], along);
                motion.acceleration_at(t, point)
            }
        }
    }

    /// Checks the wall's fields; `index` names it in messages.
    pub(crate) fn validate(&self, index: usize) -> Result<(), SolverError> {
        let needed = if self.closed { 3 } else { 2 };
        let closed_side = matches!(self.side, FluidSide::Inside | FluidSide::Outside);
        if self.closed != closed_side {
            return Err(SolverError::InvalidScene(format!(
                "wall {index}: fluid side {:?} needs {} wall",
                self.side,
                if closed_side { "a closed" } else { "an open" }
            )));
        }
        if self.vertices.len() < needed {
            return Err(SolverError::InvalidScene(format!(
                "wall {index} has {} vertices; a {} needs at least {needed}",
                self.vertices.len(),
                if self.closed { "polygon" } else { "polyline" }
            )));
        }
        if let Some(k) = self.vertices.iter().position(|v| !v.is_finite()) {
            return Err(SolverError::InvalidScene(format!(
                "wall {index} vertex {k} is not finite: {}",
                self.vertices[k]
            )));
        }
        for e in 0..self.edge_count() {
            let (a, b) = self.edge(e);
            if a.distance(b) <= 0.0 {
                return Err(SolverError::InvalidScene(format!(
                    "wall {index} edge {e} has zero length at {a}"
                )));
            }
        }
        if !(0.0..=1.0).contains(&self.restitution) {
            return Err(invalid_field(
                Field::new(Owner::Wall, "restitution"),
                self.restitution,
                "a number in [0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&self.friction) {
            return Err(invalid_field(
                Field::new(Owner::Wall, "friction"),
                self.friction,
                "a number in [0, 1]",
            ));
        }
        if !(0.0..=1.0).contains(&self.no_slip) {
            return Err(invalid_field(
                Field::new(Owner::Wall, "no_slip"),
                self.no_slip,
                "a number in [0, 1]",
            ));
        }
        match self.motion {
            WallMotion::Oscillate {
                amplitude,
                frequency,
            } if !(amplitude.is_finite() && frequency.is_finite() && frequency >= 0.0) => {
                Err(invalid_field(
                    Field::new(Owner::Wall, "motion.frequency"),
                    frequency,
                    "a finite number ≥ 0 with a finite amplitude",
                ))
            }
            WallMotion::Translate {
                velocity,
                start,
                stop,
            } if !(velocity.is_finite()
                && start.is_finite()
                && stop.is_finite()
                && start <= stop) =>
            {
                Err(invalid_field(
                    Field::new(Owner::Wall, "motion"),
                    format!("velocity {velocity}, start {start}, stop {stop}"),
                    "finite values with start ≤ stop",
                ))
            }
            WallMotion::Rotate {
                center,
                angular_velocity,
                start,
                stop,
            } if !(center.is_finite()
                && angular_velocity.is_finite()
                && start.is_finite()
                && stop.is_finite()
                && start <= stop) =>
            {
                Err(invalid_field(
                    Field::new(Owner::Wall, "motion"),
                    format!(
                        "center {center}, angular velocity {angular_velocity}, start {start}, stop {stop}"
                    ),
                    "finite values with start ≤ stop",
                ))
            }
            WallMotion::Table {
                ref times,
                ref offsets,
            } if times.is_empty()
                || times.len() != offsets.len()
                || !times.iter().all(|t| t.is_finite())
                || !offsets.iter().all(|x| x.is_finite())
                || times.windows(2).any(|t| t[0] >= t[1]) =>
            {
                Err(invalid_field(
                    Field::new(Owner::Wall, "motion"),
                    format!(
                        "a table of {} times and {} offsets",
                        times.len(),
                        offsets.len()
                    ),
                    "as many finite offsets as times, at least one, the times strictly increasing",
                ))
            }
            _ => Ok(()),
        }
    }

    /// Replaces vertex positions and velocities (a deforming, caller-driven wall).
    pub(crate) fn set_state(
        &mut self,
        positions: &[Vec2],
        velocities: &[Vec2],
        time: f64,
    ) -> Result<(), SolverError> {
        if positions.len() != self.vertices.len() || velocities.len() != self.vertices.len() {
            return Err(SolverError::InvalidScene(format!(
                "wall state needs {} positions and velocities, got {} and {}",
                self.vertices.len(),
                positions.len(),
                velocities.len()
            )));
        }
        if let Some(k) = positions
            .iter()
            .chain(velocities)
            .position(|v| !v.is_finite())
        {
            return Err(SolverError::InvalidScene(format!(
                "wall state entry {k} is not finite"
            )));
        }
        let elapsed = self.state_time.map_or(0.0, |t| time - t);
        for ((a, new), old) in self
            .accelerations
            .iter_mut()
            .zip(velocities)
            .zip(&self.velocities)
        {
            *a = if elapsed > 0.0 {
                (*new - *old) / elapsed as f32
            } else {
                Vec2::ZERO
            };
        }
        self.state_time = Some(time);
        self.vertices.copy_from_slice(positions);
        self.velocities.copy_from_slice(velocities);
        self.counter_clockwise = self.twice_signed_area() > 0.0;
        Ok(())
    }

    /// The moving state a checkpoint needs: vertices, velocities, the
    /// finite-difference accelerations and the time of the last `set_state`.
    pub(crate) fn moving_state(&self) -> (Vec<Vec2>, Vec<Vec2>, Vec<Vec2>, Option<f64>) {
        (
            self.vertices.clone(),
            self.velocities.clone(),
            self.accelerations.clone(),
            self.state_time,
        )
    }

    /// Puts back a state from [`Wall::moving_state`] (lengths checked by the caller).
    pub(crate) fn restore_moving_state(
        &mut self,
        vertices: &[Vec2],
        velocities: &[Vec2],
        accelerations: &[Vec2],
        state_time: Option<f64>,
    ) {
        self.vertices.copy_from_slice(vertices);
        self.velocities.copy_from_slice(velocities);
        self.accelerations.copy_from_slice(accelerations);
        self.state_time = state_time;
        self.counter_clockwise = self.twice_signed_area() > 0.0;
    }

    /// Moves the wall to time `t` by its prescribed motion, or (kinematic)
    /// by its vertex velocities over `dt`. Returns whether anything moved.
    pub(crate) fn advance(&mut self, t: f32, dt: f32) -> bool {
        match self.motion {
            WallMotion::Static | WallMotion::Slide { .. } => false,
            WallMotion::Kinematic => {
                for (x, v) in self.vertices.iter_mut().zip(&self.velocities) {
                    *x += dt * *v;
                }
                self.velocities.iter().any(|v| *v != Vec2::ZERO)
            }
            ref motion => {
                for ((x, v), rest) in self
                    .vertices
                    .iter_mut()
                    .zip(self.velocities.iter_mut())
                    .zip(&self.rest)
                {
                    (*x, *v) = motion.place(*rest, t);
                }
                true
            }
        }
    }

    /// Twice the signed area (positive for counter-clockwise vertices).
    fn twice_signed_area(&self) -> f32 {
        let n = self.vertices.len();
        (0..n)
            .map(|k| self.vertices[k].perp_dot(self.vertices[(k + 1) % n]))
            .sum()
    }

    /// Unit normal of edge `e` pointing to the fluid side (for a two-sided
    /// open wall: the left normal of the edge direction).
    #[inline]
    pub fn edge_normal(&self, e: usize) -> Vec2 {
        let (a, b) = self.edge(e);
        let left = (b - a).perp().normalize_or_zero();
        match self.side {
            FluidSide::Both | FluidSide::Left => left,
            FluidSide::Right => -left,
            side => {
                // The left normal points inside a counter-clockwise polygon.
                if self.counter_clockwise == (side == FluidSide::Inside) {
                    left
                } else {
                    -left
                }
            }
        }
    }

    /// Whether `p` is inside the closed polygon (crossing-number rule).
    pub fn contains(&self, p: Vec2) -> bool {
        super::geometry::polygon_contains(&self.vertices, p)
    }

    /// Closest point on edge `e` to `p`: `(closest, along)`.
    #[inline]
    pub fn closest_on_edge(&self, e: usize, p: Vec2) -> (Vec2, f32) {
        let (a, b) = self.edge(e);
        super::geometry::closest_on_segment(p, a, b)
    }

    /// Exact signed distance from `p` to the whole wall, O(edges).
    ///
    /// For a closed wall the sign comes from the crossing-number test, so it is
    /// right everywhere; for a one-sided open wall from the fluid-side normal
    /// of the closest edge (or vertex); for a two-sided wall the distance is
    /// unsigned and the normal points from the wall towards `p`.
    pub fn signed_distance(&self, p: Vec2) -> WallDistance {
        let mut best = (f32::INFINITY, 0usize, Vec2::ZERO, 0.0f32);
        for e in 0..self.edge_count() {
            let (c, along) = self.closest_on_edge(e, p);
            let d = c.distance_squared(p);
            if d < best.0 {
                best = (d, e, c, along);
            }
        }
        let (d2, edge, closest, along) = best;
        let distance = d2.sqrt();
        let fluid_normal = self.edge_normal(edge);
        match self.side {
            FluidSide::Both => {
                let to_p = (p - closest).normalize_or(fluid_normal);
                WallDistance {
                    distance,
                    normal: to_p,
                    closest,
                    edge,
                    along,
                }
            }
            FluidSide::Left | FluidSide::Right => self
                .local_distance(p, p, 0..self.edge_count())
                .expect("a wall has edges"),
            side => {
                let on_fluid_side = self.contains(p) == (side == FluidSide::Inside);
                let to_p = (p - closest).normalize_or(fluid_normal);
                let normal = if on_fluid_side { to_p } else { -to_p };
                let normal = if distance > 0.0 { normal } else { fluid_normal };
                WallDistance {
                    distance: if on_fluid_side { distance } else { -distance },
                    normal,
                    closest,
                    edge,
                    along,
                }
            }
        }
    }

    /// Signed distance from `p` using only the `edges` given (the edges near
    /// `p`), with the sign from the fluid-side normal of the closest edge, or
    /// of the vertex (average of its two edge normals) when the closest point
    /// is a vertex. For a `Both` wall the side is that of `reference`, the
    /// particle's position before the step.
    pub(crate) fn local_distance(
        &self,
        p: Vec2,
        reference: Vec2,
        edges: impl Iterator<Item = usize>,
    ) -> Option<WallDistance> {
        let mut best: Option<(f32, usize, Vec2, f32)> = None;
        for e in edges {
            let (c, along) = self.closest_on_edge(e, p);
            let d = c.distance_squared(p);
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, e, c, along));
            }
        }
        let (d2, edge, closest, along) = best?;
        let mut normal = self.edge_normal(edge);
        let n = self.vertices.len();
        if self.closed
            || (edge > 0 && along <= 0.0)
            || (edge + 1 < self.edge_count() && along >= 1.0)
        {
            if along <= 0.0 {
                normal = (normal + self.edge_normal((edge + n - 1) % n)).normalize_or(normal);
            } else if along >= 1.0 {
                normal = (normal + self.edge_normal((edge + 1) % n)).normalize_or(normal);
            }
        }
        if self.side == FluidSide::Both {
            // Stay on the side the particle came from.
            let (c_ref, _) = self.closest_on_edge(edge, reference);
            if (reference - c_ref).dot(normal) < 0.0 {
                normal = -normal;
            }
        }
        let offset = p - closest;
        let signed = if offset.dot(normal) >= 0.0 {
            d2.sqrt()
        } else {
            -d2.sqrt()
        };
        Some(WallDistance {
            distance: signed,
            normal,
            closest,
            edge,
            along,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_one_sided_polyline_is_positive_on_its_fluid_side() {
        let points = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
        ];
        let left = Wall::one_sided(points.clone(), FluidSide::Left);
        let right = Wall::one_sided(points, FluidSide::Right);
        // Walking (0,0) → (1,0) → (1,1), the left is above the first edge and
        // left of the second.
        let above = Vec2::new(0.5, 0.25);
        let below = Vec2::new(0.5, -0.25);
        assert!((left.signed_distance(above).distance - 0.25).abs() < 1e-6);
        assert!((left.signed_distance(below).distance + 0.25).abs() < 1e-6);
        assert!((right.signed_distance(below).distance - 0.25).abs() < 1e-6);
        assert!((left.edge_normal(1) - Vec2::new(-1.0, 0.0)).length() < 1e-6);
        assert!((right.edge_normal(1) - Vec2::new(1.0, 0.0)).length() < 1e-6);
        assert!(left.validate(0).is_ok());
        // A side that does not fit the wall is refused.
        let closed = Wall::polygon(vec![Vec2::ZERO, Vec2::X, Vec2::ONE], FluidSide::Left);
        assert!(closed.validate(0).is_err());
        let open = Wall::one_sided(vec![Vec2::ZERO, Vec2::X], FluidSide::Inside);
        assert!(open.validate(0).is_err());
    }

    #[test]
    fn box_signed_distance_has_fluid_side_positive() {
        for side in [FluidSide::Inside, FluidSide::Outside] {
            let wall = Wall::rectangle(Vec2::ZERO, Vec2::new(2.0, 1.0), side);
            let inside = wall.signed_distance(Vec2::new(0.5, 0.25));
            let outside = wall.signed_distance(Vec2::new(0.5, -0.25));
            let sign = if side == FluidSide::Inside { 1.0 } else { -1.0 };
            assert!(
                (inside.distance - sign * 0.25).abs() < 1e-6,
                "{side:?}: {inside:?}"
            );
            assert!(
                (outside.distance + sign * 0.25).abs() < 1e-6,
                "{side:?}: {outside:?}"
            );
            // The normal points to the fluid side in both cases.
            assert!((inside.normal - Vec2::new(0.0, sign)).length() < 1e-6);
            assert!((outside.normal - Vec2::new(0.0, sign)).length() < 1e-6);
        }
    }

    #[test]
    fn local_distance_agrees_with_exact_for_both_orientations() {
        let mut points = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        for _ in 0..2 {
            let wall = Wall::polygon(points.clone(), FluidSide::Inside);
            for p in [
                Vec2::new(0.1, 0.05),
                Vec2::new(0.5, -0.01),
                Vec2::new(-0.02, -0.03),
                Vec2::new(0.97, 0.99),
            ] {
                let exact = wall.signed_distance(p);
                let local = wall.local_distance(p, p, 0..4).unwrap();
                assert!(
                    (exact.distance - local.distance).abs() < 1e-6,
                    "{p}: {exact:?} vs {local:?}"
                );
            }
            points.reverse();
        }
    }

    #[test]
    fn circle_normals_point_into_a_container() {
        let wall = Wall::circle(Vec2::ZERO, 1.0, FluidSide::Inside, 0.05);
        let d = wall.signed_distance(Vec2::new(0.9, 0.0));
        assert!(d.distance > 0.09 && d.distance < 0.1 + 1e-3);
        assert!(d.normal.x < -0.99);
    }

    #[test]
    fn translate_motion_holds_still_outside_its_window() {
        let motion = WallMotion::Translate {
            velocity: Vec2::X,
            start: 1.0,
            stop: 2.0,
        };
        assert_eq!(motion.at(0.5), (Vec2::ZERO, Vec2::ZERO));
        assert_eq!(motion.at(1.5), (Vec2::new(0.5, 0.0), Vec2::X));
        assert_eq!(motion.at(3.0), (Vec2::X, Vec2::ZERO));
    }

    #[test]
    fn a_rotation_turns_the_wall_about_its_centre_in_its_window() {
        let motion = WallMotion::Rotate {
            center: Vec2::new(1.0, 0.0),
            angular_velocity: std::f32::consts::FRAC_PI_2,
            start: 1.0,
            stop: 2.0,
        };
        let rest = Vec2::new(2.0, 0.0);
        assert_eq!(motion.place(rest, 0.5), (rest, Vec2::ZERO));
        // At the stop, t = 2: a quarter turn.
        let (x, v) = motion.place(rest, 2.0);
        assert!((x - Vec2::new(1.0, 1.0)).length() < 1e-6, "{x}");
        assert_eq!(v, Vec2::ZERO);
        let (x, v) = motion.place(rest, 1.0);
        assert!((x - rest).length() < 1e-6);
        assert!((v - Vec2::new(0.0, std::f32::consts::FRAC_PI_2)).length() < 1e-6);
        let a = motion.acceleration_at(1.5, Vec2::new(2.0, 0.0));
        assert!(
            (a.x + std::f32::consts::FRAC_PI_2.powi(2)).abs() < 1e-5,
            "{a}"
        );
        let square =
            Wall::rectangle(Vec2::ZERO, Vec2::ONE, FluidSide::Inside).with_motion(motion.clone());
        assert!(square.validate(0).is_ok());
        assert!(
            (motion.max_speed(square.rest_vertices()) - std::f32::consts::FRAC_PI_2 * 2f32.sqrt())
                .abs()
                < 1e-5
        );
        let mut wall = square;
        assert!(wall.advance(2.0, 0.1));
        // The corner (1, 1) turned a quarter about (1, 0) lands at (0, 0).
        assert!(wall.vertices()[2].length() < 1e-6, "{:?}", wall.vertices());
    }

    #[test]
    fn a_table_is_piecewise_linear_and_holds_its_ends() {
        let motion = WallMotion::table(&[
            (1.0, Vec2::ZERO),
            (2.0, Vec2::new(1.0, 0.0)),
            (4.0, Vec2::new(1.0, 2.0)),
        ]);
        assert_eq!(motion.at(0.0), (Vec2::ZERO, Vec2::ZERO));
        assert_eq!(motion.at(1.5), (Vec2::new(0.5, 0.0), Vec2::X));
        assert_eq!(motion.at(3.0), (Vec2::new(1.0, 1.0), Vec2::Y));
        assert_eq!(motion.at(9.0), (Vec2::new(1.0, 2.0), Vec2::ZERO));
        assert_eq!(motion.max_speed(&[]), 1.0);
        let wall = Wall::segment(Vec2::ZERO, Vec2::Y).with_motion(motion);
        assert!(wall.validate(0).is_ok());
        let bad = Wall::segment(Vec2::ZERO, Vec2::Y)
            .with_motion(WallMotion::table(&[(1.0, Vec2::ZERO), (1.0, Vec2::X)]));
        let e = bad
            .validate(0)
            .expect_err("times not increasing")
            .to_string();
        assert!(
            e.contains("Wall::motion") && e.contains("strictly increasing"),
            "{e}"
        );
    }
}
