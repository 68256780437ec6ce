// The step's report (one workgroup): the workgroups' sums of the
// integration pass, combined in a fixed order (the same bits every run).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(17) var<storage, read> partials: array<vec4f>;
@group(0) @binding(18) var<storage, read_write> record: StepRecord;

var<workgroup> sums: array<vec4f, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3u) {
    var m = vec4f(0.0);
    for (var g = lid.x; g < P.n_groups; g += 256u) {
        let p = partials[g];
        m = vec4f(max(m.x, p.x), m.yzw + p.yzw);
    }
    sums[lid.x] = m;
    workgroupBarrier();
    for (var half = 128u; half > 0u; half /= 2u) {
        if lid.x < half {
            let a = sums[lid.x];
            let b = sums[lid.x + half];
            sums[lid.x] = vec4f(max(a.x, b.x), a.yzw + b.yzw);
        }
        workgroupBarrier();
    }
    if lid.x == 0u {
        record.max_speed = sums[0].x;
        record.kinetic = sums[0].y;
        record.potential = sums[0].z;
        record.contacts = u32(sums[0].w + 0.5);
    }
}
