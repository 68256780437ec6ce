//! The five kernel shapes as zero-sized types.
//!
//! Every kernel is written as `W(r, h) = σ_D / h^D · f(q)` with `q = r/h` and
//! support radius `h` (W = 0 for r ≥ h), so one dimensionless shape `f` and one
//! normalisation constant `σ_D` per dimension describe it completely. The
//! constants are the corrected ones of `docs/physics.md` § Kernels; the tests re-derive
//! every one of them by quadrature.

use core::f64::consts::PI;
use core::fmt::Debug;

use crate::Real;

/// A smoothing-kernel shape: `W(r, h) = σ_D h^-D f(r/h)` on `0 ≤ r < h`, zero outside.
///
/// Implementors are zero-sized marker types, so a pair loop written against
/// [`Kernel<K, T, D>`](crate::Kernel) is statically dispatched.
pub trait KernelShape: Copy + Debug + Default + Send + Sync + 'static {
    /// Short lower-case name, used in tables and error messages.
    const NAME: &'static str;

    /// `σ_D`, the dimensionless normalisation so that `∫ W dV = 1` in `dim`
    /// dimensions. Only `dim` = 2 and 3 are defined.
    fn normalization(dim: usize) -> f64;

    /// The shape `f(q)` for `0 ≤ q ≤ 1`.
    fn shape<T: Real>(q: T) -> T;

    /// The shape from `q²`; kernels that are polynomials in `q²` (poly6)
    /// override it so density sums need no square root.
    #[inline(always)]
    fn shape_from_squared<T: Real>(q_squared: T) -> T {
        Self::shape(q_squared.sqrt())
    }

    /// `df/dq` for `0 < q ≤ 1`.
    fn shape_derivative<T: Real>(q: T) -> T;

    /// `λ_D`, the normalisation of the Laplacian form the viscosity force uses:
    /// `∇²W ≈ λ_D h^-(D+2) g(q)`. Defaults to `σ_D` (Brookshaw form).
    fn laplacian_normalization(dim: usize) -> f64 {
        Self::normalization(dim)
    }

    /// `g(q)`, the shape of the Laplacian form used by the force.
    ///
    /// The default is the Brookshaw (1985) / Morris et al. (1997) form
    /// `∇²W ≈ −2 (dW/dr) / r`, i.e. `g(q) = −2 f'(q)/q`, whose second moment
    /// `∫ g r² dV` is `2D` for any normalised kernel, so that
    /// `Σ V_j (u_j − u_i) ∇²W_ij` reproduces `∇²u`.
    #[inline(always)]
    fn laplacian_shape<T: Real>(q: T) -> T {
        T::from_f64(-2.0) * Self::shape_derivative(q) / q
    }

    /// Whether `W ≥ 0` everywhere inside the support (true for all five kernels here).
    const NON_NEGATIVE: bool = true;

    /// Whether `W` itself is singular at `r = 0` (the viscosity kernel): its
    /// value there is infinite and must not be used as a density weight.
    const SINGULAR_AT_ORIGIN: bool = false;
}

fn only_2d_or_3d(name: &str, dim: usize) -> ! {
    panic!("kernel `{name}`: dimension {dim} is not supported (2 or 3)")
}

/// Poly6 kernel (Müller, Charypar & Gross 2003), used for density.
///
/// `W = 4/(π h⁸) (h² − r²)³` in 2D, `315/(64 π h⁹) (h² − r²)³` in 3D;
/// `f(q) = (1 − q²)³`. Units of W: m^-D.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Poly6;

impl KernelShape for Poly6 {
    const NAME: &'static str = "poly6";

