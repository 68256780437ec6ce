//! The fluid–fluid pair loops of the DFSPH scheme ([`crate::dfsph`]).
//!
//! Once per step, the factor pass walks the 3 × 3 cells around each particle
//! as the WCSPH passes do ([`crate::passes`]): particles in the grid's slot
//! order, the cells read as contiguous slot spans,
//! [`LANES`](crate::lanes::LANES) candidates at a time, every lane with its
//! own running sum, the lanes added in a fixed order. Besides the sums of the
//! factor α it lists, per chunk of slots, every neighbour within the support
//! with its kernel gradient ([`ChunkPairs`]). The solver iterations then read
//! that list instead of searching the cells and evaluating the kernel again:
//! a cell search offers about three candidates per neighbour, and the
//! iterations are most of a DFSPH step (BENCHMARKS.md, "DFSPH: the solves
//! read a neighbour list"). Each pass is a per-particle gather (it writes
//! only its own particle's sum, in the list's fixed order), so the result
//! does not depend on the thread count, and the AVX and portable paths give
//! the same bits (the list passes' multiply–adds are fused on both).
//!
//! Three sums, all over the density kernel's gradient `∇W_ij = f(r) (x_i − x_j)`:
//! - [`FactorPass`]: `Σ_j ∇W_ij` and `Σ_j |∇W_ij|²`, for the factor α_i,
//!   and the list;
//! - [`divergence`]: `Σ_j (v_i − v_j)·∇W_ij`, the rate of density change;
//! - [`kappa`]: `Σ_j (κ_i + κ_j) ∇W_ij`, the pressure's velocity change.
//!
//! The transport velocity's sub-steps ([`TransportPass`]) walk the same list
//! but evaluate the gradient again at the positions the sub-step reached.
//!
//! The kernel is a type parameter of the factor pass, matched once per run
//! ([`select`]); the list passes do not depend on it.

use glam::Vec2;
use sph_spatial::{CellSpans, Grid};

use crate::lanes::{F8, LANES, Lanes, span_chunks};
use crate::pairs::{GradientShape, PairConstants, Poly6Shape, Wendland, support_fraction};
use crate::params::{DensityKernel, FluidParameters};

/// One chunk of slots' fluid neighbours within the support, with their
/// kernel gradients `∇W_ij`, in a fixed order (the cell spans' order).
/// Written by the factor pass at the step's positions, read by every
/// iteration of both solves.
#[derive(Debug, Default)]
pub(crate) struct ChunkPairs {
    /// Per slot of the chunk, one past its last entry.
    ends: Vec<u32>,
    /// Each entry's neighbour slot.
    slots: Vec<u32>,
    /// Each entry's `∇W_ij`, x and y.
    gradient_x: Vec<f32>,
    gradient_y: Vec<f32>,
}

impl ChunkPairs {
    /// Empties the ends; the entries keep their storage (overwritten).
    fn clear(&mut self) {
        self.ends.clear();
    }

    /// The entries of the chunk's slot `s`: neighbour slots, `∂W/∂x`, `∂W/∂y`.
    #[inline(always)]
    pub(crate) fn of(&self, s: usize) -> (&[u32], &[f32], &[f32]) {
        let start = if s == 0 { 0 } else { self.ends[s - 1] as usize };
        let range = start..self.ends[s] as usize;
        (
            &self.slots[range.clone()],
            &self.gradient_x[range.clone()],
            &self.gradient_y[range],
        )
    }

    /// The number of listed pairs.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.ends.last().map_or(0, |&e| e as usize)
    }

    /// Room for `extra` more entries after the first `len`.
    fn reserve(&mut self, len: usize, extra: usize) {
        if self.slots.len() < len + extra {
            let grown = 2 * (len + extra);
            self.slots.resize(grown, 0);
            self.gradient_x.resize(grown, 0.0);
            self.gradient_y.resize(grown, 0.0);
        }
    }
}

/// `Σ_j ∇W_ij` and `Σ_j |∇W_ij|²` for the slots `first .. first + g.len()`,
/// and their neighbours listed into the [`ChunkPairs`].
pub(crate) type FactorPass =
    fn(&Grid, &PairConstants, usize, &mut [Vec2], &mut [f32], &mut ChunkPairs);

