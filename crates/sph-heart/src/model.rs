//! The pure 0-D + cable heart ([`HeartModel`]): SA node → wall cable →
//! active tension → time-varying elastance with valves and Windkessel, with
//! a 1 ms time series and per-beat clinical metrics ([`BeatMetrics`]).
//!
//! A beat runs from one SA upstroke to the next. Its hemodynamic window is
//! made of whole model steps (the step in which the upstroke falls opens the
//! new beat), so the per-beat mass balance `∫(Q_mv − Q_av)dt = ΔV` is exact
//! to rounding; activation times are measured from the interpolated upstroke.

use std::fmt::Write as _;

use crate::circulation::{CirculationParameters, CirculationState};
use crate::electro::{ElectroParameters, Electrophysiology};
use crate::error::{HeartError, positive};
use crate::geometry::{GeometryParameters, VentricleGeometry, WallShape};
use crate::units::{ML, MMHG, to_ml, to_mmhg};

/// Everything the 0-D + cable model needs.
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct HeartParameters {
    /// SA node, wall cable, pacing and tension.
    pub electro: ElectroParameters,
    /// Elastance, valves and Windkessel.
    pub circulation: CirculationParameters,
    /// Ventricle geometry (used for the cable length and the wall shape).
    pub geometry: GeometryParameters,
    /// Model time step and output timing.
    pub timing: Timing,
}

/// Time step and output timing (s).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timing {
    /// Largest model step (s). Default 1e-4 (the cable's Euler limit is 0.16 ms).
    pub time_step: f64,
    /// Interval of the time series (s). Default 1e-3.
    pub sample_interval: f64,
    /// Time of the first SA upstroke (s). Default 0.05.
    pub first_beat: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            time_step: 1e-4,
            sample_interval: 1e-3,
            first_beat: 0.05,
        }
    }
}

/// One row of the time series.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Time (s).
    pub time: f64,
    /// SA membrane variable v (FHN units).
    pub v_sa: f64,
    /// Mean activation e (0..1).
    pub activation: f64,
    /// Chamber volume V (m³, area–length).
    pub volume: f64,
    /// Cavity area A (m², 2-D).
    pub area: f64,
    /// LV pressure (Pa).
    pub p_lv: f64,
    /// Aortic pressure (Pa).
    pub p_ao: f64,
    /// Mitral flow, mean over the last step (m³/s).
    pub q_mv: f64,
    /// Aortic flow, mean over the last step (m³/s).
    pub q_av: f64,
    /// Mitral valve open in the last step.
    pub mitral_open: bool,
    /// Aortic valve open in the last step.
    pub aortic_open: bool,
}

/// Clinical figures of one beat (SA upstroke to the next). Volumes are
/// area–length volumes.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BeatMetrics {
    /// Beat number (1-based).
    pub index: usize,
    /// SA upstroke time (s).
    pub start: f64,
    /// Beat length (s) to the next upstroke.
    pub duration: f64,
    /// Heart rate 60/duration (bpm).
    pub hr_bpm: f64,
    /// End-diastolic volume (mL): the largest volume of the beat.
    pub edv_ml: f64,
    /// End-systolic volume (mL): the smallest volume of the beat.
    pub esv_ml: f64,
    /// Stroke volume EDV − ESV (mL).
    pub sv_ml: f64,
    /// Ejection fraction SV/EDV.
    pub ef: f64,
    /// Peak LV pressure (mmHg).
    pub plv_max_mmhg: f64,
    /// Aortic systolic pressure (mmHg).
    pub pao_sys_mmhg: f64,
    /// Aortic diastolic pressure (mmHg).
    pub pao_dia_mmhg: f64,
    /// Cardiac output SV × HR (L/min).
    pub co_l_min: f64,
    /// Stroke work −∮P dV (mmHg·mL; 1 mmHg·mL = 1.333e-4 J).
    pub stroke_work_mmhg_ml: f64,
    /// Isovolumic contraction: mitral closure to aortic opening (ms).
    pub ivc_ms: Option<f64>,
    /// Ejection: aortic opening to closure (ms).
    pub ejection_ms: Option<f64>,
    /// Isovolumic relaxation: aortic closure to mitral opening (ms).
    pub ivr_ms: Option<f64>,
    /// ∫Q_mv dt over the beat (mL).
    pub mitral_volume_ml: f64,
    /// ∫Q_av dt over the beat (mL).
    pub aortic_volume_ml: f64,
    /// Volume change over the beat (mL).
    pub volume_change_ml: f64,
    /// Steps in which both valves carried flow (should be 0).
    pub both_open_steps: usize,
    /// Per wall node: number of upstrokes in the beat (1 = 1:1 capture).
    pub activations: Vec<u32>,
    /// Per wall node: activation time after the SA upstroke (ms; NaN if none).
    pub activation_ms: Vec<f64>,
    /// Per wall node: action potential duration, time with v ≥ 0 (ms; NaN if unknown).
    pub apd_ms: Vec<f64>,
    /// Smallest contraction factor β of the beat.
    pub min_beta: f64,
}

