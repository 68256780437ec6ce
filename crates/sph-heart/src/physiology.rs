//! The heart in a cardiologist's units (docs/heart.md §11): heart rate (bpm),
//! circulation (mmHg, mL, mmHg·s/mL, mL/mmHg), excitation (FHN a, b, ε,
//! conduction velocity in m/s, tension time constants in ms) and chamber
//! size (mm), each with the range the model is known to handle
//! ([`Physiology::ranges`]), turned into the SI [`HeartParameters`] by
//! [`Physiology::parameters`].
//!
//! The defaults are today's model: `Physiology::default().parameters()` is
//! bit for bit [`HeartParameters::default`] (test below), because every
//! conversion is the expression the SI defaults are written with.

use crate::circulation::CirculationParameters;
use crate::electro::{ElectroParameters, TensionLaw};
use crate::error::{HeartError, invalid};
use crate::fhn::FhnParameters;
use crate::geometry::GeometryParameters;
use crate::model::{HeartModel, HeartParameters};
use crate::units::{FHN_LENGTH_UNIT, ML, MMHG};

/// Default heart rate (bpm): the SA node at I = 0.5 with the default FHN time unit.
pub const DEFAULT_RATE: f64 = 75.0;

/// Default wall conduction velocity (m/s), docs/heart.md §1.
pub const DEFAULT_CONDUCTION_VELOCITY: f64 = 0.5;

/// The circulation in clinical units (docs/heart.md §3).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Circulation {
    /// End-systolic (maximal) elastance Emax (mmHg/mL). Default 2.3.
    pub emax: f64,
    /// Diastolic (minimal) elastance Emin (mmHg/mL). Default 0.08.
    pub emin: f64,
    /// Unstressed volume V0 (mL). Default 10.
    pub v0: f64,
    /// Left atrial pressure P_LA (mmHg). Default 9.
    pub p_la: f64,
    /// Mitral valve resistance R_mv (mmHg·s/mL). Default 0.005.
    pub r_mv: f64,
    /// Aortic valve resistance R_av (mmHg·s/mL). Default 0.005.
    pub r_av: f64,
    /// Characteristic impedance of the aorta Z_c (mmHg·s/mL). Default 0.05.
    pub z_c: f64,
    /// Peripheral resistance R_p (mmHg·s/mL). Default 1.0.
    pub r_p: f64,
    /// Arterial compliance C (mL/mmHg). Default 2.0.
    pub compliance: f64,
}

impl Default for Circulation {
    fn default() -> Self {
        Self {
            emax: 2.3,
            emin: 0.08,
            v0: 10.0,
            p_la: 9.0,
            r_mv: 0.005,
            r_av: 0.005,
            z_c: 0.05,
            r_p: 1.0,
            compliance: 2.0,
        }
    }
}

impl Circulation {
    /// The SI parameters; the run starts at rest at atrial pressure,
    /// `V = V0 + P_LA/Emin`, and at P_c = 80 mmHg.
    pub fn parameters(&self) -> CirculationParameters {
        let elastance = MMHG / ML;
        let resistance = MMHG / ML;
        let (e_min, v0, p_la) = (self.emin * elastance, self.v0 * ML, self.p_la * MMHG);
        CirculationParameters {
            e_max: self.emax * elastance,
            e_min,
            v0,
            p_la,
            r_mv: self.r_mv * resistance,
            r_av: self.r_av * resistance,
            z_c: self.z_c * resistance,
            r_p: self.r_p * resistance,
            compliance: self.compliance * ML / MMHG,
            initial_volume: v0 + p_la / e_min,
            initial_p_c: 80.0 * MMHG,
        }
    }
}

/// Excitation and active tension (docs/heart.md §1–2).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Electro {
    /// FHN a of every cell (dimensionless). Default 0.7.
    pub a: f64,
    /// FHN b (dimensionless). Default 0.8.
    pub b: f64,
    /// FHN ε, the recovery rate (dimensionless). Default 0.08.
    pub epsilon: f64,
    /// Conduction velocity along the wall (m/s) at the default a, b, ε. Default 0.5.
    pub conduction_velocity: f64,
    /// First tension stage τ1 (ms). Default 30.
    pub tau1: f64,
    /// Second tension stage τ2 (ms). Default 30.
    pub tau2: f64,
}

impl Default for Electro {
    fn default() -> Self {
        Self {
            a: 0.7,
            b: 0.8,
            epsilon: 0.08,
            conduction_velocity: DEFAULT_CONDUCTION_VELOCITY,
            tau1: 30.0,
            tau2: 30.0,
        }
    }
}

