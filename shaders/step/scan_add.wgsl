// Grid, pass 4 of 5: adds each block's offset to its cells' starts, so that
// `cells[c] .. cells[c + 1]` are the slots of cell c (`cells[n_cells] = n`).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(7) var<storage, read_write> cells: array<u32>;
@group(0) @binding(15) var<storage, read> block_sums: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let c = id.x;
    if c < P.n_cells {
        cells[c] += block_sums[c / 1024u];
    }
    if c == 0u {
        cells[P.n_cells] = P.n;
    }
}
