// Is anything on the segment from `o` to `o + d` (open at both ends)? The
// software BVH (shaders/bvh.wgsl). The ray-query twin is
// shaders/segment_rq.wgsl.
fn segment_blocked(o: vec3<f32>, d: vec3<f32>) -> bool {
    return occluded(o, d) == 1;
}
