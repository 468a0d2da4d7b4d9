// G-buffer, accumulating in a scene with emitters: the emission the camera
// sees, box-filtered over each pixel from a visibility buffer at twice the
// width and height (src/render/gbuffer.rs), in place of the centre
// sample's. Runs after the resolve (resolve.wgsl), whose bindings it shares,
// binding 0 being the fine buffer. The sky stays the centre sample's: a
// pixel whose centre misses the scene keeps its sky and adds the emitters
// its four samples see, so each term is an unbiased share of the box
// filter over the frames' jitter.

// Samples per pixel side. Must match `FINE` in src/render/gbuffer.rs.
const FINE: u32 = 2u;

@group(0) @binding(0) var fine: texture_2d<u32>;
@group(0) @binding(5) var<storage, read_write> gbuf: array<GPixel>;
@group(0) @binding(6) var<uniform> cam: Camera;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let pi = camera_pixel(id, cam.size);
    if (pi < 0) {
        return;
    }
    let i = u32(pi);
    var e = vec3<f32>(0.0);
    for (var k = 0u; k < FINE * FINE; k++) {
        let q = id.xy * FINE + vec2<u32>(k % FINE, k / FINE);
        let v = textureLoad(fine, vec2<i32>(q), 0);
        if (v.x == 0u) {
            continue;
        }
        let tri = v.x - 1u;
        // Most samples land on surfaces that emit nothing.
        let m = materials[bitcast<u32>(tris[tri * TRI_STRIDE].w)];
        if (all(m.emission.rgb == vec3<f32>(0.0))) {
            continue;
        }
        e += surface_point(tri, bitcast<f32>(v.y), bitcast<f32>(v.z), cam.position.xyz).emission.rgb;
    }
    let px = gbuf[i];
    let sky = select(vec3<f32>(0.0), px.emission.rgb, px.position.w == 0.0);
    gbuf[i].emission = vec4<f32>(sky + e / f32(FINE * FINE), 0.0);
}
