//! Shared by the GPU tests: the device (a skip without one, a failure in
//! CI), and comparisons with the CPU solver.

#![allow(dead_code, unreachable_pub)]

use std::collections::HashMap;

use sph_gpu::{GpuContext, GpuSolver};
use sph_solver::{Particles, Scene, Solver, Vec2};

/// A device, or `None` (the test then passes as a skip) outside CI; inside
/// CI (`SPH_RENDER_REQUIRE_GPU` or `SPH_GPU_REQUIRE` set) a missing adapter
/// fails the test.
pub fn device() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            let required = ["SPH_GPU_REQUIRE", "SPH_RENDER_REQUIRE_GPU"]
                .iter()
                .any(|v| std::env::var_os(v).is_some());
            assert!(!required, "no GPU adapter, and one is required: {e}");
            eprintln!("skipped: {e}");
            None
        }
    }
}

/// The GPU solver of `scene` on `ctx`.
pub fn gpu(scene: Scene, ctx: GpuContext) -> GpuSolver {
    GpuSolver::from_solver(Solver::new(scene).expect("valid scene"), ctx).expect("supported")
}

/// `a` reordered to `b`'s particle order, by id.
pub fn by_id(a: &Particles, b: &Particles) -> Vec<usize> {
    let index: HashMap<u32, usize> = a.ids().iter().enumerate().map(|(k, &id)| (id, k)).collect();
    b.ids().iter().map(|id| index[id]).collect()
}

/// Largest `|a − b|` over the particles, and the largest `|b|`.
pub fn worst(a: &[Vec2], b: &[Vec2], order: &[usize]) -> (f32, f32) {
    let mut diff = 0.0f32;
    let mut scale = 0.0f32;
    for (k, &j) in order.iter().enumerate() {
        diff = diff.max((a[j] - b[k]).length());
        scale = scale.max(b[k].length());
    }
    (diff, scale)
}

/// Largest `|a − b|` of scalars, and the largest `|b|`.
pub fn worst_scalar(a: &[f32], b: &[f32], order: &[usize]) -> (f32, f32) {
    let mut diff = 0.0f32;
    let mut scale = 0.0f32;
    for (k, &j) in order.iter().enumerate() {
        diff = diff.max((a[j] - b[k]).abs());
        scale = scale.max(b[k].abs());
    }
    (diff, scale)
}
