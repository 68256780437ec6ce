//! Numerical moments of a kernel: the checks that prove its constants.
//!
//! Two independent quadratures, so that a wrong Jacobian cannot hide:
//! - [`moments`]: composite Gauss–Legendre in `r` (panels that put every knot
//!   of a piecewise kernel on a panel edge) times a uniform rule in angle
//!   (exact for trigonometric polynomials), in polar (2D) or spherical (3D)
//!   coordinates. Exact up to rounding (about 1e-13) for all five kernels.
//! - [`lattice_moments`]: a plain sum over a fine Cartesian lattice, `Σ f(x) a^D`,
//!   with a deliberately asymmetric offset. Crude (error ~ lattice spacing for
//!   the singular viscosity kernel) but uses no coordinate transform at all.
//!
//! All sums are accumulated in `f64`; the kernel is evaluated in `T`, so the
//! `f32` kernels are checked at their own precision.

use core::f64::consts::PI;

use crate::{Kernel, KernelShape, Real};

/// Gauss–Legendre nodes and weights on `[-1, 1]` with `N` points,
/// computed by Newton iteration on the Legendre polynomial (no tables to mistype).
#[derive(Clone, Copy, Debug)]
pub struct GaussLegendre<const N: usize> {
    /// Nodes in ascending order.
    pub nodes: [f64; N],
    /// Weights, summing to 2.
    pub weights: [f64; N],
}

impl<const N: usize> GaussLegendre<N> {
    /// Computes the `N`-point rule (exact for polynomials of degree `2N − 1`).
    pub fn new() -> Self {
        let mut nodes = [0.0; N];
        let mut weights = [0.0; N];
        let n = N as f64;
        for i in 0..N {
            // Chebyshev-like initial guess for the i-th root, then Newton.
            let mut x = -(PI * (i as f64 + 0.75) / (n + 0.5)).cos();
            let mut derivative = 1.0;
            for _ in 0..100 {
                let (p, dp) = legendre(N, x);
                derivative = dp;
                let step = p / dp;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre(N, x);
            let dp = if dp.is_finite() { dp } else { derivative };
            nodes[i] = x;
            weights[i] = 2.0 / ((1.0 - x * x) * dp * dp);
        }
        Self { nodes, weights }
    }

    /// `∫_a^b f(x) dx` by this rule.
    pub fn integrate(&self, a: f64, b: f64, mut f: impl FnMut(f64) -> f64) -> f64 {
        let half = 0.5 * (b - a);
        let mid = 0.5 * (a + b);
        let mut sum = 0.0;
        for (x, w) in self.nodes.iter().zip(&self.weights) {
            sum += w * f(mid + half * x);
        }
        sum * half
    }
}

impl<const N: usize> Default for GaussLegendre<N> {
    fn default() -> Self {
        Self::new()
    }
}

/// `(P_n(x), P_n'(x))` by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let k = k as f64;
        let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

/// The moments of one kernel in `D` dimensions, as measured by a quadrature.
///
/// For a correct kernel: `integral = 1`, `gradient_integral = 0`,
/// `first_moment = −1` on every axis, `laplacian_second_moment = 2D`
/// (4 in 2D, 6 in 3D), `max_gradient_error ≈ 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments<const D: usize> {
    /// `∫ W dV` (dimensionless).
    pub integral: f64,
    /// `max_a |∫ ∂W/∂x_a dV| · h` (dimensionless; made scale-free by `h`).
    pub gradient_integral: f64,
    /// `∫ x_a ∂W/∂x_a dV` for each axis `a` (dimensionless).
    pub first_moment: [f64; D],
    /// `∫ ∇²W · r² dV`, the second moment of the force's Laplacian form.
    pub laplacian_second_moment: f64,
    /// `max |dW/dr − (W(r+δ) − W(r−δ))/2δ| / max |dW/dr|` over a sweep of `r`
    /// in the support (the singular viscosity kernel is sampled from `q = 0.05`).
    pub max_gradient_error: f64,
}

