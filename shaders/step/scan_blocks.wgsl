// Grid, pass 2 of 5: the exclusive prefix sum of the cell counts within
// blocks of 1024 cells (256 threads, 4 cells each), and each block's total.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(7) var<storage, read_write> cells: array<u32>;
@group(0) @binding(14) var<storage, read> counts: array<u32>;
@group(0) @binding(15) var<storage, read_write> block_sums: array<u32>;

var<workgroup> partial: array<u32, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3u, @builtin(workgroup_id) wid: vec3u) {
    let base = wid.x * 1024u + lid.x * 4u;
    var v = array<u32, 4>(0u, 0u, 0u, 0u);
    var total = 0u;
    for (var k = 0u; k < 4u; k++) {
        if base + k < P.n_cells {
            v[k] = counts[base + k];
        }
        total += v[k];
    }
    partial[lid.x] = total;
    workgroupBarrier();
    // Hillis–Steele inclusive scan of the 256 thread totals.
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
    for (var k = 0u; k < 4u; k++) {
        if base + k < P.n_cells {
            cells[base + k] = running;
        }
        running += v[k];
    }
    if lid.x == 255u {
        block_sums[wid.x] = partial[255];
    }
}
