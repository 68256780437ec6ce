// Grid, pass 1 of 5: each particle's cell, and how many particles each cell
// holds. The counts are sums (the same whatever order the atomics run in);
// the rank each particle draws is only a provisional slot, which the cell
// sort pass puts back in the particles' previous order.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(5) var<storage, read_write> keys: array<u32>;
@group(0) @binding(6) var<storage, read_write> ranks: array<u32>;
@group(0) @binding(14) var<storage, read_write> counts: array<atomic<u32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= P.n {
        return;
    }
    let cell = cell_index(cell_coord(state[i].xy));
    keys[i] = cell;
    ranks[i] = atomicAdd(&counts[cell], 1u);
}
