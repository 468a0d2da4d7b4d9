// Exact shadow rays through the scene's BVH (src/trace/bvh.rs, uploaded by
// `GpuBvh` in src/gpu/scene.rs), for the passes that bind `bvh_nodes`
// and `bvh_tris`, and include shaders/material.wgsl with its bindings: a
// hit in the hole of an alpha-tested triangle is no hit.


// Bits of a leaf's triangle count in `BvhNode.hi.w`. Must match
// `LEAF_BITS` in src/trace/bvh.rs.
const BVH_LEAF_BITS: u32 = 3u;

// Does the segment o + t·d, t in [0, reach], enter node `n`'s box?
fn bvh_enters(n: BvhNode, o: vec3<f32>, inv: vec3<f32>, reach: f32) -> bool {
    let t0 = (n.lo.xyz - o) * inv;
    let t1 = (n.hi.xyz - o) * inv;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let tmin = max(max(lo.x, lo.y), max(lo.z, 0.0));
    // Conservative exit (as the CPU's 1 + 2γ₃), so grazing rays stay in.
    let tmax = min(min(hi.x, hi.y), min(hi.z, reach)) * 1.0000004;
    return tmin <= tmax;
}

// The segment's hit on triangle k (either face): (t, b1, b2), t in
// (0, reach), or t = -1 for none.
fn bvh_hit(k: u32, o: vec3<f32>, d: vec3<f32>, reach: f32) -> vec3<f32> {
    let a = bvh_tris[3u * k].xyz;
    let e1 = bvh_tris[3u * k + 1u].xyz - a;
    let e2 = bvh_tris[3u * k + 2u].xyz - a;
    let p = cross(d, e2);
    let det = dot(e1, p);
    if (abs(det) < 1e-30) {
        return vec3<f32>(-1.0, 0.0, 0.0);
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = dot(s, p) * inv;
    // Most triangles a segment meets in a leaf miss it here already.
    if (u < 0.0 || u > 1.0) {
        return vec3<f32>(-1.0, 0.0, 0.0);
    }
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    if (v < 0.0 || u + v > 1.0) {
        return vec3<f32>(-1.0, 0.0, 0.0);
    }
    let t = dot(e2, q) * inv;
    if (t > 0.0 && t < reach) {
        return vec3<f32>(t, u, v);
    }
    return vec3<f32>(-1.0, 0.0, 0.0);
}

// Traverses the tree along the segment o + t·d, t in (0, 1): with
// `any_hit`, stops at the first triangle hit; otherwise finds the closest.
// Returns (t, b1, b2, scene triangle index as bits), t = -1 for no hit.
// `bvh_tris[3k].w` holds triangle k's index in the scene (`GpuBvh` in
// src/gpu/scene.rs). Stackless: the nodes are threaded in preorder
// (`Bvh::threaded`), so a missed node or a tested leaf goes on at its
// escape and an entered interior node at the next node, its left child;
// the root's escape, the node count, ends the walk. A per-invocation stack
// array is memory traffic on every push and pop on a CPU adapter, and
// bounds the depth; this has neither.
fn bvh_traverse(o: vec3<f32>, d: vec3<f32>, any_hit: bool) -> vec4<f32> {
    // No division by zero: a zero component becomes a tiny one of either sign.
    let dd = select(d, vec3<f32>(1e-30), abs(d) < vec3<f32>(1e-30));
    let inv = 1.0 / dd;
    var best = vec4<f32>(-1.0, 0.0, 0.0, 0.0);
    var reach = 1.0;
    let end = bitcast<u32>(bvh_nodes[0].lo.w);
    var node = 0u;
    loop {
        if (node >= end) {
            break;
        }
        let n = bvh_nodes[node];
        let escape = bitcast<u32>(n.lo.w);
        let leaf = bitcast<u32>(n.hi.w);
        if (!bvh_enters(n, o, inv, reach)) {
            node = escape;
            continue;
        }
        if (leaf == 0u) {
            node = node + 1u;
            continue;
        }
        let first = leaf >> BVH_LEAF_BITS;
        let last = first + (leaf & ((1u << BVH_LEAF_BITS) - 1u));
        for (var k = first; k < last; k++) {
            let h = bvh_hit(k, o, d, reach);
            if (h.x > 0.0) {
                let tri = bitcast<u32>(bvh_tris[3u * k].w);
                if (tri_masked(tri) && is_hole(tri, h.y, h.z)) {
                    continue;
                }
                best = vec4<f32>(h, bvh_tris[3u * k].w);
                if (any_hit) {
                    return best;
                }
                reach = h.x;
            }
        }
        node = escape;
    }
    return best;
}

// 1 if something lies on the segment from `o` to `o + d` (open at both
// ends), 0 if not.
fn occluded(o: vec3<f32>, d: vec3<f32>) -> i32 {
    return select(0, 1, bvh_traverse(o, d, true).x > 0.0);
}

// Closest hit on the segment o + t·d, t in (0, 1): (t, b1, b2, scene
// triangle index as bits), t < 0 for none.
fn bvh_closest(o: vec3<f32>, d: vec3<f32>) -> vec4<f32> {
    return bvh_traverse(o, d, false);
}
