//! The FitzHugh–Nagumo (FHN) model (docs/heart.md §1) in its own dimensionless
//! units: the 0-D oscillator and the excitable cable.
//!
//! `dv/dt = D ∂²v/∂s² + v − v³/3 − w + I`, `dw/dt = ε (v + a − b w)` with
//! a = 0.7, b = 0.8, ε = 0.08 (FitzHugh 1961; Nagumo, Arimoto & Yoshizawa 1962).
//!
//! - [`Oscillator`]: one cell (`D = 0`), stepped by RK4 or explicit Euler.
//! - [`Cable`]: a 1-D cable of cell-centred nodes with no-flux ends and the
//!   three-point Laplacian, stepped explicitly with sub-steps
//!   `dt ≤ 0.2 ds²/D` (Euler) or by RK4.
//! - Measurements: [`Oscillator::period`] (upward zero crossings with linear
//!   interpolation after transients), [`rest_state`](FhnParameters::rest_state),
//!   [`hopf_points`](FhnParameters::hopf_points), [`spikes_after_kick`],
//!   [`pulse_speed`] and the solitary pulse duration.

use crate::error::{HeartError, positive};

/// The FHN parameters (dimensionless).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FhnParameters {
    /// a (0.7).
    pub a: f64,
    /// b (0.8).
    pub b: f64,
    /// ε, the recovery rate (0.08).
    pub epsilon: f64,
}

impl Default for FhnParameters {
    fn default() -> Self {
        Self {
            a: 0.7,
            b: 0.8,
            epsilon: 0.08,
        }
    }
}

/// Time integrator for FHN states.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FhnIntegrator {
    /// Explicit (forward) Euler, first order.
    Euler,
    /// Classical fourth-order Runge–Kutta.
    Rk4,
}

impl FhnParameters {
    /// Checks the fields (`a`, `b`, `ε` finite and > 0).
    pub fn validate(&self) -> Result<(), HeartError> {
        positive("fhn.a", self.a)?;
        positive("fhn.b", self.b)?;
        positive("fhn.epsilon", self.epsilon)
    }

    /// The reaction terms `(dv/dt, dw/dt)` of one cell with current `current`
    /// (no diffusion).
    #[inline]
    pub fn reaction(&self, v: f64, w: f64, current: f64) -> (f64, f64) {
        (
            v - v * v * v / 3.0 - w + current,
            self.epsilon * (v + self.a - self.b * w),
        )
    }

    /// The unique fixed point `(v*, w*)` at constant current `current`
    /// (Newton on `v − v³/3 − (v + a)/b + I = 0`, which is strictly
    /// decreasing in v for b < 1, so the root is unique).
    pub fn rest_state(&self, current: f64) -> (f64, f64) {
        let mut v: f64 = -1.0;
        for _ in 0..100 {
            let g = v - v * v * v / 3.0 - (v + self.a) / self.b + current;
            let dg = 1.0 - v * v - 1.0 / self.b;
            let step = g / dg;
            v -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        (v, (v + self.a) / self.b)
    }

    /// The currents where the fixed point changes stability (Hopf
    /// bifurcations): the trace of the Jacobian `1 − v*² − ε b` vanishes at
    /// `v* = ±√(1 − ε b)`, and `I = (v* + a)/b − v* + v*³/3` there.
    /// Returns `(I_low, I_high)`; the fixed point is unstable between them.
    pub fn hopf_points(&self) -> (f64, f64) {
        let v = (1.0 - self.epsilon * self.b).sqrt();
        let current = |v: f64| (v + self.a) / self.b - v + v * v * v / 3.0;
        (current(-v), current(v))
    }

    /// Eigenvalues' real part sign: whether the fixed point at `current` is stable
    /// (trace of the Jacobian < 0; its determinant is positive for these parameters).
    pub fn rest_state_is_stable(&self, current: f64) -> bool {
        let (v, _) = self.rest_state(current);
        let trace = 1.0 - v * v - self.epsilon * self.b;
        let determinant = self.epsilon * (1.0 - self.b * (1.0 - v * v));
        trace < 0.0 && determinant > 0.0
    }
}

/// One FHN cell: state `(v, w)` under a constant current.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Oscillator {
    /// Membrane variable v.
    pub v: f64,
    /// Recovery variable w.
    pub w: f64,
    /// Applied current I.
    pub current: f64,
    /// Model parameters.
    pub parameters: FhnParameters,
}