/// The transport sums `Σ_j m (1/ρ_i² + 1/ρ_j²) ∇W_ij` over the listed
/// neighbours at the positions given, for the slots `first ..` of the chunk.
pub(crate) type TransportPass =
    fn(&ChunkPairs, &TransportInputs<'_>, usize, &PairConstants, &mut [Vec2]);

/// What a transport sub-step reads: positions and inverse densities in slot
/// order, which particles move, and the periods of the periodic axes.
pub(crate) struct TransportInputs<'a> {
    pub positions: &'a [Vec2],
    pub inv_density: &'a [f32],
    pub free: &'a [bool],
    /// A fluid particle's mass (kg/m).
    pub mass: f32,
    /// The domain's extent on each periodic axis (0 where it is not
    /// periodic); a pair's separation is taken to its nearest image.
    pub period: Vec2,
}

/// The passes of one density kernel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DfsphPasses {
    pub factor: FactorPass,
    /// The gradient factor `f(r)` of one wall pair (`∇W = f(r) r⃗`).
    pub wall_gradient: fn(f32, &PairConstants) -> f32,
    /// The transport sums of a sub-step ([`TransportPass`]).
    pub transport: TransportPass,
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
        wall_gradient: wall_gradient::<G>,
        transport: transport::<G>,
    }
}

/// The nearest image of `d` on the periodic axes (`period` 0 elsewhere).
#[inline(always)]
fn nearest_image(d: f32, period: f32) -> f32 {
    if period > 0.0 {
        d - period * (d / period).round()
    } else {
        d
    }
}

fn transport<G: GradientShape>(
    pairs: &ChunkPairs,
    inputs: &TransportInputs<'_>,
    first: usize,
    c: &PairConstants,
    out: &mut [Vec2],
) {
    let (x, inv_rho) = (inputs.positions, inputs.inv_density);
    for (s, out) in out.iter_mut().enumerate() {
        let i = first + s;
        if !inputs.free[i] {
            *out = Vec2::ZERO;
            continue;
        }
        let inv_rho_i2 = inv_rho[i] * inv_rho[i];
        let (mut sx, mut sy) = (0.0f32, 0.0f32);
        let (slots, _, _) = pairs.of(s);
        for &j in slots {
            let j = j as usize;
            let dx = nearest_image(x[i].x - x[j].x, inputs.period.x);
            let dy = nearest_image(x[i].y - x[j].y, inputs.period.y);
            let r2 = dx.mul_add(dx, dy * dy);
            let r = r2.sqrt();
            let t = support_fraction(r, c);
            let f = inv_rho[j].mul_add(inv_rho[j], inv_rho_i2) * G::factor(r2, r, t, 1.0, c);
            sx = f.mul_add(dx, sx);
            sy = f.mul_add(dy, sy);
        }
        *out = inputs.mass * Vec2::new(sx, sy);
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
    (
        grid: &Grid,
        c: &PairConstants,
        first: usize,
        g: &mut [Vec2],
        s2: &mut [f32],
        pairs: &mut ChunkPairs
    ),
    #[inline(always)]
    fn factor_impl<L: Lanes, G: GradientShape>(
        grid: &Grid,
        c: &PairConstants,
        first: usize,
        g: &mut [Vec2],
        s2: &mut [f32],
        pairs: &mut ChunkPairs,
    ) {
        pairs.clear();
        let mut len = 0usize;
        let mut cached = ((u32::MAX, u32::MAX), CellSpans::default());
        for (s, (g, s2)) in g.iter_mut().zip(s2.iter_mut()).enumerate() {
            let i = first + s;
            spans_of(grid, i, &mut cached);
            // Room for all of the particle's candidates.
            let room: usize = cached
                .1
                .as_slice()
                .iter()
                .map(|span| ((span.end - span.start) as usize).div_ceil(LANES) * LANES)
                .sum();
            pairs.reserve(len, room);
            let slots = &mut pairs.slots[len..len + room];
            let gradient_x = &mut pairs.gradient_x[len..len + room];
            let gradient_y = &mut pairs.gradient_y[len..len + room];
            let mut k = 0usize;
            let zero = L::splat(0.0);
            let (mut gx, mut gy, mut ss) = (zero, zero, zero);
            for_each_chunk!(L, G, grid, c, i, cached.1, |j, dx, dy, r2, grad| {
                gx = grad.mul_add(dx, gx);
                gy = grad.mul_add(dy, gy);
                ss = (grad * grad).mul_add(r2, ss);
                // Zero out of the support and on masked lanes: not listed;
                // the listed lanes are visited by their bits, in lane order.
                let mut bits = grad.nonzero_bits();
                if (j..j + LANES).contains(&i) {
                    bits &= !(1 << (i - j));
                }
                if bits != 0 {
                    let (x, y) = ((grad * dx).to_array(), (grad * dy).to_array());
                    while bits != 0 {
                        let lane = bits.trailing_zeros() as usize;
                        slots[k] = (j + lane) as u32;
                        gradient_x[k] = x[lane];
                        gradient_y[k] = y[lane];
                        k += 1;
                        bits &= bits - 1;
                    }
                }
            });
            *g = Vec2::new(gx.sum(), gy.sum());
            *s2 = ss.sum();
            len += k;
            pairs.ends.push(len as u32);
        }
    }
);

/// Declares a list pass: the dispatcher (the body compiled with FMA when the
/// CPU has it; `f32::mul_add` is fused on both paths, so the bits agree) and
/// its FMA instantiation.
macro_rules! list_pass {
    ($name:ident, $fma:ident, $imp:ident, ($($arg:ident: $ty:ty),*)) => {
        pub(crate) fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            if crate::lanes::avx::available() {
                // SAFETY: AVX2 and FMA were detected.
                #[allow(unsafe_code)]
                unsafe {
                    $fma($($arg),*)
                };
                return;
            }
            $imp($($arg),*);
        }

        #[cfg(target_arch = "x86_64")]
        #[allow(unsafe_code)]
        #[target_feature(enable = "avx,avx2,fma")]
        unsafe fn $fma($($arg: $ty),*) {
            $imp($($arg),*);
        }
    };
}

