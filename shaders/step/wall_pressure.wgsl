// Dummy-wall state (Adami, Hu & Adams 2012, with the head weight of
// docs/physics.md): per wall particle b,
// `p_b = Σ_f (p_f + φ_f ρ_f (g − a_b)·r_bf) W_bf / Σ_f W_bf` with poly6
// weights, `ρ_b` by the inverse equation of state, and the no-slip ghost
// velocity `v_b + s (v_b − ũ)`, ũ the Shepard average of the fluid velocity.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(7) var<storage, read> cells: array<u32>;
@group(0) @binding(8) var<storage, read> fluid: array<vec4f>;
@group(0) @binding(11) var<storage, read> walls: array<WallParticle>;
@group(0) @binding(12) var<storage, read_write> wall_state: array<vec4f>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let b = id.x;
    if b >= P.n_wall {
        return;
    }
    let w = walls[b];
    let load = P.body - w.acceleration;
    let head_scale = 1.0 / max(length(load) * P.h, P.head_floor);
    var weight = 0.0;
    var pressure_sum = 0.0;
    var velocity = vec2f(0.0);
    let c = cell_coord(w.position);
    for (var oy = -1; oy <= 1; oy++) {
        let s = row_spans(c, oy, 0u);
        for (var part = 0u; part < 2u; part++) {
            let span = select(s.xy, s.zw, part == 1u);
            for (var j = span.x; j < span.y; j++) {
                let xj = state[j];
                // r = x_b − x_j; the fluid must be on the side b serves.
                let r = displacement(w.position, xj.xy);
                let r2 = dot(r, r);
                if r2 < P.h2 && serves(w, -r) {
                    let wt = poly6_weight(r2);
                    let f = fluid[j];
                    let pressed = clamp(f.y * head_scale / f.x, 0.0, 1.0);
                    weight += wt;
                    pressure_sum += (f.y + pressed * f.x * dot(load, r)) * wt;
                    velocity += wt * xj.zw;
                }
            }
        }
    }
    if weight > 0.0 {
        let inv = 1.0 / weight;
        var p = pressure_sum * inv;
        if CLAMP {
            p = max(p, 0.0);
        }
        wall_state[b] = vec4f(p, eos_density(p), w.velocity + w.no_slip * (w.velocity - velocity * inv));
    } else {
        wall_state[b] = vec4f(0.0, P.rest_density, w.velocity);
    }
}
