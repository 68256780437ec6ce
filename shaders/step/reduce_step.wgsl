// Time step, pass 1 of 2: per workgroup, the largest speed, acceleration and
// density (maxima: the same in any order), and the first particle whose
// density is not finite or above the allowed ratio.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(8) var<storage, read> fluid: array<vec4f>;
@group(0) @binding(10) var<storage, read> accel: array<Acceleration>;
@group(0) @binding(17) var<storage, read_write> partials: array<vec4f>;
@group(0) @binding(19) var<storage, read_write> errors: array<atomic<u32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(workgroup_id) wid: vec3u) {
    let i = id.x;
    var m = vec4f(0.0);
    if i < P.n {
        let density = fluid[i].x;
        m = vec4f(length(state[i].zw), length(accel[i].a), density, 0.0);
        // NaN fails every comparison: `!(ρ <= max)` catches it too.
        if !(density <= P.max_density) || !(abs(density) < 3.0e38) {
            atomicMin(&errors[0], i);
        }
    }
    let best = workgroup_max(lid.x, m);
    if lid.x == 0u {
        partials[wid.x] = best;
    }
}
