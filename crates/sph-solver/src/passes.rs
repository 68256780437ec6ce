//! The fluid–fluid pair loops of the CPU backend, laid out for SIMD.
//!
//! Particles sit in the grid's slot order (row-major cells), so the 3 × 3
//! cells around a particle are at most three contiguous slot spans per row
//! ([`Grid::cell_spans`]). Each span is read [`LANES`] candidates at a time
//! with plain loads from structure-of-arrays buffers; every lane evaluates the
//! shared pair formulas of [`crate::pairs`] and keeps its own running sum, and
//! the lanes are added in a fixed order at the end. No neighbour list is built
//! and no `r < h` branch is taken: out-of-range lanes get `t = 0`, lanes past a
//! span's end are masked the same way.
//!
//! The lanes are [`crate::lanes`]' AVX register lanes when the CPU has AVX2
//! and FMA (detected at run time; each pass has an entry compiled with
//! those features) and the portable [`F8`] otherwise; both give the same
//! bits. Since each particle's sum has a fixed order the result does not
//! depend on the thread count either. Products that are summed are fused
//! multiply–adds (`mul_add`): one rounding instead of two, and fewer
//! instructions (BENCHMARKS.md has what that gave).
//!
//! Which formulas a pass uses is fixed by its type parameters: the density
//! kernel, the pressure-gradient kernel, the pressure form and three
//! switches (artificial viscosity, transport velocity, XSPH). The solver picks
//! one instantiation per run ([`FluidForcePass`]), so no pair loop tests a
//! setting of the run.

use glam::Vec2;
use sph_spatial::{CellSpans, Grid};

use crate::boundary::{AkinciData, Boundaries, DummyData, WallPair, WallPairs};
use crate::lanes::{F8, LANES, Lanes, span_chunks};
use crate::pairs::{
    DensityShape, GradientShape, MullerForm, PairConstants, Poly6Shape, PressureShape, SpikyShape,
    SymmetricForm, Wendland, artificial_viscosity, poly6_weight, support_fraction,
    viscosity_laplacian, xsph_weight,
};
use crate::params::{DensityKernel, FluidParameters, PressureForce, PressureKernel};

const _: () = assert!(sph_spatial::SLOT_PADDING + 1 >= LANES);

/// Fluid density sums `Σ_j W_ij` (self included; not yet times the mass)
/// for the slots `first .. first + out.len()`.
pub(crate) fn fluid_density<K: DensityShape>(
    grid: &Grid,
    c: &PairConstants,
    first: usize,
    out: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::avx::available() {
        // SAFETY: AVX2 and FMA were detected.
        #[allow(unsafe_code)]
        unsafe {
            fluid_density_avx::<K>(grid, c, first, out)
        };
        return;
    }
    fluid_density_impl::<F8, K>(grid, c, first, out);
}

/// [`fluid_density_impl`] compiled with AVX2 and FMA, on AVX lanes.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn fluid_density_avx<K: DensityShape>(
    grid: &Grid,
    c: &PairConstants,
    first: usize,
    out: &mut [f32],
) {
    fluid_density_impl::<crate::lanes::avx::Avx8, K>(grid, c, first, out);
}

#[inline(always)]
fn fluid_density_impl<L: Lanes, K: DensityShape>(
    grid: &Grid,
    c: &PairConstants,
    first: usize,
    out: &mut [f32],
) {
    let (xs, ys) = (grid.slot_x(), grid.slot_y());
    // Slots are sorted by cell: consecutive particles mostly share their spans.
    let mut cached = ((u32::MAX, u32::MAX), CellSpans::default());
    for (k, out) in out.iter_mut().enumerate() {
        let i = first + k;
        let (xi, yi) = (xs[i], ys[i]);
        let cell = grid.slot_cell(i);
        if cell != cached.0 {
            cached = (cell, grid.spans_of_cell(cell.0, cell.1));
        }
        let mut acc = L::splat(0.0);
        for span in cached.1.as_slice() {
            let (px, py) = (L::splat(xi - span.shift.x), L::splat(yi - span.shift.y));
            let (start, len) = (span.start as usize, (span.end - span.start) as usize);
            let window = start..start + len + LANES - 1;
            let (wx, wy) = (&xs[window.clone()], &ys[window]);
            // Full chunks with the mask constant 1 (the multiplications by it
            // fold away; x · 1 = x exactly, so the bits are the same), then the
            // last, partial chunk with the real mask.
            macro_rules! chunk {
                ($k:expr, $mask:expr) => {{
                    let (k, mask) = ($k, $mask);
                    let (dx, dy) = (px - L::load(wx, k), py - L::load(wy, k));
                    let r2 = dx.mul_add(dx, dy * dy);
                    let t = if K::NEEDS_R {
                        support_fraction(r2.sqrt(), c) * mask
                    } else {
                        mask
                    };
                    acc += K::weight(r2, t, mask, c);
                }};
            }
            span_chunks!(L, len, chunk);
        }
        *out = acc.sum();
    }
}

/// The walls' share of a fluid particle's density, `Σ_b V_b W(r_b)`, by the
/// run's density kernel (chosen once per run: the pair loop tests nothing).
#[derive(Clone, Copy, Debug)]
pub(crate) struct WallDensity {
    wendland: sph_kernels::Kernel<sph_kernels::WendlandC2, f32, 2>,
    poly6: sph_kernels::Kernel<sph_kernels::Poly6, f32, 2>,
    use_wendland: bool,
}

