// particles.wgsl: each particle an instanced quad, shaded as an antialiased
// disc coloured through the particle colormap. Formulas as in
// crates/sph-render/src/frame.rs (edge_coverage) and colormap.rs (lookup).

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

@vertex
fn vs_main(
    @builtin(vertex_index) vertex: u32,
    @location(0) world: vec2<f32>,
    @location(1) scalar: f32,
) -> VertexOutput {
    let center = world_to_pixel(world);
    let pixel = center + quad_corner(vertex) * (globals.point_radius + 1.0);
    var out: VertexOutput;
    out.position = pixel_to_clip(pixel);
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
