//! Unit conversions between the model's internal SI units, the
//! dimensionless FitzHugh–Nagumo units, and the clinical units of reports
//! (mL, mmHg, ms).

/// Period of the SA oscillator at I = 0.5 in FHN time units (docs/heart.md §1).
pub const SA_PERIOD_FHN: f64 = 39.474415;

/// One FHN time unit in seconds: `0.8 s / 39.474415` = 20.2663 ms, so that
/// the SA oscillator beats every 0.8 s (75 bpm).
pub const FHN_TIME_UNIT: f64 = 0.8 / SA_PERIOD_FHN;

/// One FHN length unit in metres (12.483 mm), so that the wall conduction
/// velocity (0.8118 FHN units at D = 1) is 0.5 m/s.
pub const FHN_LENGTH_UNIT: f64 = 0.012483;

/// One millimetre of mercury in pascals.
pub const MMHG: f64 = 133.322;

/// One millilitre in cubic metres.
pub const ML: f64 = 1e-6;

/// Pascals to mmHg.
#[inline]
pub fn to_mmhg(pressure: f64) -> f64 {
    pressure / MMHG
}

/// Cubic metres to mL.
#[inline]
pub fn to_ml(volume: f64) -> f64 {
    volume / ML
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fhn_units_match_the_design() {
        // 20.2663 ms and 0.5 m/s (docs/heart.md §1).
        assert!((FHN_TIME_UNIT * 1e3 - 20.2663).abs() < 1e-4);
        let velocity = 0.8118 * FHN_LENGTH_UNIT / FHN_TIME_UNIT;
        assert!((velocity - 0.5).abs() < 1e-3, "{velocity}");
    }
}
