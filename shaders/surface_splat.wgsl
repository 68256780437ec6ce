// surface_splat.wgsl: each particle an instanced quad that adds the kernel
// A (1 - q^2)^3 (q = distance / R) into the R16Float density field with
// additive blending. Formula as in crates/sph-render/src/frame.rs (splat_weight);
// weights below the smallest normal half (2^-14) are dropped.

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
};

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, @location(0) world: vec2<f32>) -> VertexOutput {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let center = vec2<f32>(
        globals.offset.x + (world.x - globals.world_min.x) * globals.scale,
        globals.offset.y + (globals.world_max.y - world.y) * globals.scale,
    );
    let pixel = center + corners[vertex] * (globals.kernel_radius + 1.0);
    var out: VertexOutput;
    out.position = vec4<f32>(
        pixel.x / globals.target_size.x * 2.0 - 1.0,
        1.0 - pixel.y / globals.target_size.y * 2.0,
        0.0,
        1.0,
    );
    out.center = center;
    return out;
}

@fragment
fn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {
    let d = in.position.xy - in.center;
    let s = max(1.0 - dot(d, d) * (1.0 / (globals.kernel_radius * globals.kernel_radius)), 0.0);
    let w = globals.kernel_amplitude * s * s * s;
    // Below the smallest normal half: dropped (as the CPU renderer does), so
    // the result does not depend on how the target treats subnormals.
    if w < 6.1035156e-5 {
        discard;
    }
    return vec4<f32>(w, 0.0, 0.0, 0.0);
}
