//! Electrophysiology on the wall (docs/heart.md §2): the SA pacemaker, the
//! excitable wall cable, apex pacing and active tension.
//!
//! Time here is in seconds (converted to FHN units by
//! [`FHN_TIME_UNIT`]); lengths along the cable in FHN length units.
//!
//! - **SA node**: a separate 0-D FHN oscillator at I = 0.5, stepped by RK4;
//!   each upward zero crossing of v (linear interpolation) is a beat.
//! - **Wall**: an FHN cable at I = 0 along the end-diastolic arc, no-flux
//!   ends, explicit Euler sub-steps `dt ≤ 0.2 ds²/D`.
//! - **Pacing**: for 2 FHN units (40.5 ms) after each SA upstroke, I = 2 on
//!   the nodes within ±1 unit of the apex.
//! - **Active tension** per node: two-stage low-pass of `H = [v ≥ 0]`,
//!   `dX/dt = (H − X)/τ1`, `dT_a/dt = (X − T_a)/τ2`, advanced by the exact
//!   solution for H constant over the step; or the Nash–Panfilov (2004) law.
//!   The mean activation is `e = mean_k T_a,k`.

use crate::error::{HeartError, invalid, positive};
use crate::fhn::{Cable, FhnIntegrator, FhnParameters, Oscillator};
use crate::units::{FHN_TIME_UNIT, SA_PERIOD_FHN};

/// How active tension follows the membrane variable.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum TensionLaw {
    /// Two-stage low-pass of `H = [v ≥ 0]` with time constants τ1, τ2 (s);
    /// the default with τ1 = τ2 = 30 ms.
    LowPass {
        /// τ1 (s).
        tau1: f64,
        /// τ2 (s).
        tau2: f64,
    },
    /// After Nash & Panfilov (2004): `dT_a/dt = r(u) (u − T_a)` with the
    /// normalised excitation `u = clamp((v − v_rest)/(v_peak − v_rest), 0, 1)`,
    /// rate `r = active_rate` while `u ≥ threshold`, `rest_rate` below (1/s).
    NashPanfilov {
        /// Rate while excited (1/s).
        active_rate: f64,
        /// Rate while recovering (1/s).
        rest_rate: f64,
        /// Excitation threshold on u (0.05 in the paper).
        threshold: f64,
    },
}

impl Default for TensionLaw {
    fn default() -> Self {
        Self::LowPass {
            tau1: 0.030,
            tau2: 0.030,
        }
    }
}

/// Parameters of the SA node, the wall cable, pacing and tension.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ElectroParameters {
    /// FHN parameters of every cell.
    pub fhn: FhnParameters,
    /// SA oscillator current (0.5: period 39.474415 FHN units = 0.8 s).
    pub sa_current: f64,
    /// Wall diffusion D (FHN units; 1 gives 0.5 m/s with the default unit of length).
    pub diffusion: f64,
    /// Largest cable node spacing (FHN length units; ≤ 0.2).
    pub max_node_spacing: f64,
    /// Pacing current on the apex patch (FHN units). Default 2.
    pub pacing_current: f64,
    /// Pacing duration after each SA upstroke (FHN time units). Default 2.
    pub pacing_duration: f64,
    /// Half-width of the apex patch (FHN length units). Default 1.
    pub pacing_half_width: f64,
    /// FHN length unit (m): maps the wall's arc length to cable units. Default 12.483 mm.
    pub length_unit: f64,
    /// FHN time unit (s): maps model seconds to FHN time for the SA node and
    /// the cable. Default [`FHN_TIME_UNIT`] (20.2663 ms, 75 bpm at I = 0.5);
    /// [`ElectroParameters::at_rate`] sets it from a heart rate.
    pub time_unit: f64,
    /// Active tension law.
    pub tension: TensionLaw,
}

impl Default for ElectroParameters {
    fn default() -> Self {
        Self {
            fhn: FhnParameters::default(),
            sa_current: 0.5,
            diffusion: 1.0,
            max_node_spacing: 0.2,
            pacing_current: 2.0,
            pacing_duration: 2.0,
            pacing_half_width: 1.0,
            length_unit: crate::units::FHN_LENGTH_UNIT,
            time_unit: FHN_TIME_UNIT,
            tension: TensionLaw::default(),
        }
    }
}

