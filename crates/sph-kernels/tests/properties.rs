//! Property tests of every kernel, in f32 and f64, in 2D and 3D.
//!
//! The support radius is drawn log-uniformly over six decades, so a wrong
//! power of `h` cannot pass, and `r` both inside and outside the support.
//! `PROPTEST_CASES` sets the number of cases (`cargo xtask integrals` uses 4096).

use std::f64::consts::PI;

use proptest::prelude::*;
use sph_kernels::moments::{lattice_moments, max_gradient_error, moments};
use sph_kernels::{
    CubicSpline, Kernel, KernelShape, Poly6, Real, Spiky, Viscosity, WendlandC2, for_each_kernel,
};

/// Support radius drawn log-uniformly in [1e-4, 1e2] m.
fn support_radius() -> impl Strategy<Value = f64> {
    (-4.0f64..2.0).prop_map(|e| 10f64.powf(e))
}

/// The moments every kernel must have, at tolerance `tolerance`.
fn check_moments<K: KernelShape, T: Real, const D: usize>(
    h: f64,
    tolerance: f64,
) -> Result<(), TestCaseError> {
    let m = moments::<K, T, D>(h);
    prop_assert!(
        (m.integral - 1.0).abs() < tolerance,
        "{} {D}D h={h}: ∫W = {}",
        K::NAME,
        m.integral
    );
    prop_assert!(
        m.gradient_integral < tolerance,
        "{} {D}D h={h}: |∫∇W|·h = {}",
        K::NAME,
        m.gradient_integral
    );
    for (axis, first) in m.first_moment.iter().enumerate() {
        prop_assert!(
            (first + 1.0).abs() < tolerance,
            "{} {D}D h={h}: ∫x∂W axis {axis} = {first}",
            K::NAME
        );
    }
    let second = m.laplacian_second_moment / (2 * D) as f64;
    prop_assert!(
        (second - 1.0).abs() < tolerance,
        "{} {D}D h={h}: ∫∇²W r² = {}",
        K::NAME,
        m.laplacian_second_moment
    );
    Ok(())
}

/// Every function of the kernel is exactly zero at and beyond the support radius.
fn check_outside<K: KernelShape, T: Real, const D: usize>(
    h: f64,
    s: f64,
) -> Result<(), TestCaseError> {
    let kernel = Kernel::<K, T, D>::new(T::from_f64(h));
    let r = T::from_f64(h * s);
    let r = if r < kernel.support_radius() {
        kernel.support_radius()
    } else {
        r
    };
    prop_assert_eq!(kernel.value(r), T::ZERO);
    prop_assert_eq!(kernel.value_from_squared(r * r), T::ZERO);
    prop_assert_eq!(kernel.derivative(r), T::ZERO);
    prop_assert_eq!(kernel.gradient_factor(r), T::ZERO);
    prop_assert_eq!(kernel.laplacian(r), T::ZERO);
    let mut separation = [T::ZERO; D];
    separation[0] = r;
    prop_assert!(kernel.gradient(separation).iter().all(|g| *g == T::ZERO));
    Ok(())
}

/// Non-negative inside, even (value depends on |r| only; gradient odd), and
/// `value_from_squared` agrees with `value`.
fn check_shape<K: KernelShape, T: Real, const D: usize>(
    h: f64,
    q: f64,
    direction: [f64; 3],
) -> Result<(), TestCaseError> {
    let kernel = Kernel::<K, T, D>::new(T::from_f64(h));
    let norm = direction[..D]
        .iter()
        .map(|c| c * c)
        .sum::<f64>()
        .sqrt()
        .max(1e-12);
    let separation: [T; D] = core::array::from_fn(|a| T::from_f64(direction[a] / norm * q * h));
    let r = separation.iter().fold(T::ZERO, |s, c| s + *c * *c).sqrt();
    let w = kernel.value(r);
    if K::NON_NEGATIVE {
        prop_assert!(w >= T::ZERO, "{} W({q}h) = {w:?} < 0", K::NAME);
    }
    let w2 = kernel.value_from_squared(r * r);
    let scale = kernel.value_coefficient().to_f64() * 10.0;
    prop_assert!(
        (w - w2).abs().to_f64() <= 1e3 * T::EPSILON.to_f64() * scale,
        "{}: {w:?} vs {w2:?}",
        K::NAME
    );
    let forward = kernel.gradient(separation);
    let backward = kernel.gradient(separation.map(|c| -c));
    for a in 0..D {
        prop_assert_eq!(forward[a], -backward[a]);
    }
    Ok(())
}

