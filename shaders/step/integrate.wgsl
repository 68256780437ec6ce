// Integration and the collision with the wall segments: `v += k a` (the
// kick k is dt, or dt/2 under velocity Verlet, whose second kick is the
// `kick` pass), `x += dt (v + drift + dt shift)`; a particle that starts the
// step near a wall and ends it closer than the contact distance (or behind
// the wall) is put back on its fluid side and loses its normal velocity by
// the wall's restitution, as the CPU's `Boundaries::collide` does. Then the
// periodic wrap, the checks (finite, moved at most h/2, inside the domain)
// and per-workgroup sums for the step's report.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> state: array<vec4f>;
@group(0) @binding(7) var<storage, read> cells: array<u32>;
@group(0) @binding(9) var<storage, read> flags: array<u32>;
@group(0) @binding(10) var<storage, read> accel: array<Acceleration>;
@group(0) @binding(11) var<storage, read> walls: array<WallParticle>;
@group(0) @binding(13) var<storage, read> edges: array<Edge>;
@group(0) @binding(17) var<storage, read_write> partials: array<vec4f>;
@group(0) @binding(18) var<storage, read> record: StepRecord;
@group(0) @binding(19) var<storage, read_write> errors: array<atomic<u32>>;

const MAX_CANDIDATES: u32 = 48u;

fn normalize_or(v: vec2f, fallback: vec2f) -> vec2f {
    let l = length(v);
    if l > 1e-30 {
        return v * (1.0 / l);
    }
    return fallback;
}

// Closest point on segment a–b to p, and its parameter in [0, 1].
fn closest_on_segment(p: vec2f, a: vec2f, b: vec2f) -> vec3f {
    let ab = b - a;
    let along = clamp(dot(p - a, ab) / dot(ab, ab), 0.0, 1.0);
    return vec3f(a + along * ab, along);
}

// Applies the collision law to one particle; returns whether it touched.
fn collide(x: ptr<function, vec2f>, v: ptr<function, vec2f>, previous: vec2f, resting_speed: f32) -> bool {
    // The edges near the particle, through their wall particles within h.
    var candidates: array<u32, MAX_CANDIDATES>;
    var count = 0u;
    let c = cell_coord(*x);
    for (var oy = -1; oy <= 1; oy++) {
        let ws = row_spans(c, oy, P.wall_cells);
        for (var part = 0u; part < 2u; part++) {
            let span = select(ws.xy, ws.zw, part == 1u);
            for (var b = span.x; b < span.y; b++) {
                let r = displacement(*x, walls[b].position);
                if dot(r, r) < P.h2 {
                    let e = walls[b].edge;
                    var seen = false;
                    for (var k = 0u; k < count; k++) {
                        if candidates[k] == e {
                            seen = true;
                            break;
                        }
                    }
                    if !seen && count < MAX_CANDIDATES {
                        candidates[count] = e;
                        count += 1u;
                    }
                }
            }
        }
    }
    if count == 0u {
        return false;
    }
    // Edges are numbered wall by wall: sorted, they group by wall.
    for (var k = 1u; k < count; k++) {
        let e = candidates[k];
        var j = k;
        loop {
            if j == 0u || candidates[j - 1u] <= e {
                break;
            }
            candidates[j] = candidates[j - 1u];
            j -= 1u;
        }
        candidates[j] = e;
    }
    var touched = false;
    // Two passes settle a particle caught in a corner between two walls.
    for (var sweep = 0; sweep < 2; sweep++) {
        var start = 0u;
        loop {
            if start >= count {
                break;
            }
            let wall = edges[candidates[start]].wall;
            var end = start + 1u;
            loop {
                if end >= count || edges[candidates[end]].wall != wall {
                    break;
                }
                end += 1u;
            }
            // The closest of this wall's candidate edges (the first on ties).
            var best_d2 = 0.0;
            var best = 0u;
            var closest = vec2f(0.0);
            var along = 0.0;
            for (var k = start; k < end; k++) {
                let e = candidates[k];
                let q = closest_on_segment(*x, edges[e].a, edges[e].b);
                let d = q.xy - *x;
                let d2 = dot(d, d);
                if k == start || d2 < best_d2 {
                    best_d2 = d2;
                    best = e;
                    closest = q.xy;
                    along = q.z;
                }
            }
            let edge = edges[best];
            var normal = edge.normal;
            if along <= 0.0 && (edge.flags & 1u) != 0u {
                normal = normalize_or(normal + edge.prev_normal, normal);
            } else if along >= 1.0 && (edge.flags & 2u) != 0u {
                normal = normalize_or(normal + edge.next_normal, normal);
            }
            if (edge.flags & 4u) != 0u {
                // A two-sided wall: stay on the side the particle came from.
                let q = closest_on_segment(previous, edge.a, edge.b);
                if dot(previous - q.xy, normal) < 0.0 {
                    normal = -normal;
                }
            }
            var distance = sqrt(best_d2);
            if dot(*x - closest, normal) < 0.0 {
                distance = -distance;
            }
            if distance < P.contact {
                touched = true;
                *x = closest + normal * P.contact;
                let wall_velocity = mix(edge.va, edge.vb, along);
                let relative = *v - wall_velocity;
                let normal_speed = dot(relative, normal);
                if normal_speed < 0.0 {
                    let tangential = relative - normal_speed * normal;
                    var restitution = 0.0;
                    if -normal_speed > 2.0 * resting_speed {
                        restitution = edge.restitution;
                    }
                    *v = wall_velocity - restitution * normal_speed * normal
                        + (1.0 - edge.friction) * tangential;
                }
            }
            start = end;
        }
    }
    return touched;
}