impl BeatMetrics {
    /// `|∫(Q_mv − Q_av)dt − ΔV|` (mL).
    pub fn mass_balance_error_ml(&self) -> f64 {
        (self.mitral_volume_ml - self.aortic_volume_ml - self.volume_change_ml).abs()
    }
}

/// Running sums of the beat in progress.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct BeatAccumulator {
    start: f64,
    volume_start: f64,
    volume_max: f64,
    volume_min: f64,
    p_lv_max: f64,
    p_ao_max: f64,
    p_ao_min: f64,
    mitral: f64,
    aortic: f64,
    work: f64,
    both_open: usize,
    mitral_was_open: bool,
    aortic_was_open: bool,
    mitral_close: Option<f64>,
    aortic_open: Option<f64>,
    aortic_close: Option<f64>,
    mitral_open: Option<f64>,
    min_beta: f64,
}

/// The 0-D + cable heart: runs many beats fast, without SPH.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeartModel {
    parameters: HeartParameters,
    geometry: VentricleGeometry,
    electro: Electrophysiology,
    state: CirculationState,
    time: f64,
    samples: Vec<Sample>,
    beats: Vec<BeatMetrics>,
    current: Option<BeatAccumulator>,
    next_sample: f64,
    last_flows: (f64, f64),
    last_open: (bool, bool),
}

impl HeartModel {
    /// Validates `parameters` and sets up the model at t = 0 (the chamber at
    /// its initial volume, the wall at rest, the SA node `first_beat` before
    /// its first upstroke).
    pub fn new(parameters: HeartParameters) -> Result<Self, HeartError> {
        parameters.circulation.validate()?;
        parameters.geometry.validate()?;
        positive("timing.time_step", parameters.timing.time_step)?;
        positive("timing.sample_interval", parameters.timing.sample_interval)?;
        positive("timing.first_beat", parameters.timing.first_beat)?;
        if parameters.timing.time_step > 1e-3 {
            return Err(crate::error::invalid(
                "timing.time_step",
                parameters.timing.time_step,
                "≤ 1e-3 s (the valves and the cable need a fine step)",
            ));
        }
        let arc = crate::geometry::ellipse_arc(
            parameters.geometry.long_axis,
            parameters.geometry.short_axis,
            std::f64::consts::FRAC_PI_2,
        );
        let electro =
            Electrophysiology::new(parameters.electro, arc, parameters.timing.first_beat)?;
        let geometry = VentricleGeometry::new(parameters.geometry, electro.node_count())?;
        let state = CirculationState::new(&parameters.circulation);
        let mut model = Self {
            parameters,
            geometry,
            electro,
            state,
            time: 0.0,
            samples: Vec::new(),
            beats: Vec::new(),
            current: None,
            next_sample: 0.0,
            last_flows: (0.0, 0.0),
            last_open: (false, false),
        };
        model.record_sample();
        Ok(model)
    }

    /// Advances by `dt` seconds in sub-steps no larger than the model step.
    pub fn advance(&mut self, dt: f64) {
        if dt <= 0.0 {
            return;
        }
        let count = (dt / self.parameters.timing.time_step).ceil().max(1.0) as usize;
        let sub = dt / count as f64;
        for _ in 0..count {
            self.step_once(sub);
        }
    }

    /// Runs until `beats` beats are complete (the next upstroke has come).
    pub fn run_beats(&mut self, beats: usize) {
        let dt = self.parameters.timing.time_step;
        while self.beats.len() < beats {
            self.step_once(dt);
        }
    }

