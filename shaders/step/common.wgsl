// Shared by every pass of the GPU step (sph-gpu prefixes each pass with this
// file; WGSL has no include): the run's parameters, the settings fixed for
// the run as pipeline-overridable constants (each pass is specialised once,
// when its pipeline is built, so no pair loop tests a setting), and the pair
// formulas restated from sph-solver's `pairs` module.

// ---- settings fixed for the run (pipeline constants) ----
// Density kernel: 0 Wendland C2, 1 poly6.
override DENSITY_KERNEL: u32 = 0u;
// Pressure-gradient kernel: 0 Wendland C2, 1 poly6, 2 spiky.
override GRADIENT_KERNEL: u32 = 0u;
// The paper's pressure form (Müller et al. 2003) instead of the symmetric one.
override MULLER: bool = false;
// Monaghan's artificial viscosity.
override ARTIFICIAL: bool = false;
// Transport velocity (Adami et al. 2013).
override TRANSPORT: bool = false;
// XSPH.
override XSPH: bool = false;
// Tait equation of state (else linear), and whether its γ is 7.
override TAIT: bool = true;
override TAIT7: bool = true;
// Negative pressures clamped to 0.
override CLAMP: bool = true;
// Periodic axes.
override PERIODIC_X: bool = false;
override PERIODIC_Y: bool = false;
// Akinci sheet walls (else dummy layers).
override AKINCI: bool = false;
// A fixed time step (else adaptive).
override FIXED_STEP: bool = false;
// Velocity Verlet (kick–drift–kick; else symplectic Euler).
override VERLET: bool = false;

const WORKGROUP: u32 = 256u;
const NONE: u32 = 0xffffffffu;

struct Params {
    n: u32,
    n_cells: u32,
    nx: u32,
    ny: u32,
    n_wall: u32,
    wall_cells: u32,
    n_blocks: u32,
    n_groups: u32,
    grid_min: vec2f,
    inv_w: vec2f,
    extent: vec2f,
    half_extent: vec2f,
    body: vec2f,
    domain_min: vec2f,
    domain_max: vec2f,
    gravity: vec2f,
    h: f32,
    inv_h: f32,
    h2: f32,
    mass: f32,
    rest_density: f32,
    sound_speed: f32,
    eos_b: f32,
    gamma: f32,
    viscosity: f32,
    artificial: f32,
    xsph: f32,
    background: f32,
    smoothing: f32,
    r_floor: f32,
    wendland_value: f32,
    wendland_gradient: f32,
    poly6_value: f32,
    poly6_gradient: f32,
    spiky_gradient: f32,
    laplacian: f32,
    viscous_scale: f32,
    contact: f32,
    max_density: f32,
    courant: f32,
    force_coefficient: f32,
    viscous_dt: f32,
    max_dt: f32,
    fixed_dt: f32,
    move_limit: f32,
    head_floor: f32,
    _pad0: f32,
    _pad1: f32,
}

// A wall particle (sorted by wall-grid cell).
struct WallParticle {
    position: vec2f,
    volume: f32,
    no_slip: f32,
    velocity: vec2f,
    acceleration: vec2f,
    side_a: vec4f,
    side_b: vec4f,
    side_c: vec4f,
    // Global index of the edge it was laid on.
    edge: u32,
    _p0: u32,
    _p1: u32,
    _p2: u32,
}

// A wall edge, with what the collision needs of its wall.
struct Edge {
    a: vec2f,
    b: vec2f,
    normal: vec2f,
    prev_normal: vec2f,
    next_normal: vec2f,
    va: vec2f,
    vb: vec2f,
    wall: u32,
    // Bit 0: average with the previous edge's normal at along <= 0; bit 1:
    // with the next one's at along >= 1; bit 2: a two-sided wall.
    flags: u32,
    restitution: f32,
    friction: f32,
    _p0: u32,
    _p1: u32,
}

// Per-particle outputs of the force pass.
struct Acceleration {
    a: vec2f,
    drift: vec2f,
    shift: vec2f,
    _pad: vec2f,
}

// What one step reports (read back by the host).
struct StepRecord {
    // The step taken, and the adaptive limit (the step itself unless fixed).
    dt: f32,
    adaptive_dt: f32,
    // The binding adaptive limit: 0 sound speed, 1 force, 2 viscosity, 3 maximum.
    limit: u32,
    max_density: f32,
    max_acceleration: f32,
    // After the step: the largest speed, Σ|v|², Σ −g·x, wall contacts.
    max_speed: f32,
    kinetic: f32,
    potential: f32,
    contacts: u32,
    _p0: u32,
    _p1: u32,
    _p2: u32,
}

// ---- pair formulas (sph-solver `pairs`) ----

fn support_fraction(r: f32) -> f32 {
    return max(1.0 - r * P.inv_h, 0.0);
}

