// Workgroup reductions and scans in a fixed order (the same bits every run),
// prefixed after common.wgsl to the passes that combine their 256 threads'
// values: one shared array for each kind.

var<workgroup> lanes: array<vec4f, 256>;
var<workgroup> scanned: array<u32, 256>;

// The largest of every thread's `value`, componentwise (every thread gets it).
fn workgroup_max(lid: u32, value: vec4f) -> vec4f {
    lanes[lid] = value;
    workgroupBarrier();
    for (var half = 128u; half > 0u; half /= 2u) {
        if lid < half {
            lanes[lid] = max(lanes[lid], lanes[lid + half]);
        }
        workgroupBarrier();
    }
    let result = lanes[0];
    workgroupBarrier();
    return result;
}

// The largest `x` and the sums of `y`, `z`, `w` of every thread's `value`.
fn workgroup_max_sum(lid: u32, value: vec4f) -> vec4f {
    lanes[lid] = value;
    workgroupBarrier();
    for (var half = 128u; half > 0u; half /= 2u) {
        if lid < half {
            let a = lanes[lid];
            let b = lanes[lid + half];
            lanes[lid] = vec4f(max(a.x, b.x), a.yzw + b.yzw);
        }
        workgroupBarrier();
    }
    let result = lanes[0];
    workgroupBarrier();
    return result;
}

// The inclusive prefix sum of every thread's `value` (Hillis–Steele), and
// in `.y` the workgroup's total.
fn workgroup_scan(lid: u32, value: u32) -> vec2u {
    scanned[lid] = value;
    workgroupBarrier();
    for (var offset = 1u; offset < 256u; offset *= 2u) {
        var add = 0u;
        if lid >= offset {
            add = scanned[lid - offset];
        }
        workgroupBarrier();
        scanned[lid] += add;
        workgroupBarrier();
    }
    let result = vec2u(scanned[lid], scanned[255]);
    workgroupBarrier();
    return result;
}
