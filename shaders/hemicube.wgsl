// A VPL's hemicube or imperfect-shadow-map lookup and its term at a
// receiver, or its shadow ray through the BVH (shaders/bvh.wgsl, with
// shaders/material.wgsl), for the passes that bind `sh`, `atlas` (reversed-Z depth),
// `atlas_ids`, `atlas_gather`, `planes` (each surface's plane (n, n · p),
// by id) and `ism_maps` (src/render/ism.rs).

// Must match `GpuVpl` in src/render/indirect.rs.
struct Vpl {
    // xyz: eye position (offset off its surface)
    position: vec4<f32>,
    // xyz: normal n
    normal: vec4<f32>,
    // xyz: tangent t; (t, b, n) is the frame the shadow views were built in
    tangent: vec4<f32>,
    bitangent: vec4<f32>,
    // rgb: weighted power (P · weight)
    power: vec4<f32>,
    // atlas uv origins of the faces: (f0, f1), (f2, f3), (f4, ISM); ISM:
    // (0, unused) for a hemicube, (1, map index) for an imperfect map, (2,
    // map index) for one whose undecided lookups ask for exact rays, (3,
    // unused) for none: a shadow ray per receiver
    tiles: array<vec4<f32>, 3>,
}

// The pair census (src/render/census.rs, shaders/census.wgsl) sets CENSUS
// and reads why the last lookup was undecided from `census_cause`: bits
// CAUSE_*. Every other pass leaves CENSUS false, and the notes compile out.
override CENSUS: bool = false;
var<private> census_cause: u32;
// A texel shows another surface coplanar with the receiver in its band (a
// floor beyond a thin wall, or a floor split into surfaces).
const CAUSE_COPLANAR: u32 = 1u;
// A texel shows another, non-coplanar surface in the band (a contact: a
// wall's or a block's foot).
const CAUSE_CONTACT: u32 = 2u;
// Some texel's gap is within half the band: a map of twice the
// resolution (half the band) would still be undecided there.
const CAUSE_NEAR: u32 = 4u;
// An imperfect map's lit and shadowed texels side by side.
const CAUSE_ISM_EDGE: u32 = 8u;
// An imperfect map's 4×4 block disagreeing with its 2×2 texels.
const CAUSE_ISM_PYRAMID: u32 = 16u;
// Some undecided texel is nearer than the receiver (shadowed by depth):
// the VPL and the receiver lie on opposite sides of its surface's plane,
// or that plane is the receiver's own. Without it, every undecided texel
// lies at or behind the receiver (lit by depth), where a thin occluder the
// map does not resolve may stand in between.
const CAUSE_NEARER: u32 = 32u;
// Marks a texel of `atlas_ids` drawn by a thin triangle's band. Must
// match `EDGE_FLAG` in shaders/shadow.wgsl.
const EDGE_FLAG: u32 = 0x80000000u;

