// device_range.wgsl: the extent (smallest and largest finite value) of the
// particle scalar read from a simulation's device buffers, for an automatic
// colour range without reading the particles back. Compute, one thread per
// particle; the extent is kept as order-preserving u32 keys so that atomics
// take it (min and max are exact and independent of the order).
//
// Uniforms, bindings and helpers: device_common.wgsl.

var<workgroup> group_lo: atomic<u32>;
var<workgroup> group_hi: atomic<u32>;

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