impl ElectroParameters {
    /// The SA node's period in FHN time units: [`SA_PERIOD_FHN`] for the
    /// default cells and SA current, else measured (RK4, dt 0.01, after a
    /// transient of 300 units, over 400 units). `None` if it does not oscillate.
    pub fn sa_period(&self) -> Option<f64> {
        let defaults = Self::default();
        if self.fhn == defaults.fhn && self.sa_current == defaults.sa_current {
            return Some(SA_PERIOD_FHN);
        }
        Oscillator::period(
            self.fhn,
            self.sa_current,
            0.01,
            FhnIntegrator::Rk4,
            300.0,
            400.0,
        )
    }

    /// These parameters beating at `bpm`, with the wall's conduction velocity
    /// kept (docs/heart.md §11): the FHN time unit becomes `(60/bpm)/T_SA`, so
    /// the SA node fires every 60/bpm s and every FHN time scale (action
    /// potential, refractory period, pacing window) scales with the cycle; the
    /// length unit scales by the same factor, so the conduction velocity in
    /// m/s (length unit / time unit × the FHN pulse speed) is unchanged. At
    /// 75 bpm with the default cells both units are exactly the defaults.
    pub fn at_rate(self, bpm: f64) -> Result<Self, HeartError> {
        positive("electro.rate", bpm)?;
        let period = self.sa_period().ok_or_else(|| {
            invalid(
                "electro.sa_current",
                self.sa_current,
                "a current at which the SA node oscillates",
            )
        })?;
        let time_unit = (60.0 / bpm) / period;
        Ok(Self {
            length_unit: self.length_unit * (time_unit / self.time_unit),
            time_unit,
            ..self
        })
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), HeartError> {
        self.fhn.validate()?;
        let (low, high) = self.fhn.hopf_points();
        if !(self.sa_current > low && self.sa_current < high) {
            return Err(invalid(
                "electro.sa_current",
                self.sa_current,
                format!(
                    "a current between the Hopf points ({low:.6}, {high:.6}) so the SA node oscillates"
                ),
            ));
        }
        positive("electro.diffusion", self.diffusion)?;
        if !(self.max_node_spacing > 0.0 && self.max_node_spacing <= 0.2) {
            return Err(invalid(
                "electro.max_node_spacing",
                self.max_node_spacing,
                "a spacing in (0, 0.2] FHN length units",
            ));
        }
        positive("electro.pacing_current", self.pacing_current)?;
        positive("electro.pacing_duration", self.pacing_duration)?;
        positive("electro.pacing_half_width", self.pacing_half_width)?;
        positive("electro.length_unit", self.length_unit)?;
        positive("electro.time_unit", self.time_unit)?;
        match self.tension {
            TensionLaw::LowPass { tau1, tau2 } => {
                positive("electro.tension.tau1", tau1)?;
                positive("electro.tension.tau2", tau2)
            }
            TensionLaw::NashPanfilov {
                active_rate,
                rest_rate,
                threshold,
            } => {
                positive("electro.tension.active_rate", active_rate)?;
                positive("electro.tension.rest_rate", rest_rate)?;
                crate::error::within("electro.tension.threshold", threshold, 0.0, 1.0)
            }
        }
    }
}

/// The SA node, the wall cable and the tension state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Electrophysiology {
    parameters: ElectroParameters,
    time: f64,
    sa: Oscillator,
    cable: Cable,
    /// First low-pass stage X per node.
    stage: Vec<f64>,
    /// Active tension T_a per node (0..1).
    tension: Vec<f64>,
    mean_activation: f64,
    /// Whether each node is in the apex pacing patch.
    patch: Vec<bool>,
    pacing_until: f64,
    beats: Vec<f64>,
    upstrokes: Vec<Vec<f64>>,
    downstrokes: Vec<Vec<f64>>,
}

impl Electrophysiology {
    /// A wall of `arc_length` metres (end-diastolic) with nodes no further
    /// apart than `max_node_spacing`, at rest; the SA node on its limit cycle
    /// with its next upstroke `first_beat` seconds from now.
    pub fn new(
        parameters: ElectroParameters,
        arc_length: f64,
        first_beat: f64,
    ) -> Result<Self, HeartError> {
        parameters.validate()?;
        positive("electro.arc_length", arc_length)?;
        let length = arc_length / parameters.length_unit;
        let nodes = (length / parameters.max_node_spacing).ceil().max(3.0) as usize;
        let spacing = length / nodes as f64;
        let cable = Cable::new(parameters.fhn, nodes, spacing, parameters.diffusion)?;
        // Offsets from the apex, computed so that mirrored nodes get exactly
        // opposite values (and hence the same patch membership).
        let patch = (0..nodes)
            .map(|k| {
                let offset = ((2 * k + 1) as f64 - nodes as f64) * 0.5 * spacing;
                offset.abs() <= parameters.pacing_half_width
            })
            .collect();
        let sa = Self::sa_on_limit_cycle(&parameters, first_beat);
        Ok(Self {
            parameters,
            time: 0.0,
            sa,
            cable,
            stage: vec![0.0; nodes],
            tension: vec![0.0; nodes],
            mean_activation: 0.0,
            patch,
            pacing_until: f64::NEG_INFINITY,
            beats: Vec::new(),
            upstrokes: vec![Vec::new(); nodes],
            downstrokes: vec![Vec::new(); nodes],
        })
    }