    fn step_once(&mut self, dt: f64) {
        let p = self.parameters.circulation;
        let volume_before = self.state.volume;
        let p_lv_before = self.state.p_lv(&p);
        let beat = self.electro.step(dt);
        let elastance = p.elastance(self.electro.mean_activation());
        let flow = self.state.step(&p, dt, elastance);
        self.time += dt;
        if let Some(t) = beat {
            if let Some(finished) = self.current.take() {
                self.finish_beat(finished, t, volume_before);
            }
            let (was_mitral, was_aortic) = self.last_open;
            self.current = Some(BeatAccumulator {
                start: t,
                volume_start: volume_before,
                volume_max: volume_before,
                volume_min: volume_before,
                p_lv_max: p_lv_before,
                p_ao_max: f64::NEG_INFINITY,
                p_ao_min: f64::INFINITY,
                mitral: 0.0,
                aortic: 0.0,
                work: 0.0,
                both_open: 0,
                mitral_was_open: was_mitral,
                aortic_was_open: was_aortic,
                mitral_close: None,
                aortic_open: None,
                aortic_close: None,
                mitral_open: None,
                min_beta: f64::INFINITY,
            });
        }
        let mitral_open = flow.mitral_volume > 0.0;
        let aortic_open = flow.aortic_volume > 0.0;
        self.last_flows = (flow.mitral_volume / dt, flow.aortic_volume / dt);
        self.last_open = (mitral_open, aortic_open);
        let (volume, p_lv, p_ao) = (self.state.volume, self.state.p_lv(&p), self.state.p_ao(&p));
        let time = self.time;
        let need_beta = self.current.is_some() && self.steps_since_sample_due();
        let beta = if need_beta {
            Some(self.wall_shape().beta)
        } else {
            None
        };
        if let Some(acc) = self.current.as_mut() {
            acc.volume_max = acc.volume_max.max(volume);
            acc.volume_min = acc.volume_min.min(volume);
            acc.p_lv_max = acc.p_lv_max.max(p_lv);
            acc.p_ao_max = acc.p_ao_max.max(p_ao);
            acc.p_ao_min = acc.p_ao_min.min(p_ao);
            acc.mitral += flow.mitral_volume;
            acc.aortic += flow.aortic_volume;
            acc.work -= 0.5 * (p_lv + p_lv_before) * (volume - volume_before);
            if mitral_open && aortic_open {
                acc.both_open += 1;
            }
            if acc.mitral_was_open && !mitral_open && acc.mitral_close.is_none() {
                acc.mitral_close = Some(time - dt);
            }
            if !acc.aortic_was_open && aortic_open && acc.aortic_open.is_none() {
                acc.aortic_open = Some(time - dt);
            }
            if acc.aortic_was_open && !aortic_open && acc.aortic_close.is_none() {
                acc.aortic_close = Some(time - dt);
            }
            if !acc.mitral_was_open
                && mitral_open
                && acc.aortic_close.is_some()
                && acc.mitral_open.is_none()
            {
                acc.mitral_open = Some(time - dt);
            }
            acc.mitral_was_open = mitral_open;
            acc.aortic_was_open = aortic_open;
            if let Some(beta) = beta {
                acc.min_beta = acc.min_beta.min(beta);
            }
        }
        if self.time + 1e-12 >= self.next_sample {
            self.record_sample();
        }
    }

    /// Whether the next sample is due (the wall shape is evaluated then).
    fn steps_since_sample_due(&self) -> bool {
        self.time + 1e-12 >= self.next_sample
    }

    fn record_sample(&mut self) {
        let p = self.parameters.circulation;
        let (q_mv, q_av) = self.last_flows;
        self.samples.push(Sample {
            time: self.time,
            v_sa: self.electro.sa_v(),
            activation: self.electro.mean_activation(),
            volume: self.state.volume,
            area: self.parameters.geometry.area_at(self.state.volume),
            p_lv: self.state.p_lv(&p),
            p_ao: self.state.p_ao(&p),
            q_mv,
            q_av,
            mitral_open: self.last_open.0,
            aortic_open: self.last_open.1,
        });
        while self.next_sample <= self.time + 1e-12 {
            self.next_sample += self.parameters.timing.sample_interval;
        }
    }

