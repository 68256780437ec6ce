//! Fluid parameters with physical units, the methods chosen once at
//! construction, and their validation.
//!
//! Units are SI. The solver is 2D: a particle's "mass" is kg per metre of
//! depth, so that `ρ = Σ m W` (W in m⁻²) is an ordinary density in kg/m³ and
//! pressures are in Pa.

use glam::Vec2;
use serde::{Deserialize, Serialize};
use sph_kernels::{Kernel, Poly6, WendlandC2};

use crate::boundary::WallModel;
use crate::error::{Field, SolverError, invalid_field};

/// Equation of state `p(ρ)` (docs/physics.md § Density and equation of state).
///
/// Serialized as `"linear"` or `{ tait = { gamma = 7.0 } }`; a scene file
/// names it by [`EquationOfStateKind`] and gives γ on its own.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EquationOfState {
    /// `p = K (ρ − ρ0)` with `K = c0²` (the paper's Eq. 14).
    Linear,
    /// Tait: `p = B ((ρ/ρ0)^γ − 1)` with `B = ρ0 c0²/γ`, γ = 7 for water.
    Tait {
        /// The exponent γ (7 for water).
        gamma: f32,
    },
}

impl EquationOfState {
    /// Its name without its constant.
    pub fn kind(&self) -> EquationOfStateKind {
        match self {
            Self::Linear => EquationOfStateKind::Linear,
            Self::Tait { .. } => EquationOfStateKind::Tait,
        }
    }
}

/// An equation of state by name (`"linear"`, `"tait"`), without its
/// constant: what a scene file's `fluid.equation_of_state` holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EquationOfStateKind {
    /// [`EquationOfState::Linear`].
    Linear,
    /// [`EquationOfState::Tait`].
    Tait,
}

impl EquationOfStateKind {
    /// The equation with its default constant (Tait: γ = 7, water).
    pub fn with_defaults(self) -> EquationOfState {
        match self {
            Self::Linear => EquationOfState::Linear,
            Self::Tait => EquationOfState::Tait { gamma: 7.0 },
        }
    }
}

/// How pressure becomes a force (docs/physics.md § Pressure force).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureForce {
    /// Monaghan's symmetric form `a_i = −Σ m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij`:
    /// conserves momentum exactly and gives 0.89–0.99 of ∇p. The default.
    Symmetric,
    /// The paper's form (Eq. 12/17), `f_i = −Σ m_j (p_i + p_j)/(2ρ_j) ∇W_ij`,
    /// `a = f/ρ_i`: only about ½∇p in the bulk, so a tank settles at about
    /// twice the hydrostatic pressure.
    Muller2003,
}

/// Which kernel's gradient the pressure force uses.
///
/// With poly6 densities and spiky gradients (the paper's pair) the pressure
/// force is not the gradient of the internal energy, so it is not
/// conservative. Measured here (`cargo run --release -p sph-solver --example
/// pressure_kernels`): two water blocks meeting at 5 m/s with no viscosity
/// end with 3.64× their kinetic energy with spiky and 1.0002× with the poly6
/// gradient; a 0.5 m tank left to settle (α = 0.05) still stirs at up to
/// 0.30 m/s after 6 s with spiky and is down to 1.3e-3 m/s with poly6.
/// (Those figures were taken with poly6 densities and the Akinci wall.) With
/// the dummy walls the same example gives: poly6/poly6 1.0001 and 3.8e-2 m/s,
/// poly6/spiky 3.63 and 0.57 m/s, Wendland/Wendland 1.0002 and 2.4e-2 m/s,
/// Wendland/spiky 1.0165 and 2.9e-3 m/s (at h/dx = 2 a square lattice is
/// metastable with either density kernel: the tank rearranges in bursts that set
/// the whole column bouncing; the hydrostatic scene uses h/dx = 3). The
/// corrected default is the density kernel's own gradient, the only
/// conservative choice; the `paper` preset keeps spiky.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureKernel {
    /// The gradient of the density kernel ([`DensityKernel`]): the force is the exact
    /// gradient of the SPH internal energy, so pressure forces conserve energy.
    /// The default.
    Density,
    /// Spiky (Desbrun & Gascuel 1996, as in Müller et al. 2003): its gradient
    /// does not vanish at r → 0, but mixed with poly6 densities it is not
    /// conservative (see above). The paper's choice.
    Spiky,
}