    /// The SA oscillator on its limit cycle, `lead` seconds before an upstroke.
    fn sa_on_limit_cycle(parameters: &ElectroParameters, lead: f64) -> Oscillator {
        let dt = 0.01;
        let mut sa = Oscillator::from_rest(parameters.fhn, parameters.sa_current);
        for _ in 0..(400.0 / dt) as usize {
            sa.step(dt, FhnIntegrator::Rk4);
        }
        // Find an upstroke, then run on to one period minus the lead.
        let period = Oscillator::period(
            parameters.fhn,
            parameters.sa_current,
            dt,
            FhnIntegrator::Rk4,
            300.0,
            400.0,
        )
        .unwrap_or(crate::units::SA_PERIOD_FHN);
        loop {
            let before = sa.v;
            sa.step(dt, FhnIntegrator::Rk4);
            if before < 0.0 && sa.v >= 0.0 {
                break;
            }
        }
        let lead_units = (lead / parameters.time_unit).rem_euclid(period);
        let run = period - lead_units;
        let steps = (run / dt).round() as usize;
        for _ in 0..steps {
            sa.step(dt, FhnIntegrator::Rk4);
        }
        sa
    }

    /// Advances by `dt` seconds. Returns the SA upstroke time (s) if a beat
    /// started in this step.
    pub fn step(&mut self, dt: f64) -> Option<f64> {
        let units = dt / self.parameters.time_unit;
        let start = self.time;
        let end = start + dt;
        // SA node (RK4 at this step: dt ≪ its time scales).
        let before = self.sa.v;
        self.sa.step(units, FhnIntegrator::Rk4);
        let mut beat = None;
        if before < 0.0 && self.sa.v >= 0.0 {
            let t = start + dt * before / (before - self.sa.v);
            self.beats.push(t);
            self.pacing_until = t + self.parameters.pacing_duration * self.parameters.time_unit;
            beat = Some(t);
        }
        // Pacing current on the apex patch while the window covers the step's middle.
        let middle = start + 0.5 * dt;
        let pacing = self.beats.last().is_some_and(|t| *t <= middle) && middle < self.pacing_until;
        for (current, in_patch) in self.cable.current.iter_mut().zip(&self.patch) {
            *current = if pacing && *in_patch {
                self.parameters.pacing_current
            } else {
                0.0
            };
        }
        let previous: Vec<f64> = self.cable.v().to_vec();
        self.cable.advance(units);
        for (k, (&a, &b)) in previous.iter().zip(self.cable.v()).enumerate() {
            if a < 0.0 && b >= 0.0 {
                self.upstrokes[k].push(start + dt * a / (a - b));
            } else if a >= 0.0 && b < 0.0 {
                self.downstrokes[k].push(start + dt * a / (a - b));
            }
        }
        self.update_tension(dt);
        self.time = end;
        beat
    }

    fn update_tension(&mut self, dt: f64) {
        let v = self.cable.v();
        match self.parameters.tension {
            TensionLaw::LowPass { tau1, tau2 } => {
                let (e1, e2) = ((-dt / tau1).exp(), (-dt / tau2).exp());
                // Exact solution for constant H: y = X − H decays with τ1,
                // z = T_a − H obeys z' = (y − z)/τ2.
                let coupling = if (tau1 - tau2).abs() <= 1e-12 * tau1 {
                    dt / tau1 * e1
                } else {
                    tau1 * (e1 - e2) / (tau1 - tau2)
                };
                for ((x, t), &v) in self.stage.iter_mut().zip(&mut self.tension).zip(v) {
                    let h = if v >= 0.0 { 1.0 } else { 0.0 };
                    let (y, z) = (*x - h, *t - h);
                    *x = h + y * e1;
                    *t = h + z * e2 + y * coupling;
                }
            }
            TensionLaw::NashPanfilov {
                active_rate,
                rest_rate,
                threshold,
            } => {
                let (rest, peak) = (self.parameters.fhn.rest_state(0.0).0, 2.0);
                for (t, &v) in self.tension.iter_mut().zip(v) {
                    let u = ((v - rest) / (peak - rest)).clamp(0.0, 1.0);
                    let rate = if u >= threshold {
                        active_rate
                    } else {
                        rest_rate
                    };
                    *t = u + (*t - u) * (-rate * dt).exp();
                }
            }
        }
        self.mean_activation = self.tension.iter().sum::<f64>() / self.tension.len() as f64;
    }