fn poly6_weight(r2: f32) -> f32 {
    let u = max(P.h2 - r2, 0.0);
    return P.poly6_value * (u * u * u);
}

fn wendland_weight(t: f32) -> f32 {
    let t2 = t * t;
    return P.wendland_value * (t2 * t2) * (5.0 - 4.0 * t);
}

// W(r) of the density kernel.
fn density_weight(r2: f32, t: f32) -> f32 {
    if DENSITY_KERNEL == 0u {
        return wendland_weight(t);
    }
    return poly6_weight(r2);
}

// ∇W_ij = factor · (x_i − x_j) of the pressure-gradient kernel.
fn gradient_factor(r2: f32, r: f32, t: f32) -> f32 {
    if GRADIENT_KERNEL == 0u {
        return P.wendland_gradient * (t * t * t);
    }
    if GRADIENT_KERNEL == 1u {
        let u = max(P.h2 - r2, 0.0);
        return P.poly6_gradient * (u * u);
    }
    return P.spiky_gradient * (t * t) / max(r, P.r_floor);
}

fn viscosity_laplacian(t: f32) -> f32 {
    return P.laplacian * t;
}

fn pressure_term(pressure: f32, inv_density: f32) -> f32 {
    if MULLER {
        return pressure;
    }
    return pressure * inv_density * inv_density;
}

fn pressure_pair(term_i: f32, term_j: f32, inv_density_j: f32) -> f32 {
    if MULLER {
        return 0.5 * (term_i + term_j) * inv_density_j;
    }
    return term_i + term_j;
}

fn pressure_finish(inv_density_i: f32) -> f32 {
    if MULLER {
        return inv_density_i;
    }
    return 1.0;
}

fn pressure_over_density2(term: f32, inv_density: f32) -> f32 {
    if MULLER {
        return term * inv_density * inv_density;
    }
    return term;
}

fn artificial_viscosity(approach: f32, r2: f32, density_sum: f32) -> f32 {
    let s = 2.0 * P.smoothing;
    return s * min(approach, 0.0) / ((r2 + 0.01 * P.smoothing * P.smoothing) * density_sum);
}

fn xsph_weight(r2: f32, density_sum: f32) -> f32 {
    return 2.0 * poly6_weight(r2) / density_sum;
}

// ---- equation of state ----

fn eos_pressure(density: f32) -> f32 {
    var p: f32;
    if TAIT {
        let ratio = density / P.rest_density;
        var power: f32;
        if TAIT7 {
            let r2 = ratio * ratio;
            power = r2 * r2 * r2 * ratio;
        } else {
            power = pow(ratio, P.gamma);
        }
        p = P.eos_b * (power - 1.0);
    } else {
        p = P.sound_speed * P.sound_speed * (density - P.rest_density);
    }
    if CLAMP {
        p = max(p, 0.0);
    }
    return p;
}

fn eos_density(pressure: f32) -> f32 {
    if TAIT {
        return P.rest_density * pow(max(pressure / P.eos_b + 1.0, 1e-3), 1.0 / P.gamma);
    }
    return P.rest_density + pressure / (P.sound_speed * P.sound_speed);
}

// ---- grid ----

// The cell of a (wrapped) position, clamped into the grid.
fn cell_coord(x: vec2f) -> vec2i {
    let u = (x - P.grid_min) * P.inv_w;
    let c = vec2i(floor(max(u, vec2f(0.0))));
    return clamp(c, vec2i(0), vec2i(i32(P.nx) - 1, i32(P.ny) - 1));
}

fn cell_index(c: vec2i) -> u32 {
    return u32(c.y) * P.nx + u32(c.x);
}

// x_a − x_b, by the minimum image on periodic axes.
fn displacement(a: vec2f, b: vec2f) -> vec2f {
    var d = a - b;
    if PERIODIC_X {
        if d.x > P.half_extent.x {
            d.x -= P.extent.x;
        } else if d.x < -P.half_extent.x {
            d.x += P.extent.x;
        }
    }
    if PERIODIC_Y {
        if d.y > P.half_extent.y {
            d.y -= P.extent.y;
        } else if d.y < -P.half_extent.y {
            d.y += P.extent.y;
        }
    }
    return d;
}

// Whether fluid at offset `r` (fluid minus wall particle) is on the side the
// wall particle serves.
fn serves(w: WallParticle, r: vec2f) -> bool {
    return dot(r, w.side_a.xy) > w.side_a.z && dot(r, w.side_b.xy) > w.side_b.z
        && dot(r, w.side_c.xy) > w.side_c.z;
}

// Non-negative floats order as their bits: a max by atomicMax.
fn order_bits(x: f32) -> u32 {
    return bitcast<u32>(max(x, 0.0));
}