/// The gradient vector equals a central difference of W along each axis.
fn check_gradient<K: KernelShape, T: Real, const D: usize>(
    h: f64,
    q: f64,
    direction: [f64; 3],
) -> Result<(), TestCaseError> {
    // Central differences cannot resolve the jump of f'' at the cubic spline's knot.
    if (q - 0.5).abs() < 0.02 {
        return Ok(());
    }
    let kernel = Kernel::<K, T, D>::new(T::from_f64(h));
    let is_f32 = T::EPSILON.to_f64() > 1e-10;
    let norm = direction[..D]
        .iter()
        .map(|c| c * c)
        .sum::<f64>()
        .sqrt()
        .max(1e-12);
    let point: [f64; D] = core::array::from_fn(|a| direction[a] / norm * q * h);
    let gradient = kernel.gradient(point.map(T::from_f64));
    let relative_step = if is_f32 { 1e-3 } else { 1e-6 };
    let step = relative_step * if K::SINGULAR_AT_ORIGIN { q * h } else { h };
    let value_at = |p: [f64; D]| {
        kernel
            .value(T::from_f64(p.iter().map(|c| c * c).sum::<f64>().sqrt()))
            .to_f64()
    };
    // Scale of |∇W| at this radius (the singular kernel's grows like 1/q²).
    let scale = kernel.value_coefficient().to_f64() / h
        * if K::SINGULAR_AT_ORIGIN {
            1.0 / (q * q)
        } else {
            3.0
        };
    let tolerance = if is_f32 { 5e-3 } else { 1e-6 };
    for a in 0..D {
        let mut plus = point;
        let mut minus = point;
        plus[a] += step;
        minus[a] -= step;
        let difference = (value_at(plus) - value_at(minus)) / (2.0 * step);
        let error = (gradient[a].to_f64() - difference).abs() / scale;
        prop_assert!(
            error < tolerance,
            "{} {D}D h={h} q={q} axis {a}: ∇W {:?} vs FD {difference} (rel {error:e})",
            K::NAME,
            gradient[a]
        );
    }
    Ok(())
}

macro_rules! kernel_properties {
    ($name:ident, $t:ty, $moment_tolerance:expr) => {
        mod $name {
            use super::*;

            proptest! {
                #[test]
                fn integrals_hold_at_any_support_radius(h in support_radius()) {
                    for_each_kernel!(K => {
                        check_moments::<K, $t, 2>(h, $moment_tolerance)?;
                        check_moments::<K, $t, 3>(h, $moment_tolerance)?;
                    });
                }

                #[test]
                fn vanishes_at_and_beyond_support(h in support_radius(), s in 1.0f64..10.0) {
                    for_each_kernel!(K => {
                        check_outside::<K, $t, 2>(h, s)?;
                        check_outside::<K, $t, 3>(h, s)?;
                    });
                }

                #[test]
                fn non_negative_and_even(h in support_radius(), q in 0.001f64..0.999, d in prop::array::uniform3(-1.0f64..1.0)) {
                    for_each_kernel!(K => {
                        check_shape::<K, $t, 2>(h, q, d)?;
                        check_shape::<K, $t, 3>(h, q, d)?;
                    });
                }

                #[test]
                fn gradient_is_finite_difference_of_value(h in support_radius(), q in 0.05f64..0.99, d in prop::array::uniform3(-1.0f64..1.0)) {
                    for_each_kernel!(K => {
                        check_gradient::<K, $t, 2>(h, q, d)?;
                        check_gradient::<K, $t, 3>(h, q, d)?;
                    });
                }
            }
        }
    };
}

