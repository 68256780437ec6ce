//! The one error type of `sph-heart`: bad parameters (naming the field, the
//! value and what is allowed) and failures of the SPH solver underneath.

use sph_solver::SolverError;

/// Everything that can go wrong in `sph-heart`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HeartError {
    /// A parameter is outside its allowed range.
    #[error("invalid parameter `{field}` = {value}: allowed {allowed}")]
    InvalidParameter {
        /// Dotted path of the field, e.g. `circulation.e_max`.
        field: &'static str,
        /// The rejected value, as written.
        value: String,
        /// The allowed range or set, in words.
        allowed: String,
    },
    /// The SPH solver rejected the scene or failed during a step.
    #[error("SPH solver: {0}")]
    Solver(#[from] SolverError),
}

/// Shorthand for a [`HeartError::InvalidParameter`].
pub(crate) fn invalid(
    field: &'static str,
    value: impl ToString,
    allowed: impl ToString,
) -> HeartError {
    HeartError::InvalidParameter {
        field,
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), HeartError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, value, "a finite number > 0"))
    }
}

/// Checks that `value` is finite and in `lo..=hi`.
pub(crate) fn within(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), HeartError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(invalid(field, value, format!("a number in [{lo}, {hi}]")))
    }
}
