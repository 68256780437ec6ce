// Grid, pass 3 of 5: the exclusive prefix sum of the block totals, in one
// workgroup (each thread sums a contiguous run of blocks, then the threads'
// sums are scanned), so any number of blocks is handled in a fixed order.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(15) var<storage, read_write> block_sums: array<u32>;

var<workgroup> partial: array<u32, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3u) {
    let per = (P.n_blocks + 255u) / 256u;
    let first = lid.x * per;
    var total = 0u;
    for (var k = 0u; k < per; k++) {
        if first + k < P.n_blocks {
            total += block_sums[first + k];
        }
    }
    partial[lid.x] = total;
    workgroupBarrier();
    for (var offset = 1u; offset < 256u; offset *= 2u) {
        var add = 0u;
        if lid.x >= offset {
            add = partial[lid.x - offset];
        }
        workgroupBarrier();
        partial[lid.x] += add;
        workgroupBarrier();
    }
    var running = partial[lid.x] - total;
    for (var k = 0u; k < per; k++) {
        if first + k < P.n_blocks {
            let v = block_sums[first + k];
            block_sums[first + k] = running;
            running += v;
        }
    }
}
