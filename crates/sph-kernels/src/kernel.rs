//! [`Kernel`]: a kernel shape bound to one support radius, with every
//! coefficient precomputed so pair loops do no divisions by `h`.

use core::marker::PhantomData;

use crate::{KernelShape, Real};

/// A smoothing kernel of shape `K`, scalar `T`, in `D` dimensions (2 or 3),
/// with support radius `h` fixed at construction.
///
/// `h`, `h²`, `1/h` and the three coefficients `σ_D/h^D`, `σ_D/h^(D+1)` and
/// `λ_D/h^(D+2)` are computed once in [`Kernel::new`]; every evaluation is then
/// a handful of multiplications. All functions return 0 for `r ≥ h`.
///
/// Units: with `h` in metres, `W` is in m^-D, `dW/dr` and `∇W` in m^-(D+1),
/// the Laplacian in m^-(D+2).
///
/// ```
/// use sph_kernels::{Kernel, Poly6};
/// let w = Kernel::<Poly6, f64, 2>::new(0.1);
/// // 2D poly6 at the centre: 4/(π h²).
/// assert!((w.value(0.0) - 4.0 / (std::f64::consts::PI * 0.01)).abs() < 1e-9);
/// assert_eq!(w.value(0.1), 0.0);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel<K: KernelShape, T: Real, const D: usize> {
    support_radius: T,
    support_radius_squared: T,
    inverse_support_radius: T,
    inverse_support_radius_squared: T,
    value_coefficient: T,
    derivative_coefficient: T,
    laplacian_coefficient: T,
    shape: PhantomData<K>,
}

impl<K: KernelShape, T: Real, const D: usize> Kernel<K, T, D> {
    const DIMENSION_IS_2_OR_3: () = assert!(D == 2 || D == 3, "kernels are defined in 2D and 3D");

    /// Binds shape `K` to the support radius `h` (metres).
    ///
    /// # Panics
    /// If `h` is not finite and positive: the radius is a validated parameter
    /// by the time it reaches a kernel (the solver rejects bad values with a
    /// message), so a bad one here is a programming error.
    pub fn new(support_radius: T) -> Self {
        #[allow(clippy::let_unit_value)]
        let () = Self::DIMENSION_IS_2_OR_3;
        let h = support_radius.to_f64();
        assert!(
            h.is_finite() && h > 0.0,
            "kernel support radius must be finite and > 0, got {h}"
        );
        let h_pow_d = h.powi(D as i32);
        Self {
            support_radius,
            support_radius_squared: T::from_f64(h * h),
            inverse_support_radius: T::from_f64(1.0 / h),
            inverse_support_radius_squared: T::from_f64(1.0 / (h * h)),
            value_coefficient: T::from_f64(K::normalization(D) / h_pow_d),
            derivative_coefficient: T::from_f64(K::normalization(D) / (h_pow_d * h)),
            laplacian_coefficient: T::from_f64(K::laplacian_normalization(D) / (h_pow_d * h * h)),
            shape: PhantomData,
        }
    }

    /// The support radius `h` (m).
    #[inline(always)]
    pub fn support_radius(&self) -> T {
        self.support_radius
    }

    /// `h²` (m²).
    #[inline(always)]
    pub fn support_radius_squared(&self) -> T {
        self.support_radius_squared
    }

    /// `σ_D / h^D` (m^-D): the kernel value is this times the shape `f(q)`.
    #[inline(always)]
    pub fn value_coefficient(&self) -> T {
        self.value_coefficient
    }

    /// `W(r)` (m^-D) at distance `r ≥ 0`.
    #[inline(always)]
    pub fn value(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        self.value_coefficient * K::shape(r * self.inverse_support_radius)
    }

    /// `W` from the squared distance `r²`, avoiding a square root for
    /// kernels that are polynomials in `r²` (poly6).
    #[inline(always)]
    pub fn value_from_squared(&self, r_squared: T) -> T {
        if r_squared >= self.support_radius_squared {
            return T::ZERO;
        }
        self.value_coefficient
            * K::shape_from_squared(r_squared * self.inverse_support_radius_squared)
    }

    /// `dW/dr` (m^-(D+1)) at `r > 0`.
    #[inline(always)]
    pub fn derivative(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        self.derivative_coefficient * K::shape_derivative(r * self.inverse_support_radius)
    }

    /// `(dW/dr)/r` (m^-(D+2)), so that `∇W(r⃗) = gradient_factor(|r⃗|) · r⃗`.
    ///
    /// Returns 0 at `r = 0`, where the direction is undefined (a particle
    /// exerts no pressure force on itself).
    #[inline(always)]
    pub fn gradient_factor(&self, r: T) -> T {
        if r >= self.support_radius || r <= T::ZERO {
            return T::ZERO;
        }
        self.derivative(r) / r
    }

    /// `∇W(r⃗)` (m^-(D+1)) for the separation `r⃗ = x_i − x_j`.
    #[inline(always)]
    pub fn gradient(&self, separation: [T; D]) -> [T; D] {
        let mut r_squared = T::ZERO;
        for c in separation {
            r_squared = r_squared + c * c;
        }
        let factor = self.gradient_factor(r_squared.sqrt());
        separation.map(|c| factor * c)
    }

    /// The Laplacian form used by the viscosity force, `∇²W(r)` (m^-(D+2)).
    ///
    /// For [`Viscosity`](crate::Viscosity) the Müller form (`40/(π h⁵)(h − r)` in
    /// 2D); for the others the Brookshaw form `−2 (dW/dr)/r`. See
    /// [`KernelShape::laplacian_shape`].
    #[inline(always)]
    pub fn laplacian(&self, r: T) -> T {
        if r >= self.support_radius {
            return T::ZERO;
        }
        self.laplacian_coefficient * K::laplacian_shape(r * self.inverse_support_radius)
    }
}