impl WallDensity {
    /// For the run's density kernel and support radius `h`.
    pub(crate) fn new(p: &FluidParameters) -> Self {
        let h = p.support_radius();
        Self {
            wendland: sph_kernels::Kernel::new(h),
            poly6: sph_kernels::Kernel::new(h),
            use_wendland: p.density_kernel == DensityKernel::WendlandC2,
        }
    }

    /// `(Σ_b V_b W(r_b), whether any wall particle is within h)` at `x`;
    /// appends the wall particles it summed over to `pairs`, in their order.
    #[inline]
    pub(crate) fn share(
        &self,
        boundaries: &crate::boundary::Boundaries,
        x: Vec2,
        pairs: &mut Vec<WallPair>,
    ) -> (f32, bool) {
        let (mut wall, mut near) = (0.0, false);
        if self.use_wendland {
            boundaries.for_each_near(x, |b, r, d, volume, _, _| {
                near = true;
                wall += volume * self.wendland.value(d);
                pairs.push(WallPair { b: b as u32, d, r });
            });
        } else {
            boundaries.for_each_near(x, |b, r, d, volume, _, _| {
                near = true;
                wall += volume * self.poly6.value(d);
                pairs.push(WallPair { b: b as u32, d, r });
            });
        }
        (wall, near)
    }
}

/// What the fluid force pass and the dummy walls' extrapolation read, all in
/// slot order and padded by [`sph_spatial::SLOT_PADDING`] finite entries
/// (positions come from the grid).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FluidInputs<'a> {
    pub grid: &'a Grid,
    pub velocity_x: &'a [f32],
    pub velocity_y: &'a [f32],
    /// Pressure (Pa; the extrapolation).
    pub pressure: &'a [f32],
    /// The pressure form's per-particle term ([`PressureShape::term`]).
    pub pressure_term: &'a [f32],
    pub inv_density: &'a [f32],
    pub density: &'a [f32],
    pub constants: PairConstants,
    /// Smoothing length `h/2` (artificial viscosity).
    pub smoothing: f32,
}

/// Per-particle constants of the combination `a = body + m(−P + ν V + α c0 Π)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FluidCoefficients {
    pub body: Vec2,
    pub mass: f32,
    /// `μ` times the lattice calibration (Pa·s).
    pub viscosity: f32,
    /// `α c0` (m/s).
    pub artificial: f32,
    /// XSPH `ε`.
    pub xsph: f32,
    /// Transport background pressure `p_b` (Pa).
    pub background: f32,
}

/// The outputs of the fluid force pass for one range of slots. `drift` and
/// `shift` are empty unless the pass computes them.
pub(crate) struct FluidOutputs<'a> {
    pub acceleration: &'a mut [Vec2],
    pub drift: &'a mut [Vec2],
    pub shift: &'a mut [Vec2],
}

/// A fluid force pass: fills accelerations (body force, fluid pressure,
/// viscosity and artificial viscosity), and the XSPH drift and transport
/// shift when on, for slots `first ..` of the outputs' length.
pub(crate) type FluidForcePass = fn(&FluidInputs<'_>, &FluidCoefficients, usize, FluidOutputs<'_>);

/// A fluid density pass ([`fluid_density`] for one kernel).
pub(crate) type FluidDensityPass = fn(&Grid, &PairConstants, usize, &mut [f32]);

/// The density pass for the run's density kernel.
pub(crate) fn select_density_pass(p: &FluidParameters) -> FluidDensityPass {
    match p.density_kernel {
        DensityKernel::WendlandC2 => fluid_density::<Wendland>,
        DensityKernel::Poly6 => fluid_density::<Poly6Shape>,
    }
}

/// A family of passes instantiated for a gradient kernel and a pressure form.
trait PassFamily {
    /// The pass type (a function pointer).
    type Pass;
    /// The instantiation for `G`, `P` and the rest of `p`'s settings.
    fn select<G: GradientShape, P: PressureShape>(p: &FluidParameters) -> Self::Pass;
}

/// Matches the run's gradient kernel and pressure form once and hands them
/// to `F` as types.
fn by_gradient_and_form<F: PassFamily>(p: &FluidParameters) -> F::Pass {
    fn form<F: PassFamily, G: GradientShape>(p: &FluidParameters) -> F::Pass {
        match p.pressure_force {
            PressureForce::Symmetric => F::select::<G, SymmetricForm>(p),
            PressureForce::Muller2003 => F::select::<G, MullerForm>(p),
        }
    }
    match (p.pressure_kernel, p.density_kernel) {
        (PressureKernel::Spiky, _) => form::<F, SpikyShape>(p),
        (PressureKernel::Density, DensityKernel::WendlandC2) => form::<F, Wendland>(p),
        (PressureKernel::Density, DensityKernel::Poly6) => form::<F, Poly6Shape>(p),
    }
}

/// The fluid force passes.
struct FluidForces;

impl PassFamily for FluidForces {
    type Pass = FluidForcePass;
    fn select<G: GradientShape, P: PressureShape>(p: &FluidParameters) -> FluidForcePass {
        with_form::<G, P>(p)
    }
}

