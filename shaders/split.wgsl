// The deinterleaved G-buffer (Segovia et al. 2006), for the indirect pass's
// `DEINTERLEAVED` layout: subset s's pixels as one contiguous sub-image of
// ceil(W/K) × ceil(H/K), sub-images in subset order (src/render/indirect.rs).

@group(0) @binding(0) var<uniform> sh: Shading;
@group(0) @binding(1) var<storage, read> gbuf: array<GPixel>;
@group(0) @binding(2) var<storage, read_write> split: array<GPixel>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= sh.width || id.y >= sh.height) {
        return;
    }
    let k = sh.interleave;
    let bw = (sh.width + k - 1u) / k;
    let bh = (sh.height + k - 1u) / k;
    let u = id.xy / k;
    split[pixel_subset(id.xy, k) * bw * bh + u.y * bw + u.x] = gbuf[id.y * sh.width + id.x];
}