    fn finish_beat(&mut self, acc: BeatAccumulator, next_start: f64, volume_end: f64) {
        let duration = next_start - acc.start;
        let edv = to_ml(acc.volume_max);
        let esv = to_ml(acc.volume_min);
        let sv = edv - esv;
        let hr = 60.0 / duration;
        let nodes = self.electro.node_count();
        let mut activations = vec![0u32; nodes];
        let mut activation_ms = vec![f64::NAN; nodes];
        let mut apd_ms = vec![f64::NAN; nodes];
        for k in 0..nodes {
            let ups: Vec<f64> = self.electro.upstrokes()[k]
                .iter()
                .copied()
                .filter(|t| *t >= acc.start && *t < next_start)
                .collect();
            activations[k] = ups.len() as u32;
            if let Some(&up) = ups.first() {
                activation_ms[k] = (up - acc.start) * 1e3;
                if let Some(down) = self.electro.downstrokes()[k].iter().find(|t| **t > up) {
                    apd_ms[k] = (down - up) * 1e3;
                }
            }
        }
        let between = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if b >= a => Some((b - a) * 1e3),
            _ => None,
        };
        self.beats.push(BeatMetrics {
            index: self.beats.len() + 1,
            start: acc.start,
            duration,
            hr_bpm: hr,
            edv_ml: edv,
            esv_ml: esv,
            sv_ml: sv,
            ef: sv / edv,
            plv_max_mmhg: to_mmhg(acc.p_lv_max),
            pao_sys_mmhg: to_mmhg(acc.p_ao_max),
            pao_dia_mmhg: to_mmhg(acc.p_ao_min),
            co_l_min: sv * hr * 1e-3,
            stroke_work_mmhg_ml: acc.work / (MMHG * ML),
            ivc_ms: between(acc.mitral_close, acc.aortic_open),
            ejection_ms: between(acc.aortic_open, acc.aortic_close),
            ivr_ms: between(acc.aortic_close, acc.mitral_open),
            mitral_volume_ml: to_ml(acc.mitral),
            aortic_volume_ml: to_ml(acc.aortic),
            volume_change_ml: to_ml(volume_end - acc.volume_start),
            both_open_steps: acc.both_open,
            activations,
            activation_ms,
            apd_ms,
            min_beta: acc.min_beta,
        });
    }
}

impl HeartModel {
    /// The parameters.
    pub fn parameters(&self) -> &HeartParameters {
        &self.parameters
    }

    /// Model time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The wall's material geometry.
    pub fn geometry(&self) -> &VentricleGeometry {
        &self.geometry
    }

    /// SA node, cable and tension.
    pub fn electro(&self) -> &Electrophysiology {
        &self.electro
    }

    /// Chamber volume and Windkessel pressure now.
    pub fn state(&self) -> &CirculationState {
        &self.state
    }

    /// LV pressure now (Pa).
    pub fn p_lv(&self) -> f64 {
        self.state.p_lv(&self.parameters.circulation)
    }

    /// Mean valve flows `(Q_mv, Q_av)` over the last step (m³/s).
    pub fn last_flows(&self) -> (f64, f64) {
        self.last_flows
    }

    /// Valve states `(mitral, aortic)` in the last step (open = carried flow).
    pub fn valves_open(&self) -> (bool, bool) {
        self.last_open
    }

    /// The wall now (volume, tension and mean activation of this instant).
    pub fn wall_shape(&self) -> WallShape {
        self.geometry.shape(
            self.state.volume,
            self.electro.tension(),
            self.electro.mean_activation(),
        )
    }

    /// The 1 ms time series so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Completed beats.
    pub fn beats(&self) -> &[BeatMetrics] {
        &self.beats
    }

    /// The time series as CSV (SI time, clinical units): `t_s, v_sa, e,
    /// volume_ml, area_cm2, p_lv_mmhg, p_ao_mmhg, q_mv_ml_s, q_av_ml_s,
    /// mitral_open, aortic_open`.
    pub fn timeseries_csv(&self) -> String {
        let mut out = String::from(
            "t_s,v_sa,e,volume_ml,area_cm2,p_lv_mmhg,p_ao_mmhg,q_mv_ml_s,q_av_ml_s,mitral_open,aortic_open\n",
        );
        for s in &self.samples {
            let _ = writeln!(
                out,
                "{:.4},{:.5},{:.5},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{},{}",
                s.time,
                s.v_sa,
                s.activation,
                to_ml(s.volume),
                s.area * 1e4,
                to_mmhg(s.p_lv),
                to_mmhg(s.p_ao),
                to_ml(s.q_mv),
                to_ml(s.q_av),
                u8::from(s.mitral_open),
                u8::from(s.aortic_open)
            );
        }
        out
    }

    /// The per-beat table as CSV (see [`beats_csv`]).
    pub fn beats_csv(&self) -> String {
        beats_csv(&self.beats)
    }

    /// Activation map of the last complete beat as CSV: `node, s_cm` (arc
    /// length from the left hinge, end-diastolic), `s_apex_cm` (signed, from
    /// the apex), `theta_rad, t_act_ms, apd_ms`. Empty table before the first
    /// beat completes.
    pub fn activation_map_csv(&self) -> String {
        let mut out = String::from("node,s_cm,s_apex_cm,theta_rad,t_act_ms,apd_ms\n");
        let Some(beat) = self.beats.last() else {
            return out;
        };
        let half = 0.5 * self.geometry.arc_length();
        for (k, theta) in self.geometry.angles().iter().enumerate() {
            let s = self.geometry.node_arc(k);
            let _ = writeln!(
                out,
                "{k},{:.4},{:.4},{:.5},{:.3},{:.3}",
                s * 100.0,
                (s - half) * 100.0,
                theta,
                beat.activation_ms[k],
                beat.apd_ms[k]
            );
        }
        out
    }
}

