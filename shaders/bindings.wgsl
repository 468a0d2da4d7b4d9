// The lookup set: group 0 of every shading pass (direct, indirect, edges,
// the compensation's steps and gathers), declared once here and once in
// Rust (`LookupSet` in src/render/lookup.rs, whose `ENTRIES` must match
// these bindings one for one). A pass's own buffers are its group 1.
// Composed after shaders/common.wgsl, which defines the types.

@group(0) @binding(0) var<uniform> sh: Shading;
// Shadow views and the depth atlas with its comparison sampler (lookup.wgsl).
@group(0) @binding(1) var<storage, read> views: array<View>;
@group(0) @binding(2) var atlas: texture_depth_2d;
@group(0) @binding(3) var atlas_sampler: sampler_comparison;
// The surface ids beside the depth atlas, their nearest sampler and the
// surfaces' planes (hemicube.wgsl).
@group(0) @binding(4) var atlas_ids: texture_2d<u32>;
@group(0) @binding(5) var atlas_gather: sampler;
@group(0) @binding(6) var<storage, read> planes: array<vec4<f32>>;
// Every imperfect shadow map's pyramid (src/render/ism.rs).
@group(0) @binding(7) var<storage, read> ism_maps: array<u32>;
// Punctual lights with their first shadow view (punctual.wgsl).
@group(0) @binding(8) var<storage, read> lights: array<Light>;
// The scene's BVH (bvh.wgsl).
@group(0) @binding(9) var<storage, read> bvh_nodes: array<BvhNode>;
@group(0) @binding(10) var<storage, read> bvh_tris: array<vec4<f32>>;
// The scene's triangles, materials and textures (material.wgsl).
@group(0) @binding(11) var<storage, read> tris: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read> materials: array<Material>;
@group(0) @binding(13) var textures: texture_2d_array<f32>;
@group(0) @binding(14) var tex_sampler: sampler;
// Per emissive triangle: x its index (bits), y the CDF by power up to and
// including it, z its selection probability per unit area
// (`compensate::emitter_table`; `sh.emitters` rows). shaders/emitters.wgsl
// samples it.
@group(0) @binding(15) var<storage, read> emitters: array<vec4<f32>>;