/// The force pass for the run's settings: matched once, here.
pub(crate) fn select_force_pass(p: &FluidParameters) -> FluidForcePass {
    by_gradient_and_form::<FluidForces>(p)
}

fn with_form<G: GradientShape, P: PressureShape>(p: &FluidParameters) -> FluidForcePass {
    let av = p.artificial_viscosity > 0.0;
    let tvf = p.transport_pressure > 0.0;
    let xsph = p.xsph > 0.0;
    match (av, tvf, xsph) {
        (false, false, false) => fluid_forces::<G, P, false, false, false>,
        (false, false, true) => fluid_forces::<G, P, false, false, true>,
        (false, true, false) => fluid_forces::<G, P, false, true, false>,
        (false, true, true) => fluid_forces::<G, P, false, true, true>,
        (true, false, false) => fluid_forces::<G, P, true, false, false>,
        (true, false, true) => fluid_forces::<G, P, true, false, true>,
        (true, true, false) => fluid_forces::<G, P, true, true, false>,
        (true, true, true) => fluid_forces::<G, P, true, true, true>,
    }
}

/// The pressure-form term of a particle, for filling
/// [`FluidInputs::pressure_term`].
pub(crate) fn pressure_term(form: PressureForce, pressure: f32, inv_density: f32) -> f32 {
    match form {
        PressureForce::Symmetric => SymmetricForm::term(pressure, inv_density),
        PressureForce::Muller2003 => MullerForm::term(pressure, inv_density),
    }
}

/// The fluid sums of one particle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct FluidSums {
    /// `Σ (α c0 Π_ij − f_i s_ij) ∇W_ij`: the pressure form's scalar `s`
    /// (times its per-particle factor `f_i`) and the artificial viscosity
    /// `Π_ij = 2 μ_ij/(ρ_i + ρ_j)`, both along the gradient.
    pub pressure: Vec2,
    /// `Σ ∇²W_ij (v_j − v_i)/ρ_j`.
    pub viscous: Vec2,
    /// `Σ (1/ρ_i² + 1/ρ_j²) ∇W_ij`.
    pub shift: Vec2,
    /// `Σ 2 W_ij/(ρ_i + ρ_j) (v_j − v_i)`.
    pub xsph: Vec2,
}

fn fluid_forces<
    G: GradientShape,
    P: PressureShape,
    const AV: bool,
    const TVF: bool,
    const XSPH: bool,
>(
    inputs: &FluidInputs<'_>,
    k: &FluidCoefficients,
    first: usize,
    out: FluidOutputs<'_>,
) {
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::avx::available() {
        // SAFETY: AVX2 and FMA were detected.
        #[allow(unsafe_code)]
        unsafe {
            fluid_forces_avx::<G, P, AV, TVF, XSPH>(inputs, k, first, out)
        };
        return;
    }
    fluid_forces_impl::<F8, G, P, AV, TVF, XSPH>(inputs, k, first, out);
}

/// [`fluid_forces_impl`] compiled with AVX2 and FMA, on AVX lanes.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn fluid_forces_avx<
    G: GradientShape,
    P: PressureShape,
    const AV: bool,
    const TVF: bool,
    const XSPH: bool,
>(
    inputs: &FluidInputs<'_>,
    k: &FluidCoefficients,
    first: usize,
    out: FluidOutputs<'_>,
) {
    fluid_forces_impl::<crate::lanes::avx::Avx8, G, P, AV, TVF, XSPH>(inputs, k, first, out);
}

#[inline(always)]
fn fluid_forces_impl<
    L: Lanes,
    G: GradientShape,
    P: PressureShape,
    const AV: bool,
    const TVF: bool,
    const XSPH: bool,
>(
    inputs: &FluidInputs<'_>,
    k: &FluidCoefficients,
    first: usize,
    out: FluidOutputs<'_>,
) {
    let grid = inputs.grid;
    let mut cached = ((u32::MAX, u32::MAX), CellSpans::default());
    for s in 0..out.acceleration.len() {
        let i = first + s;
        let cell = grid.slot_cell(i);
        if cell != cached.0 {
            cached = (cell, grid.spans_of_cell(cell.0, cell.1));
        }
        let sums = fluid_sums::<L, G, P, AV, TVF, XSPH>(inputs, i, &cached.1, k.artificial);
        let inv_rho_i = inputs.inv_density[i];
        out.acceleration[s] =
            k.body + k.mass * (sums.pressure + (k.viscosity * inv_rho_i) * sums.viscous);
        if XSPH {
            out.drift[s] = (k.xsph * k.mass) * sums.xsph;
        }
        if TVF {
            out.shift[s] = (-k.background * k.mass) * sums.shift;
        }
    }
}

/// The sums of slot `i` over its fluid neighbours, lane by lane.
#[inline(always)]
pub(crate) fn fluid_sums<
    L: Lanes,
    G: GradientShape,
    P: PressureShape,
    const AV: bool,
    const TVF: bool,
    const XSPH: bool,
