//! The 0-D chamber and circulation (docs/heart.md §3), in SI units.
//!
//! `P_LV = E(t)(V − V0)`, `E = Emin + (Emax − Emin) e(t)`;
//! diode valves `Q_mv = max(P_LA − P_LV, 0)/R_mv`,
//! `Q_av = max(P_LV − P_c, 0)/(R_av + Z_c)`; a three-element Windkessel
//! `P_ao = P_c + Z_c Q_av`, `C dP_c/dt = Q_av − P_c/R_p`; `dV/dt = Q_mv − Q_av`.
//! Stepped by RK4 with the elastance interpolated linearly over the step;
//! the volume is updated from the RK4-weighted valve flows themselves, so
//! `ΔV = ∫Q_mv dt − ∫Q_av dt` holds to rounding every step.

use crate::error::{HeartError, positive};
use crate::units::{ML, MMHG};

/// Circulation parameters (SI: Pa/m³, m³, Pa, Pa·s/m³, m³/Pa).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CirculationParameters {
    /// Maximal elastance Emax (Pa/m³). Default 2.3 mmHg/mL.
    pub e_max: f64,
    /// Minimal (diastolic) elastance Emin (Pa/m³). Default 0.08 mmHg/mL.
    pub e_min: f64,
    /// Unstressed volume V0 (m³). Default 10 mL.
    pub v0: f64,
    /// Left atrial pressure P_LA (Pa). Default 9 mmHg.
    pub p_la: f64,
    /// Mitral valve resistance R_mv (Pa·s/m³). Default 0.005 mmHg·s/mL.
    pub r_mv: f64,
    /// Aortic valve resistance R_av (Pa·s/m³). Default 0.005 mmHg·s/mL.
    pub r_av: f64,
    /// Characteristic impedance Z_c (Pa·s/m³). Default 0.05 mmHg·s/mL.
    pub z_c: f64,
    /// Peripheral resistance R_p (Pa·s/m³). Default 1.0 mmHg·s/mL.
    pub r_p: f64,
    /// Arterial compliance C (m³/Pa). Default 2.0 mL/mmHg.
    pub compliance: f64,
    /// Initial volume (m³). Default V0 + P_LA/Emin = 122.5 mL.
    pub initial_volume: f64,
    /// Initial Windkessel pressure P_c (Pa). Default 80 mmHg.
    pub initial_p_c: f64,
}

impl Default for CirculationParameters {
    fn default() -> Self {
        let elastance = MMHG / ML;
        let resistance = MMHG / ML;
        let (e_min, v0, p_la) = (0.08 * elastance, 10.0 * ML, 9.0 * MMHG);
        Self {
            e_max: 2.3 * elastance,
            e_min,
            v0,
            p_la,
            r_mv: 0.005 * resistance,
            r_av: 0.005 * resistance,
            z_c: 0.05 * resistance,
            r_p: 1.0 * resistance,
            compliance: 2.0 * ML / MMHG,
            initial_volume: v0 + p_la / e_min,
            initial_p_c: 80.0 * MMHG,
        }
    }
}

impl CirculationParameters {
    /// Checks every field (all finite and > 0, Emax > Emin).
    pub fn validate(&self) -> Result<(), HeartError> {
        positive("circulation.e_max", self.e_max)?;
        positive("circulation.e_min", self.e_min)?;
        positive("circulation.v0", self.v0)?;
        positive("circulation.p_la", self.p_la)?;
        positive("circulation.r_mv", self.r_mv)?;
        positive("circulation.r_av", self.r_av)?;
        positive("circulation.z_c", self.z_c)?;
        positive("circulation.r_p", self.r_p)?;
        positive("circulation.compliance", self.compliance)?;
        positive("circulation.initial_volume", self.initial_volume)?;
        positive("circulation.initial_p_c", self.initial_p_c)?;
        if self.e_max <= self.e_min {
            return Err(crate::error::invalid(
                "circulation.e_max",
                self.e_max,
                format!("> e_min = {} Pa/m³", self.e_min),
            ));
        }
        Ok(())
    }

    /// Elastance E (Pa/m³) at mean activation `e`.
    #[inline]
    pub fn elastance(&self, e: f64) -> f64 {
        self.e_min + (self.e_max - self.e_min) * e
    }

    /// Valve flows `(Q_mv, Q_av)` (m³/s) at volume `volume`, Windkessel
    /// pressure `p_c` and elastance `elastance`.
    #[inline]
    pub fn flows(&self, volume: f64, p_c: f64, elastance: f64) -> (f64, f64) {
        let p_lv = elastance * (volume - self.v0);
        (
            (self.p_la - p_lv).max(0.0) / self.r_mv,
            (p_lv - p_c).max(0.0) / (self.r_av + self.z_c),
        )
    }
}

