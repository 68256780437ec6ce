// The step's report (one workgroup): the workgroups' sums of the
// integration pass, combined in a fixed order (the same bits every run).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(17) var<storage, read> partials: array<vec4f>;
@group(0) @binding(18) var<storage, read_write> record: StepRecord;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3u) {
    var m = vec4f(0.0);
    for (var g = lid.x; g < P.n_groups; g += 256u) {
        let p = partials[g];
        m = vec4f(max(m.x, p.x), m.yzw + p.yzw);
    }
    let sums = workgroup_max_sum(lid.x, m);
    if lid.x == 0u {
        record.max_speed = sums.x;
        record.kinetic = sums.y;
        record.potential = sums.z;
        record.contacts = u32(sums.w + 0.5);
    }
}
