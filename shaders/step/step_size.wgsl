// Time step, pass 2 of 2 (one workgroup): the maxima of every workgroup, in
// a fixed order, and the step from its limits, as the CPU chooses it: the
// acoustic CFL `λ_c ℓ/(c0 + |v|max)`, the force limit `λ_f √(ℓ/|a|max)`, the
// viscous limit and the maximum; the first smallest binds.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(17) var<storage, read> partials: array<vec4f>;
@group(0) @binding(18) var<storage, read_write> record: StepRecord;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3u) {
    var m = vec4f(0.0);
    for (var g = lid.x; g < P.n_groups; g += 256u) {
        m = max(m, partials[g]);
    }
    let best = workgroup_max(lid.x, m);
    if lid.x == 0u {
        let max_speed = best.x;
        let max_acceleration = best.y;
        var dt = P.courant * P.smoothing / (P.sound_speed + max_speed);
        var limit = 0u;
        if max_acceleration > 0.0 {
            let force = P.force_coefficient * sqrt(P.smoothing / max_acceleration);
            if force < dt {
                dt = force;
                limit = 1u;
            }
        }
        if P.viscous_dt < dt {
            dt = P.viscous_dt;
            limit = 2u;
        }
        if P.max_dt < dt {
            dt = P.max_dt;
            limit = 3u;
        }
        record.adaptive_dt = dt;
        record.limit = limit;
        if FIXED_STEP {
            record.dt = P.fixed_dt;
        } else {
            record.dt = dt;
        }
        record.max_density = best.z;
        record.max_acceleration = max_acceleration;
    }
}
