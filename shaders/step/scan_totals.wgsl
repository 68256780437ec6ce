// Grid, pass 3 of 5: the exclusive prefix sum of the block totals, in one
// workgroup (each thread sums a contiguous run of blocks, then the threads'
// sums are scanned), so any number of blocks is handled in a fixed order.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(15) var<storage, read_write> block_sums: array<u32>;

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
    var running = workgroup_scan(lid.x, total).x - total;
    for (var k = 0u; k < per; k++) {
        if first + k < P.n_blocks {
            let v = block_sums[first + k];
            block_sums[first + k] = running;
            running += v;
        }
    }
}
