// walls.wgsl: each wall segment an instanced quad around it, shaded by the
// distance to the segment (antialiased thick line with round caps), coloured
// by the per-vertex scalar through the wall colormap. Formulas as in
// crates/sph-render/src/cpu.rs (draw_walls).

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

@vertex
fn vs_main(
    @builtin(vertex_index) vertex: u32,
    @location(0) a: vec2<f32>,
    @location(1) b: vec2<f32>,
    @location(2) t: vec2<f32>,
    @location(3) use_lut: u32,
    @location(4) color: vec4<f32>,
) -> VertexOutput {
    let corner = quad_corner(vertex);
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
    out.position = pixel_to_clip(pixel);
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
