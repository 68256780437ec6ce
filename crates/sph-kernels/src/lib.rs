//! Smoothing kernels for Smoothed Particle Hydrodynamics, with their
//! normalisation proven by quadrature.
//!
//! Five kernel shapes, each a zero-sized type implementing [`KernelShape`]:
//!
//! | kernel | 2D `W(r)`, `0 ≤ r < h` | source | typical use |
//! |---|---|---|---|
//! | [`Poly6`] | `4/(π h⁸) (h² − r²)³` | Müller et al. 2003 | density |
//! | [`Spiky`] | `10/(π h⁵) (h − r)³` | Desbrun & Gascuel 1996 | pressure force |
//! | [`Viscosity`] | `10/(3π h²)(−r³/2h³ + r²/h² + h/2r − 1)` | Müller et al. 2003 | viscosity force |
//! | [`CubicSpline`] | `40/(7π h²) f(r/h)` | Monaghan & Lattanzio 1985 | general |
//! | [`WendlandC2`] | `7/(π h²) (1 − q)⁴(1 + 4q)` | Wendland 1995 | general |
//!
//! Every kernel has its 2D and 3D constants (dimension is a const parameter
//! `D`) and works in `f32` and `f64` ([`Real`]). [`Kernel<K, T, D>`] binds a
//! shape to a support radius `h` and precomputes `h²`, `1/h` and all
//! coefficients, so a pair loop does no division by `h`. It gives the value,
//! `dW/dr`, the gradient vector and the Laplacian form a viscosity force uses
//! (for [`Viscosity`]: `40/(π h⁵)(h − r)` in 2D and `45/(π h⁶)(h − r)` in 3D,
//! correcting the source paper's Eq. 22, which used the 3D constant in 2D).
//!
//! The support radius `h` is where every kernel reaches zero (some texts call
//! half of it the smoothing length). Distances are in metres; `W` is in m^-D.
//!
//! The [`moments`] module measures `∫W`, `∫∇W`, the first moment of `∇W` and
//! the Laplacian's second moment by two independent quadratures; the tests and
//! `cargo xtask integrals` use it.
//!
//! # Example
//! A density sum with poly6, self contribution included (2D, f32):
//! ```
//! use sph_kernels::{Kernel, Poly6};
//! let dx = 0.01_f32;
//! let kernel = Kernel::<Poly6, f32, 2>::new(2.0 * dx);
//! let mass = 1000.0 * dx * dx; // kg per metre of depth
//! let mut density = 0.0;
//! for i in -3..=3 {
//!     for j in -3..=3 {
//!         let r2 = ((i * i + j * j) as f32) * dx * dx;
//!         density += mass * kernel.value_from_squared(r2);
//!     }
//! }
//! // The lattice sum of poly6 at h/dx = 2 is 1.0146 ρ0 (docs/physics.md § Errata, E6).
//! assert!((density / 1000.0 - 1.0146).abs() < 1e-3);
//! ```

mod kernel;
pub mod moments;
mod real;
mod shapes;

pub use kernel::Kernel;
pub use real::Real;
pub use shapes::{CubicSpline, KernelShape, Poly6, Spiky, Viscosity, WendlandC2};

/// Calls `$body` once per kernel shape with `$k` bound to the type: the one
/// place that lists every kernel, used by tests and tools.
#[macro_export]
macro_rules! for_each_kernel {
    ($k:ident => $body:block) => {{
        {
            type $k = $crate::Poly6;
            $body
        }
        {
            type $k = $crate::Spiky;
            $body
        }
        {
            type $k = $crate::Viscosity;
            $body
        }
        {
            type $k = $crate::CubicSpline;
            $body
        }
        {
            type $k = $crate::WendlandC2;
            $body
        }
    }};
}
