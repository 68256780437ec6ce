// device_unpack.wgsl: packs a simulation's device buffers into the particle
// instances the particle and splat pipelines draw ([x, y, scalar], 3 × f32),
// as `GpuRenderer::encode` packs slices on the CPU: a non-finite scalar
// becomes the range minimum; a particle with a non-finite position is moved
// to `park`, off the target, where nothing of it is drawn (the CPU leaves it
// out). With an automatic or symmetric range, the range is resolved here from
// the extent of device_range.wgsl, as `Range::resolve` does on the CPU, and
// thread 0 writes it for the renderer to copy into `Globals`.
//
// Uniforms, bindings 2 to 5 and helpers: device_common.wgsl.

@group(0) @binding(6) var<storage, read_write> instances: array<f32>;

// `Range::resolve` (crates/sph-render/src/colormap.rs) of the extent.
fn resolved_range() -> vec2<f32> {
    let lo_key = atomicLoad(&extent.lo_key);
    let hi_key = atomicLoad(&extent.hi_key);
    var lo = 0.0;
    var hi = 0.0;
    if lo_key <= hi_key {
        lo = key_value(lo_key);
        hi = key_value(hi_key);
    }
    if params.mode == 2u {
        let m = max(abs(lo), abs(hi));
        lo = -m;
        hi = m;
    }
    if lo < hi {
        return vec2<f32>(lo, hi);
    }
    return vec2<f32>(lo - 0.5, lo + 0.5);
}

// The dispatch grid of device_range.wgsl.
@compute @workgroup_size(64)
fn cs_main(
    @builtin(global_invocation_id) id: vec3<u32>,
    @builtin(num_workgroups) groups: vec3<u32>,
) {
    let i = id.x + id.y * groups.x * 64u;
    var range_min = params.range_min;
    if params.mode != 0u {
        let range = resolved_range();
        range_min = range.x;
        if i == 0u {
            extent.range_min = range.x;
            extent.range_inv_span = 1.0 / (range.y - range.x);
        }
    }
    if i >= params.count {
        return;
    }
    var position = state[i].xy;
    if !(is_finite_f32(position.x) && is_finite_f32(position.y)) {
        position = params.park;
    }
    var s = 0.0;
    if params.scalar != 0u {
        s = particle_scalar(i);
        if !is_finite_f32(s) {
            s = range_min;
        }
    }
    instances[3u * i] = position.x;
    instances[3u * i + 1u] = position.y;
    instances[3u * i + 2u] = s;
}