// Visibility of `x` (the receiver, already offset along its normal;
// `surface` its id) from VPL
// `v` through its hemicube: the full face along n (up b) and the upper
// halves of the faces along ±t and ±b (up n), exactly as
// src/render/shadow.rs builds them. Returns (visibility, undecided):
// bilinear over the 2×2 texels, each lit if it shows the receiver's own
// surface or lies behind the receiver. A texel that shows another surface
// within `margin` of the receiver's depth is undecided: a floor coplanar
// with the receiver beyond a thin wall, or the foot of a block, which the
// map cannot tell from the receiver at its resolution. Undecided texels
// count by depth alone in the visibility; `undecided` = 1 asks for a ray.
fn vpl_shadow(v: Vpl, x: vec3<f32>, surface: u32, margin: f32, face_uv: vec4<f32>, near: f32,
              lift: f32, rn: vec3<f32>) -> vec2<f32> {
    let d = x - v.position.xyz;
    let t = v.tangent.xyz;
    let b = v.bitangent.xyz;
    let n = v.normal.xyz;
    let l = vec3<f32>(dot(d, t), dot(d, b), dot(d, n));
    let a = abs(l);
    var f: vec3<f32>;
    var up: vec3<f32>;
    var origin: vec2<f32>;
    var size: vec2<f32>;
    var half = true;
    if (l.z >= a.x && l.z >= a.y) {
        f = n;
        up = b;
        origin = v.tiles[0].xy;
        size = face_uv.xy;
        half = false;
    } else if (a.x >= a.y) {
        up = n;
        size = face_uv.zw;
        if (l.x > 0.0) {
            f = t;
            origin = v.tiles[0].zw;
        } else {
            f = -t;
            origin = v.tiles[1].xy;
        }
    } else {
        up = n;
        size = face_uv.zw;
        if (l.y > 0.0) {
            f = b;
            origin = v.tiles[1].zw;
        } else {
            f = -b;
            origin = v.tiles[2].xy;
        }
    }
    let depth = dot(d, f);
    if (depth <= 0.0) {
        return vec2<f32>(1.0, 0.0);
    }
    let right = cross(f, up);
    var ndc = vec2<f32>(dot(d, right), dot(d, up)) / depth;
    if (half) {
        ndc.y = 2.0 * ndc.y - 1.0;
    }
    let local = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    // The 2×2 footprint stays in the tile.
    let half_texel = 0.5 * sh.texel;
    let uv = clamp(origin + local * size, origin + half_texel, origin + size - half_texel);
    let p = uv / sh.texel - 0.5;
    let w = p - floor(p);
    // Gather order: (0, 1), (1, 1), (1, 0), (0, 0) in texel offsets.
    let zs = textureGather(atlas, atlas_gather, uv);
    let ids = textureGather(0, atlas_ids, atlas_gather, uv);
    let weights = vec4<f32>((1.0 - w.x) * w.y, w.x * w.y, w.x * (1.0 - w.y), (1.0 - w.x) * (1.0 - w.y));
    var vis = 0.0;
    var undecided = 0.0;
    // A texel of a thin triangle's band (`vs_thin` in shaders/shadow.wgsl).
    let edge = (ids & vec4<u32>(EDGE_FLAG)) != vec4<u32>(0u);
    let seen = ids & vec4<u32>(~EDGE_FLAG);
    let own = any(seen == vec4<u32>(surface));
    for (var k = 0; k < 4; k++) {
        // Reversed Z with an infinite far plane (`frustum_reversed` in
        // src/gpu/projection.rs): distance = near / z; z = 0 is nothing.
        let gap = near / max(zs[k], 1e-38) - depth;
        var lit = gap >= -depth / 65536.0;
        if (seen[k] == surface) {
            lit = true;
        } else if (edge[k] && !lit) {
            // A triangle thinner than a texel or two in front of the
            // receiver: whether it covers the receiver's own ray is below
            // the map's resolution. Undecided, shadowed by depth (the
            // census counts it among the contacts).
            undecided = 1.0;
        } else if (abs(gap) < margin) {
            // Another surface within the receiver's depth band, which the
            // map cannot tell from the receiver at its resolution. A
            // planar surface cannot block a segment whose two ends lie on
            // one side of its plane, unless it is coplanar with the
            // receiver's (parallel, the receiver within twice `lift`, its
            // offset, of its plane), where the side is moot (a coplanar
            // floor beyond a thin wall). Then:
            // - shadowed by depth (the surface nearer), a contact would
            //   darken falsely: lit;
            // - lit by depth (the surface at or behind the receiver: the
            //   wall behind a receiver in a room's corner), lit only if a
            //   texel of the footprint shows the receiver's own surface.
            //   Without one, a thin occluder may stand between the texel's
            //   ray and the receiver's: behind a 1 mm wall, the texels at
            //   its junction with the lit room's side wall show that wall
            //   (lit in 32 frames: a mean of 8.6e-5 and a pixel of 1.0e-2
            //   of the lit room's mean, against 1.7e-8 and 8.8e-6). With
            //   one, the receiver's surface itself is seen beside it, and
            //   an occluder's edge between the rays errs no more than the
            //   receiver's own texels do.
            // Else undecided: the surface straddles the segment and may
            // block it (a thin wall just in front of the receiver).
            let pl = planes[seen[k]];
            let sr = dot(pl.xyz, x) - pl.w;
            let sv = dot(pl.xyz, v.position.xyz) - pl.w;
            let coplanar = abs(dot(pl.xyz, rn)) > 0.999 && abs(sr) <= 2.0 * lift;
            if (!coplanar && sr * sv > 0.0 && (!lit || own)) {
                lit = true;
            } else {
                undecided = 1.0;
                if (CENSUS) {
                    census_cause |= select(CAUSE_CONTACT, CAUSE_COPLANAR, coplanar)
                        | select(0u, CAUSE_NEAR, abs(gap) < 0.5 * margin)
                        | select(CAUSE_NEARER, 0u, lit);
                }
            }
        }
        vis += select(0.0, weights[k], lit);
    }
    return vec2<f32>(vis, undecided);
}