>(
    inputs: &FluidInputs<'_>,
    i: usize,
    spans: &CellSpans,
    artificial: f32,
) -> FluidSums {
    let grid = inputs.grid;
    let c = &inputs.constants;
    let (xs, ys) = (grid.slot_x(), grid.slot_y());
    let (vxs, vys) = (inputs.velocity_x, inputs.velocity_y);
    let (terms, inv_rhos, rhos) = (inputs.pressure_term, inputs.inv_density, inputs.density);
    let (vxi, vyi) = (L::splat(vxs[i]), L::splat(vys[i]));
    let (term_i, inv_rho_i, rho_i) = (L::splat(terms[i]), L::splat(inv_rhos[i]), L::splat(rhos[i]));
    let inv_rho_i2 = inv_rho_i * inv_rho_i;
    let smoothing = inputs.smoothing;
    let zero = L::splat(0.0);
    let neg_finish_i = L::splat(-P::finish(inv_rhos[i]));
    let artificial = L::splat(artificial);
    let (mut px, mut py, mut vx, mut vy) = (zero, zero, zero, zero);
    let (mut sx, mut sy, mut xx, mut xy) = (zero, zero, zero, zero);
    for span in spans.as_slice() {
        let (qx, qy) = (
            L::splat(xs[i] - span.shift.x),
            L::splat(ys[i] - span.shift.y),
        );
        // The span's window of every buffer, padded: one bounds check per
        // buffer and span, and the loads inside need none (k < len − 7).
        let (start, len) = (span.start as usize, (span.end - span.start) as usize);
        let window = start..start + len + LANES - 1;
        let (wx, wy) = (&xs[window.clone()], &ys[window.clone()]);
        let (wvx, wvy) = (&vxs[window.clone()], &vys[window.clone()]);
        let (wterm, winv, wrho) = (
            &terms[window.clone()],
            &inv_rhos[window.clone()],
            &rhos[window],
        );
        // Full chunks with the mask constant 1 (folded away, same bits), then
        // the last, partial chunk with the real mask.
        macro_rules! chunk {
            ($k:expr, $mask:expr) => {{
                let (k, mask) = ($k, $mask);
                let (dx, dy) = (qx - L::load(wx, k), qy - L::load(wy, k));
                let r2 = dx.mul_add(dx, dy * dy);
                let r = r2.sqrt();
                let t = support_fraction(r, c) * mask;
                let grad = G::factor(r2, r, t, mask, c);
                let (dvx, dvy) = (L::load(wvx, k) - vxi, L::load(wvy, k) - vyi);
                let inv_rho_j = L::load(winv, k);
                // −finish_i s_ij + α c0 Π_ij, both along ∇W_ij.
                let mut f = P::pair(term_i, L::load(wterm, k), inv_rho_j) * neg_finish_i;
                if AV || XSPH {
                    let density_sum = rho_i + L::load(wrho, k);
                    if AV {
                        // (v_i − v_j)·(x_i − x_j)
                        let approach = -dvx.mul_add(dx, dvy * dy);
                        f = artificial_viscosity(approach, r2, smoothing, density_sum)
                            .mul_add(artificial, f);
                    }
                    if XSPH {
                        let w = xsph_weight(r2, mask, density_sum, c);
                        xx = w.mul_add(dvx, xx);
                        xy = w.mul_add(dvy, xy);
                    }
                }
                let f = f * grad;
                px = f.mul_add(dx, px);
                py = f.mul_add(dy, py);
                let lap = viscosity_laplacian(t, c) * inv_rho_j;
                vx = lap.mul_add(dvx, vx);
                vy = lap.mul_add(dvy, vy);
                if TVF {
                    let b = inv_rho_j.mul_add(inv_rho_j, inv_rho_i2) * grad;
                    sx = b.mul_add(dx, sx);
                    sy = b.mul_add(dy, sy);
                }
            }};
        }
        span_chunks!(L, len, chunk);
    }
    let v = |x: L, y: L| Vec2::new(x.sum(), y.sum());
    FluidSums {
        pressure: v(px, py),
        viscous: v(vx, vy),
        shift: v(sx, sy),
        xsph: v(xx, xy),
    }
}

/// One dummy wall particle's sums over the fluid on the side it serves,
/// by poly6 weights `W`: `Σ W`, `Σ (p_j + φ_j ρ_j load·r) W` and `Σ W v_j`
/// (`r = x_b − x_j`, `φ_j = clamp(p_j head_scale/ρ_j, 0, 1)`; see
/// `Boundaries::extrapolate`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ExtrapolationSums {
    pub weight: f32,
    pub pressure: f32,
    pub velocity: Vec2,
}

/// Where a dummy wall particle is and what it serves: the fluid counts
/// where `(x_j − x_b)·n > c` for all three `(n, c)` of `sides`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ExtrapolationPoint {
    pub position: Vec2,
    pub sides: [(Vec2, f32); 3],
    /// `g − a_w` (m/s²).
    pub load: Vec2,
    /// `1/(|g − a_w| h)`.
    pub head_scale: f32,
}

/// [`ExtrapolationSums`] of one wall particle over the fluid in its 3 × 3
/// cells, lane by lane as the fluid passes run.
pub(crate) fn extrapolation_sums(
    fluid: &FluidInputs<'_>,
    point: &ExtrapolationPoint,
) -> ExtrapolationSums {
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::avx::available() {
        // SAFETY: AVX2 and FMA were detected.
        #[allow(unsafe_code)]
        return unsafe { extrapolation_sums_avx(fluid, point) };
    }
    extrapolation_sums_impl::<F8>(fluid, point)
}

