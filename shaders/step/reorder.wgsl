// Moves every particle to its slot: positions, velocities and ids in cell
// order (the host then copies the scratch buffers back).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(2) var<storage, read_write> state_tmp: array<vec4f>;
@group(0) @binding(3) var<storage, read> ids: array<u32>;
@group(0) @binding(4) var<storage, read_write> ids_tmp: array<u32>;
@group(0) @binding(16) var<storage, read> perm: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let s = id.x;
    if s >= P.n {
        return;
    }
    let j = perm[s];
    state_tmp[s] = state[j];
    ids_tmp[s] = ids[j];
}