// Visibility of `x` (the receiver, already offset along its normal) from
// VPL `v` through its imperfect shadow map: bilinear over 2×2 texels of the
// hole-filled paraboloid map, each lit if `x` is no farther than its
// distance plus `bias`. `ism`: (map side R, u32 per map, _, frame tag).
// A texel of another frame is a hole left after pull-push: the map is
// empty, lit.
fn ism_shadow(v: Vpl, x: vec3<f32>, ism: vec4<f32>, bias: f32) -> vec2<f32> {
    let d = x - v.position.xyz;
    let dist = length(d);
    let l = vec3<f32>(dot(d, v.tangent.xyz), dot(d, v.bitangent.xyz), dot(d, v.normal.xyz)) / dist;
    if (l.z <= 0.0) {
        return vec2<f32>(1.0, 0.0);
    }
    let r = u32(ism.x);
    let base = u32(v.tiles[2].w) * u32(ism.y);
    let p = clamp(paraboloid(l) * ism.x - 0.5, vec2<f32>(0.0), vec2<f32>(ism.x - 1.0));
    let t0 = vec2<u32>(p);
    let t1 = min(t0 + 1u, vec2<u32>(r - 1u));
    let w = p - vec2<f32>(t0);
    let e = vec4<u32>(ism_maps[base + t0.y * r + t0.x], ism_maps[base + t0.y * r + t1.x],
                      ism_maps[base + t1.y * r + t0.x], ism_maps[base + t1.y * r + t1.x]);
    let weights = vec4<f32>((1.0 - w.x) * (1.0 - w.y), w.x * (1.0 - w.y), (1.0 - w.x) * w.y, w.x * w.y);
    var vis = 0.0;
    var lit_texels = 0u;
    for (var k = 0; k < 4; k++) {
        let hole = (e[k] >> 24u) != u32(ism.w);
        let lit = hole || dist <= ism_distance(e[k]) + bias;
        vis += select(0.0, weights[k], lit);
        lit_texels += u32(lit);
    }
    // Lit and shadowed texels side by side: an occluder's edge, or a gap
    // between a near surface's points that shows what lies behind it (a
    // thin wall's points are sparse). So is a footprint whose 4×4-texel
    // block, pulled towards its nearest points (level 2 of the pyramid),
    // decides otherwise: a gap wider than the footprint. Undecided: the
    // edges pass traces it.
    var mixed = lit_texels > 0u && lit_texels < 4u;
    if (CENSUS && mixed) {
        census_cause |= CAUSE_ISM_EDGE;
    }
    if (!mixed && r >= 8u) {
        let r2 = r / 4u;
        let t2 = min(vec2<u32>(paraboloid(l) * f32(r2)), vec2<u32>(r2 - 1u));
        let e2 = ism_maps[base + r * r + (r / 2u) * (r / 2u) + t2.y * r2 + t2.x];
        let lit2 = (e2 >> 24u) != u32(ism.w) || dist <= ism_distance(e2) + bias;
        mixed = lit2 != (lit_texels == 4u);
        if (CENSUS && mixed) {
            census_cause |= CAUSE_ISM_PYRAMID;
        }
    }
    return vec2<f32>(vis, f32(mixed));
}