/// [`extrapolation_sums_impl`] compiled with AVX2 and FMA, on AVX lanes.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx,avx2,fma")]
unsafe fn extrapolation_sums_avx(
    fluid: &FluidInputs<'_>,
    point: &ExtrapolationPoint,
) -> ExtrapolationSums {
    extrapolation_sums_impl::<crate::lanes::avx::Avx8>(fluid, point)
}

#[inline(always)]
fn extrapolation_sums_impl<L: Lanes>(
    fluid: &FluidInputs<'_>,
    point: &ExtrapolationPoint,
) -> ExtrapolationSums {
    let grid = fluid.grid;
    // Into the domain on periodic axes, as the fluid's slots are.
    let position = grid.wrap(point.position);
    let Some((cx, cy)) = grid.cell_of(position) else {
        return ExtrapolationSums::default();
    };
    let spans = grid.spans_of_cell(cx, cy);
    let c = &fluid.constants;
    let (xs, ys) = (grid.slot_x(), grid.slot_y());
    let zero = L::splat(0.0);
    let (mut weight, mut pressure, mut vx, mut vy) = (zero, zero, zero, zero);
    let sides = point
        .sides
        .map(|(n, c)| (L::splat(n.x), L::splat(n.y), L::splat(-c)));
    let (load_x, load_y) = (L::splat(point.load.x), L::splat(point.load.y));
    let (head_scale, one) = (L::splat(point.head_scale), L::splat(1.0));
    for span in spans.as_slice() {
        let (qx, qy) = (
            L::splat(position.x - span.shift.x),
            L::splat(position.y - span.shift.y),
        );
        let (start, len) = (span.start as usize, (span.end - span.start) as usize);
        let window = start..start + len + LANES - 1;
        let (wx, wy) = (&xs[window.clone()], &ys[window.clone()]);
        let (wvx, wvy) = (
            &fluid.velocity_x[window.clone()],
            &fluid.velocity_y[window.clone()],
        );
        let (wp, wrho, winv) = (
            &fluid.pressure[window.clone()],
            &fluid.density[window.clone()],
            &fluid.inv_density[window],
        );
        macro_rules! chunk {
            ($k:expr, $mask:expr) => {{
                let (k, mask) = ($k, $mask);
                let (dx, dy) = (qx - L::load(wx, k), qy - L::load(wy, k));
                let r2 = dx.mul_add(dx, dy * dy);
                let mut w = poly6_weight(r2, mask, c);
                // On the side b serves: (x_j − x_b)·n > c, i.e. r·n < −c.
                for (nx, ny, bound) in sides {
                    w = w * dx.mul_add(nx, dy * ny).lt_mask(bound);
                }
                let p = L::load(wp, k);
                let pressed = (p * head_scale * L::load(winv, k)).max(zero).min(one);
                let head = dx.mul_add(load_x, dy * load_y);
                pressure = (pressed * L::load(wrho, k))
                    .mul_add(head, p)
                    .mul_add(w, pressure);
                weight += w;
                vx = w.mul_add(L::load(wvx, k), vx);
                vy = w.mul_add(L::load(wvy, k), vy);
            }};
        }
        span_chunks!(L, len, chunk);
    }
    ExtrapolationSums {
        weight: weight.sum(),
        pressure: pressure.sum(),
        velocity: Vec2::new(vx.sum(), vy.sum()),
    }
}

/// What the wall force pass reads besides the fluid inputs.
#[derive(Clone, Copy)]
pub(crate) struct WallInputs<'a> {
    pub boundaries: &'a crate::boundary::Boundaries,
    pub velocities: &'a [Vec2],
    pub near_wall: &'a [bool],
    /// The wall neighbours the density pass recorded at these positions.
    pub pairs: &'a WallPairs,
    /// Rest density ρ0 (kg/m³).
    pub rest_density: f32,
}

/// A wall force pass: adds the wall particles' pressure, viscosity,
/// artificial viscosity and transport shift to the outputs of the fluid pass
/// for the slots `first ..` that are near a wall.
pub(crate) type WallForcePass =
    fn(&FluidInputs<'_>, &WallInputs<'_>, &FluidCoefficients, usize, FluidOutputs<'_>);

/// The wall force pass for the run's settings and wall model.
pub(crate) fn select_wall_pass(p: &FluidParameters) -> WallForcePass {
    by_gradient_and_form::<WallForces>(p)
}

/// The wall force passes.
struct WallForces;

impl PassFamily for WallForces {
    type Pass = WallForcePass;
    fn select<G: GradientShape, P: PressureShape>(p: &FluidParameters) -> WallForcePass {
        wall_with_form::<G, P>(p)
    }
}

fn wall_with_form<G: GradientShape, P: PressureShape>(p: &FluidParameters) -> WallForcePass {
    use crate::boundary::WallModel;
    let av = p.artificial_viscosity > 0.0;
    let tvf = p.transport_pressure > 0.0;
    match (p.wall_model, av, tvf) {
        (WallModel::Dummy, false, false) => wall_forces::<G, P, DummyLayers, false, false>,
        (WallModel::Dummy, false, true) => wall_forces::<G, P, DummyLayers, false, true>,
        (WallModel::Dummy, true, false) => wall_forces::<G, P, DummyLayers, true, false>,
        (WallModel::Dummy, true, true) => wall_forces::<G, P, DummyLayers, true, true>,
        (WallModel::Akinci, false, false) => wall_forces::<G, P, AkinciSheet, false, false>,
        (WallModel::Akinci, false, true) => wall_forces::<G, P, AkinciSheet, false, true>,
        (WallModel::Akinci, true, false) => wall_forces::<G, P, AkinciSheet, true, false>,
        (WallModel::Akinci, true, true) => wall_forces::<G, P, AkinciSheet, true, true>,
    }
}

/// A wall model as the force passes see it: its own data, and what one of
/// its particles adds to a fluid particle's sums.
trait WallForm: Copy + Send + Sync + 'static {
    /// The model's data ([`crate::boundary::ModelData`]'s variant).
    type Data: Sync;
    /// The model's data in `b`. A pass is selected from the same
    /// [`crate::params::FluidParameters::wall_model`] the walls were built
    /// with, so the variant is always there.
    fn data(b: &Boundaries) -> &Self::Data;
    /// Adds wall particle `w` (at separation `r`, distance `d`, pressure
    /// gradient `grad · r`, viscosity Laplacian `lap`) to `sums`.
    fn add<P: PressureShape, const AV: bool, const TVF: bool>(
        data: &Self::Data,
        sums: &mut WallSums,
        wall: &WallParticle,
        i: &ParticleTerms,
    );
    /// The factor applied to the summed pressure term once per particle.
    fn finish<P: PressureShape>(inv_density_i: f32) -> f32;
    /// The calibration of the summed viscous term.
    fn viscous_scale(data: &Self::Data) -> f32;
}

