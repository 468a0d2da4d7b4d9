// Punctual lights (point, spot, directional) through their shadow views,
// for the passes that bind `sh`, `views`, `atlas`, `atlas_sampler` and
// `lights`: the direct pass, and the compensation at its secondary points.


// Cube face of direction d: +x, -x, +y, -y, +z, -z.
fn cube_face(d: vec3<f32>) -> u32 {
    let a = abs(d);
    if (a.x >= a.y && a.x >= a.z) {
        return select(1u, 0u, d.x > 0.0);
    }
    if (a.y >= a.z) {
        return select(3u, 2u, d.y > 0.0);
    }
    return select(5u, 4u, d.z > 0.0);
}

// Irradiance at `x` (normal `n`) from every punctual light, shadowed:
// Σ E cos θ (times albedo / π it is the reflected radiance).
fn punctual(x: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < sh.light_count; k++) {
        let li = lights[k];
        let kind = u32(li.position.w);
        var wi: vec3<f32>;
        var e: vec3<f32>;
        var dist = 1.0;
        var vi = li.view.x;
        if (kind == 2u) {
            wi = -li.direction.xyz;
            e = li.intensity.rgb;
        } else {
            let d = li.position.xyz - x;
            let d2 = dot(d, d);
            dist = sqrt(d2);
            wi = d / dist;
            e = li.intensity.rgb / d2;
            if (kind == 1u) {
                let c = dot(li.direction.xyz, -wi);
                let t = clamp((c - li.intensity.w) / max(li.direction.w - li.intensity.w, 1e-4), 0.0, 1.0);
                e = e * t * t;
            }
            vi = vi + cube_face(-d);
        }
        let cos_x = dot(n, wi);
        if (cos_x <= 0.0 || max(e.r, max(e.g, e.b)) <= 0.0) {
            continue;
        }
        let vis = shadow(vi, x + n * receiver_offset(vi, dist));
        sum += e * cos_x * vis;
    }
    return sum;
}