impl Electro {
    /// The SI parameters beating at `rate` bpm ([`ElectroParameters::at_rate`]).
    pub fn parameters(&self, rate: f64) -> Result<ElectroParameters, HeartError> {
        let defaults = ElectroParameters::default();
        ElectroParameters {
            fhn: FhnParameters {
                a: self.a,
                b: self.b,
                epsilon: self.epsilon,
            },
            length_unit: FHN_LENGTH_UNIT * (self.conduction_velocity / DEFAULT_CONDUCTION_VELOCITY),
            tension: TensionLaw::LowPass {
                tau1: self.tau1 / 1000.0,
                tau2: self.tau2 / 1000.0,
            },
            ..defaults
        }
        .at_rate(rate)
    }
}

/// The chamber at end-diastole (docs/heart.md §4), in mm. The valve plane
/// spans the chamber's width; the ports stay where they are.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Geometry {
    /// Base-to-apex length a_ED (mm). Default 80.
    pub length: f64,
    /// Internal diameter at the base 2 b_ED (mm). Default 54.
    pub diameter: f64,
}

impl Default for Geometry {
    fn default() -> Self {
        Self {
            length: 80.0,
            diameter: 54.0,
        }
    }
}

impl Geometry {
    /// The SI parameters (the other fields at their defaults; the valve plane
    /// half-width equals b_ED).
    pub fn parameters(&self) -> GeometryParameters {
        let short_axis = self.diameter / 2000.0;
        GeometryParameters {
            long_axis: self.length / 1000.0,
            short_axis,
            valve_plane_half_width: short_axis,
            ..GeometryParameters::default()
        }
    }
}

/// One checked field: its path under `[heart]`, value, range and unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Dotted path under the scene's `[heart]` table, e.g. `circulation.emax`.
    pub path: &'static str,
    /// The value given.
    pub value: f64,
    /// Smallest allowed value.
    pub lo: f64,
    /// Largest allowed value.
    pub hi: f64,
    /// Its unit, as the docs write it.
    pub unit: &'static str,
}

/// Rate, circulation, excitation and chamber of the heart, in clinical units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physiology {
    /// Heart rate (bpm). Default 75 ([`DEFAULT_RATE`]).
    pub rate: f64,
    /// The circulation.
    pub circulation: Circulation,
    /// Excitation and tension.
    pub electro: Electro,
    /// The chamber.
    pub geometry: Geometry,
}

/// Ratio of the resting filled volume `V0 + P_LA/Emin` to the chamber's
/// end-diastolic volume `(2/3)π a b²` above which the wall would have to
/// widen past the valve plane (1.003 by default).
pub const MAX_FILL_RATIO: f64 = 1.02;

/// Beats of the 0-D model run by [`Physiology::check_model`].
pub const CHECK_BEATS: usize = 6;

/// Smallest distance (m) of a hinge from a port edge that
/// [`Physiology::check_model`] accepts (the default heart keeps 2.6 mm).
pub const MIN_HINGE_CLEARANCE: f64 = 1e-3;

/// Smallest ejection fraction [`Physiology::check_model`] accepts.
pub const MIN_EJECTION_FRACTION: f64 = 0.15;

impl Physiology {
    /// The default heart at `rate` bpm.
    pub fn at_rate(rate: f64) -> Self {
        Self {
            rate,
            ..Self::default()
        }
    }

    /// Every field with its allowed range (docs/heart.md §11).
    pub fn ranges(&self) -> Vec<Bound> {
        let (c, e, g) = (&self.circulation, &self.electro, &self.geometry);
        let b = |path, value, lo, hi, unit| Bound {
            path,
            value,
            lo,
            hi,
            unit,
        };
        let resistance = "mmHg·s/mL";
        vec![
            b("rate", self.rate, 50.0, 150.0, "bpm"),
            b("circulation.emax", c.emax, 1.0, 3.5, "mmHg/mL"),
            b("circulation.emin", c.emin, 0.05, 0.15, "mmHg/mL"),
            b("circulation.v0", c.v0, 5.0, 20.0, "mL"),
            b("circulation.p_la", c.p_la, 5.0, 15.0, "mmHg"),
            b("circulation.r_mv", c.r_mv, 0.002, 0.05, resistance),
            b("circulation.r_av", c.r_av, 0.002, 0.05, resistance),
            b("circulation.z_c", c.z_c, 0.02, 0.1, resistance),
            b("circulation.r_p", c.r_p, 0.6, 2.0, resistance),
            b("circulation.compliance", c.compliance, 1.0, 3.0, "mL/mmHg"),
            b("electro.a", e.a, 0.6, 0.8, "(FHN)"),
            b("electro.b", e.b, 0.7, 0.9, "(FHN)"),
            b("electro.epsilon", e.epsilon, 0.06, 0.1, "(FHN)"),
            b(
                "electro.conduction_velocity",
                e.conduction_velocity,
                0.4,
                1.0,
                "m/s",
            ),
            b("electro.tau1", e.tau1, 15.0, 60.0, "ms"),
            b("electro.tau2", e.tau2, 15.0, 60.0, "ms"),
            b("geometry.length", g.length, 70.0, 90.0, "mm"),
            b("geometry.diameter", g.diameter, 50.0, 60.0, "mm"),
        ]
    }

