//! A FitzHugh–Nagumo-driven left ventricle (2-D long-axis view) whose
//! prescribed wall motion pumps SPH blood through mitral and aortic ports
//! (the design is `docs/heart.md`).
//!
//! The chain: **SA pacemaker → excitation wave along the wall → active
//! tension → chamber volume (time-varying elastance, diode valves,
//! three-element Windkessel) → prescribed wall motion → SPH blood**.
//!
//! - [`fhn`]: the FitzHugh–Nagumo oscillator (RK4, Euler) and cable, with the
//!   reference measurements (period, rest state, Hopf points, kick threshold,
//!   pulse speed and duration).
//! - [`electro`]: SA node, wall cable, apex pacing, active tension.
//! - [`circulation`]: elastance, valves, Windkessel (SI units).
//! - [`geometry`]: half-ellipse wall from material angles, area–length
//!   volume, the contraction factor β, apex-to-base weights, hinge guard.
//! - [`model`]: [`HeartModel`], the 0-D + cable heart that runs many beats
//!   fast, with a 1 ms time series and per-beat [`BeatMetrics`].
//! - [`physiology`]: [`Physiology`], the heart in clinical units (rate,
//!   circulation, excitation, chamber) with the ranges the model handles.
//! - [`sph`]: [`HeartSimulation`], the coupled 0-D + cable + wall + SPH run.
//! - [`validation`]: the checks of docs/heart.md §7 as data.
//!
//! Units: SI inside (s, m, m³, Pa); the FHN model in its own dimensionless
//! units (1 time unit = 20.2663 ms, 1 length unit = 12.483 mm,
//! [`units`]); reports and CSV in mL, mmHg, ms, cm.
//!
//! # Example
//! Eight beats of the 0-D + cable model (about 0.1 s of CPU):
//! ```
//! use sph_heart::{HeartModel, HeartParameters};
//! let mut heart = HeartModel::new(HeartParameters::default())?;
//! heart.run_beats(8);
//! let beat = heart.beats().last().expect("eight beats");
//! assert!((beat.hr_bpm - 75.0).abs() < 0.075);
//! assert!((0.50..=0.70).contains(&beat.ef));
//! println!("{}", heart.beats_csv());
//! # Ok::<(), sph_heart::HeartError>(())
//! ```

pub mod circulation;
pub mod electro;
pub mod error;
pub mod fhn;
pub mod geometry;
pub mod model;
pub mod physiology;
pub mod sph;
pub mod units;
pub mod validation;

pub use error::HeartError;
pub use model::{BeatMetrics, HeartModel, HeartParameters, Sample, Timing};
pub use physiology::Physiology;
pub use sph::{HeartSimulation, SphParameters, SphSample};
pub use validation::{Check, validation_checks};
