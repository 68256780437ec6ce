//! The one error type of the solver: invalid input at construction, loud
//! failure during a step.

use glam::Vec2;
use sph_spatial::SpatialError;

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
        /// Dotted path of the field, e.g. `fluid.particle_spacing`.
        field: &'static str,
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
        /// The bound `fluid.max_density_ratio`.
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
    /// The neighbour grid rejected the input.
    #[error("neighbour grid: {0}")]
    Spatial(#[from] SpatialError),
}

/// Shorthand for an [`SolverError::InvalidParameter`].
pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    allowed: impl ToString,
) -> SolverError {
    SolverError::InvalidParameter {
        field,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}
