// Grid, pass 5 of 5 (second half): sorts each cell's slots by the
// particles' previous index (insertion sort; a cell holds a few particles),
// which makes the whole sort stable: the order is that of a sequential
// counting sort, the same as the CPU grid's, whatever order the atomics of
// the count pass ran in.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(7) var<storage, read> cells: array<u32>;
@group(0) @binding(16) var<storage, read_write> perm: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let c = id.x;
    if c >= P.n_cells {
        return;
    }
    let start = cells[c];
    let end = cells[c + 1u];
    for (var k = start + 1u; k < end; k++) {
        let v = perm[k];
        var j = k;
        loop {
            if j <= start || perm[j - 1u] <= v {
                break;
            }
            perm[j] = perm[j - 1u];
            j -= 1u;
        }
        perm[j] = v;
    }
}
