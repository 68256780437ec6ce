//! The fluid–fluid pair loops of the DFSPH scheme ([`crate::dfsph`]), laid
//! out as the WCSPH passes are ([`crate::passes`]): particles in the grid's
//! slot order, the 3 × 3 cells around a particle read as contiguous slot
//! spans, [`LANES`](crate::lanes::LANES) candidates at a time, every lane with its own running
//! sum, the lanes added in a fixed order. Each pass is a per-particle gather
//! (it writes only its own particle's sum), so the result does not depend
//! on the thread count, and the AVX and portable lanes give the same bits.
//!
//! Three sums, all over the density kernel's gradient `∇W_ij = f(r) (x_i − x_j)`:
//! - [`FactorPass`]: `Σ_j ∇W_ij` and `Σ_j |∇W_ij|²`, for the factor α_i;
//! - [`DivergencePass`]: `Σ_j (v_i − v_j)·∇W_ij`, the rate of density change;
//! - [`KappaPass`]: `Σ_j (κ_i + κ_j) ∇W_ij`, the pressure's velocity change.
//!
//! The kernel is a type parameter, matched once per run ([`select`]).

use glam::Vec2;
use sph_spatial::{CellSpans, Grid};

use crate::lanes::{F8, Lanes, span_chunks};
use crate::pairs::{GradientShape, PairConstants, Poly6Shape, Wendland, support_fraction};
use crate::params::{DensityKernel, FluidParameters};

/// `Σ_j ∇W_ij` and `Σ_j |∇W_ij|²` for the slots `first .. first + g.len()`.
pub(crate) type FactorPass = fn(&Grid, &PairConstants, usize, &mut [Vec2], &mut [f32]);

/// `Σ_j (v_i − v_j)·∇W_ij` from the slot-ordered, padded velocity components,
/// for the slots `first .. first + out.len()`.
pub(crate) type DivergencePass = fn(&Grid, &PairConstants, &[f32], &[f32], usize, &mut [f32]);

/// `Σ_j (κ_i + κ_j) ∇W_ij` from the slot-ordered, padded κ, for the slots
/// `first .. first + out.len()`.
pub(crate) type KappaPass = fn(&Grid, &PairConstants, &[f32], usize, &mut [Vec2]);

/// The three passes of one density kernel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DfsphPasses {
    pub factor: FactorPass,
    pub divergence: DivergencePass,
    pub kappa: KappaPass,
    /// The gradient factor `f(r)` of one wall pair (`∇W = f(r) r⃗`).
    pub wall_gradient: fn(f32, &PairConstants) -> f32,
}

/// The passes for the run's density kernel: matched once, here.
pub(crate) fn select(p: &FluidParameters) -> DfsphPasses {
    match p.density_kernel {
        DensityKernel::WendlandC2 => passes_for::<Wendland>(),
        DensityKernel::Poly6 => passes_for::<Poly6Shape>(),
    }
}

fn passes_for<G: GradientShape>() -> DfsphPasses {
    DfsphPasses {
        factor: factor::<G>,
        divergence: divergence::<G>,
        kappa: kappa::<G>,
        wall_gradient: wall_gradient::<G>,
    }
}

fn wall_gradient<G: GradientShape>(d: f32, c: &PairConstants) -> f32 {
    G::factor(d * d, d, support_fraction(d, c), 1.0, c)
}

/// Runs `$body` once per chunk of [`LANES`](crate::lanes::LANES) candidates of slot `$i`'s spans,
/// with `$j` the chunk's first slot, `$dx`, `$dy` the lanes' `x_i − x_j`,
/// `$r2` their squared distance and `$grad` the gradient factor (zero out of
/// the support and on masked lanes), the full chunks and the masked last one
/// as [`span_chunks`] runs them. A macro, not a closure, so that the body
/// is compiled with the AVX features of the pass that expands it.
macro_rules! for_each_chunk {
    ($L:ty, $G:ty, $grid:expr, $c:expr, $i:expr, $spans:expr,
     |$j:ident, $dx:ident, $dy:ident, $r2:ident, $grad:ident| $body:block) => {{
        let (xs, ys) = ($grid.slot_x(), $grid.slot_y());
        for span in $spans.as_slice() {
            let (qx, qy) = (
                <$L>::splat(xs[$i] - span.shift.x),
                <$L>::splat(ys[$i] - span.shift.y),
            );
            let (start, len) = (span.start as usize, (span.end - span.start) as usize);
            macro_rules! chunk {
                ($k:expr, $mask:expr) => {{
                    let mask = $mask;
                    let $j = start + $k;
                    let $dx = qx - <$L>::load(xs, $j);
                    let $dy = qy - <$L>::load(ys, $j);
                    let $r2 = $dx.mul_add($dx, $dy * $dy);
                    let r = $r2.sqrt();
                    let t = support_fraction(r, $c) * mask;
                    let $grad = <$G>::factor($r2, r, t, mask, $c);
                    $body
                }};
            }
            span_chunks!($L, len, chunk);
        }
    }};
}

