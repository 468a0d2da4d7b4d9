// Materials and their textures, for the passes that bind `materials`,
// `textures` and `tex_sampler` (the G-buffer resolve, the compensation's
// secondary hits).


fn wrap1(x: f32, mode: i32) -> f32 {
    if (mode == 0) {
        return fract(x);
    }
    if (mode == 1) {
        return clamp(x, 0.0, 1.0);
    }
    let m = x - 2.0 * floor(x * 0.5);
    return select(m, 2.0 - m, m > 1.0);
}

fn tex_lookup4(layer: i32, wrap: i32, uv: vec2<f32>) -> vec4<f32> {
    if (layer < 0) {
        return vec4<f32>(1.0);
    }
    let w = vec2<f32>(wrap1(uv.x, wrap & 3), wrap1(uv.y, (wrap >> 2u) & 3));
    return textureSampleLevel(textures, tex_sampler, w, layer, 0.0);
}

fn tex_lookup(layer: i32, wrap: i32, uv: vec2<f32>) -> vec3<f32> {
    return tex_lookup4(layer, wrap, uv).rgb;
}

// COLOR_0 at barycentrics (b0, b1, b2) of the triangle whose first vec4 is
// tris[t] (opaque white without COLOR_0).
fn vertex_color(t: u32, b0: f32, b1: f32, b2: f32) -> vec4<f32> {
    let c = tris[t + 7u];
    return unpack4x8unorm(bitcast<u32>(c.x)) * b0 + unpack4x8unorm(bitcast<u32>(c.y)) * b1
        + unpack4x8unorm(bitcast<u32>(c.z)) * b2;
}

// Whether triangle `tri` is alpha-tested (alphaMode MASK).
fn tri_masked(tri: u32) -> bool {
    return (bitcast<u32>(tris[tri * TRI_STRIDE + 7u].w) & 1u) != 0u;
}

// Whether the point at barycentrics (b1, b2) of an alpha-tested triangle is
// a hole: baseColorFactor.a × texture alpha × COLOR_0 alpha below the
// material's cutoff (`emission.w`). Must match `surface_alpha` in
// src/scene/mod.rs.
fn is_hole(tri: u32, b1: f32, b2: f32) -> bool {
    let t = tri * TRI_STRIDE;
    let b0 = 1.0 - b1 - b2;
    let uv = vec2<f32>(tris[t + 1u].w, tris[t + 2u].w) * b0 + vec2<f32>(tris[t + 3u].w, tris[t + 4u].w) * b1
        + vec2<f32>(tris[t + 5u].w, tris[t + 6u].x) * b2;
    let m = materials[bitcast<u32>(tris[t].w)];
    let a = m.albedo.a * tex_lookup4(m.tex.x, m.tex.z, uv).a * vertex_color(t, b0, b1, b2).a;
    return a < m.emission.w;
}


// The G-buffer pixel of the point at barycentrics (b1, b2) of scene
// triangle `tri` (`tris`, TRI_STRIDE vec4 per triangle: see shaders/resolve.wgsl),
// seen from `eye`: the shading normal turned to the eye's side, emission
// only where the eye sees the front face (counter-clockwise).
fn surface_point(tri: u32, b1: f32, b2: f32, eye: vec3<f32>) -> GPixel {
    let t = tri * TRI_STRIDE;
    let b0 = 1.0 - b1 - b2;
    let r0 = tris[t];
    let r1 = tris[t + 1u];
    let r2 = tris[t + 2u];
    let r3 = tris[t + 3u];
    let r4 = tris[t + 4u];
    let r5 = tris[t + 5u];
    let r6 = tris[t + 6u];
    let p = r0.xyz * b0 + r1.xyz * b1 + r2.xyz * b2;
    let uv = vec2<f32>(r1.w, r2.w) * b0 + vec2<f32>(r3.w, r4.w) * b1 + vec2<f32>(r5.w, r6.x) * b2;
    let m = materials[bitcast<u32>(r0.w)];
    let ng_raw = cross(r1.xyz - r0.xyz, r2.xyz - r0.xyz);
    let ng = ng_raw * inverseSqrt(max(dot(ng_raw, ng_raw), 1e-38));
    let view = p - eye;
    let front = dot(view, ng) < 0.0;
    let ng_f = select(-ng, ng, front);
    var ns = r3.xyz * b0 + r4.xyz * b1 + r5.xyz * b2;
    let len2 = dot(ns, ns);
    ns = select(ng_f, ns * inverseSqrt(max(len2, 1e-38)), len2 > 1e-20);
    if (dot(ns, ng_f) < 0.0) {
        ns = -ns;
    }
    let albedo = m.albedo.rgb * tex_lookup(m.tex.x, m.tex.z, uv) * vertex_color(t, b0, b1, b2).rgb;
    var emission = vec3<f32>(0.0);
    if (front) {
        emission = m.emission.rgb * tex_lookup(m.tex.y, m.tex.w, uv);
    }
    var px: GPixel;
    px.position = vec4<f32>(p, 1.0);
    px.normal = vec4<f32>(ns, r6.y);
    px.albedo = vec4<f32>(albedo, 0.0);
    px.emission = vec4<f32>(emission, 0.0);
    return px;
}
