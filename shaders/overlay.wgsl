// overlay.wgsl: axis-aligned rectangles on integer pixel edges: the world
// background, the colour bar (a vertical ramp through a colormap) and the
// bitmap-font labels. Formulas as in crates/sph-render/src/cpu.rs (draw_rects).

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
    @location(0) @interpolate(flat) min_corner: vec2<f32>,
    @location(1) @interpolate(flat) max_corner: vec2<f32>,
    @location(2) @interpolate(flat) color: vec4<f32>,
    @location(3) @interpolate(flat) lut: u32,
};

fn lookup(lut: u32, t: f32) -> vec4<f32> {
    let u = clamp(t, 0.0, 1.0) * 255.0;
    let i = min(u32(floor(u)), 254u);
    let f = u - f32(i);
    if lut == 1u {
        return luts.particle[i] + (luts.particle[i + 1u] - luts.particle[i]) * f;
    }
    return luts.wall[i] + (luts.wall[i + 1u] - luts.wall[i]) * f;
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
    @location(0) min_corner: vec2<f32>,
    @location(1) max_corner: vec2<f32>,
    @location(2) color: vec4<f32>,
    @location(3) lut: u32,
) -> VertexOutput {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 0.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(0.0, 0.0), vec2<f32>(1.0, 1.0), vec2<f32>(0.0, 1.0),
    );
    let pixel = min_corner + (max_corner - min_corner) * corners[vertex];
    var out: VertexOutput;
    out.position = vec4<f32>(
        pixel.x / globals.target_size.x * 2.0 - 1.0,
        1.0 - pixel.y / globals.target_size.y * 2.0,
        0.0,
        1.0,
    );
    out.min_corner = min_corner;
    out.max_corner = max_corner;
    out.color = color;
    out.lut = lut;
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    var color = in.color;
    if in.lut != 0u {
        color = lookup(in.lut, (in.max_corner.y - in.position.y) / (in.max_corner.y - in.min_corner.y));
    }
    return vec4<f32>(output_color(color.rgb) * color.a, color.a);
}
