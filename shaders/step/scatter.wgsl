// Grid, pass 5 of 5 (first half): each particle's provisional slot, its
// cell's start plus the rank it drew; `perm[slot]` is its previous index.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(5) var<storage, read> keys: array<u32>;
@group(0) @binding(6) var<storage, read> ranks: array<u32>;
@group(0) @binding(7) var<storage, read> cells: array<u32>;
@group(0) @binding(16) var<storage, read_write> perm: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= P.n {
        return;
    }
    perm[cells[keys[i]] + ranks[i]] = i;
}
