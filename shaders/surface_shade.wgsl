// surface_shade.wgsl: a full-screen pass that thresholds the density field
// with an antialiased edge (signed distance (F - threshold) / |grad F| in
// pixels) and shades it as water: shallow-to-deep tint with distance from the
// surface, a lit rim along it. Formula as in crates/sph-render/src/frame.rs
// (shade_surface).

@group(1) @binding(0) var field: texture_2d<f32>;

const LIGHT: vec2<f32> = vec2<f32>(-0.6, -0.8);

fn load(p: vec2<i32>) -> f32 {
    let size = vec2<i32>(textureDimensions(field));
    return textureLoad(field, clamp(p, vec2<i32>(0, 0), size - vec2<i32>(1, 1)), 0).r;
}

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    var corners = array<vec2<f32>, 3>(vec2<f32>(-1.0, -1.0), vec2<f32>(3.0, -1.0), vec2<f32>(-1.0, 3.0));
    return vec4<f32>(corners[vertex], 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(floor(position.xy));
    let f = load(p);
    let gx = (load(p + vec2<i32>(1, 0)) - load(p - vec2<i32>(1, 0))) * 0.5;
    let gy = (load(p + vec2<i32>(0, 1)) - load(p - vec2<i32>(0, 1))) * 0.5;
    let g = max(sqrt(gx * gx + gy * gy), 1e-6);
    let distance = (f - globals.threshold) / g;
    let coverage = clamp(distance + 0.5, 0.0, 1.0);
    if coverage <= 0.0 {
        discard;
    }
    let depth = smoothstep(0.0, globals.depth_pixels, distance);
    let base = globals.shallow + (globals.deep - globals.shallow) * depth;
    let light = max((-gx / g) * LIGHT.x + (-gy / g) * LIGHT.y, 0.0);
    let rim = 1.0 - smoothstep(0.0, globals.rim_pixels, distance);
    let c = base + (globals.highlight - base) * (rim * (0.35 + 0.65 * light));
    let a = coverage * c.a;
    return vec4<f32>(output_color(c.rgb) * a, a);
}
