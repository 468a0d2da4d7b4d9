//! Writes the built-in scenes to `scenes/`: `cargo run --example make_scenes`.

fn main() -> anyhow::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    std::fs::create_dir_all(&dir)?;
    for name in bounce::scene::generate::BUILTIN {
        let text = bounce::scene::generate::builtin(name).expect("listed built-in");
        let path = dir.join(format!("{name}.gltf"));
        let tmp = dir.join(format!(".{name}.gltf.tmp"));
        std::fs::write(&tmp, text)?;
        std::fs::rename(&tmp, &path)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
