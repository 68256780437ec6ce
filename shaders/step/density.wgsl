// Density: `ρ_i = m Σ_j W_ij + ρ0 Σ_b V_b W_ib` (the fluid over the 3 × 3
// cells, self included, and the wall particles serving it), the pressure by
// the equation of state, the pressure form's term, and whether any wall
// particle is within h (only those particles take the wall loops later).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(7) var<storage, read> cells: array<u32>;
@group(0) @binding(8) var<storage, read_write> fluid: array<vec4f>;
@group(0) @binding(9) var<storage, read_write> flags: array<u32>;
@group(0) @binding(11) var<storage, read> walls: array<WallParticle>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= P.n {
        return;
    }
    let xi = state[i].xy;
    let c = cell_coord(xi);
    var sum = 0.0;
    var wall = 0.0;
    var near = 0u;
    for (var oy = -1; oy <= 1; oy++) {
        let s = row_spans(c, oy, 0u);
        for (var part = 0u; part < 2u; part++) {
            let span = select(s.xy, s.zw, part == 1u);
            for (var j = span.x; j < span.y; j++) {
                let d = displacement(xi, state[j].xy);
                let r2 = dot(d, d);
                sum += density_weight(r2, support_fraction(sqrt(r2)));
            }
        }
        let ws = row_spans(c, oy, P.wall_cells);
        for (var part = 0u; part < 2u; part++) {
            let span = select(ws.xy, ws.zw, part == 1u);
            for (var b = span.x; b < span.y; b++) {
                let w = walls[b];
                let r = displacement(xi, w.position);
                let r2 = dot(r, r);
                if r2 < P.h2 && serves(w, r) {
                    near = 1u;
                    wall += w.volume * density_weight(r2, support_fraction(sqrt(r2)));
                }
            }
        }
    }
    let density = P.mass * sum + P.rest_density * wall;
    let pressure = eos_pressure(density);
    let inv_density = 1.0 / density;
    fluid[i] = vec4f(density, pressure, pressure_term(pressure, inv_density), inv_density);
    flags[i] = near;
}
