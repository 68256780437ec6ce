//! The pair formulas: what one fluid–fluid pair adds to a density or a force,
//! as pure `#[inline(always)]` functions of plain numbers.
//!
//! Every backend shares them: the CPU passes call them once per SIMD lane
//! (`crate::passes`), the scalar reference in the tests once per pair, and a
//! GPU backend restates them in WGSL. They take the squared distance `r²`
//! and, where needed, `r` and `t = max(1 − r/h, 0)`, so that no formula
//! tests `r < h`: outside the support `t = 0` (or `h² − r² ≤ 0`, clamped)
//! makes every term vanish, and a masked lane is one with `t = 0`.
//!
//! The constants come from [`sph_kernels::Kernel`] (one source for the
//! normalisations proven by the kernel crate's quadrature tests); the test
//! below checks each formula against the kernel crate for `r < h`.
//! Model and references: `docs/physics.md`.

use sph_kernels::{Kernel, Poly6, Spiky, Viscosity, WendlandC2};

pub use crate::lanes::{F8, LANES, Real};

/// Every coefficient a pair formula needs, for one support radius `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairConstants {
    /// Support radius `h` (m).
    pub h: f32,
    /// `1/h`.
    pub inv_h: f32,
    /// `h²`.
    pub h2: f32,
    /// Wendland C2 value coefficient `σ/h²`.
    pub wendland_value: f32,
    /// Wendland C2 gradient factor coefficient: `∇W = wendland_gradient t³ r⃗`.
    pub wendland_gradient: f32,
    /// Poly6 value coefficient on `(h² − r²)³`.
    pub poly6_value: f32,
    /// Poly6 gradient coefficient on `(h² − r²)²`: `∇W = poly6_gradient u² r⃗`.
    pub poly6_gradient: f32,
    /// Spiky gradient coefficient: `∇W = spiky_gradient t²/r r⃗`.
    pub spiky_gradient: f32,
    /// Viscosity Laplacian coefficient: `∇²W = laplacian t`.
    pub laplacian: f32,
    /// Smallest `r` a spiky gradient divides by (coincident particles give
    /// `r⃗ = 0`, so any finite value leaves the pair's force zero).
    pub r_floor: f32,
}

impl PairConstants {
    /// The constants for support radius `h` (m).
    pub fn new(h: f32) -> Self {
        let wendland = Kernel::<WendlandC2, f64, 2>::new(f64::from(h));
        let poly6 = Kernel::<Poly6, f64, 2>::new(f64::from(h));
        let spiky = Kernel::<Spiky, f64, 2>::new(f64::from(h));
        let viscosity = Kernel::<Viscosity, f64, 2>::new(f64::from(h));
        let h64 = f64::from(h);
        let inv_h = 1.0 / h64;
        // f(q) = (1 − q)⁴ (1 + 4q): f'(q) = −20 q (1 − q)³, and q/r = 1/h.
        let wendland_gradient = -20.0 * wendland.derivative_coefficient_f64() * inv_h;
        // f(q) = (1 − q²)³: f'(q) = −6 q (1 − q²)², (1 − q²) = (h² − r²)/h².
        let poly6_gradient = -6.0 * poly6.derivative_coefficient_f64() * inv_h * inv_h.powi(4);
        // f(q) = (1 − q)³: f'(q) = −3 (1 − q)².
        let spiky_gradient = -3.0 * spiky.derivative_coefficient_f64();
        Self {
            h,
            inv_h: inv_h as f32,
            h2: (h64 * h64) as f32,
            wendland_value: wendland.value_coefficient() as f32,
            wendland_gradient: wendland_gradient as f32,
            poly6_value: (poly6.value_coefficient() * inv_h.powi(6)) as f32,
            poly6_gradient: poly6_gradient as f32,
            spiky_gradient: spiky_gradient as f32,
            laplacian: viscosity.laplacian(0.0) as f32,
            r_floor: (1e-6 * h64) as f32,
        }
    }
}

/// Extension to read the derivative coefficient `σ/h^(D+1)` of a kernel.
trait DerivativeCoefficient {
    fn derivative_coefficient_f64(&self) -> f64;
}

impl<K: sph_kernels::KernelShape> DerivativeCoefficient for Kernel<K, f64, 2> {
    fn derivative_coefficient_f64(&self) -> f64 {
        self.value_coefficient() / self.support_radius()
    }
}

/// `t = max(1 − r/h, 0)`.
#[inline(always)]
pub fn support_fraction<T: Real>(r: T, c: &PairConstants) -> T {
    r.mul_add(T::splat(-c.inv_h), T::splat(1.0))
        .max(T::splat(0.0))
}