    fn normalization(dim: usize) -> f64 {
        match dim {
            2 => 4.0 / PI,
            3 => 315.0 / (64.0 * PI),
            _ => only_2d_or_3d(Self::NAME, dim),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(q: T) -> T {
        Self::shape_from_squared(q * q)
    }
    #[inline(always)]
    fn shape_from_squared<T: Real>(q_squared: T) -> T {
        let s = T::ONE - q_squared;
        s * s * s
    }
    #[inline(always)]
    fn shape_derivative<T: Real>(q: T) -> T {
        let s = T::ONE - q * q;
        T::from_f64(-6.0) * q * s * s
    }
    #[inline(always)]
    fn laplacian_shape<T: Real>(q: T) -> T {
        // −2 f'(q)/q with the q cancelled, so it is finite at q = 0.
        let s = T::ONE - q * q;
        T::from_f64(12.0) * s * s
    }
}

/// Spiky kernel (Desbrun & Gascuel 1996, as used by Müller et al. 2003), whose
/// gradient does not vanish at `r → 0`; used for the pressure force.
///
/// `W = 10/(π h⁵) (h − r)³` in 2D, `15/(π h⁶) (h − r)³` in 3D;
/// `∇W = −30/(π h⁵) (h − r)² r̂` in 2D. Note: `(h − r)³` is the value, not the
/// derivative (a widely copied 2D snippet confuses them).
///
/// Its Brookshaw Laplacian `6 (1 − q)²/q` is singular at `r = 0`; it is
/// integrable, but use [`Viscosity`] for the viscosity force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Spiky;

impl KernelShape for Spiky {
    const NAME: &'static str = "spiky";

    fn normalization(dim: usize) -> f64 {
        match dim {
            2 => 10.0 / PI,
            3 => 15.0 / PI,
            _ => only_2d_or_3d(Self::NAME, dim),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(q: T) -> T {
        let s = T::ONE - q;
        s * s * s
    }
    #[inline(always)]
    fn shape_derivative<T: Real>(q: T) -> T {
        let s = T::ONE - q;
        T::from_f64(-3.0) * s * s
    }
}

/// Viscosity kernel (Müller et al. 2003), whose Laplacian is positive; used
/// for the viscosity force.
///
/// `W = 10/(3π h²) (−r³/(2h³) + r²/h² + h/(2r) − 1)` in 2D, `15/(2π h³) (…)` in 3D.
/// W itself is singular (but integrable) at `r = 0`.
///
/// Laplacian form used by the force (`docs/physics.md` § Errata, E2: the
/// paper's Eq. 22): `∇²W = 40/(π h⁵) (h − r)` in 2D, `45/(π h⁶) (h − r)` in 3D. The 3D
/// form is the exact Laplacian; the 2D one is the linear form with second
/// moment 4 (the exact 2D Laplacian is singular at 0 and is not used).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Viscosity;

impl KernelShape for Viscosity {
    const NAME: &'static str = "viscosity";
    const SINGULAR_AT_ORIGIN: bool = true;

    fn normalization(dim: usize) -> f64 {
        match dim {
            2 => 10.0 / (3.0 * PI),
            3 => 15.0 / (2.0 * PI),
            _ => only_2d_or_3d(Self::NAME, dim),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(q: T) -> T {
        let half = T::from_f64(0.5);
        -half * q * q * q + q * q + half / q - T::ONE
    }
    #[inline(always)]
    fn shape_derivative<T: Real>(q: T) -> T {
        T::from_f64(-1.5) * q * q + T::from_f64(2.0) * q - T::from_f64(0.5) / (q * q)
    }
    fn laplacian_normalization(dim: usize) -> f64 {
        match dim {
            2 => 40.0 / PI,
            3 => 45.0 / PI,
            _ => only_2d_or_3d(Self::NAME, dim),
        }
    }
    #[inline(always)]
    fn laplacian_shape<T: Real>(q: T) -> T {
        T::ONE - q
    }
}

/// Cubic B-spline kernel (Monaghan & Lattanzio 1985), written with support
/// radius `h` (smoothing length `h/2`), as in SPlisHSPlasH.
///
/// `f(q) = 6(q³ − q²) + 1` for `q ≤ ½`, `2(1 − q)³` for `½ < q ≤ 1`;
/// `σ₂ = 40/(7π)`, `σ₃ = 8/π`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CubicSpline;

impl KernelShape for CubicSpline {
    const NAME: &'static str = "cubic_spline";

    fn normalization(dim: usize) -> f64 {
        match dim {
            2 => 40.0 / (7.0 * PI),
            3 => 8.0 / PI,
            _ => only_2d_or_3d(Self::NAME, dim),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(q: T) -> T {
        if q <= T::from_f64(0.5) {
            T::from_f64(6.0) * (q * q * q - q * q) + T::ONE
        } else {
            let s = T::ONE - q;
            T::from_f64(2.0) * s * s * s
        }
    }
    #[inline(always)]
    fn shape_derivative<T: Real>(q: T) -> T {
        if q <= T::from_f64(0.5) {
            T::from_f64(18.0) * q * q - T::from_f64(12.0) * q
        } else {
            let s = T::ONE - q;
            T::from_f64(-6.0) * s * s
        }
    }
    #[inline(always)]
    fn laplacian_shape<T: Real>(q: T) -> T {
        // −2 f'(q)/q with the q cancelled, finite at q = 0.
        if q <= T::from_f64(0.5) {
            T::from_f64(24.0) - T::from_f64(36.0) * q
        } else {
            let s = T::ONE - q;
            T::from_f64(12.0) * s * s / q
        }
    }
}

/// Wendland C2 kernel (Wendland 1995; Dehnen & Aly 2012), immune to the pairing instability.
///
/// `f(q) = (1 − q)⁴ (1 + 4q)`; `σ₂ = 7/π`, `σ₃ = 21/(2π)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC2;

impl KernelShape for WendlandC2 {
    const NAME: &'static str = "wendland_c2";

    fn normalization(dim: usize) -> f64 {
        match dim {
            2 => 7.0 / PI,
            3 => 21.0 / (2.0 * PI),
            _ => only_2d_or_3d(Self::NAME, dim),
        }
    }
    #[inline(always)]
    fn shape<T: Real>(q: T) -> T {
        let s = T::ONE - q;
        let s2 = s * s;
        s2 * s2 * (T::ONE + T::from_f64(4.0) * q)
    }
    #[inline(always)]
    fn shape_derivative<T: Real>(q: T) -> T {
        let s = T::ONE - q;
        T::from_f64(-20.0) * q * s * s * s
    }
    #[inline(always)]
    fn laplacian_shape<T: Real>(q: T) -> T {
        let s = T::ONE - q;
        T::from_f64(40.0) * s * s * s
    }
}