/// The per-beat table as CSV: `beat, hr_bpm, edv_ml, esv_ml, sv_ml, ef,
/// plv_max_mmhg, pao_sys_mmhg, pao_dia_mmhg, co_l_min, stroke_work_mmhg_ml,
/// ivc_ms, ejection_ms, ivr_ms, mass_balance_error_ml` (an unknown duration is empty).
pub fn beats_csv(beats: &[BeatMetrics]) -> String {
    let mut out = String::from(
        "beat,hr_bpm,edv_ml,esv_ml,sv_ml,ef,plv_max_mmhg,pao_sys_mmhg,pao_dia_mmhg,co_l_min,stroke_work_mmhg_ml,ivc_ms,ejection_ms,ivr_ms,mass_balance_error_ml\n",
    );
    let opt = |x: Option<f64>| x.map(|x| format!("{x:.1}")).unwrap_or_default();
    for b in beats {
        let _ = writeln!(
            out,
            "{},{:.3},{:.2},{:.2},{:.2},{:.4},{:.2},{:.2},{:.2},{:.3},{:.1},{},{},{},{:.2e}",
            b.index,
            b.hr_bpm,
            b.edv_ml,
            b.esv_ml,
            b.sv_ml,
            b.ef,
            b.plv_max_mmhg,
            b.pao_sys_mmhg,
            b.pao_dia_mmhg,
            b.co_l_min,
            b.stroke_work_mmhg_ml,
            opt(b.ivc_ms),
            opt(b.ejection_ms),
            opt(b.ivr_ms),
            b.mass_balance_error_ml()
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::electro::TensionLaw;

    #[test]
    fn eight_beats_match_the_design_and_write_their_tables() {
        let mut model = HeartModel::new(HeartParameters::default()).expect("model");
        model.run_beats(8);
        let beat = model.beats().last().expect("beats");
        // docs/heart.md §3: EF near 0.55, pressures near 120/70 mmHg.
        assert!((beat.ef - 0.55).abs() < 0.03, "EF {}", beat.ef);
        assert!(
            (beat.pao_sys_mmhg - 120.0).abs() < 10.0,
            "{}",
            beat.pao_sys_mmhg
        );
        assert!(
            (beat.pao_dia_mmhg - 70.0).abs() < 10.0,
            "{}",
            beat.pao_dia_mmhg
        );
        assert!(beat.ivc_ms.is_some() && beat.ejection_ms.is_some() && beat.ivr_ms.is_some());
        assert!((model.beats()[0].start - 0.05).abs() < 1e-3);
        let beats = model.beats_csv();
        assert!(beats.starts_with(
            "beat,hr_bpm,edv_ml,esv_ml,sv_ml,ef,plv_max_mmhg,pao_sys_mmhg,pao_dia_mmhg"
        ));
        assert_eq!(beats.lines().count(), 9);
        let series = model.timeseries_csv();
        // One row per millisecond.
        let rows = series.lines().count() - 1;
        assert!((rows as f64 - model.time() * 1e3).abs() <= 2.0, "{rows}");
        let map = model.activation_map_csv();
        assert!(map.starts_with("node,s_cm,s_apex_cm,theta_rad,t_act_ms,apd_ms"));
        assert_eq!(map.lines().count(), model.electro().node_count() + 1);
    }

    #[test]
    fn nash_panfilov_tension_is_an_option() {
        let mut parameters = HeartParameters::default();
        parameters.electro.tension = TensionLaw::NashPanfilov {
            active_rate: 1.0 / 0.03,
            rest_rate: 1.0 / 0.03,
            threshold: 0.05,
        };
        let mut model = HeartModel::new(parameters).expect("model");
        model.run_beats(3);
        let beat = model.beats().last().expect("beats");
        assert!(beat.ef > 0.2 && beat.ef < 0.9, "{}", beat.ef);
    }

    #[test]
    fn bad_timing_names_the_field() {
        let mut parameters = HeartParameters::default();
        parameters.timing.time_step = 0.01;
        match HeartModel::new(parameters) {
            Err(HeartError::InvalidParameter { field, .. }) => {
                assert_eq!(field, "timing.time_step")
            }
            other => panic!("{:?}", other.map(|_| ())),
        }
    }
}