list_pass!(
    divergence,
    divergence_fma,
    divergence_impl,
    (pairs: &ChunkPairs, vx: &[f32], vy: &[f32], first: usize, out: &mut [f32])
);

/// `Σ_j (v_i − v_j)·∇W_ij` from the slot-ordered, padded velocity components,
/// for the slots `first .. first + out.len()` of the chunk `pairs` lists.
#[inline(always)]
fn divergence_impl(pairs: &ChunkPairs, vx: &[f32], vy: &[f32], first: usize, out: &mut [f32]) {
    for (s, out) in out.iter_mut().enumerate() {
        let i = first + s;
        let (vxi, vyi) = (vx[i], vy[i]);
        let mut acc = 0.0f32;
        let (slots, gx, gy) = pairs.of(s);
        for ((&j, &gx), &gy) in slots.iter().zip(gx).zip(gy) {
            let j = j as usize;
            acc = gx.mul_add(vxi - vx[j], gy.mul_add(vyi - vy[j], acc));
        }
        *out = acc;
    }
}

list_pass!(
    kappa,
    kappa_fma,
    kappa_impl,
    (pairs: &ChunkPairs, k: &[f32], first: usize, out: &mut [Vec2])
);

/// `Σ_j (κ_i + κ_j) ∇W_ij` from the slot-ordered, padded κ, for the slots
/// `first .. first + out.len()` of the chunk `pairs` lists.
#[inline(always)]
fn kappa_impl(pairs: &ChunkPairs, k: &[f32], first: usize, out: &mut [Vec2]) {
    for (s, out) in out.iter_mut().enumerate() {
        let ki = k[first + s];
        let (mut ax, mut ay) = (0.0f32, 0.0f32);
        let (slots, gx, gy) = pairs.of(s);
        for ((&j, &gx), &gy) in slots.iter().zip(gx).zip(gy) {
            let w = ki + k[j as usize];
            ax = w.mul_add(gx, ax);
            ay = w.mul_add(gy, ay);
        }
        *out = Vec2::new(ax, ay);
    }
}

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
            let mut pairs = ChunkPairs::default();
            if avx {
                // SAFETY: only called when AVX2 and FMA were detected.
                #[allow(unsafe_code)]
                unsafe {
                    factor_avx::<Wendland>(&grid, &c, 0, &mut g, &mut s2, &mut pairs);
                    divergence_fma(&pairs, &vx, &vy, 0, &mut div);
                    kappa_fma(&pairs, &k, 0, &mut kap);
                }
            } else {
                factor_impl::<F8, Wendland>(&grid, &c, 0, &mut g, &mut s2, &mut pairs);
                divergence_impl(&pairs, &vx, &vy, 0, &mut div);
                kappa_impl(&pairs, &k, 0, &mut kap);
            }
            (g, s2, div, kap, pairs.len())
        };
        let portable = run(false);
        let mut listed = 0;
        for i in 0..n {
            let (mut g, mut s2, mut div, mut kap) = (Vec2::ZERO, 0.0f32, 0.0f32, Vec2::ZERO);
            let mut scale = (0.0f32, 0.0f32, 0.0f32);
            for j in 0..n {
                let r = pos(i) - pos(j);
                let d = r.length();
                let grad = wall_gradient::<Wendland>(d, &c) * r;
                listed += usize::from(j != i && d < h);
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
        // Every pair within the support is listed once per side, none beyond.
        assert_eq!(portable.4, listed);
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

    /// The transport sums read the listed neighbours at new positions, each
    /// pair at its nearest periodic image: they match a brute-force sum over
    /// every image, vanish on the undisturbed lattice (the seam included),
    /// and push a displaced particle back towards its place.
    #[test]
    fn transport_sums_take_the_nearest_image_and_match_a_reference() {
        let (h, dx) = (0.02f32, 0.01f32);
        let side = 10;
        let period = Vec2::splat(side as f32 * dx);
        let mut grid = Grid::new(GridConfig {
            min: Vec2::ZERO,
            max: period,
            cell_size: h,
            out_of_bounds: OutOfBounds::Clamp,
            periodic: Periodic { x: true, y: true },
        })
        .unwrap();
        let lattice: Vec<Vec2> = (0..side * side)
            .map(|k| (Vec2::new((k % side) as f32, (k / side) as f32) + 0.5) * dx)
            .collect();
        grid.rebuild(&lattice).unwrap();
        let n = lattice.len();
        let c = PairConstants::new(h);
        let (mut g, mut s2, mut pairs) = (vec![Vec2::ZERO; n], vec![0.0; n], ChunkPairs::default());
        factor_impl::<F8, Wendland>(&grid, &c, 0, &mut g, &mut s2, &mut pairs);
        let slot = |k: usize| Vec2::new(grid.slot_x()[k], grid.slot_y()[k]);
        let at_lattice: Vec<Vec2> = (0..n).map(slot).collect();
        let inv_density = vec![1e-3f32; n + sph_spatial::SLOT_PADDING];
        let free = vec![true; n];
        let sums = |positions: &[Vec2]| {
            let inputs = TransportInputs {
                positions,
                inv_density: &inv_density,
                free: &free,
                mass: 0.1,
                period,
            };
            let mut out = vec![Vec2::ZERO; n];
            transport::<Wendland>(&pairs, &inputs, 0, &c, &mut out);
            out
        };
        let scale = 0.1 * 2e-6 * (wall_gradient::<Wendland>(0.5 * h, &c).abs() * h) * 30.0;
        for s in sums(&at_lattice) {
            assert!(s.length() <= 1e-5 * scale, "lattice sum {s}");
        }
        // One particle moved by a fifth of a spacing: every sum against the
        // brute force over the nine images of every particle.
        let mut moved = at_lattice.clone();
        moved[37] += Vec2::new(0.2 * dx, -0.1 * dx);
        let got = sums(&moved);
        for i in 0..n {
            let mut want = Vec2::ZERO;
            for j in 0..n {
                for (ox, oy) in (-1..=1).flat_map(|a| (-1..=1).map(move |b| (a, b))) {
                    let r = moved[i] - moved[j] - Vec2::new(ox as f32, oy as f32) * period;
                    let d = r.length();
                    if j != i && d < h {
                        want += (0.1 * 2e-6 * wall_gradient::<Wendland>(d, &c)) * r;
                    }
                }
            }
            assert!(
                (got[i] - want).length() <= 1e-4 * scale,
                "{i}: {} vs {want}",
                got[i]
            );
        }
        // The moved particle's sum points along its displacement, so the
        // shift `−p_b × sum` takes it back.
        assert!(got[37].dot(Vec2::new(0.2, -0.1)) > 0.0, "{}", got[37]);
    }
}