impl Oscillator {
    /// A cell at the rest state of I = 0, with current `current` switched on.
    pub fn from_rest(parameters: FhnParameters, current: f64) -> Self {
        let (v, w) = parameters.rest_state(0.0);
        Self {
            v,
            w,
            current,
            parameters,
        }
    }

    /// Advances the state by `dt` FHN time units.
    #[inline]
    pub fn step(&mut self, dt: f64, integrator: FhnIntegrator) {
        let p = self.parameters;
        let i = self.current;
        match integrator {
            FhnIntegrator::Euler => {
                let (dv, dw) = p.reaction(self.v, self.w, i);
                self.v += dt * dv;
                self.w += dt * dw;
            }
            FhnIntegrator::Rk4 => {
                let (v, w) = (self.v, self.w);
                let k1 = p.reaction(v, w, i);
                let k2 = p.reaction(v + 0.5 * dt * k1.0, w + 0.5 * dt * k1.1, i);
                let k3 = p.reaction(v + 0.5 * dt * k2.0, w + 0.5 * dt * k2.1, i);
                let k4 = p.reaction(v + dt * k3.0, w + dt * k3.1, i);
                self.v += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                self.w += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            }
        }
    }

    /// The upward zero crossings of v (linear interpolation in time) while
    /// integrating from the current state for `duration` FHN time units.
    pub fn upward_crossings(
        &mut self,
        duration: f64,
        dt: f64,
        integrator: FhnIntegrator,
    ) -> Vec<f64> {
        let steps = (duration / dt).ceil() as usize;
        let mut crossings = Vec::new();
        for n in 0..steps {
            let before = self.v;
            self.step(dt, integrator);
            if before < 0.0 && self.v >= 0.0 {
                let fraction = before / (before - self.v);
                crossings.push((n as f64 + fraction) * dt);
            }
        }
        crossings
    }

    /// The oscillation period at current `current` (FHN time units): from the
    /// rest state of I = 0, skips `transient` time units, then averages the
    /// interval between the first and last of the upward zero crossings in
    /// the next `window` units: `T = (t_last − t_first)/(n − 1)`. `None` if
    /// fewer than two crossings occur (no oscillation).
    pub fn period(
        parameters: FhnParameters,
        current: f64,
        dt: f64,
        integrator: FhnIntegrator,
        transient: f64,
        window: f64,
    ) -> Option<f64> {
        let mut cell = Self::from_rest(parameters, current);
        let skip = (transient / dt).ceil() as usize;
        for _ in 0..skip {
            cell.step(dt, integrator);
        }
        let crossings = cell.upward_crossings(window, dt, integrator);
        match (crossings.first(), crossings.last()) {
            (Some(first), Some(last)) if crossings.len() >= 2 => {
                Some((last - first) / (crossings.len() - 1) as f64)
            }
            _ => None,
        }
    }
}

/// Whether a kick `Δv` from the rest state (I = 0) triggers a spike (v
/// exceeds 1 within 100 time units), integrating by RK4 with step `dt`.
pub fn spikes_after_kick(parameters: FhnParameters, kick: f64, dt: f64) -> bool {
    let mut cell = Oscillator::from_rest(parameters, 0.0);
    cell.v += kick;
    let steps = (100.0 / dt).ceil() as usize;
    (0..steps).any(|_| {
        cell.step(dt, FhnIntegrator::Rk4);
        cell.v > 1.0
    })
}

/// The kick threshold from rest by bisection between `low` (no spike) and
/// `high` (a spike), to `tolerance`.
pub fn kick_threshold(parameters: FhnParameters, dt: f64, tolerance: f64) -> f64 {
    let (mut low, mut high) = (0.0, 2.0);
    while high - low > tolerance {
        let middle = 0.5 * (low + high);
        if spikes_after_kick(parameters, middle, dt) {
            high = middle;
        } else {
            low = middle;
        }
    }
    0.5 * (low + high)
}

/// An excitable FHN cable: `n` cell-centred nodes at spacing `ds` (FHN
/// length units), node k at arc length `(k + ½) ds`, no-flux ends (mirror
/// ghosts), diffusion `D`, and a per-node current.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cable {
    v: Vec<f64>,
    w: Vec<f64>,
    /// Current per node (background plus stimulus), set by the caller.
    pub current: Vec<f64>,
    spacing: f64,
    diffusion: f64,
    parameters: FhnParameters,
    // RK4 scratch.
    scratch: [Vec<f64>; 6],
}

