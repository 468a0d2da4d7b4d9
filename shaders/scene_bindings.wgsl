// The scene's triangles (TRI_STRIDE vec4 each, see resolve.wgsl), materials
// and textures at bindings 1–4 of group 0: the raster passes (G-buffer,
// shadow atlas, radiosity display) and the G-buffer resolve, each with its
// own binding 0. One Rust layout: `material_layout(1, …)` and
// `GpuScene::material_resources` in src/gpu/scene.rs.
@group(0) @binding(1) var<storage, read> tris: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> materials: array<Material>;
@group(0) @binding(3) var textures: texture_2d_array<f32>;
@group(0) @binding(4) var tex_sampler: sampler;
