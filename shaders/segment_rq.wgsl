// Is anything on the segment from `o` to `o + d`? A hardware ray query
// (`Features::EXPERIMENTAL_RAY_QUERY`) against the scene's opaque BLAS
// (src/gpu/accel.rs), stopping at the first hit: the twin of
// shaders/segment.wgsl, for the gathers of a scene without alpha-tested
// materials. The module must begin with `enable wgpu_ray_query;`
// (`indirect::source`).
@group(1) @binding(5) var scene_accel: acceleration_structure;

fn segment_blocked(o: vec3<f32>, d: vec3<f32>) -> bool {
    var rq: ray_query;
    let flags = RAY_FLAG_TERMINATE_ON_FIRST_HIT | RAY_FLAG_FORCE_OPAQUE;
    rayQueryInitialize(&rq, scene_accel, RayDesc(flags, 0xFFu, 0.0, 1.0, o, d));
    rayQueryProceed(&rq);
    return rayQueryGetCommittedIntersection(&rq).kind != RAY_QUERY_INTERSECTION_NONE;
}