kernel_properties!(in_f64, f64, 1e-10);
kernel_properties!(in_f32, f32, 2e-5);

/// Closed forms exactly as `docs/physics.md` § Kernels writes them, one row per formula:
/// `(name, kernel function, formula, scale)`, compared at random (h, r) to
/// 1e-12 of the formula's natural scale (its constant over the power of h),
/// since the viscosity polynomial cancels near q = 1.
fn check_formulas(h: f64, q: f64) -> Result<(), TestCaseError> {
    let r = q * h;
    type K2<S> = Kernel<S, f64, 2>;
    type K3<S> = Kernel<S, f64, 3>;
    let rows: [(&str, f64, f64, f64); 12] = [
        (
            "poly6 2D W",
            K2::<Poly6>::new(h).value(r),
            4.0 / (PI * h.powi(8)) * (h * h - r * r).powi(3),
            4.0 / (PI * h * h),
        ),
        (
            "poly6 3D W",
            K3::<Poly6>::new(h).value(r),
            315.0 / (64.0 * PI * h.powi(9)) * (h * h - r * r).powi(3),
            315.0 / (64.0 * PI * h.powi(3)),
        ),
        (
            "spiky 2D W",
            K2::<Spiky>::new(h).value(r),
            10.0 / (PI * h.powi(5)) * (h - r).powi(3),
            10.0 / (PI * h * h),
        ),
        (
            "spiky 2D dW/dr",
            K2::<Spiky>::new(h).derivative(r),
            -30.0 / (PI * h.powi(5)) * (h - r).powi(2),
            30.0 / (PI * h.powi(3)),
        ),
        (
            "spiky 3D W",
            K3::<Spiky>::new(h).value(r),
            15.0 / (PI * h.powi(6)) * (h - r).powi(3),
            15.0 / (PI * h.powi(3)),
        ),
        (
            "viscosity 2D W",
            K2::<Viscosity>::new(h).value(r),
            10.0 / (3.0 * PI * h * h)
                * (-r.powi(3) / (2.0 * h.powi(3)) + r * r / (h * h) + h / (2.0 * r) - 1.0),
            10.0 / (3.0 * PI * h * h * q),
        ),
        (
            "viscosity 3D W",
            K3::<Viscosity>::new(h).value(r),
            15.0 / (2.0 * PI * h.powi(3))
                * (-r.powi(3) / (2.0 * h.powi(3)) + r * r / (h * h) + h / (2.0 * r) - 1.0),
            15.0 / (2.0 * PI * h.powi(3) * q),
        ),
        (
            "viscosity 2D ∇²W",
            K2::<Viscosity>::new(h).laplacian(r),
            40.0 / (PI * h.powi(5)) * (h - r),
            40.0 / (PI * h.powi(4)),
        ),
        (
            "viscosity 3D ∇²W",
            K3::<Viscosity>::new(h).laplacian(r),
            45.0 / (PI * h.powi(6)) * (h - r),
            45.0 / (PI * h.powi(5)),
        ),
        (
            "cubic spline 2D W",
            K2::<CubicSpline>::new(h).value(r),
            40.0 / (7.0 * PI * h * h)
                * if q <= 0.5 {
                    6.0 * (q.powi(3) - q * q) + 1.0
                } else {
                    2.0 * (1.0 - q).powi(3)
                },
            40.0 / (7.0 * PI * h * h),
        ),
        (
            "wendland 2D W",
            K2::<WendlandC2>::new(h).value(r),
            7.0 / (PI * h * h) * (1.0 - q).powi(4) * (1.0 + 4.0 * q),
            7.0 / (PI * h * h),
        ),
        (
            "wendland 3D W",
            K3::<WendlandC2>::new(h).value(r),
            21.0 / (2.0 * PI * h.powi(3)) * (1.0 - q).powi(4) * (1.0 + 4.0 * q),
            21.0 / (2.0 * PI * h.powi(3)),
        ),
    ];
    for (name, got, want, scale) in rows {
        prop_assert!(
            (got - want).abs() <= 1e-12 * scale,
            "{name} at h={h}, q={q}: {got} vs {want}"
        );
    }
    Ok(())
}

