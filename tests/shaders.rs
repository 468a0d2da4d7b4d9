//! Every WGSL module, as the passes compile it (substitutions included),
//! parses and validates with naga (CPU only, no device needed), and every
//! Rust struct mirrored in WGSL has the size naga lays the WGSL out with.

fn module(name: &str, source: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    // Ray queries only where the pass asks the adapter for them.
    let caps = if source.contains("enable wgpu_ray_query;") {
        naga::valid::Capabilities::RAY_QUERY
    } else {
        naga::valid::Capabilities::default()
    };
    let info = naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    (module, info)
}

/// The renderer's passes and the radiosity stage's.
fn all_shaders() -> Vec<(&'static str, String)> {
    let mut s = bounce::render::shaders();
    s.extend(bounce::radiosity::shaders());
    s
}

#[test]
fn every_shader_validates() {
    let shaders = all_shaders();
    for (name, source) in &shaders {
        module(name, source);
    }
    // Other chunk sizes (smaller uniform-buffer limits) compile too.
    for chunk in [1, 7, 255] {
        let s = bounce::render::indirect::source(chunk, false).unwrap();
        assert!(s.contains(&format!("const VPL_CHUNK: u32 = {chunk}u;")));
        module("indirect", &s);
    }
    // The traversal decodes a threaded leaf with the builder's count bits.
    let bvh = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders/bvh.wgsl"),
    )
    .unwrap();
    let bits = bounce::trace::LEAF_BITS;
    assert!(bvh.contains(&format!("const BVH_LEAF_BITS: u32 = {bits}u;")));
    // Every file in shaders/ is part of some composed module, whole (the
    // indirect shader before its chunk substitution).
    let mut sources: Vec<&str> = shaders.iter().map(|(_, s)| s.as_str()).collect();
    sources.push(bounce::render::indirect::SOURCE);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            sources.iter().any(|s| s.contains(text.trim())),
            "{} is not used by any pass",
            path.display()
        );
    }
}

#[test]
fn rust_mirrors_match_the_wgsl_layouts() {
    let shaders = all_shaders();
    let layouts = bounce::render::LAYOUTS
        .iter()
        .chain(bounce::radiosity::LAYOUTS);
    for &(shader, name, rust_size) in layouts {
        let source = &shaders
            .iter()
            .find(|(n, _)| *n == shader)
            .unwrap_or_else(|| panic!("no shader '{shader}'"))
            .1;
        let (m, _) = module(shader, source);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(m.to_ctx()).unwrap();
        let (handle, _) = m
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("{shader}.wgsl has no struct {name}"));
        let wgsl_size = layouter[handle].size as usize;
        assert_eq!(
            wgsl_size, rust_size,
            "{name} in {shader}.wgsl is {wgsl_size} bytes, its Rust mirror {rust_size}"
        );
    }
}
