//! Prints the moment table of every kernel in 2D and 3D (f64 and f32) and
//! exits non-zero if any moment is off: what `cargo xtask integrals` shows.
//!
//! Run: `cargo run --release -p sph-kernels --example integrals`

use sph_kernels::moments::{Moments, lattice_moments, moments};
use sph_kernels::{KernelShape, Real, for_each_kernel};

/// Tolerance on every moment of the f64 quadrature (|∫W − 1| < 1e-6 is the
/// acceptance bar of issue 2; the quadrature itself is good to ~1e-12).
const TOLERANCE_F64: f64 = 1e-6;
/// f32 kernels carry ~1e-7 relative rounding per evaluation.
const TOLERANCE_F32: f64 = 2e-5;
/// Relative error of dW/dr against a central difference of W.
const GRADIENT_TOLERANCE_F64: f64 = 1e-6;
const GRADIENT_TOLERANCE_F32: f64 = 1e-3;
/// The Cartesian lattice sum is a crude, Jacobian-free cross-check.
const TOLERANCE_LATTICE: f64 = 5e-3;

fn row<K: KernelShape, T: Real, const D: usize>(precision: &str, tolerance: f64) -> bool {
    // A support radius far from 1 so that a wrong power of h shows up.
    let h = 0.037;
    let m: Moments<D> = moments::<K, T, D>(h);
    let (lattice_integral, lattice_gradient, lattice_first) =
        lattice_moments::<K, T, D>(h, if D == 2 { 400 } else { 60 });
    let first = m.first_moment.iter().fold(m.first_moment[0], |w, v| {
        if (v + 1.0).abs() > (w + 1.0).abs() {
            *v
        } else {
            w
        }
    });
    let lattice_first_worst = lattice_first
        .iter()
        .fold(0.0f64, |w, v| w.max((v + 1.0).abs()));
    let lattice_ok = (lattice_integral - 1.0).abs() < TOLERANCE_LATTICE
        && (K::SINGULAR_AT_ORIGIN || lattice_gradient < TOLERANCE_LATTICE)
        && lattice_first_worst < TOLERANCE_LATTICE;
    if !lattice_ok {
        println!(
            "  lattice: ∫W {lattice_integral:e}, ∫∇W·h {lattice_gradient:e}, first moment {lattice_first:?}"
        );
    }
    let gradient_tolerance = if precision == "f64" {
        GRADIENT_TOLERANCE_F64
    } else {
        GRADIENT_TOLERANCE_F32
    };
    let ok = m.worst_error() < tolerance && m.max_gradient_error < gradient_tolerance && lattice_ok;
    println!(
        "{:<13} {}D {:<4} {:>+12.3e} {:>11.2e} {:>+12.3e} {:>+12.3e} {:>10.2e} {:>+11.2e}  {}",
        K::NAME,
        D,
        precision,
        m.integral - 1.0,
        m.gradient_integral,
        first + 1.0,
        m.laplacian_second_moment - 2.0 * D as f64,
        m.max_gradient_error,
        lattice_integral - 1.0,
        if ok { "ok" } else { "FAIL" }
    );
    ok
}

fn main() {
    println!(
        "{:<13} {:<2} {:<4} {:>12} {:>11} {:>12} {:>12} {:>10} {:>11}",
        "kernel",
        "D",
        "prec",
        "∫W − 1",
        "|∫∇W|·h",
        "∫x∂xW + 1",
        "∫∇²W r² − 2D",
        "grad − FD",
        "lattice∫W−1"
    );
    let mut all_ok = true;
    for_each_kernel!(K => {
        all_ok &= row::<K, f64, 2>("f64", TOLERANCE_F64);
        all_ok &= row::<K, f64, 3>("f64", TOLERANCE_F64);
    });
    for_each_kernel!(K => {
        all_ok &= row::<K, f32, 2>("f32", TOLERANCE_F32);
        all_ok &= row::<K, f32, 3>("f32", TOLERANCE_F32);
    });
    if all_ok {
        println!(
            "all kernel moments within tolerance (f64 {TOLERANCE_F64:e}, f32 {TOLERANCE_F32:e}, lattice {TOLERANCE_LATTICE:e})"
        );
    } else {
        println!("FAILED: at least one kernel moment is out of tolerance");
        std::process::exit(1);
    }
}