proptest! {
    #[test]
    fn constants_match_physics_md(h in support_radius(), q in 0.001f64..0.999) {
        check_formulas(h, q)?;
    }

    #[test]
    fn f32_agrees_with_f64(h in support_radius(), q in 0.01f64..0.999) {
        for_each_kernel!(K => {
            let k64 = Kernel::<K, f64, 2>::new(h);
            let k32 = Kernel::<K, f32, 2>::new(h as f32);
            let r = q * h;
            for (a, b, scale) in [
                (k64.value(r), k32.value(r as f32) as f64, k64.value_coefficient() / q),
                (k64.derivative(r), k32.derivative(r as f32) as f64, k64.value_coefficient() / (h * q * q)),
            ] {
                prop_assert!((a - b).abs() <= 1e-5 * scale, "{}: {a} vs {b}", K::NAME);
            }
        });
    }
}

/// Cross-check on a fine Cartesian lattice, with no coordinate transform, so
/// a wrong Jacobian in the polar quadrature cannot hide a wrong constant.
#[test]
fn lattice_sum_agrees_with_quadrature() {
    fn check<K: KernelShape, const D: usize>(cells_per_radius: usize) {
        let h = 0.37;
        let (integral, gradient, first) = lattice_moments::<K, f64, D>(h, cells_per_radius);
        // Lattice error: ≤ 1e-5 for the bounded kernels (spiky's gradient has a cone at 0);
        // ~spacing for the 1/r-singular viscosity kernel. A wrong Jacobian would be O(1).
        let tolerance = if K::SINGULAR_AT_ORIGIN { 5e-3 } else { 1e-4 };
        assert!(
            (integral - 1.0).abs() < tolerance,
            "{} {D}D lattice ∫W = {integral}",
            K::NAME
        );
        if !K::SINGULAR_AT_ORIGIN {
            assert!(
                gradient < tolerance,
                "{} {D}D lattice |∫∇W| = {gradient}",
                K::NAME
            );
        }
        for m in first {
            assert!(
                (m + 1.0).abs() < tolerance,
                "{} {D}D lattice first moment {m}",
                K::NAME
            );
        }
    }
    for_each_kernel!(K => {
        check::<K, 2>(400);
        check::<K, 3>(60);
    });
}

/// The finite-difference sweep of the moments module, in both precisions.
#[test]
fn derivative_sweep_matches_finite_difference() {
    for_each_kernel!(K => {
        let e64 = max_gradient_error::<K, f64, 2>(0.02);
        let e32 = max_gradient_error::<K, f32, 3>(0.02);
        assert!(e64 < 1e-6, "{}: f64 {e64:e}", K::NAME);
        assert!(e32 < 1e-3, "{}: f32 {e32:e}", K::NAME);
    });
}

/// A wrong constant must fail: scale the 2D poly6 value by 1.0001 and the
/// moment check must see it (guards against a test that cannot fail).
#[test]
fn moment_check_detects_a_wrong_constant() {
    #[derive(Clone, Copy, Debug, Default)]
    struct WrongPoly6;
    impl KernelShape for WrongPoly6 {
        const NAME: &'static str = "wrong_poly6";
        fn normalization(dim: usize) -> f64 {
            Poly6::normalization(dim) * 1.0001
        }
        fn shape<T: Real>(q: T) -> T {
            Poly6::shape(q)
        }
        fn shape_derivative<T: Real>(q: T) -> T {
            Poly6::shape_derivative(q)
        }
    }
    let m = moments::<WrongPoly6, f64, 2>(0.1);
    assert!((m.integral - 1.0001).abs() < 1e-10);
    assert!(check_moments::<WrongPoly6, f64, 2>(0.1, 1e-6).is_err());
}
