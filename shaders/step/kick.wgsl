// Velocity Verlet's second kick, `v += dt/2 a` with the forces at the new
// positions, and the step report's per-workgroup sums of the new velocities
// (the wall contacts counted by the integration pass are kept).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> state: array<vec4f>;
@group(0) @binding(10) var<storage, read> accel: array<Acceleration>;
@group(0) @binding(17) var<storage, read_write> partials: array<vec4f>;
@group(0) @binding(18) var<storage, read> record: StepRecord;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(workgroup_id) wid: vec3u) {
    let i = id.x;
    var mine = vec4f(0.0);
    if i < P.n {
        let s = state[i];
        let v = s.zw + 0.5 * record.dt * accel[i].a;
        state[i] = vec4f(s.xy, v);
        mine = vec4f(length(v), dot(v, v), -dot(P.gravity, s.xy), 0.0);
    }
    let sums = workgroup_max_sum(lid.x, mine);
    if lid.x == 0u {
        let contacts = partials[wid.x].w;
        partials[wid.x] = vec4f(sums.xyz, contacts);
    }
}