    /// The first field outside its range, else the joint condition: the
    /// resting filled volume must fit the chamber ([`MAX_FILL_RATIO`]).
    pub fn validate(&self) -> Result<(), HeartError> {
        for bound in self.ranges() {
            if !(bound.value.is_finite() && (bound.lo..=bound.hi).contains(&bound.value)) {
                return Err(invalid(
                    bound.path,
                    bound.value,
                    format!(
                        "{} ≤ {} ≤ {} {}",
                        bound.lo, bound.path, bound.hi, bound.unit
                    ),
                ));
            }
        }
        let c = &self.circulation;
        let fill = c.v0 + c.p_la / c.emin;
        let chamber = self.geometry.parameters().end_diastolic_volume() / ML;
        if fill > MAX_FILL_RATIO * chamber {
            return Err(invalid(
                "circulation.p_la",
                c.p_la,
                format!(
                    "a resting filled volume V0 + P_LA/Emin = {fill:.1} mL at most {MAX_FILL_RATIO} × the chamber's (2/3)π a b² = {chamber:.1} mL: lower `heart.circulation.p_la` or `.v0`, raise `.emin`, or enlarge `heart.geometry.length` or `.diameter`"
                ),
            ));
        }
        Ok(())
    }

    /// Runs the 0-D + cable model for [`CHECK_BEATS`] beats and checks what
    /// the ranges alone cannot: every wall node follows the SA node 1:1, the
    /// hinges stay [`MIN_HINGE_CLEARANCE`] clear of the port edges at
    /// end-systole (the wall model shrinks the chamber from its end-diastolic
    /// shape, so a heart that empties far below its geometry's volume drives
    /// its hinges into the ports), and the ejection fraction of the last beat
    /// is at least [`MIN_EJECTION_FRACTION`]. The message says which failed.
    pub fn check_model(&self) -> Result<(), String> {
        let parameters = self.parameters().map_err(|e| e.to_string())?;
        let mut model = HeartModel::new(parameters).map_err(|e| e.to_string())?;
        model.run_beats(CHECK_BEATS);
        let beats = &model.beats()[1..];
        if let Some(beat) = beats
            .iter()
            .find(|b| b.activations.iter().any(|count| *count != 1))
        {
            return Err(format!(
                "at {} bpm the wall does not follow the SA node 1:1 (beat {}): lower `heart.rate` or change `heart.electro`",
                self.rate, beat.index
            ));
        }
        let g = parameters.geometry;
        let clearance = beats
            .iter()
            .map(|b| {
                let hinge = g.short_axis * b.min_beta;
                (hinge + g.mitral_port[0]).min(hinge - g.aortic_port[1])
            })
            .fold(f64::INFINITY, f64::min);
        if clearance < MIN_HINGE_CLEARANCE {
            return Err(format!(
                "the chamber empties so far below its end-diastolic shape ({:.1} mL, `heart.geometry`) that its hinges come {:.2} mm from the valve ports at end-systole (at least {} mm needed): the circulation fills it too little (raise `heart.circulation.p_la`, lower `heart.circulation.emin` or `heart.circulation.r_mv`) or empties it too far (lower `heart.circulation.emax`, raise `heart.circulation.r_p`), or make `heart.geometry.diameter` smaller",
                g.end_diastolic_volume() / ML,
                clearance * 1e3,
                MIN_HINGE_CLEARANCE * 1e3
            ));
        }
        let ef = beats.last().map_or(0.0, |b| b.ef);
        if ef < MIN_EJECTION_FRACTION {
            return Err(format!(
                "the ventricle barely ejects (EF {ef:.3} < {MIN_EJECTION_FRACTION}): at {} bpm the tension (`heart.electro.tau1`, `heart.electro.tau2`) or the conduction (`heart.electro.conduction_velocity`) leaves no time to relax and fill",
                self.rate
            ));
        }
        Ok(())
    }