/// One wall particle as seen from a fluid particle.
pub(crate) struct WallParticle {
    pub index: usize,
    pub r: Vec2,
    pub d: f32,
    pub grad: f32,
    pub lap: f32,
    pub volume: f32,
    pub velocity: Vec2,
    pub no_slip: f32,
    pub smoothing: f32,
}

/// A fluid particle's own terms, as the wall forms need them.
pub(crate) struct ParticleTerms {
    pub velocity: Vec2,
    pub term: f32,
    pub p_over_rho2: f32,
    pub inv_density: f32,
    pub density: f32,
    pub rest_density: f32,
}

/// The wall sums of one particle (each term already carries the wall
/// particle's mass or volume).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WallSums {
    pub pressure: Vec2,
    pub viscous: Vec2,
    pub artificial: Vec2,
    pub shift: Vec2,
}

/// Dummy particles (Adami, Hu & Adams 2012): mass `ρ0 V_w`, the extrapolated
/// `p_w`, `ρ_w` in the fluid's own pressure form, the ghost velocity in the
/// viscosity.
#[derive(Clone, Copy, Debug)]
struct DummyLayers;

/// Akinci et al. (2012) sheet: `a = −ρ0 ψ_b (p_i/ρ_i²) ∇W`, the gradient of
/// the wall's share of the density times `p/ρ²`, so walls are conservative
/// (a mirrored symmetric form doubles it and pumps energy into the fluid).
#[derive(Clone, Copy, Debug)]
struct AkinciSheet;

impl WallForm for DummyLayers {
    type Data = DummyData;
    #[inline]
    fn data(b: &Boundaries) -> &DummyData {
        b.dummy().expect("a dummy-layer pass runs on dummy walls")
    }
    #[inline(always)]
    fn add<P: PressureShape, const AV: bool, const TVF: bool>(
        data: &DummyData,
        sums: &mut WallSums,
        w: &WallParticle,
        i: &ParticleTerms,
    ) {
        let m_w = i.rest_density * w.volume;
        let (p_w, rho_w) = (data.pressures[w.index], data.densities[w.index]);
        let inv_rho_w = 1.0 / rho_w;
        let term_w = P::term(p_w, inv_rho_w);
        sums.pressure += (m_w * P::pair(i.term, term_w, inv_rho_w) * w.grad) * w.r;
        if TVF {
            sums.shift +=
                (m_w * (i.inv_density * i.inv_density + inv_rho_w * inv_rho_w) * w.grad) * w.r;
        }
        sums.viscous += (m_w * inv_rho_w * w.lap) * (data.ghost_velocities[w.index] - i.velocity);
        if AV {
            let approach = (i.velocity - w.velocity).dot(w.r);
            let a = artificial_viscosity(approach, w.d * w.d, w.smoothing, i.density + rho_w);
            sums.artificial += (m_w * a * w.grad) * w.r;
        }
    }
    #[inline(always)]
    fn finish<P: PressureShape>(inv_density_i: f32) -> f32 {
        P::finish(inv_density_i)
    }
    #[inline(always)]
    fn viscous_scale(_data: &DummyData) -> f32 {
        1.0
    }
}

