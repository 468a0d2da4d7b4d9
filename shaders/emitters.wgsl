// Points on the emitters, for the passes that bind the lookup set and
// include shaders/bvh.wgsl and shaders/material.wgsl: the emitter-rays pass
// (`--emitters rays`: the clamped part of the emitters' light) and the
// compensation's steps (what the clamp leaves out, or the whole light at
// its later points).

fn pcg(v: u32) -> u32 {
    let s = v * 747796405u + 2891336453u;
    let w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (w >> 22u) ^ w;
}

// Where a sum of finite values overflowed or met 0 · ∞: nothing.
fn finite(v: vec3<f32>) -> vec3<f32> {
    let ok = all(abs(v) < vec3<f32>(1e30));
    return select(vec3<f32>(0.0), v, ok);
}

// A uniform in [0, 1) from the state, which it advances.
fn rand(state: ptr<function, u32>) -> f32 {
    *state = pcg(*state);
    return f32(*state >> 8u) * (1.0 / 16777216.0);
}

// Most emitter rows for which a pick weighs every row at the point (above,
// by power alone).
const LOCAL_ROWS: u32 = 32u;

// Row k's triangle area.
fn emitter_area(k: u32) -> f32 {
    let t = bitcast<u32>(emitters[k].x) * TRI_STRIDE;
    return 0.5 * length(cross(tris[t + 1u].xyz - tris[t].xyz, tris[t + 2u].xyz - tris[t].xyz));
}

// Row k's weight at x (normal n): its power share times the unoccluded
// geometry term to its centroid, the distance bounded by the triangle's
// size; 0 where it faces away or lies behind.
fn emitter_weight(k: u32, x: vec3<f32>, n: vec3<f32>) -> f32 {
    let t = bitcast<u32>(emitters[k].x) * TRI_STRIDE;
    let p0 = tris[t].xyz;
    let p1 = tris[t + 1u].xyz;
    let p2 = tris[t + 2u].xyz;
    let c = (p0 + p1 + p2) / 3.0;
    let ng_raw = cross(p1 - p0, p2 - p0);
    let area = 0.5 * length(ng_raw);
    let d = c - x;
    let d2 = dot(d, d);
    let inv = inverseSqrt(max(d2, 1e-30));
    let cos_x = max(dot(n, d) * inv, 0.0);
    let cos_e = max(-dot(ng_raw, d) * inv / max(2.0 * area, 1e-30), 0.0);
    return emitters[k].z * area * cos_x * cos_e / max(d2, area);
}

// (G − least)⁺ Le V / pdf at x (normal n), G = min(cos_x cos_e / d², cap),
// for one point on an emitter, uniformly on its triangle: with `least` 0
// an unbiased estimate of the emitters' irradiance at x (in the VPL sum's
// units, before albedo / π), with `least` g_max (and no cap) of what the
// clamped bounce-0 VPLs leave out of it. The emitter is chosen by power,
// or with `local` (and at most LOCAL_ROWS rows) by its weight at x, mixed
// with a tenth of the power's choice so that every emitter may be chosen.
// The ray is traced only where the term exceeds `least`.
fn emitted(x: vec3<f32>, n: vec3<f32>, least: f32, cap: f32, local: bool, state: ptr<function, u32>) -> vec3<f32> {
    let count = sh.emitters;
    let u = rand(state);
    let u1 = rand(state);
    let u2 = rand(state);
    if (count == 0u) {
        return vec3<f32>(0.0);
    }
    var lo = 0u;
    // The chosen row's probability per unit area.
    var pdf = 0.0;
    if (local && count <= LOCAL_ROWS) {
        var total = 0.0;
        for (var k = 0u; k < count; k++) {
            total += emitter_weight(k, x, n);
        }
        let mix = select(0.0, 0.9, total > 0.0);
        // By the mixture's CDF: (1 − mix) power + mix weight / total.
        var below = 0.0;
        var prev = 0.0;
        lo = count - 1u;
        for (var k = 0u; k < count; k++) {
            let power = emitters[k].y - prev;
            prev = emitters[k].y;
            let w = (1.0 - mix) * power + mix * emitter_weight(k, x, n) / max(total, 1e-30);
            if (u < below + w || k == count - 1u) {
                lo = k;
                pdf = w / max(emitter_area(k), 1e-30);
                break;
            }
            below += w;
        }
    } else {
        // The first emitter whose CDF exceeds u.
        var hi = count - 1u;
        while (lo < hi) {
            let mid = (lo + hi) / 2u;
            if (emitters[mid].y > u) {
                hi = mid;
            } else {
                lo = mid + 1u;
            }
        }
        pdf = emitters[lo].z;
    }
    let e = emitters[lo];
    let tri = bitcast<u32>(e.x);
    let su = sqrt(u1);
    let b1 = 1.0 - su;
    let b2 = u2 * su;
    let t = tri * TRI_STRIDE;
    let p0 = tris[t].xyz;
    let p1 = tris[t + 1u].xyz;
    let p2 = tris[t + 2u].xyz;
    let q = p0 + (p1 - p0) * b1 + (p2 - p0) * b2;
    let ng_raw = cross(p1 - p0, p2 - p0);
    let ng = ng_raw * inverseSqrt(max(dot(ng_raw, ng_raw), 1e-38));
    let d = q - x;
    let d2 = dot(d, d);
    if (d2 <= 1e-30 || pdf <= 0.0) {
        return vec3<f32>(0.0);
    }
    let inv = inverseSqrt(d2);
    let cos_x = dot(n, d) * inv;
    let cos_e = -dot(ng, d) * inv;
    if (cos_x <= 0.0 || cos_e <= 0.0) {
        return vec3<f32>(0.0);
    }
    let g = cos_x * cos_e / d2;
    if (g <= least) {
        return vec3<f32>(0.0);
    }
    let off = sh.ray_offset;
    let o = x + n * off;
    if (occluded(o, q + ng * off - o) != 0) {
        return vec3<f32>(0.0);
    }
    // The emitted radiance where the point lies (front face, seen from x).
    let le = surface_point(tri, b1, b2, x).emission.rgb;
    return le * ((min(g, cap) - least) / pdf);
}
