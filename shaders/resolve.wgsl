// G-buffer, resolve half: position, shading normal, albedo and emission per
// pixel from the visibility buffer and the scene's triangles and materials.


// `tris` (scene_bindings.wgsl), TRI_STRIDE vec4 per triangle: p0 mat | p1 u0 |
// p2 v0 | n0 u1 | n1 v1 | n2 u2 | v2 surface - - | c0 c1 c2 flags
// (src/gpu/scene.rs `GpuScene::update`; surface, COLOR_0 (rgba8 unorm) and
// flags (bit 0: alpha-tested) as u32 bits).
@group(0) @binding(0) var vis: texture_2d<u32>;
@group(0) @binding(5) var<storage, read_write> gbuf: array<GPixel>;
@group(0) @binding(6) var<uniform> cam: Camera;

// The sky's radiance from direction w (unit): src/scene/lighting.rs `Sky`.
fn sky_radiance(w: vec3<f32>) -> vec3<f32> {
    return cam.sky_horizon.rgb + (cam.sky_zenith.rgb - cam.sky_horizon.rgb) * max(w.y, 0.0);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let pi = camera_pixel(id, cam.size);
    if (pi < 0) {
        return;
    }
    let i = u32(pi);
    let v = textureLoad(vis, vec2<i32>(id.xy), 0);
    if (v.x == 0u) {
        // Background: no surface, the sky's radiance as emission.
        var px: GPixel;
        px.position = vec4<f32>(0.0);
        let ndc = vec2<f32>((f32(id.x) + 0.5) / cam.size.x * 2.0 - 1.0, 1.0 - (f32(id.y) + 0.5) / cam.size.y * 2.0);
        let q = cam.inv_view_proj * vec4<f32>(ndc, 0.5, 1.0);
        let d = q.xyz / q.w - cam.position.xyz;
        px.emission = vec4<f32>(sky_radiance(normalize(d)), 0.0);
        gbuf[i] = px;
        return;
    }
    gbuf[i] = surface_point(v.x - 1u, bitcast<f32>(v.y), bitcast<f32>(v.z), cam.position.xyz);
}
