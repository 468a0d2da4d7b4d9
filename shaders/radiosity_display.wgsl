// Gouraud display of a solved radiosity mesh, for `src/radiosity/display.rs`
// (material.wgsl and common.wgsl's Camera bound beside it).

@group(0) @binding(0) var<uniform> cam: Camera;

// Must match `DisplayVertex` in src/radiosity/display.rs.
struct DisplayVertex {
    @location(0) pos: vec3<f32>,
    // the input triangle's material
    @location(1) material: u32,
    @location(2) uv: vec2<f32>,
    // COLOR_0, rgb
    @location(3) color: vec3<f32>,
    // incident radiance at this corner (Σ_j F_ij B_j in radiance units),
    // Gouraud-averaged, on the front and on the back side
    @location(4) front: vec3<f32>,
    @location(5) back: vec3<f32>,
}

struct DisplayOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) material: u32,
    @location(1) uv: vec2<f32>,
    @location(2) color: vec3<f32>,
    @location(3) front: vec3<f32>,
    @location(4) back: vec3<f32>,
}

@vertex
fn vs_display(v: DisplayVertex) -> DisplayOut {
    var out: DisplayOut;
    out.clip = cam.view_proj * vec4<f32>(v.pos, 1.0);
    out.material = v.material;
    out.uv = v.uv;
    out.color = v.color;
    out.front = v.front;
    out.back = v.back;
    return out;
}

// Radiance: emission (front only, as the path tracer has it) plus albedo
// at the pixel times the Gouraud-interpolated incident radiance.
@fragment
fn fs_display(in: DisplayOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let m = materials[in.material];
    let albedo = m.albedo.rgb * tex_lookup(m.tex.x, m.tex.z, in.uv) * in.color;
    var l = albedo * select(in.back, in.front, front);
    if (front) {
        l += m.emission.rgb * tex_lookup(m.tex.y, m.tex.w, in.uv);
    }
    return vec4<f32>(l, 1.0);
}
