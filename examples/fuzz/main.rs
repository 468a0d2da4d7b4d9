//! A mutation fuzzer for bounce's glTF loading, runnable by anyone on stable:
//!
//! `cargo run --release --example fuzz -- --seconds N [--seed S] [--out DIR] [CORPUS...]`
//!
//! CORPUS is any number of .gltf/.glb files or folders (default: the Khronos
//! samples in `../shared/gltf-samples` and `scenes/`). Each mutant — edits
//! of the JSON's structure (replaced, deleted, duplicated and moved fields,
//! extreme numbers, truncated data URIs; inside GLB containers too) or of
//! its raw bytes — is loaded in-process and run through `bounce info`, and
//! one in `--render-every` of those that load through `bounce render` as
//! subprocesses (8 GiB address-space limit, 20 s time limit). Every panic,
//! abort, hang, or error that is not one `error:` line naming the file is
//! saved under `--out` (default `out/fuzz-crashes/`). Exit 1 if any was found.

mod engine;

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn value<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String> {
    let v = v.ok_or_else(|| format!("{flag} needs a value"))?;
    v.parse()
        .map_err(|_| format!("{flag} '{v}' is not a valid value"))
}

fn run() -> Result<bool, String> {
    let mut seconds = 60.0f64;
    let mut seed = 0u64;
    let mut out = PathBuf::from("out/fuzz-crashes");
    let mut render_every = 8u64;
    let mut corpus = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seconds" => seconds = value("--seconds", args.next())?,
            "--seed" => seed = value("--seed", args.next())?,
            "--out" => out = value("--out", args.next())?,
            "--render-every" => render_every = value("--render-every", args.next())?,
            "-h" | "--help" => {
                println!(
                    "usage: fuzz [--seconds N] [--seed S] [--out DIR] [--render-every K] [CORPUS...]"
                );
                return Ok(true);
            }
            s if s.starts_with("--") => return Err(format!("unknown option '{s}'")),
            s => corpus.push(PathBuf::from(s)),
        }
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err("--seconds must be a positive number".into());
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if corpus.is_empty() {
        corpus = vec![root.join("../shared/gltf-samples"), root.join("scenes")];
    }
    let bounce = bounce_binary(&root)?;
    let seeds = engine::load_corpus(&corpus).map_err(|e| format!("cannot read the corpus: {e}"))?;
    if seeds.is_empty() {
        return Err("the corpus holds no .gltf or .glb file".into());
    }
    eprintln!(
        "fuzzing {} seeds for {seconds} s (seed {seed}); crashers go to {}",
        seeds.len(),
        out.display()
    );
    engine::quiet_panics();
    let plan = engine::Plan {
        seconds,
        seed,
        bounce,
        out,
        render_every,
    };
    let report = engine::fuzz(&seeds, &plan, &|r| eprintln!("{}", r.summary()))
        .map_err(|e| format!("fuzzing stopped: {e}"))?;
    println!("{}", report.summary());
    for (p, place, o) in &report.crashers {
        println!("crasher: {} ({place}: {o:?})", p.display());
    }
    Ok(report.failures() == 0)
}

/// The `bounce` binary of this build (built first if needed: `cargo run
/// --example` builds only the example).
fn bounce_binary(root: &std::path::Path) -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    // target/<profile>/examples/fuzz → target/<profile>/bounce
    let profile_dir = exe
        .parent()
        .and_then(|p| p.parent())
        .ok_or("cannot locate the target folder")?;
    let bin = profile_dir.join("bounce");
    let release = profile_dir.ends_with("release");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.current_dir(root)
        .args(["build", "--bin", "bounce", "--quiet"]);
    if release {
        cmd.arg("--release");
    }
    let ok = cmd.status().map(|s| s.success()).unwrap_or(false);
    if !ok && !bin.exists() {
        return Err("cannot build the bounce binary".into());
    }
    Ok(bin)
}
