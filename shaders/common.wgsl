// Types shared by the passes. Composed in front of a pass's own source at
// build time (see src/render/).

// vec4s per scene triangle in `tris`. Must match `TRI_VEC4` in
// src/gpu/scene.rs.
const TRI_STRIDE: u32 = 8u;

// Must match `CameraU` in src/gpu/camera.rs.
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
    // xy: the tile's size in texels
    texels: vec4<f32>,
    pad: array<vec4<f32>, 9>,
}

// A resolved G-buffer pixel (`GPIXEL_SIZE` bytes in src/render/targets.rs).
// position.w = 1 where a surface was hit; normal.w: the surface id's bits
// (`surfaces` in src/gpu/scene.rs).
struct GPixel {
    position: vec4<f32>,
    normal: vec4<f32>,
    albedo: vec4<f32>,
    emission: vec4<f32>,
}

// Must match `ShadingU` in src/render/targets.rs.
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
    // how far the punctual lights' shadow rays start off the receiver
    ray_offset: f32,
    // rows of the emitter table (bindings.wgsl)
    emitters: u32,
    // shadow rays to the emitters per pixel (shaders/emitter_rays.wgsl; 0:
    // the VPLs carry their light), and their random key
    emitter_rays: u32,
    emitter_seed: u32,
    pad: u32,
}

// Must match `GpuMaterial` in src/gpu/scene.rs.
struct Material {
    // rgb albedo, a alpha (baseColorFactor)
    albedo: vec4<f32>,
    // rgb emission, a alpha cutoff (0: opaque)
    emission: vec4<f32>,
    // albedo layer, emission layer (-1: none), albedo wrap, emission wrap
    tex: vec4<i32>,
}

// Must match `GpuLight` in src/render/targets.rs.
struct Light {
    // xyz position, w kind (0 point, 1 spot, 2 directional)
    position: vec4<f32>,
    // xyz direction the light points, w cos(inner cone)
    direction: vec4<f32>,
    // rgb intensity (W/sr; W/m² for directional), w cos(outer cone)
    intensity: vec4<f32>,
    // x: its shadow view (the sky's directions), y: 1 for an exact shadow
    // ray instead (the file's lights and the sun)
    view: vec4<u32>,
}

// Must match `BVH_NODE_SIZE` in src/gpu/scene.rs and `Bvh::threaded` in
// src/trace/bvh.rs: the nodes in depth-first preorder.
struct BvhNode {
    // xyz: lower bound, w: escape, the node after this one's subtree, as bits
    lo: vec4<f32>,
    // xyz: upper bound, w: 0 for an interior node (its left child is the
    // next node), first triangle << BVH_LEAF_BITS | count for a leaf, as bits
    hi: vec4<f32>,
}

// The interleaving subset of pixel `p`: its place in its K×K tile.
fn pixel_subset(p: vec2<u32>, k: u32) -> u32 {
    return (p.x % k) + k * (p.y % k);
}

const PI: f32 = 3.14159265358979;

// The index of the pixel invocation `id` shades in an image of `size.xy`
// pixels (the camera's `size`), or -1 past its edge.
fn camera_pixel(id: vec3<u32>, size: vec4<f32>) -> i32 {
    let w = u32(size.x);
    if (id.x >= w || id.y >= u32(size.y)) {
        return -1;
    }
    return i32(id.y * w + id.x);
}