/// The kernel of the density sum (and, with [`PressureKernel::Density`], of
/// the pressure gradient).
///
/// Poly6's gradient vanishes at r → 0 and peaks at r = h/√5 = 0.447 h, so a
/// compressed lattice at h/dx = 2.5 (neighbours at 0.4 h, inside the peak)
/// is unstable and collapses into clumps (measured: four particles on one
/// spot in a settled tank), and at h/dx = 2 tension does the same (the
/// Taylor–Green vortex). Wendland C2 peaks at h/4 and has a positive Fourier
/// transform (Dehnen & Aly 2012): no pairing at any h/dx used here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityKernel {
    /// Müller's poly6 `4/(π h⁸)(h² − r²)³` (the paper's density kernel).
    Poly6,
    /// Wendland C2 `7/(π h²)(1 − q)⁴(1 + 4q)`, q = r/h.
    WendlandC2,
}

/// Time integrator (docs/physics.md § Integrators).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Semi-implicit (symplectic) Euler: `v += dt a; x += dt v`. The default.
    SymplecticEuler,
    /// Velocity Verlet (kick–drift–kick), second order; one force evaluation per step.
    VelocityVerlet,
}

/// The pressure scheme: how the fluid is kept near its rest density
/// (docs/physics.md § Pressure solvers). A scene file's `fluid.scheme`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FluidScheme {
    /// Weakly compressible SPH: pressure from the equation of state, explicit.
    /// The default.
    #[default]
    Wcsph,
    /// Divergence-free SPH (Bender & Koschier 2015, 2017): two iterative
    /// solves per step, one on the velocity divergence, one on the density,
    /// with a time step limited by the particle speed, not the sound speed.
    Dfsph,
}

/// How the DFSPH solves treat the liquid (docs/physics.md § Pressure
/// solvers): fixed for a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DfsphSolve {
    /// The liquid may have a free surface: among walls it only pushes (the
    /// sources are clamped at zero) and is solved by Jacobi sweeps; a liquid
    /// that may pull and fills a periodic domain with no wall solves the
    /// two-sided problem by conjugate gradients. The default.
    #[default]
    Open,
    /// The liquid fills its container, walls and held blood on every side
    /// (the heart's chamber): it may pull, so both solves take the
    /// two-sided problem in every step, by preconditioned BiCGSTAB, with the
    /// held particles carrying the average of the free liquid's κ around
    /// them (as their pressure is extrapolated under WCSPH) and the walls
    /// none; a held particle also pushes its free neighbours away by its own
    /// compression, at the pressure the fluid's equation of state gives it
    /// (`max(p(ρ), 0)`, as WCSPH would; nothing else
    /// keeps held blood, which the solves do not move, from being squeezed
    /// by the free blood around it). A free surface does not belong in it: a surface's truncated
    /// neighbourhoods ask for unbounded tension. Not a scene-file setting;
    /// the heart's blood uses it under DFSPH (docs/physics.md § Pressure
    /// solvers).
    Confined,
}

