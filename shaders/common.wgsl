// common.wgsl: the bind group every pipeline shares (globals and colormap
// tables, mirrored by `Globals`/`Luts` in crates/sph-render/src/gpu.rs) and the
// output-colour helpers. The renderer prepends this file to each pipeline's
// file (WGSL has no include); the naga test validates each pair.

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

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    return select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
}

fn output_color(c: vec3<f32>) -> vec3<f32> {
    if globals.output_linear == 1u {
        return srgb_to_linear(c);
    }
    return c;
}

// Pixel coordinates (origin top left) to clip space.
fn pixel_to_clip(pixel: vec2<f32>) -> vec4<f32> {
    return vec4<f32>(pixel.x / globals.target_size.x * 2.0 - 1.0, 1.0 - pixel.y / globals.target_size.y * 2.0, 0.0, 1.0);
}

// World coordinates (m) to pixels (origin top left, letterboxed), as
// `Frame::to_pixels` in crates/sph-render/src/frame.rs.
fn world_to_pixel(world: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(
        globals.offset.x + (world.x - globals.world_min.x) * globals.scale,
        globals.offset.y + (globals.world_max.y - world.y) * globals.scale,
    );
}

// Corner `k` (0..6) of the quad [-1, 1]², as two triangles.
fn quad_corner(k: u32) -> vec2<f32> {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    return corners[k];
}