    /// The parameters.
    pub fn parameters(&self) -> &ElectroParameters {
        &self.parameters
    }

    /// Time (s) since the start.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// SA membrane variable v.
    pub fn sa_v(&self) -> f64 {
        self.sa.v
    }

    /// The wall cable.
    pub fn cable(&self) -> &Cable {
        &self.cable
    }

    /// Number of wall nodes.
    pub fn node_count(&self) -> usize {
        self.cable.len()
    }

    /// Active tension T_a per node (dimensionless, 0..1).
    pub fn tension(&self) -> &[f64] {
        &self.tension
    }

    /// Mean activation e(t) = mean of T_a over the nodes.
    pub fn mean_activation(&self) -> f64 {
        self.mean_activation
    }

    /// Whether node k is in the apex pacing patch.
    pub fn in_pacing_patch(&self, k: usize) -> bool {
        self.patch.get(k).copied().unwrap_or(false)
    }

    /// SA upstroke times (s).
    pub fn beats(&self) -> &[f64] {
        &self.beats
    }

    /// Upward zero crossings of v (s) for each node.
    pub fn upstrokes(&self) -> &[Vec<f64>] {
        &self.upstrokes
    }

    /// Downward zero crossings of v (s) for each node.
    pub fn downstrokes(&self) -> &[Vec<f64>] {
        &self.downstrokes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_pass_tension_matches_the_exact_solution() {
        // Constant H = 1 from rest: T_a(t) = 1 − (1 + t/τ) e^{−t/τ} for τ1 = τ2 = τ.
        let mut e = Electrophysiology::new(ElectroParameters::default(), 0.1786, 0.05).expect("ok");
        e.cable.v_mut().fill(0.5);
        let tau: f64 = 0.030;
        for _ in 0..10 {
            // Without stepping the cable: the tension update alone.
            e.update_tension(0.003);
        }
        let t = 0.03;
        let exact = 1.0 - (1.0 + t / tau) * (-t / tau).exp();
        assert!(
            (e.tension()[0] - exact).abs() < 1e-12,
            "{} {exact}",
            e.tension()[0]
        );
        // Unequal time constants use the general formula.
        let p = ElectroParameters {
            tension: TensionLaw::LowPass {
                tau1: 0.02,
                tau2: 0.04,
            },
            ..ElectroParameters::default()
        };
        let mut e = Electrophysiology::new(p, 0.1786, 0.05).expect("ok");
        e.cable.v_mut().fill(0.5);
        e.update_tension(0.01);
        e.update_tension(0.02);
        let t: f64 = 0.03;
        let exact = 1.0 - (0.04 * (-t / 0.04).exp() - 0.02 * (-t / 0.02).exp()) / (0.04 - 0.02);
        assert!(
            (e.tension()[0] - exact).abs() < 1e-12,
            "{} {exact}",
            e.tension()[0]
        );
    }

    #[test]
    fn the_first_beat_comes_when_asked_and_pacing_excites_the_wall() {
        let mut e = Electrophysiology::new(ElectroParameters::default(), 0.1786, 0.05).expect("ok");
        let mut first = None;
        while e.time() < 0.25 {
            if let Some(t) = e.step(1e-4) {
                first.get_or_insert(t);
            }
        }
        let first = first.expect("a beat");
        assert!((first - 0.05).abs() < 1e-3, "{first}");
        assert!(e.upstrokes().iter().all(|u| u.len() == 1));
        assert!(e.mean_activation() > 0.5);
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let p = ElectroParameters {
            sa_current: 0.2,
            ..ElectroParameters::default()
        };
        match Electrophysiology::new(p, 0.18, 0.05) {
            Err(HeartError::InvalidParameter { field, .. }) => {
                assert_eq!(field, "electro.sa_current")
            }
            other => panic!("{other:?}"),
        }
        let p = ElectroParameters {
            max_node_spacing: 0.5,
            ..ElectroParameters::default()
        };
        assert!(Electrophysiology::new(p, 0.18, 0.05).is_err());
    }
}
