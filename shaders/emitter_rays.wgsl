// The emitters' direct light by rays (`--emitters rays`): each pixel's
// estimate from `sh.emitter_rays` shadow rays to points on the emitters,
// chosen by power and by their light at the pixel (shaders/emitters.wgsl), with the geometry term clamped as
// the VPLs' is (the compensation's first step puts back what the clamp
// leaves out, as for the bounce-0 VPLs it replaces). Added to the VPL sum
// before the interleaving filter, which averages it over the tile.

@group(1) @binding(0) var<storage, read> gbuf: array<GPixel>;
@group(1) @binding(1) var<storage, read_write> irradiance: array<vec4<f32>>;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let pi = pixel_index(id);
    if (pi < 0) {
        return;
    }
    let i = u32(pi);
    let px = gbuf[i];
    let rays = sh.emitter_rays;
    if (px.position.w == 0.0 || rays == 0u) {
        return;
    }
    var state = pcg(i ^ pcg(sh.emitter_seed));
    let cap = select(3.4e38, sh.g_max, sh.g_max > 0.0);
    var sum = vec3<f32>(0.0);
    for (var k = 0u; k < rays; k++) {
        sum += emitted(px.position.xyz, px.normal.xyz, 0.0, cap, true, &state);
    }
    irradiance[i] = vec4<f32>(irradiance[i].rgb + finite(sum) / f32(rays), 1.0);
}
