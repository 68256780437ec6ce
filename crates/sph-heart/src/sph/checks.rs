//! What the coupled run measures and writes: the 1 ms samples
//! ([`SphSample`]), the fluid region for the leak count, the reported
//! pressures, the running figures of docs/heart.md §7, the time series as CSV
//! and the SPH checks as [`Check`](crate::validation::Check) rows.

use std::fmt::Write as _;

use glam::DVec2;
use sph_solver::FluidScheme;
use sph_solver::boundary::geometry::polygon_contains_f64;

use super::{HeartSimulation, SphParameters};
use crate::error::HeartError;
use crate::model::HeartParameters;
use crate::units::{to_ml, to_mmhg};

/// One row of the coupled time series (every 1 ms).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SphSample {
    /// Time since the model started (s).
    pub time: f64,
    /// SA membrane variable v.
    pub v_sa: f64,
    /// Mean activation e.
    pub activation: f64,
    /// 0-D volume (m³).
    pub volume: f64,
    /// Prescribed cavity area (m²), the wall polygon's.
    pub area: f64,
    /// SPH chamber area `N_chamber dx²` (m²).
    pub sph_area: f64,
    /// LV pressure of the 0-D model (Pa).
    pub p_lv: f64,
    /// Aortic pressure (Pa).
    pub p_ao: f64,
    /// Mitral and aortic flows (m³/s).
    pub flows: (f64, f64),
    /// Valve states (mitral, aortic).
    pub open: (bool, bool),
    /// Fluid particles in total.
    pub particles: usize,
    /// Fluid particles below the valve plane.
    pub chamber_particles: usize,
    /// Particles created and removed so far.
    pub created: u64,
    /// Particles removed so far.
    pub removed: u64,
    /// Kinetic energy (J per metre of depth).
    pub kinetic_energy: f64,
    /// Largest compression max(ρ/ρ0) − 1 of the last step.
    pub max_density_error: f64,
    /// Mean SPH pressure of the chamber particles (Pa).
    pub mean_pressure: f64,
    /// Fluid particles outside the chamber + stubs polygon (leaks; 0).
    pub outside: usize,
}

impl HeartSimulation {
    pub(super) fn record_sample(&mut self, max_density_error: f64) {
        let dx = self.sph.particle_spacing;
        let particles = self.solver.particles();
        let positions = particles.positions();
        let pressures = particles.pressures();
        let mut chamber = 0usize;
        let mut pressure_sum = 0.0;
        for (p, pressure) in positions.iter().zip(pressures) {
            if p.y < 0.0 {
                chamber += 1;
                pressure_sum += f64::from(*pressure);
            }
        }
        let container = self.container_polygon();
        let outside = positions
            .iter()
            .filter(|p| !polygon_contains_f64(&container, p.as_dvec2()))
            .count();
        let c = self.model.parameters().circulation;
        let state = self.model.state();
        let counters = self.solver.counters();
        let (kinetic, _) = self.solver.energies();
        self.samples.push(SphSample {
            time: self.model.time(),
            v_sa: self.model.electro().sa_v(),
            activation: self.model.electro().mean_activation(),
            volume: state.volume,
            area: self.shape.area,
            sph_area: chamber as f64 * dx * dx,
            p_lv: state.p_lv(&c),
            p_ao: state.p_ao(&c),
            flows: self.model.last_flows(),
            open: self.model.valves_open(),
            particles: positions.len(),
            chamber_particles: chamber,
            created: counters.created,
            removed: counters.removed,
            kinetic_energy: kinetic,
            max_density_error,
            mean_pressure: if chamber > 0 {
                pressure_sum / chamber as f64
            } else {
                0.0
            },
            outside,
        });
        while self.next_sample <= self.model.time() + 1e-12 {
            self.next_sample += self.model.parameters().timing.sample_interval;
        }
    }

    /// The fluid region: chamber (below the current wall) and both stubs,
    /// as one polygon (m): the ventricle from hinge to hinge, then the valve
    /// plane with its stubs and rounded lips back from right to left.
    pub fn container_polygon(&self) -> Vec<DVec2> {
        let walls = self.solver.boundaries().walls();
        let mut polygon: Vec<DVec2> = walls[self.handles.ventricle]
            .vertices()
            .iter()
            .map(|v| v.as_dvec2())
            .collect();
        let plane = walls[self.handles.valve_plane].vertices();
        // Without the ends at ±(w + 2 dx), beyond the hinges.
        polygon.extend(plane[1..plane.len() - 1].iter().rev().map(|v| v.as_dvec2()));
        polygon
    }