impl<const D: usize> Moments<D> {
    /// The largest deviation of any moment from its exact value; 0 for a
    /// perfect kernel and quadrature.
    /// The finite-difference check is not included: its error is set by the
    /// difference step, not by the kernel (see [`max_gradient_error`]).
    pub fn worst_error(&self) -> f64 {
        let mut worst = (self.integral - 1.0)
            .abs()
            .max(self.gradient_integral)
            .max((self.laplacian_second_moment - 2.0 * D as f64).abs() / (2.0 * D as f64));
        for m in self.first_moment {
            worst = worst.max((m + 1.0).abs());
        }
        worst
    }
}

/// Radial panels: two equal panels of a 24-point rule, so the cubic spline's
/// knot at `q = ½` lies on a panel edge. Every moment integrand here is a
/// polynomial in `r` of degree ≤ 12 on each panel (the Jacobian cancels the
/// viscosity kernel's `1/r`), which a 24-point rule integrates exactly.
const RADIAL_PANELS: usize = 2;
/// Angular points per full turn: the uniform rule is exact for trigonometric
/// polynomials of degree < 32, and the integrands have degree ≤ 2.
const ANGULAR_POINTS: usize = 32;

/// Moments of kernel `K` in `T` precision at support radius `h`, by polar
/// (2D) or spherical (3D) Gauss–Legendre quadrature.
pub fn moments<K: KernelShape, T: Real, const D: usize>(support_radius: f64) -> Moments<D> {
    let kernel = Kernel::<K, T, D>::new(T::from_f64(support_radius));
    let h = support_radius;
    let radial = GaussLegendre::<24>::new();
    let polar = GaussLegendre::<16>::new();

    let mut integral = 0.0;
    let mut gradient_integral = [0.0; D];
    let mut first_moment = [0.0; D];
    let mut laplacian_second_moment = 0.0;

    let mut accumulate = |point: [f64; D], r: f64, weight: f64| {
        let rt = T::from_f64(r);
        integral += weight * kernel.value(rt).to_f64();
        let gradient = kernel.gradient(point.map(T::from_f64));
        for a in 0..D {
            let g = gradient[a].to_f64();
            gradient_integral[a] += weight * g;
            first_moment[a] += weight * point[a] * g;
        }
        laplacian_second_moment += weight * kernel.laplacian(rt).to_f64() * r * r;
    };

    let panel = h / RADIAL_PANELS as f64;
    for p in 0..RADIAL_PANELS {
        let (a, b) = (p as f64 * panel, (p + 1) as f64 * panel);
        let half = 0.5 * (b - a);
        for (x, w_r) in radial.nodes.iter().zip(&radial.weights) {
            let r = 0.5 * (a + b) + half * x;
            let w_r = w_r * half;
            match D {
                2 => {
                    for k in 0..ANGULAR_POINTS {
                        let theta = 2.0 * PI * (k as f64 + 0.5) / ANGULAR_POINTS as f64;
                        let coords = [r * theta.cos(), r * theta.sin(), 0.0];
                        let weight = w_r * r * 2.0 * PI / ANGULAR_POINTS as f64;
                        accumulate(core::array::from_fn(|a| coords[a]), r, weight);
                    }
                }
                3 => {
                    for (mu, w_mu) in polar.nodes.iter().zip(&polar.weights) {
                        let sin_theta = (1.0 - mu * mu).sqrt();
                        for k in 0..ANGULAR_POINTS {
                            let phi = 2.0 * PI * (k as f64 + 0.5) / ANGULAR_POINTS as f64;
                            let coords =
                                [r * sin_theta * phi.cos(), r * sin_theta * phi.sin(), r * mu];
                            let weight = w_r * r * r * w_mu * 2.0 * PI / ANGULAR_POINTS as f64;
                            accumulate(core::array::from_fn(|a| coords[a]), r, weight);
                        }
                    }
                }
                _ => unreachable!("Kernel::new rejects other dimensions"),
            }
        }
    }

    Moments {
        integral,
        gradient_integral: gradient_integral.iter().fold(0.0f64, |m, g| m.max(g.abs())) * h,
        first_moment,
        laplacian_second_moment,
        max_gradient_error: max_gradient_error::<K, T, D>(h),
    }
}

