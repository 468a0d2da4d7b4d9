// Shadow-atlas lookups, for the passes that bind `sh`, `views`, `atlas`
// and `atlas_sampler`.

// Index of pixel `id` in the image buffers, or -1 outside the image.
fn pixel_index(id: vec3<u32>) -> i32 {
    if (id.x >= sh.width || id.y >= sh.height) {
        return -1;
    }
    return i32(id.y * sh.width + id.x);
}

// How far to push a receiver at distance `dist` along its normal before the
// lookup in view `vi`: `normal_offset` texels of that view at that distance.
fn receiver_offset(vi: u32, dist: f32) -> f32 {
    let t = views[vi].texel;
    return sh.normal_offset * (t.x * dist + t.y);
}

// The depth a receiver at reversed depth `z` is compared with: nearer by a
// relative 2⁻¹⁶ (75 µm at 5 m), to absorb the rasteriser's interpolation
// and the projection's rounding (a few 2⁻²⁴). Far below the 1 mm walls
// that must hold; acne is the receiver offset's job.
fn receiver_depth(z: f32) -> f32 {
    return z * (1.0 + 1.0 / 65536.0);
}

// Visibility of world point `x` in shadow view `vi`: 1 lit, 0 shadowed.
// Depth is reversed (near 1, far 0).
fn shadow(vi: u32, x: vec3<f32>) -> f32 {
    // Load only the fields used: a whole View is 256 bytes.
    let c = views[vi].view_proj * vec4<f32>(x, 1.0);
    if (c.w <= 0.0) {
        return 1.0;
    }
    let ndc = c.xyz / c.w;
    // Beyond the far plane (orthographic views only) nothing can occlude.
    // Points just outside the tile (moved there by the receiver offset)
    // clamp to its edge.
    if (ndc.z < 0.0) {
        return 1.0;
    }
    let tile = views[vi].tile;
    let local = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let half_texel = 0.5 * sh.texel;
    let uv = clamp(tile.xy + local * tile.zw, tile.xy + half_texel, tile.xy + tile.zw - half_texel);
    return textureSampleCompareLevel(atlas, atlas_sampler, uv, receiver_depth(ndc.z));
}
