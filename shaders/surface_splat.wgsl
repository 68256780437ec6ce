// surface_splat.wgsl: each particle an instanced quad that adds the kernel
// A (1 - q^2)^3 (q = distance / R) into the R16Float density field with
// additive blending. Formula as in crates/sph-render/src/frame.rs (splat_weight);
// weights below the smallest normal half (2^-14) are dropped.

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) center: vec2<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, @location(0) world: vec2<f32>) -> VertexOutput {
    let center = world_to_pixel(world);
    let pixel = center + quad_corner(vertex) * (globals.kernel_radius + 1.0);
    var out: VertexOutput;
    out.position = pixel_to_clip(pixel);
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
