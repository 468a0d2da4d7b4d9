// The paraboloid map of a VPL's hemisphere (Brabec et al. 2002), shared by
// the imperfect shadow maps' splat (shaders/ism.wgsl) and their lookup
// (shaders/hemicube.wgsl): unit direction `l` in the VPL's frame (z along
// its normal, z ≥ 0) to map coordinates in [0, 1]². A texel of an R² map
// spans 4/R radians at the pole and 2/R at the horizon.
fn paraboloid(l: vec3<f32>) -> vec2<f32> {
    return vec2<f32>(l.x, l.y) / (1.0 + l.z) * 0.5 + 0.5;
}

// The distance an imperfect map's texel value holds (`encode_depth` in
// shaders/ism.wgsl; the frame tag in the top 8 bits is ignored).
fn ism_distance(e: u32) -> f32 {
    return bitcast<f32>((0xffffffu - (e & 0xffffffu)) << 7u);
}
