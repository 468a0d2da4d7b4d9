// Types shared by the passes. Composed in front of a pass's own source at
// build time (see src/render/).

// Must match `CameraU` in src/render/prepare.rs.
// vec4s per scene triangle in `tris`. Must match `TRI_VEC4` in
// src/render/scene.rs.
const TRI_STRIDE: u32 = 8u;

struct Camera {
    view_proj: mat4x4<f32>,
    // xyz: position
    position: vec4<f32>,
    // x, y: image size in pixels
    size: vec4<f32>,
    // The inverse of view_proj, for the directions of pixels that miss.
    inv_view_proj: mat4x4<f32>,
    // The sky's zenith and horizon radiance (rgb; all 0 without a sky).
    sky_zenith: vec4<f32>,
    sky_horizon: vec4<f32>,
}


// One shadow view (a cube face, a hemicube half-face or an orthographic map).
// Must match `GpuView` in src/render/shadow.rs.
// 256 bytes, so that the shadow pass can bind one with a dynamic offset.
struct View {
    view_proj: mat4x4<f32>,
    // atlas rectangle, normalised: x, y, width, height
    tile: vec4<f32>,
    // x: angle of one texel (perspective views), y: width of one texel (orthographic)
    texel: vec4<f32>,
    pad: array<vec4<f32>, 10>,
}

// A resolved G-buffer pixel (`GPIXEL_SIZE` bytes in src/render/prepare.rs).
// position.w = 1 where a surface was hit; normal.w: the surface id's bits
// (`surfaces` in src/render/scene.rs).
struct GPixel {
    position: vec4<f32>,
    normal: vec4<f32>,
    albedo: vec4<f32>,
    emission: vec4<f32>,
}

// Must match `ShadingU` in src/render/prepare.rs.
struct Shading {
    width: u32,
    height: u32,
    light_count: u32,
    // u32 per pixel in the edge buffer: the count, then undecided VPLs
    edge_slots: u32,
    // maximum geometry term; 0 = no clamp
    g_max: f32,
    // weight of this frame in the running mean (1 / frames)
    blend: f32,
    // receiver offset along its normal, in shadow texels at the receiver
    normal_offset: f32,
    // K of the K×K interleaving pattern (src/render/filter.rs)
    interleave: u32,
    // size of one atlas texel in uv units
    texel: vec2<f32>,
    // the filter's weight of neighbours relative to the pixel itself
    neighbours: f32,
    pad: f32,
}

// The interleaving subset of pixel `p`: its place in its K×K tile.
fn pixel_subset(p: vec2<u32>, k: u32) -> u32 {
    return (p.x % k) + k * (p.y % k);
}

const PI: f32 = 3.14159265358979;
