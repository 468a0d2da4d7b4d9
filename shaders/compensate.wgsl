// Bias compensation for the clamped geometry term (Kollig & Keller 2004),
// one step of the recursion per dispatch; see src/render/compensate.rs.
//
// The VPL sum clamps G to g_max. What it leaves out at receiver x is
//   E_res(x) = ∫ L(y) (G(x, y) − g_max)⁺ V dA_y,
// in the units of the VPL sum (before albedo: radiance = albedo / π · E).
// It splits into the emitted part, estimated by next-event estimation to
// one emitter point chosen by power, and the reflected part, estimated by
// one cosine-distributed ray from x: the ray's hit y adds
//   π · w · L_r(y),  w = (1 − g_max / G(x, y))⁺,
// and L_r(y) = albedo(y) / π · (VPL sum at y + punctual light at y +
// E_res(y)), which is the next step. G ≤ 1 / d², so the ray need only
// reach 1 / √g_max.
//
// Step l reads points P_l (the G-buffer for l = 0) with the throughput
// that turns their radiance into x's sum, adds what they receive (l > 0:
// the VPL sum the indirect pass gathered at them, punctual light and their
// own emitted residual; l = 0: x's emitted residual) to x's sum, and
// traces the next point into P_{l+1} (unless it is the last step).

// Where the residual goes: false, into the VPL sum before the filter
// (`irradiance` is Targets::irradiance); true, as radiance (times x's
// albedo / π) into the unfiltered direct light (`irradiance` is
// Targets::direct), so that the filter cannot move it.
override RADIANCE: bool = false;

// Must match `CompensationU` in src/render/compensate.rs.
struct Compensation {
    // x: step, y: 1 if it traces the next point, z: seed, w: unused (the
    // emitter table's rows are `sh.emitters`)
    step: vec4<u32>,
    // x: 1 / √g_max, the ray's reach; y: how far rays start off surfaces
    reach: vec4<f32>,
}

// P_l: position, normal (w: surface id), albedo, and in `emission` the
// throughput from radiance at the point to x's sum (unused for l = 0,
// the G-buffer).
@group(1) @binding(0) var<storage, read> points: array<GPixel>;
@group(1) @binding(1) var<uniform> cu: Compensation;
// The VPL sum at P_l (the indirect pass over P_l; unused for l = 0).
@group(1) @binding(2) var<storage, read> received: array<vec4<f32>>;
@group(1) @binding(3) var<storage, read_write> next: array<GPixel>;
@group(1) @binding(4) var<storage, read_write> irradiance: array<vec4<f32>>;

// Any unit vector orthogonal to n (Duff et al. 2017).
fn tangent_of(n: vec3<f32>) -> vec3<f32> {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    return vec3<f32>(1.0 + s * n.x * n.x * a, s * n.x * n.y * a, -s * n.x);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= sh.width || id.y >= sh.height) {
        return;
    }
    let i = id.y * sh.width + id.x;
    let step = cu.step.x;
    let traces = cu.step.y != 0u;
    let px = points[i];
    var dead: GPixel;
    dead.position = vec4<f32>(0.0);
    if (px.position.w == 0.0 || sh.g_max <= 0.0) {
        if (traces) {
            next[i] = dead;
        }
        return;
    }
    let x = px.position.xyz;
    let n = px.normal.xyz;
    var state = pcg(i ^ pcg(step ^ pcg(cu.step.z)));
    // Throughput from radiance at x to the pixel's sum, and from there
    // through x's albedo to the next point's throughput.
    var add: vec3<f32>;
    var onward: vec3<f32>;
    // x takes what the clamp leaves out of the emitters' light: the
    // bounce-0 VPLs carry the clamped part, or with rays to the emitters
    // (`sh.emitter_rays` > 0) shaders/emitter_rays.wgsl does. A later
    // point's VPL sum lacks the bounce-0 VPLs with rays, so it takes the
    // emitters' whole light (one ray, `least` 0); without rays, the part
    // the clamp left out.
    let rays = sh.emitter_rays > 0u;
    if (step == 0u) {
        // To the VPL sum, or through x's albedo / π to its radiance.
        let to = select(vec3<f32>(1.0), px.albedo.rgb / PI, RADIANCE);
        add = to * emitted(x, n, sh.g_max, 3.4e38, false, &state);
        onward = PI * to;
    } else {
        let t = px.emission.rgb * px.albedo.rgb;
        let least = select(sh.g_max, 0.0, rays);
        let e = received[i].rgb + punctual(x, n) + emitted(x, n, least, 3.4e38, false, &state);
        add = t / PI * e;
        onward = t;
    }
    add = finite(add);
    if (any(add != vec3<f32>(0.0))) {
        irradiance[i] = vec4<f32>(irradiance[i].rgb + add, 1.0);
    }
    if (!traces) {
        return;
    }
    // The reflected residual: one cosine-distributed direction.
    let u1 = rand(&state);
    let u2 = rand(&state);
    let r = sqrt(u1);
    let phi = 2.0 * PI * u2;
    let tn = tangent_of(n);
    let bn = cross(n, tn);
    let w = normalize(tn * (r * cos(phi)) + bn * (r * sin(phi)) + n * sqrt(max(0.0, 1.0 - u1)));
    let cos_x = dot(n, w);
    let o = x + n * cu.reach.y;
    let h = bvh_closest(o, w * cu.reach.x);
    if (h.x < 0.0 || cos_x <= 0.0 || all(onward == vec3<f32>(0.0))) {
        next[i] = dead;
        return;
    }
    var y = surface_point(bitcast<u32>(h.w), h.y, h.z, x);
    let d = y.position.xyz - x;
    let d2 = dot(d, d);
    let cos_y = -dot(y.normal.xyz, d) * inverseSqrt(max(d2, 1e-30));
    // G = cos_x cos_y / d²; w = 1 − g_max / G where G > g_max. A hit at
    // distance 0 has G = ∞ and w = 1.
    let num = cos_x * cos_y;
    if (num <= 0.0 || num <= sh.g_max * d2) {
        next[i] = dead;
        return;
    }
    let weight = 1.0 - sh.g_max * d2 / num;
    y.emission = vec4<f32>(finite(onward * weight), 0.0);
    next[i] = y;
}
