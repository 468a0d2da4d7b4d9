// Shadow atlas: depth of the scene from one shadow view per draw. The view is
// bound with a dynamic offset; the viewport and scissor select its tile.


@group(0) @binding(0) var<uniform> view: View;

@vertex
fn vs(@location(0) pos: vec3<f32>) -> @builtin(position) vec4<f32> {
    return view.view_proj * vec4<f32>(pos, 1.0);
}
