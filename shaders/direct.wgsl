// Direct light from punctual lights (an exact ray to each of the file's
// lights and the sun, the sky's directions through their maps), plus the
// emission the camera sees. Area lights reach the image through the
// bounce-0 VPLs, or by rays to points on them (`--emitters rays`,
// shaders/emitter_rays.wgsl).

@group(1) @binding(0) var<storage, read> gbuf: array<GPixel>;
@group(1) @binding(1) var<storage, read_write> direct: array<vec4<f32>>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let pi = pixel_index(id);
    if (pi < 0) {
        return;
    }
    let i = u32(pi);
    let px = gbuf[i];
    if (px.position.w == 0.0) {
        // Background: the sky (resolve.wgsl), or black.
        direct[i] = vec4<f32>(px.emission.rgb, 0.0);
        return;
    }
    let x = px.position.xyz;
    let n = px.normal.xyz;
    // Summed before the albedo: the same order as the compensation's
    // secondary points (shaders/compensate.wgsl).
    let l = px.emission.rgb + px.albedo.rgb / PI * punctual(x, n);
    direct[i] = vec4<f32>(l, 1.0);
}