/// Declares a pass: the dispatcher (AVX when the CPU has it, else the
/// portable lanes), its AVX instantiation and the generic body.
macro_rules! pass {
    ($name:ident, $avx:ident, $imp:ident, ($($arg:ident: $ty:ty),*), $body:item) => {
        fn $name<G: GradientShape>($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if crate::lanes::avx::available() {
                // SAFETY: AVX2 and FMA were detected.
                #[allow(unsafe_code)]
                unsafe {
                    $avx::<G>($($arg),*)
                };
                return;
            }
            $imp::<F8, G>($($arg),*);
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(unsafe_code)]
        #[target_feature(enable = "avx,avx2,fma")]
        unsafe fn $avx<G: GradientShape>($($arg: $ty),*) {
            $imp::<crate::lanes::avx::Avx8, G>($($arg),*);
        }

        $body
    };
}

/// The spans of slot `i`'s cell, cached across consecutive slots of one cell.
#[inline(always)]
fn spans_of(grid: &Grid, i: usize, cached: &mut ((u32, u32), CellSpans)) {
    let cell = grid.slot_cell(i);
    if cell != cached.0 {
        *cached = (cell, grid.spans_of_cell(cell.0, cell.1));
    }
}

pass!(
    factor,
    factor_avx,
    factor_impl,
    (grid: &Grid, c: &PairConstants, first: usize, g: &mut [Vec2], s2: &mut [f32]),
    #[inline(always)]
    fn factor_impl<L: Lanes, G: GradientShape>(
        grid: &Grid,
        c: &PairConstants,
        first: usize,
        g: &mut [Vec2],
        s2: &mut [f32],
    ) {
        let mut cached = ((u32::MAX, u32::MAX), CellSpans::default());
        for (s, (g, s2)) in g.iter_mut().zip(s2.iter_mut()).enumerate() {
            let i = first + s;
            spans_of(grid, i, &mut cached);
            let zero = L::splat(0.0);
            let (mut gx, mut gy, mut ss) = (zero, zero, zero);
            for_each_chunk!(L, G, grid, c, i, cached.1, |_j, dx, dy, r2, grad| {
                gx = grad.mul_add(dx, gx);
                gy = grad.mul_add(dy, gy);
                ss = (grad * grad).mul_add(r2, ss);
            });
            *g = Vec2::new(gx.sum(), gy.sum());
            *s2 = ss.sum();
        }
    }
);

pass!(
    divergence,
    divergence_avx,
    divergence_impl,
    (grid: &Grid, c: &PairConstants, vx: &[f32], vy: &[f32], first: usize, out: &mut [f32]),
    #[inline(always)]
    fn divergence_impl<L: Lanes, G: GradientShape>(
        grid: &Grid,
        c: &PairConstants,
        vx: &[f32],
        vy: &[f32],
        first: usize,
        out: &mut [f32],
    ) {
        let mut cached = ((u32::MAX, u32::MAX), CellSpans::default());
        for (s, out) in out.iter_mut().enumerate() {
            let i = first + s;
            spans_of(grid, i, &mut cached);
            let (vxi, vyi) = (L::splat(vx[i]), L::splat(vy[i]));
            let mut acc = L::splat(0.0);
            for_each_chunk!(L, G, grid, c, i, cached.1, |j, dx, dy, _r2, grad| {
                let (dvx, dvy) = (vxi - L::load(vx, j), vyi - L::load(vy, j));
                acc = grad.mul_add(dvx.mul_add(dx, dvy * dy), acc);
            });
            *out = acc.sum();
        }
    }
);

