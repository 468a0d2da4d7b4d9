// G-buffer, resolve half: position, shading normal, albedo and emission per
// pixel from the visibility buffer and the scene's triangles and materials.


@group(0) @binding(0) var vis: texture_2d<u32>;
// 7 vec4 per triangle: p0 mat | p1 u0 | p2 v0 | n0 u1 | n1 v1 | n2 u2 | v2 surface
// (src/render/scene.rs `GpuScene::update`; surface as u32 bits, see `surfaces`)
@group(0) @binding(1) var<storage, read> tris: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> materials: array<Material>;
@group(0) @binding(3) var textures: texture_2d_array<f32>;
@group(0) @binding(4) var tex_sampler: sampler;
@group(0) @binding(5) var<storage, read_write> gbuf: array<GPixel>;
@group(0) @binding(6) var<uniform> cam: Camera;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let w = u32(cam.size.x);
    let h = u32(cam.size.y);
    if (id.x >= w || id.y >= h) {
        return;
    }
    let i = id.y * w + id.x;
    let v = textureLoad(vis, vec2<i32>(id.xy), 0);
    if (v.x == 0u) {
        var px: GPixel;
        px.position = vec4<f32>(0.0);
        gbuf[i] = px;
        return;
    }
    gbuf[i] = surface_point(v.x - 1u, bitcast<f32>(v.y), bitcast<f32>(v.z), cam.position.xyz);
}