/// `max |dW/dr − central difference of W| / max |dW/dr|` over 2000 radii in the support.
///
/// The step is `10⁻⁵` (f64) or `3·10⁻³` (f32) times `h` (times `r` for a
/// kernel singular at the origin): about the cube root of the machine
/// epsilon, which balances truncation and rounding error.
pub fn max_gradient_error<K: KernelShape, T: Real, const D: usize>(support_radius: f64) -> f64 {
    let kernel = Kernel::<K, T, D>::new(T::from_f64(support_radius));
    let h = support_radius;
    let relative_step = if T::EPSILON.to_f64() > 1e-10 {
        3e-3
    } else {
        1e-5
    };
    // The viscosity kernel is singular at 0: start the sweep away from it and
    // shrink the step with r, so truncation error stays small next to 1/r.
    let start = if K::SINGULAR_AT_ORIGIN { 0.05 * h } else { 0.0 };
    let samples = 2000;
    let (mut max_error, mut max_derivative) = (0.0f64, 0.0f64);
    for k in 0..samples {
        let r = start + (h - start) * (k as f64 + 0.5) / samples as f64;
        let step = relative_step * if K::SINGULAR_AT_ORIGIN { r } else { h };
        if r - step < 0.0 || r + step > h {
            continue;
        }
        let derivative = kernel.derivative(T::from_f64(r)).to_f64();
        let difference = (kernel.value(T::from_f64(r + step)).to_f64()
            - kernel.value(T::from_f64(r - step)).to_f64())
            / (2.0 * step);
        max_error = max_error.max((derivative - difference).abs());
        max_derivative = max_derivative.max(derivative.abs());
    }
    max_error / max_derivative
}

/// `∫ W dV`, `max |∫∇W dV|·h` and the first moments of `∇W`, by a plain sum
/// over a Cartesian lattice of `cells_per_radius` points per `h`, offset from
/// the origin by an irrational fraction of a cell so no point hits `r = 0`.
///
/// Returns `(integral, gradient_integral, first_moment)`. For a kernel
/// singular at the origin the gradient integral is only a principal value
/// (`|∇W| ~ r⁻²`), which a lattice sum cannot resolve; it is then meaningless.
pub fn lattice_moments<K: KernelShape, T: Real, const D: usize>(
    support_radius: f64,
    cells_per_radius: usize,
) -> (f64, f64, [f64; D]) {
    let kernel = Kernel::<K, T, D>::new(T::from_f64(support_radius));
    let h = support_radius;
    let spacing = h / cells_per_radius as f64;
    let offset = [0.312_345_678, 0.577_215_664, 0.141_421_356];
    let n = cells_per_radius as i64 + 1;
    let cell_volume = spacing.powi(D as i32);
    let mut integral = 0.0;
    let mut gradient_integral = [0.0; D];
    let mut first_moment = [0.0; D];
    let mut index = [-n; D];
    loop {
        let point: [f64; D] = core::array::from_fn(|a| (index[a] as f64 + offset[a]) * spacing);
        let r = point.iter().map(|c| c * c).sum::<f64>().sqrt();
        if r < h {
            integral += cell_volume * kernel.value(T::from_f64(r)).to_f64();
            let gradient = kernel.gradient(point.map(T::from_f64));
            for a in 0..D {
                let g = gradient[a].to_f64();
                gradient_integral[a] += cell_volume * g;
                first_moment[a] += cell_volume * point[a] * g;
            }
        }
        // Odometer over the D lattice indices in [−n, n).
        let mut axis = 0;
        loop {
            index[axis] += 1;
            if index[axis] < n {
                break;
            }
            index[axis] = -n;
            axis += 1;
            if axis == D {
                let worst = gradient_integral.iter().fold(0.0f64, |m, g| m.max(g.abs())) * h;
                return (integral, worst, first_moment);
            }
        }
    }
}