impl WallForm for AkinciSheet {
    type Data = AkinciData;
    #[inline]
    fn data(b: &Boundaries) -> &AkinciData {
        b.akinci()
            .expect("an Akinci-sheet pass runs on an Akinci sheet")
    }
    #[inline(always)]
    fn add<P: PressureShape, const AV: bool, const TVF: bool>(
        _data: &AkinciData,
        sums: &mut WallSums,
        w: &WallParticle,
        i: &ParticleTerms,
    ) {
        let m_w = i.rest_density * w.volume;
        sums.pressure += (m_w * i.p_over_rho2 * w.grad) * w.r;
        sums.viscous += (w.no_slip * w.volume * w.lap) * (w.velocity - i.velocity);
        if AV {
            let approach = (i.velocity - w.velocity).dot(w.r);
            let s = w.smoothing;
            // μ_ib/ρ_i: the sheet has no density of its own.
            let mu = s * approach.min(0.0) / (w.d * w.d + 0.01 * s * s);
            sums.artificial += (m_w * mu * i.inv_density * w.grad) * w.r;
        }
    }
    #[inline(always)]
    fn finish<P: PressureShape>(_inv_density_i: f32) -> f32 {
        1.0
    }
    #[inline(always)]
    fn viscous_scale(data: &AkinciData) -> f32 {
        data.viscous_scale()
    }
}

fn wall_forces<G: GradientShape, P: PressureShape, W: WallForm, const AV: bool, const TVF: bool>(
    fluid: &FluidInputs<'_>,
    walls: &WallInputs<'_>,
    k: &FluidCoefficients,
    first: usize,
    out: FluidOutputs<'_>,
) {
    let c = &fluid.constants;
    let b = walls.boundaries;
    let data = W::data(b);
    let viscous_scale = W::viscous_scale(data);
    for s in 0..out.acceleration.len() {
        let i = first + s;
        if !walls.near_wall[i] {
            continue;
        }
        let inv_rho_i = fluid.inv_density[i];
        let terms = ParticleTerms {
            velocity: walls.velocities[i],
            term: fluid.pressure_term[i],
            p_over_rho2: P::pressure_over_density2(fluid.pressure_term[i], inv_rho_i),
            inv_density: inv_rho_i,
            density: fluid.density[i],
            rest_density: walls.rest_density,
        };
        let mut sums = WallSums::default();
        b.for_each_recorded(
            walls.pairs.of(i),
            |index, r, d, volume, velocity, no_slip| {
                if d <= 0.0 {
                    return;
                }
                let t = support_fraction(d, c);
                let wall = WallParticle {
                    index,
                    r,
                    d,
                    grad: G::factor(d * d, d, t, 1.0, c),
                    lap: viscosity_laplacian(t, c),
                    volume,
                    velocity,
                    no_slip,
                    smoothing: fluid.smoothing,
                };
                W::add::<P, AV, TVF>(data, &mut sums, &wall, &terms);
            },
        );
        out.acceleration[s] += -W::finish::<P>(inv_rho_i) * sums.pressure
            + (k.viscosity * inv_rho_i * viscous_scale) * sums.viscous
            + k.artificial * sums.artificial;
        if TVF {
            out.shift[s] += -k.background * sums.shift;
        }
    }
}

/// What the on-demand wall load pass reads: the fluid's current state, the
/// walls, and the coefficients of the wall force pass.
pub(crate) struct WallLoadInputs<'a> {
    pub boundaries: &'a crate::boundary::Boundaries,
    pub positions: &'a [Vec2],
    pub velocities: &'a [Vec2],
    pub densities: &'a [f32],
    pub pressures: &'a [f32],
    /// Fluid particle mass (kg per metre of depth).
    pub mass: f32,
    pub rest_density: f32,
    /// `μ` times the lattice calibration (Pa·s).
    pub viscosity: f32,
    /// `α c0` (m/s).
    pub artificial: f32,
    pub constants: PairConstants,
    pub smoothing: f32,
}

