// Grid, pass 2 of 5: the exclusive prefix sum of the cell counts within
// blocks of 1024 cells (256 threads, 4 cells each), and each block's total.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(7) var<storage, read_write> cells: array<u32>;
@group(0) @binding(14) var<storage, read> counts: array<u32>;
@group(0) @binding(15) var<storage, read_write> block_sums: array<u32>;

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
    let scan = workgroup_scan(lid.x, total);
    var running = scan.x - total;
    for (var k = 0u; k < 4u; k++) {
        if base + k < P.n_cells {
            cells[base + k] = running;
        }
        running += v[k];
    }
    if lid.x == 255u {
        block_sums[wid.x] = scan.y;
    }
}