pass!(
    kappa,
    kappa_avx,
    kappa_impl,
    (grid: &Grid, c: &PairConstants, k: &[f32], first: usize, out: &mut [Vec2]),
    #[inline(always)]
    fn kappa_impl<L: Lanes, G: GradientShape>(
        grid: &Grid,
        c: &PairConstants,
        k: &[f32],
        first: usize,
        out: &mut [Vec2],
    ) {
        let mut cached = ((u32::MAX, u32::MAX), CellSpans::default());
        for (s, out) in out.iter_mut().enumerate() {
            let i = first + s;
            spans_of(grid, i, &mut cached);
            let ki = L::splat(k[i]);
            let zero = L::splat(0.0);
            let (mut ax, mut ay) = (zero, zero);
            for_each_chunk!(L, G, grid, c, i, cached.1, |j, dx, dy, _r2, grad| {
                let w = (ki + L::load(k, j)) * grad;
                ax = w.mul_add(dx, ax);
                ay = w.mul_add(dy, ay);
            });
            *out = Vec2::new(ax.sum(), ay.sum());
        }
    }
);

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use sph_spatial::{GridConfig, OutOfBounds, Periodic};

    /// The AVX and portable lanes give the same bits in every pass, and the
    /// sums match a brute-force scalar loop over all pairs within 1e-5 of
    /// their magnitude.
    #[test]
    fn passes_match_a_scalar_reference_and_avx_matches_portable() {
        let h = 0.02f32;
        let mut grid = Grid::new(GridConfig {
            min: Vec2::ZERO,
            max: Vec2::new(0.2, 0.2),
            cell_size: h,
            out_of_bounds: OutOfBounds::Clamp,
            periodic: Periodic::default(),
        })
        .unwrap();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let dx = 0.01f32;
        let mut positions = Vec::new();
        for j in 0..18 {
            for i in 0..18 {
                positions.push(
                    Vec2::new(i as f32 + 1.0, j as f32 + 1.0) * dx
                        + Vec2::new(rand() - 0.5, rand() - 0.5) * (0.3 * dx),
                );
            }
        }
        grid.rebuild(&positions).unwrap();
        let n = positions.len();
        let len = n + sph_spatial::SLOT_PADDING;
        let (mut vx, mut vy, mut k) = (vec![0.0; len], vec![0.0; len], vec![0.0; len]);
        for s in 0..n {
            vx[s] = rand() - 0.5;
            vy[s] = rand() - 0.5;
            k[s] = rand();
        }
        let c = PairConstants::new(h);
        let (xs, ys) = (grid.slot_x(), grid.slot_y());
        let pos = |s: usize| Vec2::new(xs[s], ys[s]);
        let run = |avx: bool| {
            let (mut g, mut s2, mut div, mut kap) = (
                vec![Vec2::ZERO; n],
                vec![0.0; n],
                vec![0.0; n],
                vec![Vec2::ZERO; n],
            );
            if avx {
                // SAFETY: only called when AVX2 and FMA were detected.
                #[allow(unsafe_code)]
                unsafe {
                    factor_avx::<Wendland>(&grid, &c, 0, &mut g, &mut s2);
                    divergence_avx::<Wendland>(&grid, &c, &vx, &vy, 0, &mut div);
                    kappa_avx::<Wendland>(&grid, &c, &k, 0, &mut kap);
                }
            } else {
                factor_impl::<F8, Wendland>(&grid, &c, 0, &mut g, &mut s2);
                divergence_impl::<F8, Wendland>(&grid, &c, &vx, &vy, 0, &mut div);
                kappa_impl::<F8, Wendland>(&grid, &c, &k, 0, &mut kap);
            }
            (g, s2, div, kap)
        };
        let portable = run(false);
        for i in 0..n {
            let (mut g, mut s2, mut div, mut kap) = (Vec2::ZERO, 0.0f32, 0.0f32, Vec2::ZERO);
            let mut scale = (0.0f32, 0.0f32, 0.0f32);
            for j in 0..n {
                let r = pos(i) - pos(j);
                let d = r.length();
                let grad = wall_gradient::<Wendland>(d, &c) * r;
                let v = Vec2::new(vx[i] - vx[j], vy[i] - vy[j]);
                g += grad;
                s2 += grad.length_squared();
                div += v.dot(grad);
                kap += (k[i] + k[j]) * grad;
                scale.0 += grad.length();
                scale.1 += v.length() * grad.length();
                scale.2 += (k[i] + k[j]) * grad.length();
            }
            let close = |a: f32, b: f32, s: f32| (a - b).abs() <= 1e-5 * s + 1e-30;
            assert!(close(portable.0[i].x, g.x, scale.0) && close(portable.0[i].y, g.y, scale.0));
            assert!(close(portable.1[i], s2, s2));
            assert!(close(portable.2[i], div, scale.1));
            assert!(
                close(portable.3[i].x, kap.x, scale.2) && close(portable.3[i].y, kap.y, scale.2)
            );
        }
        if crate::lanes::avx::available() {
            let avx = run(true);
            let bits = |v: &[Vec2]| {
                v.iter()
                    .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                    .collect::<Vec<_>>()
            };
            let fbits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&portable.0), bits(&avx.0));
            assert_eq!(fbits(&portable.1), fbits(&avx.1));
            assert_eq!(fbits(&portable.2), fbits(&avx.2));
            assert_eq!(bits(&portable.3), bits(&avx.3));
        }
    }
}
