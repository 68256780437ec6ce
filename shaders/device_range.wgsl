// device_range.wgsl: the extent (smallest and largest finite value) of the
// particle scalar read from a simulation's device buffers, for an automatic
// colour range without reading the particles back. Compute, one thread per
// particle; the extent is kept as order-preserving u32 keys so that atomics
// take it (min and max are exact and independent of the order).
//
// Buffer layouts (documented in crates/sph-render/src/gpu.rs, `DeviceParticles`):
// state: one [x, y, vx, vy] per particle; fluid: one [density, pressure, _, _].

struct DeviceParams {
    count: u32,
    // 0: none, 1: speed |v|, 2: density, 3: pressure.
    scalar: u32,
    // 0: range given in `range_min` (resolved on the CPU), 1: automatic, 2: symmetric.
    mode: u32,
    _pad0: u32,
    // Where particles with a non-finite position are drawn: off the target.
    park: vec2<f32>,
    range_min: f32,
    _pad1: f32,
};

struct Extent {
    lo_key: atomic<u32>,
    hi_key: atomic<u32>,
    // Written by device_unpack.wgsl: the resolved range as `Globals` takes it.
    range_min: f32,
    range_inv_span: f32,
};

// Bindings 0 and 1 of group 0 are common.wgsl's (unused by the compute passes).
@group(0) @binding(2) var<uniform> params: DeviceParams;
@group(0) @binding(3) var<storage, read> state: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> fluid: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> extent: Extent;

var<workgroup> group_lo: atomic<u32>;
var<workgroup> group_hi: atomic<u32>;

fn is_finite_f32(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn particle_scalar(i: u32) -> f32 {
    switch params.scalar {
        case 1u: {
            let v = state[i].zw;
            return sqrt(v.x * v.x + v.y * v.y);
        }
        case 2u: {
            return fluid[i].x;
        }
        case 3u: {
            return fluid[i].y;
        }
        default: {
            return 0.0;
        }
    }
}

// Monotonic map of floats to u32 (negative: all bits flipped; positive:
// sign bit set); -0 counts as +0.
fn order_key(x: f32) -> u32 {
    let bits = select(bitcast<u32>(x), 0u, x == 0.0);
    return select(bits | 0x80000000u, ~bits, (bits & 0x80000000u) != 0u);
}

// Workgroups of 64 in a grid of up to 65535 columns (so that more than 4M
// particles fit the dispatch limit); particle = column thread + row × width.
@compute @workgroup_size(64)
fn cs_main(
    @builtin(global_invocation_id) id: vec3<u32>,
    @builtin(local_invocation_index) local: u32,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    if local == 0u {
        atomicStore(&group_lo, 0xffffffffu);
        atomicStore(&group_hi, 0u);
    }
    workgroupBarrier();
    let i = id.x + id.y * groups.x * 64u;
    if i < params.count {
        let s = particle_scalar(i);
        if is_finite_f32(s) {
            let key = order_key(s);
            atomicMin(&group_lo, key);
            atomicMax(&group_hi, key);
        }
    }
    workgroupBarrier();
    if local == 0u {
        let lo = atomicLoad(&group_lo);
        let hi = atomicLoad(&group_hi);
        if lo <= hi {
            atomicMin(&extent.lo_key, lo);
            atomicMax(&extent.hi_key, hi);
        }
    }
}