impl Cable {
    /// `n ≥ 2` nodes at the rest state of I = 0, spacing `spacing` > 0, diffusion
    /// `diffusion` > 0, zero current.
    pub fn new(
        parameters: FhnParameters,
        n: usize,
        spacing: f64,
        diffusion: f64,
    ) -> Result<Self, HeartError> {
        parameters.validate()?;
        positive("cable.spacing", spacing)?;
        positive("cable.diffusion", diffusion)?;
        if n < 2 {
            return Err(crate::error::invalid("cable.nodes", n, "at least 2 nodes"));
        }
        let (v, w) = parameters.rest_state(0.0);
        Ok(Self {
            v: vec![v; n],
            w: vec![w; n],
            current: vec![0.0; n],
            spacing,
            diffusion,
            parameters,
            scratch: std::array::from_fn(|_| vec![0.0; n]),
        })
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.v.len()
    }

    /// Whether the cable has no nodes (never: at least 2).
    pub fn is_empty(&self) -> bool {
        self.v.is_empty()
    }

    /// Node spacing ds (FHN length units).
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Membrane variable v per node.
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// Mutable membrane variable (to kick a cable in tests and demos).
    pub fn v_mut(&mut self) -> &mut [f64] {
        &mut self.v
    }

    /// Recovery variable w per node.
    pub fn w(&self) -> &[f64] {
        &self.w
    }

    /// The largest stable explicit Euler step (FHN time units): `0.2 ds²/D`
    /// (docs/heart.md §2; the diffusion limit is `0.5 ds²/D`).
    pub fn max_euler_step(&self) -> f64 {
        0.2 * self.spacing * self.spacing / self.diffusion
    }

    /// `(dv/dt, dw/dt)` of state `(v, w)` into `(dv, dw)`. The Laplacian is
    /// written `(v[k−1] + v[k+1]) − 2 v[k]` so a left–right mirrored state
    /// gives a bit-for-bit mirrored derivative.
    fn derivative(&self, v: &[f64], w: &[f64], dv: &mut [f64], dw: &mut [f64]) {
        let n = v.len();
        let scale = self.diffusion / (self.spacing * self.spacing);
        let p = self.parameters;
        for k in 0..n {
            let left = v[k.saturating_sub(1)];
            let right = v[(k + 1).min(n - 1)];
            let laplacian = (left + right) - 2.0 * v[k];
            let (rv, rw) = p.reaction(v[k], w[k], self.current[k]);
            dv[k] = scale * laplacian + rv;
            dw[k] = rw;
        }
    }

    /// One step of `dt` FHN time units (no sub-stepping; Euler is stable for
    /// `dt ≤ 0.5 ds²/D`, RK4 for about `0.69 ds²/D`).
    pub fn step(&mut self, dt: f64, integrator: FhnIntegrator) {
        let mut s = std::mem::take(&mut self.scratch);
        match integrator {
            FhnIntegrator::Euler => {
                let [dv, dw, ..] = &mut s;
                self.derivative(&self.v, &self.w, dv, dw);
                for k in 0..self.v.len() {
                    self.v[k] += dt * dv[k];
                    self.w[k] += dt * dw[k];
                }
            }
            FhnIntegrator::Rk4 => {
                let [dv, dw, sv, sw, av, aw] = &mut s;
                let n = self.v.len();
                // Stage 1.
                self.derivative(&self.v, &self.w, dv, dw);
                for k in 0..n {
                    av[k] = dv[k];
                    aw[k] = dw[k];
                    sv[k] = self.v[k] + 0.5 * dt * dv[k];
                    sw[k] = self.w[k] + 0.5 * dt * dw[k];
                }
                // Stage 2.
                self.derivative(sv, sw, dv, dw);
                for k in 0..n {
                    av[k] += 2.0 * dv[k];
                    aw[k] += 2.0 * dw[k];
                    sv[k] = self.v[k] + 0.5 * dt * dv[k];
                    sw[k] = self.w[k] + 0.5 * dt * dw[k];
                }
                // Stage 3.
                self.derivative(sv, sw, dv, dw);
                for k in 0..n {
                    av[k] += 2.0 * dv[k];
                    aw[k] += 2.0 * dw[k];
                    sv[k] = self.v[k] + dt * dv[k];
                    sw[k] = self.w[k] + dt * dw[k];
                }
                // Stage 4.
                self.derivative(sv, sw, dv, dw);
                for k in 0..n {
                    self.v[k] += dt / 6.0 * (av[k] + dv[k]);
                    self.w[k] += dt / 6.0 * (aw[k] + dw[k]);
                }
            }
        }
        self.scratch = s;
    }