/// A density kernel: the weight `W(r)` of one pair.
pub trait DensityShape: Copy + Send + Sync + 'static {
    /// Whether the weight needs `r` (and `t`); poly6 needs only `r²`.
    const NEEDS_R: bool;
    /// `W(r)` (m⁻²) from `r²`, `t` and `mask` (1 for a real lane, 0 for a
    /// masked one; `t` is already masked).
    fn weight<T: Real>(r2: T, t: T, mask: T, c: &PairConstants) -> T;
}

/// A kernel whose gradient drives the pressure force: `∇W = factor · r⃗`.
pub trait GradientShape: Copy + Send + Sync + 'static {
    /// `factor` with `∇W_ij = factor · (x_i − x_j)` (m⁻⁴), from `r²`, `r`,
    /// `t` (already zero on masked lanes) and the lane mask.
    fn factor<T: Real>(r2: T, r: T, t: T, mask: T, c: &PairConstants) -> T;
}

/// Wendland C2 (Wendland 1995; Dehnen & Aly 2012): `W = σ/h² t⁴ (5 − 4t)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Wendland;

/// Poly6 (Müller et al. 2003): `W = 4/(π h⁸) (h² − r²)³`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Poly6Shape;

/// Spiky (Desbrun & Gascuel 1996): `∇W = −30/(π h⁵) (h − r)² r̂`.
#[derive(Clone, Copy, Debug, Default)]
pub struct SpikyShape;

impl DensityShape for Wendland {
    const NEEDS_R: bool = true;
    #[inline(always)]
    fn weight<T: Real>(_r2: T, t: T, _mask: T, c: &PairConstants) -> T {
        let t2 = t * t;
        T::splat(c.wendland_value) * (t2 * t2) * t.mul_add(T::splat(-4.0), T::splat(5.0))
    }
}

impl DensityShape for Poly6Shape {
    const NEEDS_R: bool = false;
    #[inline(always)]
    fn weight<T: Real>(r2: T, _t: T, mask: T, c: &PairConstants) -> T {
        poly6_weight(r2, mask, c)
    }
}

/// Poly6 `W(r)` from `r²`, zero outside the support and on masked lanes.
#[inline(always)]
pub fn poly6_weight<T: Real>(r2: T, mask: T, c: &PairConstants) -> T {
    let u = (T::splat(c.h2) - r2).max(T::splat(0.0)) * mask;
    T::splat(c.poly6_value) * (u * u * u)
}

impl GradientShape for Wendland {
    #[inline(always)]
    fn factor<T: Real>(_r2: T, _r: T, t: T, _mask: T, c: &PairConstants) -> T {
        T::splat(c.wendland_gradient) * (t * t * t)
    }
}

impl GradientShape for Poly6Shape {
    #[inline(always)]
    fn factor<T: Real>(r2: T, _r: T, _t: T, mask: T, c: &PairConstants) -> T {
        let u = (T::splat(c.h2) - r2).max(T::splat(0.0)) * mask;
        T::splat(c.poly6_gradient) * (u * u)
    }
}

impl GradientShape for SpikyShape {
    #[inline(always)]
    fn factor<T: Real>(_r2: T, r: T, t: T, _mask: T, c: &PairConstants) -> T {
        T::splat(c.spiky_gradient) * (t * t) / r.max(T::splat(c.r_floor))
    }
}

/// The viscosity kernel's linear 2D Laplacian `40/(π h⁵) (h − r)`.
#[inline(always)]
pub fn viscosity_laplacian<T: Real>(t: T, c: &PairConstants) -> T {
    T::splat(c.laplacian) * t
}

/// How the pressure of a pair pushes: the scalar `s` of `Σ_j m s_ij ∇W_ij`.
pub trait PressureShape: Copy + Send + Sync + 'static {
    /// The per-particle pressure term stored for the pair loop.
    fn term(pressure: f32, inv_density: f32) -> f32;
    /// `s_ij` from both particles' terms and `1/ρ_j`.
    fn pair<T: Real>(term_i: T, term_j: T, inv_density_j: T) -> T;
    /// The factor applied once per particle after the sum.
    fn finish(inv_density_i: f32) -> f32;
    /// `p/ρ²` from the particle's term.
    fn pressure_over_density2(term: f32, inv_density: f32) -> f32;
}

/// Monaghan's symmetric form `−Σ m (p_i/ρ_i² + p_j/ρ_j²) ∇W` (the default).
#[derive(Clone, Copy, Debug, Default)]
pub struct SymmetricForm;

/// The paper's form `−Σ m (p_i + p_j)/(2 ρ_j) ∇W / ρ_i` (Müller et al. 2003).
#[derive(Clone, Copy, Debug, Default)]
pub struct MullerForm;

impl PressureShape for SymmetricForm {
    #[inline(always)]
    fn term(pressure: f32, inv_density: f32) -> f32 {
        pressure * inv_density * inv_density
    }
    #[inline(always)]
    fn pair<T: Real>(term_i: T, term_j: T, _inv_density_j: T) -> T {
        term_i + term_j
    }
    #[inline(always)]
    fn finish(_inv_density_i: f32) -> f32 {
        1.0
    }
    #[inline(always)]
    fn pressure_over_density2(term: f32, _inv_density: f32) -> f32 {
        term
    }
}

