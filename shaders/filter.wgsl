// Reconstruction of the interleaved VPL sum (src/render/filter.rs): a
// separable filter over each K×K tile, weighted by geometry, on the sum
// before albedo; then albedo / π, the direct light (unfiltered) and the
// running mean.

// False: the horizontal pass (src → dst). True: the vertical pass, then
// composition into dst (this frame) and accum (the running mean).
override COMPOSE: bool = true;
// The vertical pass steps in y, the horizontal in x.
override VERTICAL: bool = true;

@group(0) @binding(0) var<uniform> sh: Shading;
@group(0) @binding(1) var<storage, read> gbuf: array<GPixel>;
@group(0) @binding(2) var<storage, read> src: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> dst: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> direct: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> accum: array<vec4<f32>>;

// A neighbour whose normal is this far off (cos^NORMAL_POWER) or whose
// position lies this far off either tangent plane (sine of the elevation
// of the step between them, Gaussian) is another surface, or the same one
// past a crease: its light is not this pixel's.
const NORMAL_POWER: f32 = 32.0;
const PLANE_TOLERANCE: f32 = 0.1;

// How much neighbour `q` is the same surface as pixel `p`, 0 to 1. Set to
// return 1.0 (geometry weights off), the filter bleeds the bright wall into
// the dark one, which tests/render.rs `the_filter_does_not_bleed_across_edges`
// catches.
fn geometry_weight(p: GPixel, q: GPixel) -> f32 {
    if (q.position.w == 0.0) {
        return 0.0;
    }
    let c = dot(p.normal.xyz, q.normal.xyz);
    if (c <= 0.0) {
        return 0.0;
    }
    let d = q.position.xyz - p.position.xyz;
    let inv = inverseSqrt(max(dot(d, d), 1e-30));
    let off = max(abs(dot(p.normal.xyz, d)), abs(dot(q.normal.xyz, d))) * inv / PLANE_TOLERANCE;
    return pow(c, NORMAL_POWER) * exp(-off * off);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= sh.width || id.y >= sh.height) {
        return;
    }
    let i = id.y * sh.width + id.x;
    let px = gbuf[i];
    var sum = src[i].rgb;
    let k = sh.interleave;
    if (px.position.w != 0.0 && k > 1u && sh.neighbours > 0.0) {
        // Offsets −K/2..K/2: a K-wide box that holds every subset once
        // (for even K the two ends are one subset, at half weight each).
        let r = i32(k / 2u);
        let even = k % 2u == 0u;
        let here = vec2<i32>(id.xy);
        let step = select(vec2<i32>(1, 0), vec2<i32>(0, 1), VERTICAL);
        let size = vec2<i32>(i32(sh.width), i32(sh.height));
        var total = 1.0;
        for (var o = -r; o <= r; o++) {
            let q = here + step * o;
            if (o == 0 || any(q < vec2<i32>(0)) || any(q >= size)) {
                continue;
            }
            let j = u32(q.y) * sh.width + u32(q.x);
            var w = sh.neighbours * geometry_weight(px, gbuf[j]);
            if (even && abs(o) == r) {
                w *= 0.5;
            }
            sum += src[j].rgb * w;
            total += w;
        }
        sum /= total;
    }
    if (COMPOSE) {
        let f = direct[i].rgb + sum * px.albedo.rgb / PI;
        dst[i] = vec4<f32>(f, 1.0);
        accum[i] = vec4<f32>(mix(accum[i].rgb, f, sh.blend), 1.0);
    } else {
        dst[i] = vec4<f32>(sum, 1.0);
    }
}
