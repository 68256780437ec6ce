//! Workspace-level tests and the validation suite (`cargo xtask validate`).
//!
//! [`validation`] holds the cases; the `validate` binary runs them and prints
//! the table; integration tests live in `tests/tests/`.

pub mod validation;
