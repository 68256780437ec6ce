//! The crate's error type, with hand-written `Display` messages that name the
//! offending particle or field, its value and what is allowed.

use glam::Vec2;
use std::fmt;

/// Why a [`Grid`](crate::Grid) could not be created or rebuilt.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SpatialError {
    /// A position has a NaN or infinite component. `index` is the smallest
    /// offending index (the report is the same whatever the thread count).
    NonFinite {
        /// Index of the particle in the slice given to `rebuild`.
        index: usize,
        /// Its position.
        position: Vec2,
    },
    /// A finite position lies outside `[min, max]` on a non-periodic axis and
    /// the policy is [`OutOfBounds::Reject`](crate::OutOfBounds::Reject).
    /// `index` is the smallest offending index.
    OutOfBounds {
        /// Index of the particle in the slice given to `rebuild`.
        index: usize,
        /// Its position.
        position: Vec2,
        /// The grid's lower corner.
        min: Vec2,
        /// The grid's upper corner.
        max: Vec2,
    },
    /// More particles than `u32` indices can address.
    TooManyParticles {
        /// Number of particles given.
        count: usize,
        /// The largest supported count, [`MAX_PARTICLES`](crate::MAX_PARTICLES).
        max: usize,
    },
    /// A [`GridConfig`](crate::GridConfig) field has a value that is not
    /// allowed.
    InvalidConfig {
        /// Name of the field, e.g. `"cell_size"` or `"max.x"`.
        field: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What would have been accepted.
        allowed: &'static str,
    },
}

impl fmt::Display for SpatialError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { index, position } => write!(
                f,
                "particle {index} has a non-finite position ({}, {}); positions must be finite",
                position.x, position.y
            ),
            Self::OutOfBounds {
                index,
                position,
                min,
                max,
            } => write!(
                f,
                "particle {index} at ({}, {}) is outside the grid bounds [{}, {}] x [{}, {}] \
                 (out_of_bounds policy is Reject)",
                position.x, position.y, min.x, max.x, min.y, max.y
            ),
            Self::TooManyParticles { count, max } => write!(
                f,
                "{count} particles exceed the supported maximum of {max} (indices are u32)"
            ),
            Self::InvalidConfig {
                field,
                value,
                allowed,
            } => write!(
                f,
                "invalid grid config: {field} = {value} (allowed: {allowed})"
            ),
        }
    }
}

impl std::error::Error for SpatialError {}