/// The stopping rules of the two DFSPH solves ([`FluidScheme::Dfsph`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DfsphParameters {
    /// Mean compression `⟨max(ρ*/ρ0 − 1, 0)⟩` the density solve stops at (a
    /// fraction: 1e-3 = 0.1 %).
    pub density_tolerance: f32,
    /// Mean compression rate times the step, `⟨max(Dρ/Dt, 0)⟩ Δt/ρ0`, the
    /// divergence solve stops at: the density change the divergence left
    /// would make over one step (a fraction; default 1e-4 = 0.01 %).
    /// SPlisHSPlasH's `maxErrorV` and salva's `max_divergence_error` count
    /// the same quantity, 0.1 % by default; at 0.1 % a settled tank's
    /// pressure misses ρ0 g H by 6 % (docs/physics.md § Pressure solvers).
    pub divergence_tolerance: f32,
    /// Iterations each solve does at least.
    pub min_iterations: u32,
    /// Iterations each solve does at most; a solve that stops there is
    /// counted and said once in the solver's warnings.
    pub max_iterations: u32,
    /// Open (the default) or confined liquid ([`DfsphSolve`]).
    pub solve: DfsphSolve,
    /// The fraction β of its density error a particle is asked to lose in
    /// one step: the density solve's target is `ρ*/ρ0 − 1 = (1 − β)(ρ/ρ0 − 1)`
    /// (a Baumgarte-stabilised density constraint). 1, the default, removes
    /// the whole error in the step (Bender & Koschier); below 1 an error that
    /// a boundary hands the liquid decays over about 1/β steps instead of
    /// being pushed out in one, at the price of a steady error of about the
    /// solve's residual over β (docs/physics.md § A confined liquid). In (0, 1].
    pub density_relaxation: f32,
    /// If set, the density solve also goes on until every particle's
    /// predicted compression or expansion `|ρ*/ρ0 − 1|` (its residual) is
    /// within this fraction, not only the mean: the mean of a large liquid
    /// can meet `density_tolerance` while a few particles (at a moving wall's
    /// corner) are far off; a solve pursues it for at most 20 iterations, then
    /// the mean alone stops it. `None`, the default: the mean alone. Above 0
    /// and below 0.1, as the other tolerances.
    pub density_peak_tolerance: Option<f32>,
}

impl Default for DfsphParameters {
    fn default() -> Self {
        Self {
            density_tolerance: 1e-3,
            divergence_tolerance: 1e-4,
            min_iterations: 2,
            max_iterations: 100,
            solve: DfsphSolve::Open,
            density_relaxation: 1.0,
            density_peak_tolerance: None,
        }
    }
}

/// Which limit set a step's `dt` (reported in every [`StepStats`](crate::StepStats)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStepLimit {
    /// Acoustic CFL `λ_c ℓ/(c0 + |v|max)`.
    SoundSpeed,
    /// Force limit `λ_f √(ℓ/|a|max)`.
    Force,
    /// Viscous limit `λ_ν ℓ² ρ0/μ`.
    Viscosity,
    /// The user's maximum step.
    Maximum,
    /// A fixed step given by the user.
    Fixed,
    /// Particle-speed CFL `λ_c dx/|v|max` (DFSPH: no sound speed).
    ParticleSpeed,
}

impl TimeStepLimit {
    /// Lower-case name for tables and CSV files (the serde name).
    pub fn name(self) -> &'static str {
        crate::names::variant_name(&self).expect("a unit variant")
    }
}

/// Time-step control (docs/physics.md § Time step).
///
/// The limits use the smoothing length `ℓ = h/2` (half the support radius),
/// the length the classical coefficients were written for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeStep {
    /// `dt = min(λ_c ℓ/(c0 + |v|max), λ_f √(ℓ/|a|max), λ_ν ℓ² ρ0/μ, max)`.
    Adaptive {
        /// λ_c, acoustic Courant number (0.4).
        courant: f32,
        /// λ_f, force number (0.25).
        force: f32,
        /// λ_ν, viscous number (0.125).
        viscous: f32,
        /// Largest step allowed (s).
        max: f32,
    },
    /// A fixed step (s). Checked against the adaptive limits every step; a
    /// step above them is reported by [`StepStats::fixed_step_exceeds`](crate::StepStats::fixed_step_exceeds).
    Fixed(f32),
}

impl TimeStep {
    /// The default adaptive control with λ_c = 0.4, λ_f = 0.25, λ_ν = 0.125
    /// and `max` seconds as the largest step.
    pub fn adaptive(max: f32) -> Self {
        Self::Adaptive {
            courant: 0.4,
            force: 0.25,
            viscous: 0.125,
            max,
        }
    }
}

/// A named set of method choices: the scene file's `fluid.preset`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// [`FluidParameters::water`]: the corrected model. The default.
    #[default]
    Water,
    /// [`FluidParameters::paper`]: Müller et al. (2003) as written.
    Paper,
}

impl Preset {
    /// The preset's parameters at particle spacing `dx`.
    pub fn parameters(self, particle_spacing: f32) -> FluidParameters {
        match self {
            Self::Water => FluidParameters::water(particle_spacing),
            Self::Paper => FluidParameters::paper(particle_spacing),
        }
    }
}

