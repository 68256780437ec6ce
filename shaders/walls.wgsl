// walls.wgsl: each wall segment an instanced quad around it, shaded by the
// distance to the segment (antialiased thick line with round caps), coloured
// by the per-vertex scalar through the wall colormap. Formulas as in
// crates/sph-render/src/cpu.rs (draw_walls).

struct Globals {
    target_size: vec2<f32>,
    world_min: vec2<f32>,
    world_max: vec2<f32>,
    offset: vec2<f32>,
    scale: f32,
    point_radius: f32,
    kernel_radius: f32,
    kernel_amplitude: f32,
    range_min: f32,
    range_inv_span: f32,
    use_lut: u32,
    output_linear: u32,
    threshold: f32,
    depth_pixels: f32,
    rim_pixels: f32,
    wall_half_width: f32,
    particle_color: vec4<f32>,
    shallow: vec4<f32>,
    deep: vec4<f32>,
    highlight: vec4<f32>,
};

struct Luts {
    particle: array<vec4<f32>, 256>,
    wall: array<vec4<f32>, 256>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var<uniform> luts: Luts;

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) a: vec2<f32>,
    @location(1) @interpolate(flat) b: vec2<f32>,
    @location(2) @interpolate(flat) t: vec2<f32>,
    @location(3) @interpolate(flat) use_lut: u32,
    @location(4) @interpolate(flat) color: vec4<f32>,
};

fn wall_colormap(t: f32) -> vec4<f32> {
    let u = clamp(t, 0.0, 1.0) * 255.0;
    let i = min(u32(floor(u)), 254u);
    let f = u - f32(i);
    let a = luts.wall[i];
    let b = luts.wall[i + 1u];
    return a + (b - a) * f;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    return select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
}

fn output_color(c: vec3<f32>) -> vec3<f32> {
    if globals.output_linear == 1u {
        return srgb_to_linear(c);
    }
    return c;
}

@vertex
fn vs_main(
    @builtin(vertex_index) vertex: u32,
    @location(0) a: vec2<f32>,
    @location(1) b: vec2<f32>,
    @location(2) t: vec2<f32>,
    @location(3) use_lut: u32,
    @location(4) color: vec4<f32>,
) -> VertexOutput {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let corner = corners[vertex];
    let ab = b - a;
    let length = sqrt(dot(ab, ab));
    var along = vec2<f32>(1.0, 0.0);
    if length > 1e-6 {
        along = ab / length;
    }
    let across = vec2<f32>(-along.y, along.x);
    let margin = globals.wall_half_width + 1.0;
    var end = a - along * margin;
    if corner.x > 0.0 {
        end = b + along * margin;
    }
    let pixel = end + across * (margin * corner.y);
    var out: VertexOutput;
    out.position = vec4<f32>(
        pixel.x / globals.target_size.x * 2.0 - 1.0,
        1.0 - pixel.y / globals.target_size.y * 2.0,
        0.0,
        1.0,
    );
    out.a = a;
    out.b = b;
    out.t = t;
    out.use_lut = use_lut;
    out.color = color;
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    let pa = in.position.xy - in.a;
    let ba = in.b - in.a;
    let length2 = dot(ba, ba);
    var h = 0.0;
    if length2 > 1e-12 {
        h = clamp(dot(pa, ba) / length2, 0.0, 1.0);
    }
    let r = pa - ba * h;
    let coverage = clamp(globals.wall_half_width - sqrt(dot(r, r)) + 0.5, 0.0, 1.0);
    if coverage <= 0.0 {
        discard;
    }
    var color = in.color;
    if in.use_lut == 1u {
        color = wall_colormap(in.t.x + (in.t.y - in.t.x) * h);
    }
    let alpha = color.a * coverage;
    return vec4<f32>(output_color(color.rgb) * alpha, alpha);
}