/// The state of the chamber and the arterial Windkessel.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CirculationState {
    /// Chamber volume V (m³).
    pub volume: f64,
    /// Windkessel (capacitor) pressure P_c (Pa).
    pub p_c: f64,
    /// Elastance at the end of the last step (Pa/m³).
    pub elastance: f64,
}

/// What one step of the circulation did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CirculationStep {
    /// Volume through the mitral valve in the step (m³, ≥ 0).
    pub mitral_volume: f64,
    /// Volume through the aortic valve in the step (m³, ≥ 0).
    pub aortic_volume: f64,
}

impl CirculationState {
    /// The initial state of `parameters` at elastance Emin.
    pub fn new(parameters: &CirculationParameters) -> Self {
        Self {
            volume: parameters.initial_volume,
            p_c: parameters.initial_p_c,
            elastance: parameters.e_min,
        }
    }

    /// LV pressure P_LV = E (V − V0) (Pa).
    pub fn p_lv(&self, parameters: &CirculationParameters) -> f64 {
        self.elastance * (self.volume - parameters.v0)
    }

    /// Valve flows `(Q_mv, Q_av)` now (m³/s).
    pub fn flows(&self, parameters: &CirculationParameters) -> (f64, f64) {
        parameters.flows(self.volume, self.p_c, self.elastance)
    }

    /// Aortic pressure P_ao = P_c + Z_c Q_av (Pa).
    pub fn p_ao(&self, parameters: &CirculationParameters) -> f64 {
        self.p_c + parameters.z_c * self.flows(parameters).1
    }

    /// One RK4 step of `dt` seconds while the elastance goes linearly from its
    /// current value to `elastance_end`.
    pub fn step(
        &mut self,
        parameters: &CirculationParameters,
        dt: f64,
        elastance_end: f64,
    ) -> CirculationStep {
        let e0 = self.elastance;
        let stage = |fraction: f64, volume: f64, p_c: f64| {
            let e = e0 + fraction * (elastance_end - e0);
            let (q_mv, q_av) = parameters.flows(volume, p_c, e);
            let dp = (q_av - p_c / parameters.r_p) / parameters.compliance;
            (q_mv, q_av, dp)
        };
        let (v, p) = (self.volume, self.p_c);
        let k1 = stage(0.0, v, p);
        let k2 = stage(0.5, v + 0.5 * dt * (k1.0 - k1.1), p + 0.5 * dt * k1.2);
        let k3 = stage(0.5, v + 0.5 * dt * (k2.0 - k2.1), p + 0.5 * dt * k2.2);
        let k4 = stage(1.0, v + dt * (k3.0 - k3.1), p + dt * k3.2);
        let weighted = |a: f64, b: f64, c: f64, d: f64| dt / 6.0 * (a + 2.0 * b + 2.0 * c + d);
        let mitral_volume = weighted(k1.0, k2.0, k3.0, k4.0);
        let aortic_volume = weighted(k1.1, k2.1, k3.1, k4.1);
        self.volume += mitral_volume - aortic_volume;
        self.p_c += weighted(k1.2, k2.2, k3.2, k4.2);
        self.elastance = elastance_end;
        CirculationStep {
            mitral_volume,
            aortic_volume,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_in_clinical_units() {
        let p = CirculationParameters::default();
        assert!((p.initial_volume / ML - 122.5).abs() < 1e-9);
        assert!((p.e_max * ML / MMHG - 2.3).abs() < 1e-12);
        // At rest with E = Emin the chamber is exactly at P_LA: no flow.
        let s = CirculationState::new(&p);
        assert!((s.p_lv(&p) - p.p_la).abs() < 1e-9);
        let (q_mv, q_av) = s.flows(&p);
        assert!(q_mv.abs() < 1e-12 && q_av == 0.0);
    }

    #[test]
    fn windkessel_decays_with_rp_c_when_the_valve_is_shut() {
        let p = CirculationParameters::default();
        let mut s = CirculationState::new(&p);
        for _ in 0..10_000 {
            s.step(&p, 1e-4, p.e_min);
        }
        // τ = R_p C = 2 s.
        let expected = p.initial_p_c * (-1.0f64 / 2.0).exp();
        assert!(
            (s.p_c - expected).abs() / expected < 1e-9,
            "{} {expected}",
            s.p_c
        );
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let p = CirculationParameters {
            e_max: -1.0,
            ..CirculationParameters::default()
        };
        match p.validate() {
            Err(HeartError::InvalidParameter { field, .. }) => {
                assert_eq!(field, "circulation.e_max")
            }
            other => panic!("{other:?}"),
        }
    }
}