    /// Advances by `dt` with explicit Euler sub-steps no larger than
    /// [`max_euler_step`](Self::max_euler_step). Returns the sub-step count.
    pub fn advance(&mut self, dt: f64) -> usize {
        if dt <= 0.0 {
            return 0;
        }
        let count = (dt / self.max_euler_step()).ceil().max(1.0) as usize;
        let sub = dt / count as f64;
        for _ in 0..count {
            self.step(sub, FhnIntegrator::Euler);
        }
        count
    }
}

/// A travelling-pulse measurement on a long uniform cable (I = 0).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PulseMeasurement {
    /// Conduction speed (FHN length per time unit), from the arrival times at
    /// 1/3 and 2/3 of the cable.
    pub speed: f64,
    /// Time v stays above 0 at the 2/3 point (FHN time units).
    pub duration: f64,
}

/// Launches a pulse at the left end of a cable `length` long (spacing
/// `spacing`, diffusion `diffusion`) by raising v to 1 on the first 2 length
/// units, integrates by `integrator` with step `dt`, and measures the speed
/// between the upward zero crossings at 1/3 and 2/3 of the length and the
/// pulse duration at 2/3. `None` if the pulse does not arrive.
pub fn pulse_speed(
    spacing: f64,
    diffusion: f64,
    length: f64,
    dt: f64,
    integrator: FhnIntegrator,
) -> Option<PulseMeasurement> {
    let n = (length / spacing).round() as usize;
    let mut cable = Cable::new(FhnParameters::default(), n, spacing, diffusion).ok()?;
    let kick = (2.0 * diffusion.sqrt() / spacing).ceil() as usize;
    for v in cable.v_mut().iter_mut().take(kick) {
        *v = 1.0;
    }
    let probes = [n / 3, 2 * n / 3];
    let mut up = [None::<f64>; 2];
    let mut down = None::<f64>;
    let mut time = 0.0;
    let horizon = 4.0 * length / (0.5 * diffusion.sqrt()) + 50.0;
    while time < horizon && down.is_none() {
        let before = [cable.v[probes[0]], cable.v[probes[1]]];
        cable.step(dt, integrator);
        for (k, &node) in probes.iter().enumerate() {
            let (a, b) = (before[k], cable.v[node]);
            if up[k].is_none() && a < 0.0 && b >= 0.0 {
                up[k] = Some(time + dt * a / (a - b));
            }
            if k == 1 && up[1].is_some() && a >= 0.0 && b < 0.0 {
                down = Some(time + dt * a / (a - b));
            }
        }
        time += dt;
    }
    let (t1, t2, t3) = (up[0]?, up[1]?, down?);
    let distance = (probes[1] - probes[0]) as f64 * spacing;
    Some(PulseMeasurement {
        speed: distance / (t2 - t1),
        duration: t3 - t2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> FhnParameters {
        FhnParameters::default()
    }

    /// Relative error check against a reference with its tolerance.
    fn check(name: &str, value: f64, reference: f64, tolerance: f64) {
        let error = (value - reference).abs() / reference.abs();
        assert!(
            error <= tolerance,
            "{name}: {value} vs reference {reference}: relative error {error:.2e} > {tolerance:.1e}"
        );
    }

    fn period(current: f64, dt: f64, integrator: FhnIntegrator) -> f64 {
        Oscillator::period(p(), current, dt, integrator, 300.0, 1200.0)
            .unwrap_or_else(|| panic!("no oscillation at I = {current}"))
    }

    #[test]
    fn period_at_i_05_by_rk4_and_euler() {
        // docs/heart.md §1: T = 39.474415; RK4 dt ≤ 0.5 within 1e-4, Euler dt ≤ 0.1 within 0.5 %.
        check(
            "RK4 dt 0.5",
            period(0.5, 0.5, FhnIntegrator::Rk4),
            39.474415,
            1e-4,
        );
        check(
            "RK4 dt 0.05",
            period(0.5, 0.05, FhnIntegrator::Rk4),
            39.474415,
            1e-5,
        );
        check(
            "Euler dt 0.1",
            period(0.5, 0.1, FhnIntegrator::Euler),
            39.474415,
            5e-3,
        );
    }

    #[test]
    fn periods_at_other_currents_and_the_symmetry() {
        for (current, reference) in [(0.4, 42.4434), (0.6, 37.8920), (0.8, 36.5180)] {
            check(
                &format!("T({current})"),
                period(current, 0.05, FhnIntegrator::Rk4),
                reference,
                1e-5,
            );
        }
        // T(I) = T(1.75 − I): T(0.35) = T(1.40) = 45.6105.
        let low = period(0.35, 0.05, FhnIntegrator::Rk4);
        let high = period(1.40, 0.05, FhnIntegrator::Rk4);
        check("T(0.35)", low, 45.6105, 1e-5);
        check("T(1.40)", high, 45.6105, 1e-5);
        for current in [0.45, 0.7] {
            let a = period(current, 0.05, FhnIntegrator::Rk4);
            let b = period(1.75 - current, 0.05, FhnIntegrator::Rk4);
            check("symmetry", a, b, 1e-6);
        }
    }

    #[test]
    fn rest_state_and_hopf_points() {
        let (v, w) = p().rest_state(0.0);
        assert!(
            (v + 1.199408).abs() < 1e-6 && (w + 0.624260).abs() < 1e-6,
            "{v} {w}"
        );
        assert!(p().rest_state_is_stable(0.0));
        let (low, high) = p().hopf_points();
        assert!((low - 0.331281).abs() < 1e-6, "{low}");
        assert!((high - 1.418719).abs() < 1e-6, "{high}");
        assert!(p().rest_state_is_stable(low - 1e-3) && !p().rest_state_is_stable(low + 1e-3));
        assert!(!p().rest_state_is_stable(high - 1e-3) && p().rest_state_is_stable(high + 1e-3));
        // Just inside the oscillatory range it oscillates; at 0.30 it does not.
        for current in [low + 2e-3, high - 2e-3] {
            assert!(
                Oscillator::period(p(), current, 0.05, FhnIntegrator::Rk4, 600.0, 600.0).is_some(),
                "no oscillation at I = {current}"
            );
        }
        let mut cell = Oscillator::from_rest(p(), 0.30);
        let crossings = cell.upward_crossings(1000.0, 0.05, FhnIntegrator::Rk4);
        assert!(crossings.iter().all(|t| *t < 200.0), "{crossings:?}");
        let (v, w) = p().rest_state(0.30);
        assert!((cell.v - v).abs() < 1e-3 && (cell.w - w).abs() < 1e-3);
    }

    #[test]
    fn kick_threshold_from_rest() {
        let threshold = 0.55547;
        assert!(!spikes_after_kick(p(), 0.98 * threshold, 0.01));
        assert!(spikes_after_kick(p(), 1.02 * threshold, 0.01));
        let found = kick_threshold(p(), 0.01, 1e-6);
        check("threshold", found, threshold, 1e-4);
    }

    #[test]
    fn cable_pulse_speed_duration_and_sqrt_d_scaling() {
        // Method of lines: RK4 with a small step isolates the spatial error,
        // which is what the reference numbers measure.
        let coarse = pulse_speed(0.5, 1.0, 60.0, 0.01, FhnIntegrator::Rk4).expect("pulse");
        check("c(ds = 0.5)", coarse.speed, 0.80428, 1e-4);
        let fine = pulse_speed(0.25, 1.0, 60.0, 0.005, FhnIntegrator::Rk4).expect("pulse");
        check("c(ds = 0.25)", fine.speed, 0.80992, 1e-4);
        // Continuum ≈ 0.8118 by Richardson extrapolation (second order).
        let continuum = (4.0 * fine.speed - coarse.speed) / 3.0;
        check("c(continuum)", continuum, 0.8118, 1e-4);
        // D = 4 at ds = 0.5 is D = 1 at ds = 0.25 rescaled by 2: c ∝ √D exactly.
        let scaled = pulse_speed(0.5, 4.0, 120.0, 0.005, FhnIntegrator::Rk4).expect("pulse");
        check(
            "c(D = 4) = 2 c(D = 1)",
            scaled.speed,
            2.0 * fine.speed,
            2e-3,
        );
        // Solitary pulse duration (v > 0) 8.93.
        check("duration", fine.duration, 8.93, 1e-3);
        // The explicit Euler sub-steps used by the heart (dt = 0.2 ds²) agree.
        let euler =
            pulse_speed(0.25, 1.0, 60.0, 0.2 * 0.0625, FhnIntegrator::Euler).expect("pulse");
        check("Euler c(ds = 0.25)", euler.speed, 0.80992, 1e-2);
    }

    #[test]
    fn cable_advance_substeps_within_the_stability_limit() {
        let mut cable = Cable::new(p(), 10, 0.2, 1.0).expect("cable");
        assert_eq!(cable.advance(0.02), 3);
        assert!(cable.v().iter().all(|v| v.is_finite()));
        assert!(Cable::new(p(), 1, 0.2, 1.0).is_err());
        assert!(Cable::new(p(), 10, -0.2, 1.0).is_err());
    }
}