impl PressureShape for MullerForm {
    #[inline(always)]
    fn term(pressure: f32, _inv_density: f32) -> f32 {
        pressure
    }
    #[inline(always)]
    fn pair<T: Real>(term_i: T, term_j: T, inv_density_j: T) -> T {
        T::splat(0.5) * (term_i + term_j) * inv_density_j
    }
    #[inline(always)]
    fn finish(inv_density_i: f32) -> f32 {
        inv_density_i
    }
    #[inline(always)]
    fn pressure_over_density2(term: f32, inv_density: f32) -> f32 {
        term * inv_density * inv_density
    }
}

/// Monaghan's artificial viscosity coefficient of one pair: `2 μ_ij/(ρ_i + ρ_j)`
/// with `μ_ij = s (v_ij·r_ij)/(r² + 0.01 s²)` for approaching pairs (else 0),
/// `s` the smoothing length `h/2`. Multiplied by `α c0 m ∇W` by the caller.
#[inline(always)]
pub fn artificial_viscosity<T: Real>(approach: T, r2: T, smoothing: f32, density_sum: T) -> T {
    // One division: 2 s min(v·r, 0) / ((r² + 0.01 s²)(ρ_i + ρ_j)).
    let s = T::splat(2.0 * smoothing);
    s * approach.min(T::splat(0.0)) / ((r2 + T::splat(0.01 * smoothing * smoothing)) * density_sum)
}

/// XSPH weight of one pair: `2 W_poly6(r)/(ρ_i + ρ_j)`.
#[inline(always)]
pub fn xsph_weight<T: Real>(r2: T, mask: T, density_sum: T, c: &PairConstants) -> T {
    T::splat(2.0) * poly6_weight(r2, mask, c) / density_sum
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() <= 2e-5 * a.abs().max(b.abs()) + 1e-30
    }

    #[test]
    fn formulas_match_the_kernel_crate_inside_the_support() {
        for h in [0.01f32, 0.05, 1.0, 3.0] {
            let c = PairConstants::new(h);
            let wendland = Kernel::<WendlandC2, f32, 2>::new(h);
            let poly6 = Kernel::<Poly6, f32, 2>::new(h);
            let spiky = Kernel::<Spiky, f32, 2>::new(h);
            let viscosity = Kernel::<Viscosity, f32, 2>::new(h);
            for k in 1..40 {
                let r = h * k as f32 / 40.0;
                let (r2, t) = (r * r, support_fraction(r, &c));
                assert!(close(Wendland::weight(r2, t, 1.0, &c), wendland.value(r)));
                assert!(close(Poly6Shape::weight(r2, t, 1.0, &c), poly6.value(r)));
                assert!(close(
                    Wendland::factor(r2, r, t, 1.0, &c),
                    wendland.gradient_factor(r)
                ));
                assert!(close(
                    Poly6Shape::factor(r2, r, t, 1.0, &c),
                    poly6.gradient_factor(r)
                ));
                assert!(close(
                    SpikyShape::factor(r2, r, t, 1.0, &c),
                    spiky.gradient_factor(r)
                ));
                assert!(close(viscosity_laplacian(t, &c), viscosity.laplacian(r)));
            }
        }
    }

    #[test]
    fn every_formula_vanishes_outside_the_support_and_on_masked_lanes() {
        let c = PairConstants::new(0.1);
        for r in [0.1f32, 0.1000001, 0.15, 1e3] {
            let (r2, t) = (r * r, support_fraction(r, &c));
            assert_eq!(Wendland::weight(r2, t, 1.0, &c), 0.0);
            assert_eq!(Poly6Shape::weight(r2, t, 1.0, &c), 0.0);
            assert_eq!(Wendland::factor(r2, r, t, 1.0, &c), 0.0);
            assert_eq!(Poly6Shape::factor(r2, r, t, 1.0, &c), 0.0);
            assert_eq!(SpikyShape::factor(r2, r, t, 1.0, &c), 0.0);
            assert_eq!(viscosity_laplacian(t, &c), 0.0);
        }
        // A masked lane inside the support: t = 0 and mask = 0.
        let r = 0.05f32;
        assert_eq!(Wendland::weight(r * r, 0.0, 0.0, &c), 0.0);
        assert_eq!(Poly6Shape::weight(r * r, 0.0, 0.0, &c), 0.0);
        assert_eq!(Poly6Shape::factor(r * r, r, 0.0, 0.0, &c), 0.0);
        assert_eq!(xsph_weight(r * r, 0.0, 2000.0, &c), 0.0);
        // Coincident particles: finite factors, so r⃗ = 0 gives no force.
        assert!(SpikyShape::factor(0.0, 0.0, 1.0, 1.0, &c).is_finite());
    }
}
