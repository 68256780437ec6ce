//! # sph-cli
//!
//! The `sph` runner as a library: scene files ([`config`]), custom scenes
//! ([`custom`]), the built-in scenes ([`scenes`]), the solver's backend
//! ([`backend`]: CPU or GPU), the run loop ([`run`]), output writers ([`output`], [`vtk`]),
//! checkpoints ([`checkpoint`]), frames ([`render`]), the heart scene
//! ([`heart`]), the live viewer ([`view`]), the scene-file field table ([`fields`]), `sph check`'s
//! estimates ([`probe`]) and the command line ([`cli`]). The binary `sph` is
//! [`cli::main`].
//!
//! `sph` runs 2D SPH scenes from TOML files and writes PNG frames, an
//! animation, ParaView (VTK) particle data, diagnostics, plots and
//! checkpoints. `sph` with no arguments runs the built-in dam break into
//! `out/dam_break/`.
//!
//! Exit codes: 0 done, 1 the simulation failed, 2 bad input (scene file,
//! parameters, files, output directory, checkpoint), 130 interrupted (a
//! checkpoint was written; `sph resume DIR` continues).

pub mod backend;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod custom;
pub mod expr;
pub mod fields;
pub mod forces;
pub mod gauges;
pub mod heart;
pub mod output;
pub mod probe;
pub mod render;
pub mod resolved;
pub mod run;
pub mod scenes;
pub mod view;
pub mod vtk;