    /// Reported pressure per particle (Pa): `P_LV(t) + p_SPH − mean(p_SPH)`,
    /// the mean over the chamber particles (the SPH pressure is only the
    /// dynamic part).
    pub fn reported_pressures(&self) -> Vec<f64> {
        let particles = self.solver.particles();
        let mean = self.samples.last().map_or(0.0, |s| s.mean_pressure);
        let p_lv = self.model.p_lv();
        particles
            .pressures()
            .iter()
            .map(|p| p_lv + f64::from(*p) - mean)
            .collect()
    }

    /// The `q`-quantile (0–1) of the per-step largest compression (0 before
    /// the first step).
    pub fn density_error_quantile(&self, q: f64) -> f64 {
        let mut sorted = self.step_density_errors.clone();
        if sorted.is_empty() {
            return 0.0;
        }
        sorted.sort_by(f32::total_cmp);
        let k = ((q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64).round()) as usize;
        f64::from(sorted[k])
    }

    /// Particles that entered or left a plug while its valve was shut (0).
    pub fn closed_port_crossings(&self) -> usize {
        self.closed_port_crossings
    }

    /// Smallest hinge-to-port distance so far (m).
    pub fn min_hinge_clearance(&self) -> f64 {
        self.min_hinge_clearance
    }

    /// Whether a hinge came closer than 1.5 dx to a port edge (the guard of docs/heart.md §4).
    pub fn hinge_guard_violated(&self) -> bool {
        self.min_hinge_clearance < 1.5 * self.sph.particle_spacing
    }

    /// Worst area tracking error `|N dx² − offset − A|/A` over the samples.
    pub fn worst_area_tracking(&self) -> f64 {
        self.samples
            .iter()
            .map(|s| (s.sph_area - self.fill_offset - s.area).abs() / s.area)
            .fold(0.0, f64::max)
    }

    /// Largest number of particles outside the fluid region in any sample.
    pub fn worst_leak(&self) -> usize {
        self.samples.iter().map(|s| s.outside).max().unwrap_or(0)
    }

    /// The coupled time series as CSV: `t_s, v_sa, e, volume_ml, area_cm2,
    /// sph_area_cm2, p_lv_mmhg, p_ao_mmhg, q_mv_ml_s, q_av_ml_s, mitral_open,
    /// aortic_open, particles, chamber_particles, created, removed,
    /// kinetic_energy_j_per_m, max_density_error, leaks`.
    pub fn timeseries_csv(&self) -> String {
        let mut out = String::from(
            "t_s,v_sa,e,volume_ml,area_cm2,sph_area_cm2,p_lv_mmhg,p_ao_mmhg,q_mv_ml_s,q_av_ml_s,mitral_open,aortic_open,particles,chamber_particles,created,removed,kinetic_energy_j_per_m,max_density_error,leaks\n",
        );
        for s in &self.samples {
            let _ = writeln!(
                out,
                "{:.4},{:.5},{:.5},{:.4},{:.4},{:.4},{:.4},{:.4},{:.3},{:.3},{},{},{},{},{},{},{:.4e},{:.4e},{}",
                s.time,
                s.v_sa,
                s.activation,
                to_ml(s.volume),
                s.area * 1e4,
                s.sph_area * 1e4,
                to_mmhg(s.p_lv),
                to_mmhg(s.p_ao),
                to_ml(s.flows.0),
                to_ml(s.flows.1),
                u8::from(s.open.0),
                u8::from(s.open.1),
                s.particles,
                s.chamber_particles,
                s.created,
                s.removed,
                s.kinetic_energy,
                s.max_density_error,
                s.outside
            );
        }
        out
    }

    /// The beats completed since the SPH started, as CSV ([`crate::model::beats_csv`]).
    pub fn beats_csv(&self) -> String {
        crate::model::beats_csv(self.beats())
    }
}

