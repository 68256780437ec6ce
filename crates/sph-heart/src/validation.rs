//! The checks of docs/heart.md §7 as data ([`Check`]), so that `cargo test` runs
//! a short version and a validation runner (`cargo xtask validate`) can run
//! long ones and print the table: [`fhn_checks`], [`heart_checks`],
//! [`validation_checks`].

use crate::fhn::{
    FhnIntegrator, FhnParameters, Oscillator, kick_threshold, pulse_speed, spikes_after_kick,
};
use crate::model::{HeartModel, HeartParameters};

/// One check: a measured value against its reference and tolerance.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// The measured value (units in the name).
    pub value: f64,
    /// The reference or bound, in words (e.g. `39.474415 ± 1e-4 rel`).
    pub reference: String,
    /// Whether the check passed.
    pub passed: bool,
}

impl Check {
    fn relative(name: &str, value: f64, reference: f64, tolerance: f64) -> Self {
        let error = (value - reference).abs() / reference.abs();
        Self {
            name: name.into(),
            value,
            reference: format!("{reference} ± {tolerance:.0e} rel (error {error:.1e})"),
            passed: error <= tolerance,
        }
    }

    fn condition(name: &str, value: f64, reference: &str, passed: bool) -> Self {
        Self {
            name: name.into(),
            value,
            reference: reference.into(),
            passed,
        }
    }
}

/// The FHN reference numbers of docs/heart.md §1.
pub fn fhn_checks() -> Vec<Check> {
    let p = FhnParameters::default();
    let period = |current: f64, dt: f64, integrator| {
        Oscillator::period(p, current, dt, integrator, 300.0, 1200.0).unwrap_or(f64::NAN)
    };
    let mut checks = vec![
        Check::relative(
            "T(0.5), RK4 dt 0.5",
            period(0.5, 0.5, FhnIntegrator::Rk4),
            39.474415,
            1e-4,
        ),
        Check::relative(
            "T(0.5), Euler dt 0.1",
            period(0.5, 0.1, FhnIntegrator::Euler),
            39.474415,
            5e-3,
        ),
    ];
    for (current, reference) in [
        (0.4, 42.4434),
        (0.6, 37.8920),
        (0.8, 36.5180),
        (0.35, 45.6105),
        (1.40, 45.6105),
    ] {
        checks.push(Check::relative(
            &format!("T({current}), RK4 dt 0.05"),
            period(current, 0.05, FhnIntegrator::Rk4),
            reference,
            1e-5,
        ));
    }
    let (v, w) = p.rest_state(0.0);
    checks.push(Check::condition(
        "rest v*",
        v,
        "−1.199408 ± 1e-6",
        (v + 1.199408).abs() < 1e-6,
    ));
    checks.push(Check::condition(
        "rest w*",
        w,
        "−0.624260 ± 1e-6",
        (w + 0.624260).abs() < 1e-6,
    ));
    let (low, high) = p.hopf_points();
    checks.push(Check::condition(
        "Hopf I_low",
        low,
        "0.331281 ± 1e-6",
        (low - 0.331281).abs() < 1e-6,
    ));
    checks.push(Check::condition(
        "Hopf I_high",
        high,
        "1.418719 ± 1e-6",
        (high - 1.418719).abs() < 1e-6,
    ));
    let inside = Oscillator::period(p, low + 2e-3, 0.05, FhnIntegrator::Rk4, 600.0, 600.0);
    checks.push(Check::condition(
        "period just inside the Hopf point (I_low + 0.002)",
        inside.unwrap_or(f64::NAN),
        "oscillates",
        inside.is_some(),
    ));
    let mut cell = Oscillator::from_rest(p, 0.30);
    let late = cell
        .upward_crossings(1000.0, 0.05, FhnIntegrator::Rk4)
        .iter()
        .filter(|t| **t > 200.0)
        .count();
    checks.push(Check::condition(
        "upstrokes after t = 200 at I = 0.30",
        late as f64,
        "0 (no oscillation)",
        late == 0,
    ));
    let threshold = 0.55547;
    let below = spikes_after_kick(p, 0.98 * threshold, 0.01);
    let above = spikes_after_kick(p, 1.02 * threshold, 0.01);
    checks.push(Check::condition(
        "spike after kick 0.98 × 0.55547",
        f64::from(u8::from(below)),
        "no spike",
        !below,
    ));
    checks.push(Check::condition(
        "spike after kick 1.02 × 0.55547",
        f64::from(u8::from(above)),
        "spike",
        above,
    ));
    checks.push(Check::relative(
        "kick threshold (bisection)",
        kick_threshold(p, 0.01, 1e-6),
        threshold,
        1e-4,
    ));
    let coarse = pulse_speed(0.5, 1.0, 60.0, 0.01, FhnIntegrator::Rk4);
    let fine = pulse_speed(0.25, 1.0, 60.0, 0.005, FhnIntegrator::Rk4);
    let scaled = pulse_speed(0.5, 4.0, 120.0, 0.005, FhnIntegrator::Rk4);
    let speed = |m: Option<crate::fhn::PulseMeasurement>| m.map_or(f64::NAN, |m| m.speed);
    checks.push(Check::relative(
        "cable speed ds 0.5",
        speed(coarse),
        0.80428,
        1e-4,
    ));
    checks.push(Check::relative(
        "cable speed ds 0.25",
        speed(fine),
        0.80992,
        1e-4,
    ));
    checks.push(Check::relative(
        "cable speed continuum (Richardson)",
        (4.0 * speed(fine) - speed(coarse)) / 3.0,
        0.8118,
        1e-4,
    ));
    checks.push(Check::relative(
        "c(D = 4, ds 0.5)/c(D = 1, ds 0.25) (∝ √D)",
        speed(scaled) / speed(fine),
        2.0,
        1e-9,
    ));
    checks.push(Check::relative(
        "solitary pulse duration (v > 0)",
        fine.map_or(f64::NAN, |m| m.duration),
        8.93,
        1e-3,
    ));
    checks
}

