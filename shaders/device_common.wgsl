// device_common.wgsl: what the two compute passes over a simulation's device
// buffers share (device_range.wgsl and device_unpack.wgsl; the renderer puts
// it after common.wgsl and before each of them): the uniforms, the extent,
// the bindings 2 to 5, the scalar of a particle and the order keys.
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

// The inverse of `order_key`.
fn key_value(key: u32) -> f32 {
    return bitcast<f32>(select(~key, key & 0x7fffffffu, (key & 0x80000000u) != 0u));
}