/// The SPH checks of docs/heart.md §7 on a run of the default heart with
/// its blood under `scheme`: `duration` seconds starting `start_offset`
/// seconds after an SA upstroke, at spacing `particle_spacing` (m) with the
/// default h/dx and c0. Leaks, exact bookkeeping, shut-port crossings, area
/// tracking (2 %) and density error (the scheme's [`density_target`]: 3 %
/// WCSPH, 1 % DFSPH), each as a [`Check`](crate::validation::Check), plus
/// two reported rows ([`REPORT`]): the steps whose density error reaches 3 %
/// and its 99th percentile. A run that fails is one failed check.
pub fn sph_checks(
    scheme: FluidScheme,
    particle_spacing: f64,
    start_offset: f64,
    duration: f64,
) -> Vec<crate::validation::Check> {
    match sph_run_with(scheme, particle_spacing, start_offset, duration) {
        Ok(sim) => checks_of(&sim, start_offset, duration),
        Err(e) => vec![crate::validation::Check {
            name: format!("SPH run ({e})"),
            value: f64::NAN,
            reference: "completes".into(),
            passed: false,
        }],
    }
}

/// The run behind [`sph_checks`]: the default heart at `particle_spacing`
/// (m), `duration` seconds from `start_offset` seconds after an SA upstroke.
pub fn sph_run(
    particle_spacing: f64,
    start_offset: f64,
    duration: f64,
) -> Result<HeartSimulation, HeartError> {
    sph_run_with(FluidScheme::Wcsph, particle_spacing, start_offset, duration)
}

/// [`sph_run`] with the blood under `scheme`.
pub fn sph_run_with(
    scheme: FluidScheme,
    particle_spacing: f64,
    start_offset: f64,
    duration: f64,
) -> Result<HeartSimulation, HeartError> {
    let sph = SphParameters {
        particle_spacing,
        start_offset,
        scheme,
        ..SphParameters::default()
    };
    let mut sim = HeartSimulation::new(HeartParameters::default(), sph)?;
    sim.run_for(duration)?;
    Ok(sim)
}

/// The checks of [`sph_checks`] on a finished run (`start_offset` and
/// `duration` only label them).
pub fn checks_of(
    sim: &HeartSimulation,
    start_offset: f64,
    duration: f64,
) -> Vec<crate::validation::Check> {
    use crate::validation::Check;
    let particle_spacing = sim.sph_parameters().particle_spacing;
    let label = format!(
        "dx {:.2} mm, t0 + {:.0} ms, {:.0} ms",
        particle_spacing * 1e3,
        start_offset * 1e3,
        duration * 1e3
    );
    let leaks = sim.worst_leak();
    let tracking = sim.worst_area_tracking();
    let density = sim.max_density_error();
    let target = density_target(sim.sph_parameters().scheme);
    vec![
        Check {
            name: format!("SPH particles outside chamber + stubs ({label})"),
            value: leaks as f64,
            reference: "0".into(),
            passed: leaks == 0,
        },
        Check {
            name: format!("SPH bookkeeping N = N0 + created − removed ({label})"),
            value: f64::from(u8::from(sim.bookkeeping_exact())),
            reference: "exact every step".into(),
            passed: sim.bookkeeping_exact(),
        },
        Check {
            name: format!("SPH chamber area tracking ({label})"),
            value: tracking,
            reference: "≤ 0.02 (offset-corrected N dx² vs polygon)".into(),
            passed: tracking <= 0.02,
        },
        Check {
            name: format!("SPH particles crossing a shut port ({label})"),
            value: sim.closed_port_crossings() as f64,
            reference: "0".into(),
            passed: sim.closed_port_crossings() == 0,
        },
        Check {
            name: format!("SPH max density error ({label})"),
            value: density,
            reference: format!("< {target}"),
            passed: density < target,
        },
        Check {
            name: format!("SPH steps whose largest density error is ≥ 0.03 ({label})"),
            value: sim
                .step_density_errors()
                .iter()
                .filter(|e| **e >= 0.03)
                .count() as f64,
            reference: format!("{REPORT} (of {} steps)", sim.step_density_errors().len()),
            passed: true,
        },
        Check {
            name: format!("SPH per-step largest density error, 99th percentile ({label})"),
            value: sim.density_error_quantile(0.99),
            reference: REPORT.into(),
            passed: true,
        },
    ]
}

/// The largest density error one SPH beat may reach under `scheme`
/// (docs/heart.md §7): 3 % for the weakly compressible blood, 1 % for the
/// divergence-free one, whose pressure solve keeps the density at the
/// tolerance it is given.
pub fn density_target(scheme: FluidScheme) -> f64 {
    match scheme {
        FluidScheme::Wcsph => 0.03,
        FluidScheme::Dfsph => 0.01,
    }
}

/// The reference of a [`Check`](crate::validation::Check) that is reported,
/// not judged (its `passed` is always true).
pub const REPORT: &str = "report";
