// This frame's VPL chunks (`Chunk` in shaders/indirect.wgsl) read as VPL
// slots from storage, for the passes that walk a pixel's subset VPL by
// VPL outside the gather's uniform chunks: the edges pass, the
// compensation's secondary gather and the pair census. Each chunk is a
// header slot (header, face_uv, view and ism in its first four fields),
// then CHUNK VPLs; VPL k of the frame is slot k % CHUNK of chunk k / CHUNK.

// VPLs per chunk: `VPL_CHUNK` of shaders/indirect.wgsl.
override CHUNK: u32 = 511u;

@group(1) @binding(1) var<storage, read> chunks: array<Vpl>;

fn slot_vpl(k: u32) -> Vpl {
    return chunks[(k / CHUNK) * (CHUNK + 1u) + 1u + k % CHUNK];
}

// The frame's lookup constants, as chunk 0's header slot holds them
// (`face_uv`, `view` and `ism` of `Chunk`).
struct ChunkLookups {
    face_uv: vec4<f32>,
    view: vec4<f32>,
    ism: vec4<f32>,
}

fn chunk_lookups() -> ChunkLookups {
    let h = chunks[0];
    return ChunkLookups(h.normal, h.tangent, h.bitangent);
}

// `vpl_term` (shaders/hemicube.wgsl) with the frame's lookup constants `l`:
// the texel angle is `view.z`, the near plane `view.x`.
fn slot_term(v: Vpl, x: vec3<f32>, n: vec3<f32>, surface: u32, shadows: bool,
             l: ChunkLookups) -> vec3<f32> {
    return vpl_term(v, x, n, surface, shadows, l.view.z, l.face_uv, l.view.x, l.ism);
}
