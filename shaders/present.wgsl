// Present pass: the linear frame, scaled by the exposure, tonemapped (ACES
// filmic, Narkowicz fit) and sRGB-encoded exactly as the PNG files are, drawn
// over the whole window with nearest-texel upscaling.

// Must match `PresentU` in src/render/present.rs.
struct Present {
    // x: exposure scale 2^EV, y: 1 to sRGB-encode here (unorm target),
    // 0 when the target format encodes; zw: target size in pixels
    params: vec4<f32>,
}

@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var<uniform> present: Present;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    // One triangle that covers the screen.
    let x = f32((i << 1u) & 2u);
    let y = f32(i & 2u);
    return vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
}

fn aces(x: vec3<f32>) -> vec3<f32> {
    let v = max(x, vec3<f32>(0.0));
    return clamp((v * (2.51 * v + 0.03)) / (v * (2.43 * v + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn to_srgb(x: vec3<f32>) -> vec3<f32> {
    let lo = 12.92 * x;
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, x <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let dim = vec2<f32>(textureDimensions(image));
    let target_size = max(present.params.zw, vec2<f32>(1.0));
    let texel = clamp(vec2<i32>(floor(frag.xy * dim / target_size)), vec2<i32>(0), vec2<i32>(dim) - 1);
    let c = textureLoad(image, texel, 0).rgb;
    // NaN never reaches the screen as a colour.
    let safe = select(c, vec3<f32>(0.0), c != c);
    var t = aces(safe * present.params.x);
    if (present.params.y > 0.5) {
        t = to_srgb(t);
    }
    return vec4<f32>(t, 1.0);
}