/// The 0-D + cable checks of docs/heart.md §7 over `beats` beats (≥ 10 for the
/// 1:1 capture check; about 15 ms of CPU per beat).
pub fn heart_checks(beats: usize) -> Vec<Check> {
    let mut checks = Vec::new();
    let mut model = match HeartModel::new(HeartParameters::default()) {
        Ok(model) => model,
        Err(e) => {
            checks.push(Check::condition(
                &format!("model builds: {e}"),
                f64::NAN,
                "Ok",
                false,
            ));
            return checks;
        }
    };
    model.run_beats(beats);
    let b = model.beats();
    let worst = |f: &dyn Fn(&crate::model::BeatMetrics) -> f64| b.iter().map(f).fold(0.0, f64::max);
    let hr_error = worst(&|m| (m.hr_bpm - 75.0).abs() / 75.0);
    checks.push(Check::condition(
        "HR worst relative error",
        hr_error,
        "≤ 1e-3 (75 bpm ± 0.1 %)",
        hr_error <= 1e-3,
    ));
    let captured = b.iter().all(|m| m.activations.iter().all(|c| *c == 1));
    checks.push(Check::condition(
        &format!("1:1 capture of every wall node over {} beats", b.len()),
        b.len() as f64,
        "every node activates once per beat, ≥ 10 beats",
        captured && b.len() >= 10,
    ));
    if let Some(last) = b.last() {
        let t = &last.activation_ms;
        let n = t.len();
        let apex_right = n / 2;
        let monotone = (apex_right + 1..n).all(|k| t[k] > t[k - 1])
            && (0..n.div_ceil(2) - 1).all(|k| t[k] > t[k + 1]);
        checks.push(Check::condition(
            "activation time increases away from the apex",
            t[0] - t[apex_right],
            "strictly monotone on both sides",
            monotone,
        ));
        let asymmetry = (0..n)
            .map(|k| (t[k] - t[n - 1 - k]).abs())
            .fold(0.0, f64::max);
        checks.push(Check::condition(
            "left–right activation asymmetry (ms)",
            asymmetry,
            "≤ 1e-9 ms",
            asymmetry <= 1e-9,
        ));
    }
    let settled: Vec<_> = b.iter().skip(4).collect();
    let ef_low = settled.iter().map(|m| m.ef).fold(f64::INFINITY, f64::min);
    let ef_high = settled.iter().map(|m| m.ef).fold(0.0, f64::max);
    checks.push(Check::condition(
        "EF lowest (beats ≥ 5)",
        ef_low,
        "in [0.50, 0.70]",
        (0.5..=0.7).contains(&ef_low),
    ));
    checks.push(Check::condition(
        "EF highest (beats ≥ 5)",
        ef_high,
        "in [0.50, 0.70]",
        (0.5..=0.7).contains(&ef_high),
    ));
    let both = b.iter().map(|m| m.both_open_steps).sum::<usize>();
    checks.push(Check::condition(
        "steps with both valves open",
        both as f64,
        "0",
        both == 0,
    ));
    let balance = worst(&|m| m.mass_balance_error_ml());
    checks.push(Check::condition(
        "per-beat mass balance error (mL)",
        balance,
        "≤ 0.1 mL",
        balance <= 0.1,
    ));
    let drift = b
        .windows(2)
        .skip(4)
        .map(|w| (w[1].edv_ml - w[0].edv_ml).abs())
        .fold(0.0, f64::max);
    checks.push(Check::condition(
        "EDV change beat to beat after beat 5 (mL)",
        drift,
        "< 0.5 mL",
        drift < 0.5 && b.len() > 5,
    ));
    checks
}

/// All checks: [`fhn_checks`] and [`heart_checks`] over `beats` beats.
pub fn validation_checks(beats: usize) -> Vec<Check> {
    let mut checks = fhn_checks();
    checks.extend(heart_checks(beats));
    checks
}

/// The checks as a plain-text table (`ok`/`FAIL`, name, value, reference).
pub fn checks_table(checks: &[Check]) -> String {
    checks
        .iter()
        .map(|c| {
            format!(
                "{:4}  {:<58} {:>14.6}  {}\n",
                if c.passed { "ok" } else { "FAIL" },
                c.name,
                c.value,
                c.reference
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heart_checks_pass_over_twelve_beats() {
        let checks = heart_checks(12);
        let table = checks_table(&checks);
        println!("{table}");
        assert!(checks.iter().all(|c| c.passed), "\n{table}");
        assert!(checks.len() >= 9);
    }

    #[test]
    fn fhn_checks_pass() {
        let checks = fhn_checks();
        let table = checks_table(&checks);
        println!("{table}");
        assert!(checks.iter().all(|c| c.passed), "\n{table}");
    }
}