/// The fluid and the numerical method, in SI units.
///
/// Build one with [`FluidParameters::water`] (the corrected default) or
/// [`FluidParameters::paper`] (the source paper's model), adjust fields, and
/// hand it to a [`Scene`](crate::Scene); it is validated when the solver is
/// created ([`FluidParameters::validate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidParameters {
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
    /// Numerical sound speed c0 (m/s); the linear EOS stiffness is `K = c0²`.
    pub sound_speed: f32,
    /// Dynamic viscosity μ (Pa·s). Water: 1e-3.
    pub dynamic_viscosity: f32,
    /// Initial particle spacing dx (m).
    pub particle_spacing: f32,
    /// Support radius over particle spacing, h/dx (sane range 1.5–4).
    pub support_ratio: f32,
    /// Gravity (m/s²).
    pub gravity: Vec2,
    /// Equation of state.
    pub equation_of_state: EquationOfState,
    /// Clamp negative pressure to zero (avoids the tensile instability at a
    /// free surface). Default on.
    pub clamp_negative_pressure: bool,
    /// Pressure-force form.
    pub pressure_force: PressureForce,
    /// Kernel whose gradient the pressure force uses.
    pub pressure_kernel: PressureKernel,
    /// Monaghan artificial viscosity α (0 = off; 0.01–0.1 typical for impacts).
    pub artificial_viscosity: f32,
    /// XSPH velocity smoothing ε (0 = off; ≤ 0.5).
    pub xsph: f32,
    /// Time integrator.
    pub integrator: Integrator,
    /// Time-step control.
    pub time_step: TimeStep,
    /// Largest density ratio ρ/ρ0 before a step fails (blow-up detection).
    pub max_density_ratio: f32,
    /// How walls take part in density, pressure and viscosity.
    pub wall_model: WallModel,
    /// The density kernel.
    pub density_kernel: DensityKernel,
    /// Background pressure p_b (Pa) of the transport-velocity formulation
    /// (Adami, Hu & Adams 2013); 0 = off (the default). Particles are moved
    /// with `ũ = v + dt δa`, `δa_i = −p_b Σ_j m_j (1/ρ_i² + 1/ρ_j²) ∇W_ij`,
    /// which keeps them evenly spread (no clumping, no tensile instability)
    /// without entering the momentum equation. For flows without a free
    /// surface (it pulls a free surface apart); ~ρ0 c0² is typical.
    pub transport_pressure: f32,
    /// The pressure scheme ([`FluidScheme`]; WCSPH by default).
    pub scheme: FluidScheme,
    /// The DFSPH solves' stopping rules (read only by [`FluidScheme::Dfsph`]).
    pub dfsph: DfsphParameters,
}

impl FluidParameters {
    /// Water at spacing `dx` with the corrected default model: ρ0 = 1000 kg/m³,
    /// μ = 1e-3 Pa·s, h/dx = 2, Tait EOS (γ = 7), Wendland C2 densities,
    /// symmetric pressure force with the density kernel's gradient
    /// ([`PressureKernel::Density`]), dummy-particle walls ([`WallModel::Dummy`]),
    /// negative pressure clamped, symplectic Euler, adaptive step, c0 = 20 m/s
    /// (10 × √(2gH) for a 1 m column; scenes set their own).
    pub fn water(particle_spacing: f32) -> Self {
        Self {
            rest_density: 1000.0,
            sound_speed: 20.0,
            dynamic_viscosity: 1e-3,
            particle_spacing,
            support_ratio: 2.0,
            gravity: Vec2::new(0.0, -9.81),
            equation_of_state: EquationOfState::Tait { gamma: 7.0 },
            clamp_negative_pressure: true,
            pressure_force: PressureForce::Symmetric,
            pressure_kernel: PressureKernel::Density,
            artificial_viscosity: 0.0,
            xsph: 0.0,
            integrator: Integrator::SymplecticEuler,
            time_step: TimeStep::adaptive(1e-2),
            max_density_ratio: 1.5,
            wall_model: WallModel::Dummy,
            density_kernel: DensityKernel::WendlandC2,
            transport_pressure: 0.0,
            scheme: FluidScheme::Wcsph,
            dfsph: DfsphParameters::default(),
        }
    }

