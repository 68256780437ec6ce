//! The one error type of the solver: invalid input at construction, loud
//! failure during a step.
//!
//! Invalid input names the solver's own field ([`Field`]: the type that holds
//! it and the field's name, `FluidParameters::sound_speed`); a front end that
//! reads the input from somewhere else (the `sph` runner's scene files) maps
//! each field to its own name for it.

use std::fmt;

use glam::Vec2;
use sph_spatial::SpatialError;

/// The type of the solver's input that holds a [`Field`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Owner {
    /// [`FluidParameters`](crate::FluidParameters).
    FluidParameters,
    /// [`Scene`](crate::Scene).
    Scene,
    /// A [`Wall`](crate::boundary::Wall) of the scene.
    Wall,
    /// An [`Inflow`](crate::Inflow) of the scene.
    Inflow,
    /// A [`Hold`](crate::Hold) of the scene.
    Hold,
    /// An argument of a [`Solver`](crate::Solver) method (the field is
    /// `method.argument`).
    Solver,
}

impl Owner {
    /// The type's name, as in Rust.
    pub fn name(self) -> &'static str {
        match self {
            Self::FluidParameters => "FluidParameters",
            Self::Scene => "Scene",
            Self::Wall => "Wall",
            Self::Inflow => "Inflow",
            Self::Hold => "Hold",
            Self::Solver => "Solver",
        }
    }
}

/// A field of the solver's input: its owner and its name there, dotted into
/// an enum variant's field where it has one (`time_step.fixed`,
/// `time_step.courant`, `equation_of_state.gamma`). Displayed as
/// `FluidParameters::sound_speed`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Field {
    /// The type that holds it.
    pub owner: Owner,
    /// The field's name in that type.
    pub name: &'static str,
}

impl Field {
    /// The field `name` of `owner`.
    pub const fn new(owner: Owner, name: &'static str) -> Self {
        Self { owner, name }
    }

    /// A field of [`FluidParameters`](crate::FluidParameters).
    pub const fn fluid(name: &'static str) -> Self {
        Self::new(Owner::FluidParameters, name)
    }

    /// A field of [`Scene`](crate::Scene).
    pub const fn scene(name: &'static str) -> Self {
        Self::new(Owner::Scene, name)
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}::{}", self.owner.name(), self.name)
    }
}

/// Everything that can go wrong in `sph-solver`.
///
/// Construction errors name the field, the value and what is allowed; step
/// errors name the particle (by its stable id, see
/// [`Particles::ids`](crate::Particles::ids)) and the step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SolverError {
    /// A parameter is outside its allowed range.
    #[error("invalid parameter `{field}` = {value}: allowed {allowed}")]
    InvalidParameter {
        /// The field, e.g. `FluidParameters::particle_spacing`.
        field: Field,
        /// The rejected value, as written.
        value: String,
        /// The allowed range or set, in words.
        allowed: String,
    },
    /// The scene is inconsistent (e.g. fluid placed outside the domain).
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    /// A particle's position, velocity or density became NaN or infinite.
    #[error(
        "step {step}: particle {particle} has a non-finite {quantity} (position {position}); the simulation blew up (time step too large or stiffness too low?)"
    )]
    NonFinite {
        /// Step number (0-based) in which it was detected.
        step: u64,
        /// Stable id of the particle.
        particle: u32,
        /// `position`, `velocity` or `density`.
        quantity: &'static str,
        /// The particle's position (possibly non-finite itself).
        position: Vec2,
    },
    /// A particle's density ratio `ρ/ρ0` exceeded the configured bound.
    #[error(
        "step {step}: particle {particle} at {position} has density ratio {ratio:.3} > {max} (compression beyond the weakly compressible regime: raise the sound speed or lower the time step)"
    )]
    DensityOutOfBounds {
        /// Step number.
        step: u64,
        /// Stable id of the particle.
        particle: u32,
        /// The particle's position.
        position: Vec2,
        /// `ρ/ρ0`.
        ratio: f32,
        /// The bound [`FluidParameters::max_density_ratio`](crate::FluidParameters::max_density_ratio).
        max: f32,
    },
    /// A particle left the domain where no opening accounts for it.
    #[error(
        "step {step}: particle {particle} escaped the domain at {position} (domain {min}..{max}); no opening covers it"
    )]
    Escaped {
        /// Step number.
        step: u64,
        /// Stable id of the particle.
        particle: u32,
        /// Where it was found.
        position: Vec2,
        /// Domain lower corner.
        min: Vec2,
        /// Domain upper corner.
        max: Vec2,
    },
    /// A particle moved further than half a support radius in one step, so
    /// the wall collision could miss it: the time step is too large.
    #[error(
        "step {step}: particle {particle} moved {distance:.3e} m in one step (limit {limit:.3e} m = h/2); the time step is too large (a fixed step, or forces beyond the adaptive limits)"
    )]
    StepTooLarge {
        /// Step number.
        step: u64,
        /// Stable id of the particle.
        particle: u32,
        /// Distance moved in the step (m).
        distance: f32,
        /// The limit (m).
        limit: f32,
    },
    /// An iterative pressure solve (DFSPH) diverged: its error became
    /// non-finite or grew for many iterations in a row.
    #[error(
        "step {step}: the DFSPH {solve} solve diverged at iteration {iteration} (mean error {error:.3e}); lower the time step (fluid.time_step.courant) or check the scene"
    )]
    SolveDiverged {
        /// Step number.
        step: u64,
        /// `density` or `divergence`.
        solve: &'static str,
        /// The iteration at which it was detected.
        iteration: u32,
        /// The solve's mean error there.
        error: f32,
    },
    /// Another backend (the GPU's) failed outside the physics: a lost
    /// device, a readback, a snapshot that does not fit it.
    #[error("the simulation backend failed: {reason}")]
    Backend {
        /// What failed.
        reason: String,
    },
    /// The neighbour grid rejected the input.
    #[error("neighbour grid: {0}")]
    Spatial(#[from] SpatialError),
}

/// Shorthand for an [`SolverError::InvalidParameter`].
pub(crate) fn invalid_field(
    field: Field,
    value: impl ToString,
    allowed: impl ToString,
) -> SolverError {
    SolverError::InvalidParameter {
        field,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::{Field, Owner, invalid_field};

    #[test]
    fn an_invalid_parameter_names_its_owner_and_field() {
        let e = invalid_field(Field::new(Owner::Wall, "motion.frequency"), 1, "x").to_string();
        assert_eq!(
            e,
            "invalid parameter `Wall::motion.frequency` = 1: allowed x"
        );
        assert_eq!(
            Field::scene("body_force"),
            Field::new(Owner::Scene, "body_force")
        );
    }
}