// What `vpl_term`'s third component says of the map's answer: it stands
// (0), it is undecided and a ray should decide (1, `UNDECIDED`), or the
// VPL has no map and only a ray can answer (`RAY`).
const UNDECIDED: f32 = 1.0;
const RAY: f32 = 2.0;

// One VPL's term at receiver `x` (normal `n`, surface id `surface`):
// (G clamped to `sh.g_max`, the shadow map's visibility, `UNDECIDED` or
// `RAY` where a ray must answer), or G = 0 where either side faces away. `texel_angle`: the angle of one
// hemicube texel; `face_uv`, `near` and `ism` as the chunk header holds them.
fn vpl_term(v: Vpl, x: vec3<f32>, n: vec3<f32>, surface: u32, shadows: bool,
            texel_angle: f32, face_uv: vec4<f32>, near: f32, ism: vec4<f32>) -> vec3<f32> {
    let d = x - v.position.xyz;
    let d2 = dot(d, d);
    let inv = inverseSqrt(max(d2, 1e-30));
    let cos_y = dot(v.normal.xyz, d) * inv;
    let cos_x = -dot(n, d) * inv;
    if (cos_y <= 0.0 || cos_x <= 0.0) {
        return vec3<f32>(0.0, 1.0, 0.0);
    }
    var g = cos_y * cos_x / d2;
    if (sh.g_max > 0.0) {
        g = min(g, sh.g_max);
    }
    if (!shadows) {
        return vec3<f32>(g, 1.0, 0.0);
    }
    // A VPL without a map (`VplShadow::Ray`): the caller traces the ray.
    if (v.tiles[2].z > 2.5) {
        return vec3<f32>(g, 1.0, RAY);
    }
    // Push the receiver off its surface by `normal_offset` texels. It then
    // stands off by offset / cos along the ray, and a texel's sample is up
    // to one texel off: the depth band in which its own or a coplanar
    // surface shows.
    if (v.tiles[2].z > 0.5) {
        // An imperfect map: its texel spans up to 4/R radians, and its
        // depths err by up to `ism.z` (point spacings) on a surface seen
        // face on, by that over the cosine at a slant.
        let texel = 4.0 / ism.x * d2 * inv;
        let offset = sh.normal_offset * texel;
        let bias = max(texel, ism.z) / max(cos_x, 0.3);
        let s = ism_shadow(v, x + n * offset, ism, bias);
        return vec3<f32>(g, s.x, s.y * f32(v.tiles[2].z > 1.5));
    }
    let texel = texel_angle * d2 * inv;
    let offset = sh.normal_offset * texel;
    let margin = 2.0 * max(offset, texel) / max(cos_x, 0.3);
    let lift = max(offset, 1e-3 * texel);
    let s = vpl_shadow(v, x + n * offset, surface, margin, face_uv, near, lift, n);
    return vec3<f32>(g, s.x, s.y);
}

// VPL `v`'s visibility from receiver `x` (normal `n`) by one shadow ray,
// started `offset` off the surface: 1 or 0. `segment_blocked` is the
// software BVH's (shaders/segment.wgsl) or a hardware ray query's
// (shaders/segment_rq.wgsl).
// Used by every exact answer of a gather: `RAY` VPLs and, in the
// compensation's gathers, undecided lookups (the edges pass traces its own).
fn ray_visibility(v: Vpl, x: vec3<f32>, n: vec3<f32>, offset: f32) -> f32 {
    let o = x + n * offset;
    return select(1.0, 0.0, segment_blocked(o, v.position.xyz - o));
}
