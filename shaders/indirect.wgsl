// Indirect light (and area lights' direct light) from the VPLs, with a
// clamped geometry term and per-VPL hemicube shadows; then the running mean.
//
// VPLs come in chunks of a uniform buffer (one dispatch per chunk, bound
// with a dynamic offset): every invocation reads the same VPL at the same
// time, which uniform loads serve far faster than storage loads on software
// devices. The hemicube projection is computed from the VPL's frame rather
// than loaded as five matrices, for the same reason.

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
    // atlas uv origins of the faces: (f0, f1), (f2, f3), (f4, unused)
    tiles: array<vec4<f32>, 3>,
}

// Set at pipeline creation from the adapter's uniform-buffer limit by
// `indirect::source` in src/render/indirect.rs, which fails if this line
// changes. (An override constant cannot size an array in a uniform buffer.)
const VPL_CHUNK: u32 = 511u;

// False only for benchmarks of the unshadowed roof.
override SHADOWS: bool = true;

// Must match `ChunkHeader` + VPL_CHUNK × `GpuVpl` in src/render/indirect.rs.
struct Chunk {
    // x: VPLs in this chunk, y: 1 for the first chunk, z: 1 for the last
    header: vec4<u32>,
    // xy: uv size of a full face, zw: of a half face
    face_uv: vec4<f32>,
    // x: near, y: far of the VPL views, z: angle of one texel
    view: vec4<f32>,
    pad: array<vec4<f32>, 5>,
    vpls: array<Vpl, VPL_CHUNK>,
}

@group(0) @binding(0) var<uniform> sh: Shading;
@group(0) @binding(1) var<storage, read> gbuf: array<GPixel>;
@group(0) @binding(2) var<storage, read> views: array<View>;
@group(0) @binding(3) var atlas: texture_depth_2d;
@group(0) @binding(4) var atlas_sampler: sampler_comparison;
@group(0) @binding(5) var<uniform> chunk: Chunk;
@group(0) @binding(6) var<storage, read> direct: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> frame: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> accum: array<vec4<f32>>;

// Visibility of `x` from VPL `v` through its hemicube: the full face along
// n (up b) and the upper halves of the faces along ±t and ±b (up n),
// exactly as src/render/shadow.rs builds them.
fn vpl_shadow(v: Vpl, x: vec3<f32>) -> f32 {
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
        size = chunk.face_uv.xy;
        half = false;
    } else if (a.x >= a.y) {
        up = n;
        size = chunk.face_uv.zw;
        if (l.x > 0.0) {
            f = t;
            origin = v.tiles[0].zw;
        } else {
            f = -t;
            origin = v.tiles[1].xy;
        }
    } else {
        up = n;
        size = chunk.face_uv.zw;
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
        return 1.0;
    }
    let right = cross(f, up);
    var ndc = vec2<f32>(dot(d, right), dot(d, up)) / depth;
    if (half) {
        ndc.y = 2.0 * ndc.y - 1.0;
    }
    let near = chunk.view.x;
    let far = chunk.view.y;
    if (depth > far) {
        return 1.0;
    }
    let z = far * (depth - near) / ((far - near) * depth);
    let local = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let half_texel = 0.5 * sh.texel;
    let uv = clamp(origin + local * size, origin + half_texel, origin + size - half_texel);
    return textureSampleCompareLevel(atlas, atlas_sampler, uv, z);
}

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let pi = pixel_index(id);
    if (pi < 0) {
        return;
    }
    let i = u32(pi);
    let px = gbuf[i];
    var sum = vec3<f32>(0.0);
    if (px.position.w != 0.0) {
        let x = px.position.xyz;
        let n = px.normal.xyz;
        let count = chunk.header.x;
        for (var k = 0u; k < count; k++) {
            let v = chunk.vpls[k];
            let d = x - v.position.xyz;
            let d2 = dot(d, d);
            let inv = inverseSqrt(max(d2, 1e-30));
            let cos_y = dot(v.normal.xyz, d) * inv;
            let cos_x = -dot(n, d) * inv;
            if (cos_y <= 0.0 || cos_x <= 0.0) {
                continue;
            }
            var g = cos_y * cos_x / d2;
            if (sh.g_max > 0.0) {
                g = min(g, sh.g_max);
            }
            // Push the receiver off its surface by `normal_offset` texels.
            let offset = sh.normal_offset * chunk.view.z * d2 * inv;
            var vis = 1.0;
            if (SHADOWS) {
                vis = vpl_shadow(v, x + n * offset);
            }
            sum += v.power.rgb * (g * vis);
        }
        sum = sum * px.albedo.rgb / PI;
    }
    var f: vec3<f32>;
    if (chunk.header.y == 1u) {
        f = direct[i].rgb + sum;
    } else {
        f = frame[i].rgb + sum;
    }
    frame[i] = vec4<f32>(f, 1.0);
    if (chunk.header.z == 1u) {
        accum[i] = vec4<f32>(mix(accum[i].rgb, f, sh.blend), 1.0);
    }
}