fn wrap(x: f32, lo: f32, size: f32) -> f32 {
    var t = (x - lo) % size;
    if t < 0.0 {
        t += size;
    }
    var w = lo + t;
    if w >= lo + size {
        w = lo;
    }
    return w;
}

fn finite(v: vec2f) -> bool {
    return all(abs(v) < vec2f(3.0e38));
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) id: vec3u, @builtin(local_invocation_id) lid: vec3u,
        @builtin(workgroup_id) wid: vec3u) {
    let i = id.x;
    var mine = vec4f(0.0);
    if i < P.n {
        let dt = record.dt;
        let s = state[i];
        let acc = accel[i];
        let previous = s.xy;
        var kick = dt;
        if VERLET {
            kick = 0.5 * dt;
        }
        var v = s.zw + kick * acc.a;
        var advect = v;
        if XSPH || TRANSPORT {
            advect = v + acc.drift + dt * acc.shift;
        }
        var x = previous + dt * advect;
        var contact = false;
        if flags[i] != 0u {
            contact = collide(&x, &v, previous, dt * length(acc.a));
        }
        let moved = distance(x, previous);
        if !(finite(x) && finite(v)) {
            atomicMin(&errors[1], i);
        } else if !(moved <= P.move_limit) {
            atomicMin(&errors[2], i);
            atomicMax(&errors[4], bitcast<u32>(moved));
        }
        if PERIODIC_X {
            x.x = wrap(x.x, P.domain_min.x, P.domain_max.x - P.domain_min.x);
        }
        if PERIODIC_Y {
            x.y = wrap(x.y, P.domain_min.y, P.domain_max.y - P.domain_min.y);
        }
        let outside_x = !PERIODIC_X && (x.x < P.domain_min.x || x.x > P.domain_max.x);
        let outside_y = !PERIODIC_Y && (x.y < P.domain_min.y || x.y > P.domain_max.y);
        if outside_x || outside_y {
            atomicMin(&errors[3], i);
        }
        state[i] = vec4f(x, v);
        mine = vec4f(length(v), dot(v, v), -dot(P.gravity, x), select(0.0, 1.0, contact));
    }
    let sums = workgroup_max_sum(lid.x, mine);
    if lid.x == 0u {
        partials[wid.x] = sums;
    }
}
