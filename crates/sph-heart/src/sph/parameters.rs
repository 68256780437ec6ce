//! The SPH settings of the heart scene ([`SphParameters`]): spacing, blood,
//! sound speed, warm-up, fill clearance, port lips and kernel support, with
//! their checks and the largest time step they allow.

use glam::DVec2;
use sph_solver::FluidScheme;

use crate::error::{HeartError, invalid, positive};

/// SPH settings of the heart scene (SI).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SphParameters {
    /// Particle spacing dx (m). Default 1e-3 (about 3,400 chamber particles).
    pub particle_spacing: f64,
    /// Kinematic viscosity ν (m²/s). Default 2e-5 (physiological 3.3e-6 is
    /// Re ≈ 6000, too high for 2-D SPH).
    pub kinematic_viscosity: f64,
    /// Blood density ρ0 (kg/m³). Default 1060.
    pub rest_density: f64,
    /// Numerical sound speed c0 (m/s). Default 15: the ejection jet reaches
    /// about 2 m/s at the aortic lips, and at 10 m/s its density peaks were
    /// 1.5–2× higher (`docs/validation.md`).
    pub sound_speed: f64,
    /// Largest flow speed expected (m/s), for the time step. Default 1.5.
    pub expected_speed: f64,
    /// Gravity (m/s²). Default zero (2-D long-axis, supine).
    pub gravity: DVec2,
    /// Beats of the 0-D model run before the SPH starts (periodic steady
    /// state in about 5). Default 5.
    pub warmup_beats: usize,
    /// Time after the SA upstroke that ends the warm-up at which the SPH
    /// starts (s). Default 0.
    pub start_offset: f64,
    /// Smallest distance of initial particles from a wall, in dx. Default 0.4.
    pub fill_clearance: f64,
    /// Radius (m) of the rounded lips where the valve plane meets the outer
    /// stub walls (mitral x = −1.6 cm, aortic x = 1.5 cm). Default 1e-3
    /// (the hinges come within 2.6 mm of the ports at end-systole).
    pub outer_lip_radius: f64,
    /// Radius (m) of the lips of the 4 mm septum between the ports (the
    /// aorto-mitral continuity). Default 2e-3 (half the septum).
    pub inner_lip_radius: f64,
    /// Kernel support over particle spacing, h/dx (Wendland C2); `None`
    /// (the default) takes [`SphParameters::default_support_ratio`]: 3 over
    /// the validated spacings (at 2 the jet's shear layer in the aortic root
    /// clumped to 4.5 %, `docs/validation.md`).
    pub support_ratio: Option<f64>,
    /// The blood's pressure scheme. Default WCSPH, the one whose checks
    /// hold (docs/heart.md §7); DFSPH runs for comparison only: it misses
    /// the heart's density target (docs/heart.md §8), and the runner does
    /// not offer it.
    pub scheme: FluidScheme,
}

impl Default for SphParameters {
    fn default() -> Self {
        Self {
            particle_spacing: 1e-3,
            kinematic_viscosity: 2e-5,
            rest_density: 1060.0,
            sound_speed: 15.0,
            expected_speed: 1.5,
            gravity: DVec2::ZERO,
            warmup_beats: 5,
            start_offset: 0.0,
            fill_clearance: 0.4,
            outer_lip_radius: 1e-3,
            inner_lip_radius: 2e-3,
            support_ratio: None,
            scheme: FluidScheme::Wcsph,
        }
    }
}

impl SphParameters {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), HeartError> {
        positive("sph.particle_spacing", self.particle_spacing)?;
        if self.particle_spacing > 5e-3 {
            return Err(invalid(
                "sph.particle_spacing",
                self.particle_spacing,
                "≤ 5e-3 m (the ports are 13–14 mm wide)",
            ));
        }
        positive("sph.kinematic_viscosity", self.kinematic_viscosity)?;
        positive("sph.rest_density", self.rest_density)?;
        positive("sph.sound_speed", self.sound_speed)?;
        positive("sph.expected_speed", self.expected_speed)?;
        if !self.gravity.is_finite() {
            return Err(invalid("sph.gravity", self.gravity, "finite components"));
        }
        if !(self.start_offset.is_finite() && self.start_offset >= 0.0) {
            return Err(invalid(
                "sph.start_offset",
                self.start_offset,
                "a finite time ≥ 0 s",
            ));
        }
        crate::error::within("sph.fill_clearance", self.fill_clearance, 0.25, 1.0)?;
        crate::error::within("sph.outer_lip_radius", self.outer_lip_radius, 0.0, 2e-3)?;
        crate::error::within("sph.inner_lip_radius", self.inner_lip_radius, 0.0, 2e-3)?;
        match self.support_ratio {
            Some(ratio) => crate::error::within("sph.support_ratio", ratio, 1.5, 4.0),
            None => Ok(()),
        }
    }

    /// The spacings (m) at which the blood meets the checks of
    /// `docs/heart.md` §7 with the default h/dx and c0 (largest density error
    /// under 3 % over a whole beat, measured at every 0.1 mm from 0.8 to
    /// 1.5 mm and at 1.05 mm by `cargo xtask validate --case heart_sweep`;
    /// 2 mm, at h/dx = 2, reached 7.5 %).
    /// The runner refuses other spacings when it reads the scene; the library
    /// builds them (tests use coarse ones for speed) without that guarantee.
    pub const VALIDATED_SPACING: (f64, f64) = (0.8e-3, 1.5e-3);

    /// The default h/dx for spacing `dx` (m): 3 while the walls' dummy
    /// layers, (⌈h/dx⌉ − ½) dx deep, fit inside the default 4 mm septum
    /// between the ports (dx < 1.6 mm), else 2. At h/dx = 2 (the neighbour
    /// count falls from about 28 to 12) the density peaks doubled: 6.8 % at
    /// 1.5 mm against 2.9 % at h/dx = 3.
    pub fn default_support_ratio(dx: f64) -> f64 {
        if 2.5 * dx < 4e-3 { 3.0 } else { 2.0 }
    }

    /// The h/dx in use: the chosen one or [`SphParameters::default_support_ratio`].
    pub fn support_ratio(&self) -> f64 {
        self.support_ratio
            .unwrap_or_else(|| Self::default_support_ratio(self.particle_spacing))
    }

    /// The largest SPH time step (s): `min(0.125 ℓ²/ν, 0.4 ℓ/(c0 + u))`,
    /// ℓ = h/2 (the smoothing length); the solver's adaptive step may take smaller ones.
    pub fn time_step(&self) -> f64 {
        let smoothing = 0.5 * self.support_ratio() * self.particle_spacing;
        let viscous = 0.125 * smoothing * smoothing / self.kinematic_viscosity;
        let acoustic = 0.4 * smoothing / (self.sound_speed + self.expected_speed);
        viscous.min(acoustic)
    }
}
