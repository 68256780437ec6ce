// overlay.wgsl: axis-aligned rectangles on integer pixel edges: the world
// background, the colour bar (a vertical ramp through a colormap) and the
// bitmap-font labels. Formulas as in crates/sph-render/src/cpu.rs (draw_rects).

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
    out.position = pixel_to_clip(pixel);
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
