//! Every WGSL module, as the passes compose it, parses and validates with
//! naga (CPU only, no device needed).

#[test]
fn every_shader_validates() {
    let mut names = Vec::new();
    for (name, source) in bounce::render::SHADERS {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        names.push(*name);
    }
    // Every file in shaders/ is part of some composed module.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            bounce::render::SHADERS
                .iter()
                .any(|(_, s)| s.contains(text.trim())),
            "{} is not used by any pass",
            path.display()
        );
    }
    assert!(names.len() >= 5);
}
