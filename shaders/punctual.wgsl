// Punctual lights (point, spot, directional) for the passes that bind
// `sh`, `views`, `atlas`, `atlas_sampler`, `lights` and the BVH (bvh.wgsl,
// material.wgsl): the direct pass, and the compensation at its secondary
// points. The file's lights and the sun are shadowed by an exact ray; the
// sky's directions, 32 of them, by their orthographic maps.

// Irradiance at `x` (normal `n`) from every punctual light, shadowed:
// Σ E cos θ (times albedo / π it is the reflected radiance).
fn punctual(x: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < sh.light_count; k++) {
        let li = lights[k];
        let kind = u32(li.position.w);
        var wi: vec3<f32>;
        var e: vec3<f32>;
        if (kind == 2u) {
            wi = -li.direction.xyz;
            e = li.intensity.rgb;
        } else {
            let d = li.position.xyz - x;
            let d2 = dot(d, d);
            wi = d * inverseSqrt(d2);
            e = li.intensity.rgb / d2;
            if (kind == 1u) {
                let c = dot(li.direction.xyz, -wi);
                let t = clamp((c - li.intensity.w) / max(li.direction.w - li.intensity.w, 1e-4), 0.0, 1.0);
                e = e * t * t;
            }
        }
        let cos_x = dot(n, wi);
        if (cos_x <= 0.0 || max(e.r, max(e.g, e.b)) <= 0.0) {
            continue;
        }
        var vis: f32;
        if (li.view.y == 1u) {
            // To the light, or out of the scene's bounds (the BVH root's
            // box) towards a directional one.
            let o = x + n * sh.ray_offset;
            var to = li.position.xyz - o;
            if (kind == 2u) {
                let root = bvh_nodes[0];
                to = wi * (length(root.hi.xyz - root.lo.xyz) + length(o - root.lo.xyz));
            }
            vis = f32(1 - occluded(o, to));
        } else {
            vis = shadow(li.view.x, x + n * receiver_offset(li.view.x, 1.0));
        }
        sum += e * cos_x * vis;
    }
    return sum;
}