    /// The checked SI parameters (model timing at its defaults).
    pub fn parameters(&self) -> Result<HeartParameters, HeartError> {
        self.validate()?;
        Ok(HeartParameters {
            electro: self.electro.parameters(self.rate)?,
            circulation: self.circulation.parameters(),
            geometry: self.geometry.parameters(),
            ..HeartParameters::default()
        })
    }
}

impl Default for Physiology {
    fn default() -> Self {
        Self {
            rate: DEFAULT_RATE,
            circulation: Circulation::default(),
            electro: Electro::default(),
            geometry: Geometry::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_physiology_is_the_default_model_bit_for_bit() {
        let p = Physiology::default().parameters().expect("valid");
        assert_eq!(p, HeartParameters::default());
        // PartialEq on f64 would accept −0 for 0; Debug prints every digit and the sign.
        assert_eq!(
            format!("{p:?}"),
            format!("{:?}", HeartParameters::default())
        );
        assert!(Physiology::default().check_model().is_ok());
    }

    #[test]
    fn out_of_range_values_name_the_field_the_value_and_the_range() {
        let mut p = Physiology::default();
        p.circulation.emax = -1.0;
        let e = p.parameters().expect_err("refused").to_string();
        assert!(
            e.contains("`circulation.emax` = -1")
                && e.contains("1 ≤ circulation.emax ≤ 3.5 mmHg/mL"),
            "{e}"
        );
        let mut p = Physiology::at_rate(200.0);
        assert!(p.validate().is_err());
        p.rate = 75.0;
        p.circulation.p_la = 14.0;
        let e = p.validate().expect_err("overfilled").to_string();
        assert!(e.contains("resting filled volume"), "{e}");
    }

    fn last_beat(physiology: Physiology) -> crate::model::BeatMetrics {
        let mut model = HeartModel::new(physiology.parameters().expect("valid")).expect("model");
        model.run_beats(8);
        model.beats().last().expect("eight beats").clone()
    }

    #[test]
    fn tachycardia_and_a_weak_ventricle_lower_ef_and_sv() {
        let normal = last_beat(Physiology::default());
        let fast = last_beat(Physiology::at_rate(120.0));
        let mut weak = Physiology::default();
        weak.circulation.emax *= 0.5;
        let weak = last_beat(weak);
        assert!((fast.hr_bpm - 120.0).abs() < 0.12, "{}", fast.hr_bpm);
        // Less filling time: smaller EDV, SV and EF; the output per minute
        // falls less than the stroke volume.
        assert!(
            fast.edv_ml < normal.edv_ml - 5.0,
            "{} {}",
            fast.edv_ml,
            normal.edv_ml
        );
        assert!(
            fast.sv_ml < 0.8 * normal.sv_ml,
            "{} {}",
            fast.sv_ml,
            normal.sv_ml
        );
        assert!(fast.ef < normal.ef - 0.1, "{} {}", fast.ef, normal.ef);
        assert!(fast.co_l_min > 0.9 * normal.co_l_min);
        // Half the contractility: the same filling, a larger ESV, smaller
        // SV, EF, pressures and stroke work.
        assert!((weak.edv_ml - normal.edv_ml).abs() < 2.0);
        assert!(weak.esv_ml > normal.esv_ml + 10.0);
        assert!(weak.sv_ml < 0.8 * normal.sv_ml && weak.ef < normal.ef - 0.1);
        assert!(weak.pao_sys_mmhg < normal.pao_sys_mmhg - 20.0);
        assert!(weak.stroke_work_mmhg_ml < 0.6 * normal.stroke_work_mmhg_ml);
        for physiology in [Physiology::at_rate(120.0), {
            let mut w = Physiology::default();
            w.circulation.emax = 1.15;
            w
        }] {
            assert_eq!(physiology.check_model(), Ok(()));
        }
    }

    #[test]
    fn the_model_check_refuses_hearts_the_wall_model_cannot_carry() {
        let mut p = Physiology::default();
        p.circulation.p_la = 5.0;
        let e = p.check_model().expect_err("hinges into the ports");
        assert!(e.contains("hinges"), "{e}");
        let mut p = Physiology::at_rate(150.0);
        p.electro.tau1 = 60.0;
        p.electro.tau2 = 60.0;
        let e = p.check_model().expect_err("no relaxation");
        assert!(e.contains("EF"), "{e}");
    }
}
