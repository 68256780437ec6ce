// Forces: `a_i = g + m (−P_i + ν V_i + α c0 Π_i)` over the fluid in the 3 × 3
// cells (pressure form, viscosity Laplacian, artificial viscosity), the XSPH
// drift and transport-velocity shift when on, then the wall particles for a
// particle near a wall: dummy layers through the fluid's own forms with the
// extrapolated pressure and ghost velocity, or Akinci's sheet.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> state: array<vec4f>;
@group(0) @binding(7) var<storage, read> cells: array<u32>;
@group(0) @binding(8) var<storage, read> fluid: array<vec4f>;
@group(0) @binding(9) var<storage, read> flags: array<u32>;
@group(0) @binding(10) var<storage, read_write> accel: array<Acceleration>;
@group(0) @binding(11) var<storage, read> walls: array<WallParticle>;
@group(0) @binding(12) var<storage, read> wall_state: array<vec4f>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u) {
    let i = id.x;
    if i >= P.n {
        return;
    }
    let si = state[i];
    let xi = si.xy;
    let vi = si.zw;
    let fi = fluid[i];
    let rho_i = fi.x;
    let term_i = fi.z;
    let inv_rho_i = fi.w;
    let inv_rho_i2 = inv_rho_i * inv_rho_i;
    var pressure = vec2f(0.0);
    var viscous = vec2f(0.0);
    var artificial = vec2f(0.0);
    var shift = vec2f(0.0);
    var xsph = vec2f(0.0);
    let c = cell_coord(xi);
    for (var oy = -1; oy <= 1; oy++) {
        let s = row_spans(c, oy, 0u);
        for (var part = 0u; part < 2u; part++) {
            let span = select(s.xy, s.zw, part == 1u);
            for (var j = span.x; j < span.y; j++) {
                let sj = state[j];
                let fj = fluid[j];
                let d = displacement(xi, sj.xy);
                let r2 = dot(d, d);
                let r = sqrt(r2);
                let t = support_fraction(r);
                let grad = gradient_factor(r2, r, t);
                let dv = sj.zw - vi;
                let inv_rho_j = fj.w;
                pressure += pressure_pair(term_i, fj.z, inv_rho_j) * grad * d;
                viscous += viscosity_laplacian(t) * inv_rho_j * dv;
                if ARTIFICIAL || XSPH {
                    let density_sum = rho_i + fj.x;
                    if ARTIFICIAL {
                        let approach = -dot(dv, d);
                        artificial += artificial_viscosity(approach, r2, density_sum) * grad * d;
                    }
                    if XSPH {
                        xsph += xsph_weight(r2, density_sum) * dv;
                    }
                }
                if TRANSPORT {
                    shift += (inv_rho_i2 + inv_rho_j * inv_rho_j) * grad * d;
                }
            }
        }
    }
    var out: Acceleration;
    out.a = P.body + P.mass * (-pressure_finish(inv_rho_i) * pressure
        + (P.viscosity * inv_rho_i) * viscous + P.artificial * artificial);
    out.drift = (P.xsph * P.mass) * xsph;
    out.shift = (-P.background * P.mass) * shift;
    out._pad = vec2f(0.0);

    if flags[i] != 0u {
        // The walls' sums, each term carrying the wall particle's mass or volume.
        var w_pressure = vec2f(0.0);
        var w_viscous = vec2f(0.0);
        var w_artificial = vec2f(0.0);
        var w_shift = vec2f(0.0);
        let p_over_rho2 = pressure_over_density2(term_i, inv_rho_i);
        for (var oy = -1; oy <= 1; oy++) {
            let ws = row_spans(c, oy, P.wall_cells);
            for (var part = 0u; part < 2u; part++) {
                let span = select(ws.xy, ws.zw, part == 1u);
                for (var b = span.x; b < span.y; b++) {
                    let w = walls[b];
                    let r = displacement(xi, w.position);
                    let r2 = dot(r, r);
                    if !(r2 < P.h2) || !serves(w, r) {
                        continue;
                    }
                    let dist = sqrt(r2);
                    if dist <= 0.0 {
                        continue;
                    }
                    let t = support_fraction(dist);
                    let grad = gradient_factor(dist * dist, dist, t);
                    let lap = viscosity_laplacian(t);
                    let m_w = P.rest_density * w.volume;
                    if AKINCI {
                        w_pressure += (m_w * p_over_rho2 * grad) * r;
                        w_viscous += (w.no_slip * w.volume * lap) * (w.velocity - vi);
                        if ARTIFICIAL {
                            let approach = dot(vi - w.velocity, r);
                            let s = P.smoothing;
                            let mu = s * min(approach, 0.0) / (dist * dist + 0.01 * s * s);
                            w_artificial += (m_w * mu * inv_rho_i * grad) * r;
                        }
                    } else {
                        let ws = wall_state[b];
                        let inv_rho_w = 1.0 / ws.y;
                        let term_w = pressure_term(ws.x, inv_rho_w);
                        w_pressure += (m_w * pressure_pair(term_i, term_w, inv_rho_w) * grad) * r;
                        if TRANSPORT {
                            w_shift += (m_w * (inv_rho_i * inv_rho_i + inv_rho_w * inv_rho_w) * grad) * r;
                        }
                        w_viscous += (m_w * inv_rho_w * lap) * (ws.zw - vi);
                        if ARTIFICIAL {
                            let approach = dot(vi - w.velocity, r);
                            let av = artificial_viscosity(approach, dist * dist, rho_i + ws.y);
                            w_artificial += (m_w * av * grad) * r;
                        }
                    }
                }
            }
        }
        var finish = 1.0;
        if !AKINCI {
            finish = pressure_finish(inv_rho_i);
        }
        out.a += -finish * w_pressure + (P.viscosity * inv_rho_i * P.viscous_scale) * w_viscous
            + P.artificial * w_artificial;
        if TRANSPORT {
            out.shift += -P.background * w_shift;
        }
    }
    accel[i] = out;
}