/// The force the fluid exerts on each wall particle, `[pressure, viscous]`
/// (N per metre of depth; viscous includes artificial viscosity): minus the
/// fluid particle's mass times what each wall–fluid pair adds to its
/// acceleration in the wall force pass ([`WallForm::add`], the same
/// formulas), evaluated on demand, outside the step.
pub(crate) type WallLoadPass = fn(&WallLoadInputs<'_>) -> Vec<[Vec2; 2]>;

/// The wall load pass for the run's settings and wall model.
pub(crate) fn select_wall_load_pass(p: &FluidParameters) -> WallLoadPass {
    by_gradient_and_form::<WallLoads>(p)
}

struct WallLoads;

impl PassFamily for WallLoads {
    type Pass = WallLoadPass;
    fn select<G: GradientShape, P: PressureShape>(p: &FluidParameters) -> WallLoadPass {
        use crate::boundary::WallModel;
        match (p.wall_model, p.artificial_viscosity > 0.0) {
            (WallModel::Dummy, false) => wall_loads::<G, P, DummyLayers, false>,
            (WallModel::Dummy, true) => wall_loads::<G, P, DummyLayers, true>,
            (WallModel::Akinci, false) => wall_loads::<G, P, AkinciSheet, false>,
            (WallModel::Akinci, true) => wall_loads::<G, P, AkinciSheet, true>,
        }
    }
}

fn wall_loads<G: GradientShape, P: PressureShape, W: WallForm, const AV: bool>(
    inputs: &WallLoadInputs<'_>,
) -> Vec<[Vec2; 2]> {
    let b = inputs.boundaries;
    let c = &inputs.constants;
    let data = W::data(b);
    let viscous_scale = W::viscous_scale(data);
    let mut loads = vec![[Vec2::ZERO; 2]; b.particle_count()];
    for i in 0..inputs.positions.len() {
        let density = inputs.densities[i];
        if !(density > 0.0 && density.is_finite()) {
            continue;
        }
        let inv_rho_i = 1.0 / density;
        let term = P::term(inputs.pressures[i], inv_rho_i);
        let terms = ParticleTerms {
            velocity: inputs.velocities[i],
            term,
            p_over_rho2: P::pressure_over_density2(term, inv_rho_i),
            inv_density: inv_rho_i,
            density,
            rest_density: inputs.rest_density,
        };
        let finish = W::finish::<P>(inv_rho_i);
        let viscous = inputs.viscosity * inv_rho_i * viscous_scale;
        b.for_each_near(
            inputs.positions[i],
            |index, r, d, volume, velocity, no_slip| {
                if d <= 0.0 {
                    return;
                }
                let t = support_fraction(d, c);
                let wall = WallParticle {
                    index,
                    r,
                    d,
                    grad: G::factor(d * d, d, t, 1.0, c),
                    lap: viscosity_laplacian(t, c),
                    volume,
                    velocity,
                    no_slip,
                    smoothing: inputs.smoothing,
                };
                let mut sums = WallSums::default();
                W::add::<P, AV, false>(data, &mut sums, &wall, &terms);
                let load = &mut loads[index];
                load[0] += inputs.mass * finish * sums.pressure;
                load[1] -=
                    inputs.mass * (viscous * sums.viscous + inputs.artificial * sums.artificial);
            },
        );
    }
    loads
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use sph_spatial::{GridConfig, OutOfBounds, Periodic};

    /// Jittered particles in a box, periodic in x, with random velocities,
    /// densities and pressures: the grid and the force inputs.
    #[allow(clippy::needless_range_loop)]
    fn inputs(n_side: usize) -> (Grid, Vec<Vec<f32>>) {
        let h = 0.02f32;
        let mut grid = Grid::new(GridConfig {
            min: Vec2::ZERO,
            max: Vec2::new(0.3, 0.3),
            cell_size: h,
            out_of_bounds: OutOfBounds::Clamp,
            periodic: Periodic { x: true, y: false },
        })
        .unwrap();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let dx = 0.3 / n_side as f32;
        let mut positions = Vec::new();
        for j in 0..n_side {
            for i in 0..n_side {
                positions.push(
                    Vec2::new(i as f32 + 0.5, j as f32 + 0.5) * dx
                        + Vec2::new(rand() - 0.5, rand() - 0.5) * (0.4 * dx),
                );
            }
        }
        grid.rebuild(&positions).unwrap();
        let len = positions.len() + sph_spatial::SLOT_PADDING;
        let mut fields = vec![vec![0.0f32; len]; 5];
        for k in 0..positions.len() {
            let rho = 1000.0 + 20.0 * rand();
            fields[0][k] = rand() - 0.5;
            fields[1][k] = rand() - 0.5;
            fields[2][k] = 1e3 * rand() / (rho * rho);
            fields[3][k] = 1.0 / rho;
            fields[4][k] = rho;
        }
        (grid, fields)
    }

    #[test]
    fn avx_and_portable_passes_give_the_same_bits() {
        if !crate::lanes::avx::available() {
            eprintln!("skipped: this CPU has no AVX2 + FMA");
            return;
        }
        let (grid, f) = inputs(40);
        let n = grid.len();
        let c = PairConstants::new(0.02);
        let mut portable = vec![0.0; n];
        let mut avx = vec![0.0; n];
        fluid_density_impl::<F8, Wendland>(&grid, &c, 0, &mut portable);
        // SAFETY: AVX2 and FMA were detected above.
        #[allow(unsafe_code)]
        unsafe {
            fluid_density_avx::<Wendland>(&grid, &c, 0, &mut avx)
        };
        assert!(
            portable
                .iter()
                .zip(&avx)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        assert!(portable.iter().all(|d| *d > 0.0));

        let inputs = FluidInputs {
            grid: &grid,
            velocity_x: &f[0],
            velocity_y: &f[1],
            pressure: &f[2],
            pressure_term: &f[2],
            inv_density: &f[3],
            density: &f[4],
            constants: c,
            smoothing: 0.01,
        };
        let k = FluidCoefficients {
            body: Vec2::new(0.0, -9.81),
            mass: 0.1,
            viscosity: 1e-2,
            artificial: 2.0,
            xsph: 0.5,
            background: 1e4,
        };
        let run = |avx: bool| {
            let (mut a, mut d, mut s) = (
                vec![Vec2::ZERO; n],
                vec![Vec2::ZERO; n],
                vec![Vec2::ZERO; n],
            );
            let out = FluidOutputs {
                acceleration: &mut a,
                drift: &mut d,
                shift: &mut s,
            };
            if avx {
                // SAFETY: AVX2 and FMA were detected above.
                #[allow(unsafe_code)]
                unsafe {
                    fluid_forces_avx::<SpikyShape, MullerForm, true, true, true>(
                        &inputs, &k, 0, out,
                    )
                };
            } else {
                fluid_forces_impl::<F8, SpikyShape, MullerForm, true, true, true>(
                    &inputs, &k, 0, out,
                );
            }
            (a, d, s)
        };
        let (p, a) = (run(false), run(true));
        let bits = |v: &[Vec2]| {
            v.iter()
                .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&p.0), bits(&a.0));
        assert_eq!(bits(&p.1), bits(&a.1));
        assert_eq!(bits(&p.2), bits(&a.2));
    }
}