    /// The source paper's model as written (docs/physics.md § Pressure force, "The paper preset"):
    /// poly6 densities, linear EOS, the `muller2003` pressure force with the spiky gradient,
    /// Müller viscosity, no
    /// clamping, restitution walls; only the errata that would break it are
    /// corrected (Eq. 10's stray factor r, Eq. 22's 3D constant, the viscosity sign).
    pub fn paper(particle_spacing: f32) -> Self {
        Self {
            equation_of_state: EquationOfState::Linear,
            pressure_kernel: PressureKernel::Spiky,
            pressure_force: PressureForce::Muller2003,
            density_kernel: DensityKernel::Poly6,
            clamp_negative_pressure: false,
            // The paper's force gives only about ½∇p, so its effective sound
            // speed is c0/√2: a stiffer K keeps the same compressibility.
            max_density_ratio: 2.0,
            ..Self::water(particle_spacing)
        }
    }

    /// Support radius h = (h/dx)·dx (m).
    pub fn support_radius(&self) -> f32 {
        self.support_ratio * self.particle_spacing
    }

    /// Kinematic viscosity ν = μ/ρ0 (m²/s).
    pub fn kinematic_viscosity(&self) -> f32 {
        self.dynamic_viscosity / self.rest_density
    }

    /// Particle mass (kg per metre of depth), calibrated so that a square
    /// lattice of spacing dx sits exactly at rest density:
    /// `m = ρ0 / Σ_lattice W_poly6` (docs/physics.md § Errata, E6; with `m = ρ0 dx²` the
    /// lattice would sit at 1.0146 ρ0 for h/dx = 2).
    pub fn particle_mass(&self) -> f32 {
        let dx = f64::from(self.particle_spacing);
        let h = f64::from(self.support_radius());
        let poly6 = Kernel::<Poly6, f64, 2>::new(h);
        let wendland = Kernel::<WendlandC2, f64, 2>::new(h);
        let reach = (h / dx).ceil() as i64 + 1;
        let mut sum = 0.0;
        for i in -reach..=reach {
            for j in -reach..=reach {
                let r2 = ((i * i + j * j) as f64) * dx * dx;
                sum += match self.density_kernel {
                    DensityKernel::Poly6 => poly6.value_from_squared(r2),
                    DensityKernel::WendlandC2 => wendland.value_from_squared(r2),
                };
            }
        }
        (f64::from(self.rest_density) / sum) as f32
    }

    /// Lattice calibration of the viscosity Laplacian: `4 / Σ_j V_j ∇²W(r_ij) r_ij²`
    /// over a square lattice of spacing dx, so that the discrete operator has
    /// the second moment 4 that the continuous `40/(π h⁵)(h − r)` has
    /// (1.174 at h/dx = 2, 0.917 at 2.5; without it a Poiseuille flow at
    /// h/dx = 2 runs 17 % too fast). The viscosity force is multiplied by it.
    pub fn viscosity_calibration(&self) -> f32 {
        let dx = f64::from(self.particle_spacing);
        let h = f64::from(self.support_radius());
        let volume = f64::from(self.particle_mass()) / f64::from(self.rest_density);
        let laplacian = Kernel::<sph_kernels::Viscosity, f64, 2>::new(h);
        let reach = (h / dx).ceil() as i64 + 1;
        let mut moment = 0.0;
        for i in -reach..=reach {
            for j in -reach..=reach {
                let r2 = ((i * i + j * j) as f64) * dx * dx;
                moment += volume * laplacian.laplacian(r2.sqrt()) * r2;
            }
        }
        (4.0 / moment) as f32
    }

