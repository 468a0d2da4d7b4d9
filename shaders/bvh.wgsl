// Exact shadow rays through the scene's BVH (src/trace/bvh.rs, uploaded by
// `GpuBvh` in src/render/scene.rs), for the passes that bind `bvh_nodes`
// and `bvh_tris`.

// Must match `BVH_NODE_SIZE` and `Bvh::flat` in src/trace/bvh.rs.
struct BvhNode {
    // xyz: lower bound, w: first triangle (leaf) or left child (interior), as bits
    lo: vec4<f32>,
    // xyz: upper bound, w: triangle count (0 for interior nodes), as bits
    hi: vec4<f32>,
}

// Deeper than the CPU builder's trees go on any scene the loader accepts;
// a deeper tree makes `occluded` give up and return `BVH_GAVE_UP`.
const BVH_STACK: u32 = 48u;
const BVH_GAVE_UP: i32 = -1;

// Does the segment o + t·d, t in [0, 1], enter node `i`?
fn bvh_enters(i: u32, o: vec3<f32>, inv: vec3<f32>) -> bool {
    return bvh_enters_within(i, o, inv, 1.0);
}

// Does the segment o + t·d, t in [0, reach], enter node `i`?
fn bvh_enters_within(i: u32, o: vec3<f32>, inv: vec3<f32>, reach: f32) -> bool {
    let n = bvh_nodes[i];
    let t0 = (n.lo.xyz - o) * inv;
    let t1 = (n.hi.xyz - o) * inv;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let tmin = max(max(lo.x, lo.y), max(lo.z, 0.0));
    // Conservative exit (as the CPU's 1 + 2γ₃), so grazing rays stay in.
    let tmax = min(min(hi.x, hi.y), min(hi.z, reach)) * 1.0000004;
    return tmin <= tmax;
}

// Does the segment hit triangle k (either face) with t in (0, 1)?
fn bvh_hits(k: u32, o: vec3<f32>, d: vec3<f32>) -> bool {
    let a = bvh_tris[3u * k].xyz;
    let e1 = bvh_tris[3u * k + 1u].xyz - a;
    let e2 = bvh_tris[3u * k + 2u].xyz - a;
    let p = cross(d, e2);
    let det = dot(e1, p);
    if (abs(det) < 1e-30) {
        return false;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = dot(s, p) * inv;
    let q = cross(s, e1);
    let v = dot(d, q) * inv;
    let t = dot(e2, q) * inv;
    return u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && t < 1.0;
}

// 1 if something lies on the segment from `o` to `o + d` (open at both
// ends), 0 if not, BVH_GAVE_UP if the tree is too deep for the stack.
fn occluded(o: vec3<f32>, d: vec3<f32>) -> i32 {
    // No division by zero: a zero component becomes a tiny one of either sign.
    let dd = select(d, vec3<f32>(1e-30), abs(d) < vec3<f32>(1e-30));
    let inv = 1.0 / dd;
    if (!bvh_enters(0u, o, inv)) {
        return 0;
    }
    var stack: array<u32, BVH_STACK>;
    var sp = 0u;
    var node = 0u;
    loop {
        let n = bvh_nodes[node];
        let first = bitcast<u32>(n.lo.w);
        let count = bitcast<u32>(n.hi.w);
        if (count > 0u) {
            for (var k = first; k < first + count; k++) {
                if (bvh_hits(k, o, d)) {
                    return 1;
                }
            }
        } else {
            let l = bvh_enters(first, o, inv);
            let r = bvh_enters(first + 1u, o, inv);
            if (l && r) {
                if (sp >= BVH_STACK) {
                    return BVH_GAVE_UP;
                }
                stack[sp] = first + 1u;
                sp++;
                node = first;
                continue;
            }
            if (l) {
                node = first;
                continue;
            }
            if (r) {
                node = first + 1u;
                continue;
            }
        }
        if (sp == 0u) {
            return 0;
        }
        sp--;
        node = stack[sp];
    }
    return 0;
}

// Closest hit on the segment o + t·d, t in (0, 1): (t, b1, b2, scene
// triangle index as bits), t < 0 for none. `bvh_tris[3k].w` holds triangle
// k's index in the scene (`GpuBvh` in src/render/scene.rs). A tree too deep
// for the stack counts as no hit.
fn bvh_closest(o: vec3<f32>, d: vec3<f32>) -> vec4<f32> {
    let dd = select(d, vec3<f32>(1e-30), abs(d) < vec3<f32>(1e-30));
    let inv = 1.0 / dd;
    var best = vec4<f32>(-1.0, 0.0, 0.0, 0.0);
    var reach = 1.0;
    if (!bvh_enters_within(0u, o, inv, reach)) {
        return best;
    }
    var stack: array<u32, BVH_STACK>;
    var sp = 0u;
    var node = 0u;
    loop {
        let n = bvh_nodes[node];
        let first = bitcast<u32>(n.lo.w);
        let count = bitcast<u32>(n.hi.w);
        var descend = false;
        if (count > 0u) {
            for (var k = first; k < first + count; k++) {
                let a = bvh_tris[3u * k];
                let e1 = bvh_tris[3u * k + 1u].xyz - a.xyz;
                let e2 = bvh_tris[3u * k + 2u].xyz - a.xyz;
                let p = cross(d, e2);
                let det = dot(e1, p);
                if (abs(det) < 1e-30) {
                    continue;
                }
                let r = 1.0 / det;
                let s = o - a.xyz;
                let u = dot(s, p) * r;
                let q = cross(s, e1);
                let v = dot(d, q) * r;
                let t = dot(e2, q) * r;
                if (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 && t < reach) {
                    reach = t;
                    best = vec4<f32>(t, u, v, a.w);
                }
            }
        } else {
            let l = bvh_enters_within(first, o, inv, reach);
            let r = bvh_enters_within(first + 1u, o, inv, reach);
            if (l && r) {
                if (sp >= BVH_STACK) {
                    return vec4<f32>(-1.0, 0.0, 0.0, 0.0);
                }
                stack[sp] = first + 1u;
                sp++;
                node = first;
                descend = true;
            } else if (l) {
                node = first;
                descend = true;
            } else if (r) {
                node = first + 1u;
                descend = true;
            }
        }
        if (descend) {
            continue;
        }
        if (sp == 0u) {
            break;
        }
        sp--;
        node = stack[sp];
    }
    return best;
}
