// particles.wgsl: each particle an instanced quad, shaded as an antialiased
// disc coloured through the particle colormap. Formulas as in
// crates/sph-render/src/frame.rs (edge_coverage) and colormap.rs (lookup).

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
    @location(0) @interpolate(flat) center: vec2<f32>,
    @location(1) @interpolate(flat) color: vec4<f32>,
};

fn particle_colormap(t: f32) -> vec4<f32> {
    let u = clamp(t, 0.0, 1.0) * 255.0;
    let i = min(u32(floor(u)), 254u);
    let f = u - f32(i);
    let a = luts.particle[i];
    let b = luts.particle[i + 1u];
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
    @location(0) world: vec2<f32>,
    @location(1) scalar: f32,
) -> VertexOutput {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let center = vec2<f32>(
        globals.offset.x + (world.x - globals.world_min.x) * globals.scale,
        globals.offset.y + (globals.world_max.y - world.y) * globals.scale,
    );
    let pixel = center + corners[vertex] * (globals.point_radius + 1.0);
    var out: VertexOutput;
    out.position = vec4<f32>(
        pixel.x / globals.target_size.x * 2.0 - 1.0,
        1.0 - pixel.y / globals.target_size.y * 2.0,
        0.0,
        1.0,
    );
    out.center = center;
    if globals.use_lut == 1u {
        out.color = particle_colormap((scalar - globals.range_min) * globals.range_inv_span);
    } else {
        out.color = globals.particle_color;
    }
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    let d = in.position.xy - in.center;
    let distance = sqrt(dot(d, d));
    let coverage = clamp(globals.point_radius - distance + 0.5, 0.0, 1.0);
    if coverage <= 0.0 {
        discard;
    }
    let a = in.color.a * coverage;
    return vec4<f32>(output_color(in.color.rgb) * a, a);
}