    /// Checks every field; `expected_speed` is the largest flow speed the scene
    /// expects (m/s, e.g. √(2gH) for a dam of height H), used to check that
    /// c0 is high enough for weak compressibility.
    ///
    /// Returns the warnings (c0 below 10 × the expected speed).
    pub fn validate(&self, expected_speed: f32) -> Result<Vec<String>, SolverError> {
        fn positive(field: &'static str, value: f32) -> Result<(), SolverError> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(invalid(field, value, "a finite number > 0"))
            }
        }
        fn within(field: &'static str, value: f32, lo: f32, hi: f32) -> Result<(), SolverError> {
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(())
            } else {
                Err(invalid(field, value, format!("a number in [{lo}, {hi}]")))
            }
        }
        // Every field named here is one of `FluidParameters`.
        fn invalid(
            field: &'static str,
            value: impl ToString,
            allowed: impl ToString,
        ) -> SolverError {
            invalid_field(Field::fluid(field), value, allowed)
        }
        positive("rest_density", self.rest_density)?;
        positive("sound_speed", self.sound_speed)?;
        positive("particle_spacing", self.particle_spacing)?;
        within("support_ratio", self.support_ratio, 1.2, 5.0)?;
        if !(self.dynamic_viscosity.is_finite() && self.dynamic_viscosity >= 0.0) {
            return Err(invalid(
                "dynamic_viscosity",
                self.dynamic_viscosity,
                "a finite number ≥ 0",
            ));
        }
        if !self.gravity.is_finite() {
            return Err(invalid("gravity", self.gravity, "finite components"));
        }
        if let EquationOfState::Tait { gamma } = self.equation_of_state {
            within("equation_of_state.gamma", gamma, 1.0, 10.0)?;
        }
        within("artificial_viscosity", self.artificial_viscosity, 0.0, 1.0)?;
        within("xsph", self.xsph, 0.0, 0.5)?;
        if !(self.transport_pressure.is_finite() && self.transport_pressure >= 0.0) {
            return Err(invalid(
                "transport_pressure",
                self.transport_pressure,
                "a finite number ≥ 0",
            ));
        }
        within("max_density_ratio", self.max_density_ratio, 1.01, 10.0)?;
        if self.wall_model == WallModel::Akinci && self.density_kernel != DensityKernel::Poly6 {
            use crate::names::variant_name;
            return Err(invalid(
                "wall_model",
                variant_name(&self.wall_model).unwrap_or_default(),
                format!(
                    "only with `density_kernel` = {} (its wall calibration is poly6's)",
                    variant_name(&DensityKernel::Poly6).unwrap_or_default()
                ),
            ));
        }
        match self.time_step {
            TimeStep::Adaptive {
                courant,
                force,
                viscous,
                max,
            } => {
                within("time_step.courant", courant, 1e-3, 1.0)?;
                within("time_step.force", force, 1e-3, 1.0)?;
                within("time_step.viscous", viscous, 1e-3, 1.0)?;
                positive("time_step.max", max)?;
            }
            TimeStep::Fixed(dt) => positive("time_step.fixed", dt)?,
        }
        self.validate_dfsph()?;
        let mut warnings = Vec::new();
        if expected_speed.is_finite() && expected_speed > 0.0 {
            // Mach 1/3 already means ~10 % density variation: reject; below
            // Mach 1/10 (≈1 %) is the weakly compressible regime: warn between.
            if self.sound_speed < 3.0 * expected_speed {
                return Err(invalid(
                    "sound_speed",
                    self.sound_speed,
                    format!(
                        "≥ 3 × the expected speed {expected_speed:.3} m/s, i.e. ≥ {:.3} m/s (10 × recommended)",
                        3.0 * expected_speed
                    ),
                ));
            }
            if self.sound_speed < 10.0 * expected_speed {
                warnings.push(format!(
                    "fluid.sound_speed = {} m/s is below 10 × the expected speed {expected_speed:.3} m/s: density errors above 1 % are likely",
                    self.sound_speed
                ));
            }
        }
        Ok(warnings)
    }

    /// The DFSPH stopping rules (always: a scene names them whatever its
    /// scheme), and, under DFSPH, the options it does not have.
    fn validate_dfsph(&self) -> Result<(), SolverError> {
        use crate::names::variant_name;
        let d = &self.dfsph;
        let peak = d
            .density_peak_tolerance
            .map(|peak| ("dfsph.density_peak_tolerance", peak));
        for (name, value) in [
            ("dfsph.density_tolerance", d.density_tolerance),
            ("dfsph.divergence_tolerance", d.divergence_tolerance),
        ]
        .into_iter()
        .chain(peak)
        {
            if !(value.is_finite() && value > 0.0 && value < 0.1) {
                return Err(invalid_field(
                    Field::fluid(name),
                    value,
                    "a number > 0 and < 0.1 (10 %)",
                ));
            }
        }
        if !(d.density_relaxation > 0.0 && d.density_relaxation <= 1.0) {
            return Err(invalid_field(
                Field::fluid("dfsph.density_relaxation"),
                d.density_relaxation,
                "a fraction in (0, 1]",
            ));
        }
        if d.max_iterations == 0 || d.max_iterations > 100_000 {
            return Err(invalid_field(
                Field::fluid("dfsph.max_iterations"),
                d.max_iterations,
                "an integer in [1, 100000]",
            ));
        }
        if d.max_iterations < d.min_iterations {
            return Err(invalid_field(
                Field::fluid("dfsph.max_iterations"),
                d.max_iterations,
                format!("≥ dfsph.min_iterations = {}", d.min_iterations),
            ));
        }
        if self.scheme != FluidScheme::Dfsph {
            return Ok(());
        }
        let dfsph = variant_name(&FluidScheme::Dfsph).unwrap_or_default();
        if self.integrator != Integrator::SymplecticEuler {
            return Err(invalid_field(
                Field::fluid("integrator"),
                variant_name(&self.integrator).unwrap_or_default(),
                format!(
                    "only {} with `scheme` = {dfsph} (it orders its own step)",
                    variant_name(&Integrator::SymplecticEuler).unwrap_or_default()
                ),
            ));
        }
        if self.xsph != 0.0 {
            return Err(invalid_field(
                Field::fluid("xsph"),
                self.xsph,
                format!("0 with `scheme` = {dfsph}"),
            ));
        }
        Ok(())
    }

    /// Density from pressure, the inverse of the equation of state without
    /// the clamp (kg/m³): for the wall's dummy particles.
    #[inline]
    pub fn density_from_pressure(&self, pressure: f32) -> f32 {
        let c2 = self.sound_speed * self.sound_speed;
        match self.equation_of_state {
            EquationOfState::Linear => self.rest_density + pressure / c2,
            EquationOfState::Tait { gamma } => {
                let b = self.rest_density * c2 / gamma;
                self.rest_density * (pressure / b + 1.0).max(1e-3).powf(1.0 / gamma)
            }
        }
    }

    /// Pressure from density by the equation of state, clamped at 0 if
    /// [`clamp_negative_pressure`](Self::clamp_negative_pressure) is set (Pa).
    #[inline(always)]
    pub fn pressure(&self, density: f32) -> f32 {
        let mut out = [0.0];
        self.pressures(&[density], &mut out);
        out[0]
    }

    /// [`Self::pressure`] of every density, into `pressures` (the shorter
    /// length of the two): the equation of state is matched once, and each
    /// branch is a plain loop the compiler vectorises.
    #[inline]
    pub fn pressures(&self, densities: &[f32], pressures: &mut [f32]) {
        #[inline(always)]
        fn fill(densities: &[f32], pressures: &mut [f32], clamp: bool, eos: impl Fn(f32) -> f32) {
            if clamp {
                for (p, d) in pressures.iter_mut().zip(densities) {
                    *p = eos(*d).max(0.0);
                }
            } else {
                for (p, d) in pressures.iter_mut().zip(densities) {
                    *p = eos(*d);
                }
            }
        }
        let c2 = self.sound_speed * self.sound_speed;
        let (rest, clamp) = (self.rest_density, self.clamp_negative_pressure);
        match self.equation_of_state {
            EquationOfState::Linear => fill(densities, pressures, clamp, |d| c2 * (d - rest)),
            // γ = 7 (water) is the common case: four multiplications, not a powf.
            EquationOfState::Tait { gamma } if gamma == 7.0 => {
                let b = rest * c2 / gamma;
                fill(densities, pressures, clamp, |d| {
                    let ratio = d / rest;
                    let r2 = ratio * ratio;
                    b * (r2 * r2 * r2 * ratio - 1.0)
                });
            }
            EquationOfState::Tait { gamma } => {
                let b = rest * c2 / gamma;
                fill(densities, pressures, clamp, |d| {
                    b * ((d / rest).powf(gamma) - 1.0)
                });
            }
        }
    }
}
