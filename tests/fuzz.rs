//! No input crashes bounce. The regression corpus (`tests/fuzz-corpus/`: one
//! minimised file per distinct panic the fuzzer found in the `gltf` crate
//! before the loader checked the JSON) must give clear errors, and a short
//! fixed-seed run of the fuzzer (`examples/fuzz`) must find no panic, abort,
//! hang or unclear error.
//!
//! Mutation check: with `check::document` turned off in the loader, every
//! corpus file becomes a contained `LoadError::Internal` and
//! `corpus_files_are_clear_errors` fails; with the containment in
//! `load_bytes` turned off as well, the corpus and the fuzz run panic.

mod common;
#[path = "../examples/fuzz/engine.rs"]
mod engine;

use bounce::scene::LoadError;
use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus")
}

fn corpus() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "gltf" || e == "glb"))
        .collect();
    files.sort();
    files
}

/// What each corpus file's error must say, in the file's terms.
const EXPECTED: &[(&str, &str)] = &[
    (
        "accessor-stride-too-small.gltf",
        "do not fit bufferView 0's stride of 8",
    ),
    (
        "animation-node-missing.gltf",
        "refers to node 1000000000, but the file has 1 node",
    ),
    (
        "animation-path-invalid.gltf",
        "path \"transl\" is not one of glTF's values",
    ),
    (
        "image-view-without-mime.gltf",
        "image 0 is stored in a bufferView but has no mimeType",
    ),
    (
        "position-accessor-missing.gltf",
        "POSITION refers to accessor 7, but the file has 3 accessors",
    ),
];

#[test]
fn corpus_files_are_clear_errors() {
    let files = corpus();
    assert_eq!(
        files.len(),
        EXPECTED.len(),
        "every corpus file has an expected message"
    );
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy().into_owned();
        let want = EXPECTED
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("{name} has no expected message"))
            .1;
        match bounce::scene::load_file(f) {
            Ok(_) => panic!("{name} loaded"),
            Err(LoadError::Internal { message, .. }) => {
                panic!("{name} reached the gltf crate unchecked (contained panic: {message})")
            }
            Err(e) => assert!(e.to_string().contains(want), "{name}: {e}"),
        }
        let o = Command::new(env!("CARGO_BIN_EXE_bounce"))
            .arg("info")
            .arg(f)
            .env("RUST_BACKTRACE", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{name}: one line, got {err}");
        assert!(
            lines[0].starts_with("error: ") && lines[0].contains(&name) && lines[0].contains(want),
            "{name}: {err}"
        );
    }
}

#[test]
fn a_short_fixed_seed_fuzz_run_finds_nothing() {
    let seconds: f64 = std::env::var("BOUNCE_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30.0);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let seeds =
        engine::load_corpus(&[common::samples_dir(), root.join("scenes"), corpus_dir()]).unwrap();
    assert!(seeds.len() > 20, "{} seeds", seeds.len());
    let out = common::temp_dir("fuzz-crashers");
    let plan = engine::Plan {
        seconds,
        seed: 1,
        bounce: PathBuf::from(env!("CARGO_BIN_EXE_bounce")),
        out: out.clone(),
        render_every: 16,
    };
    // No quiet panic hook here: the loader contains its own panics, and
    // any other one should print.
    let report = engine::fuzz(&seeds, &plan, &|_| {}).unwrap();
    eprintln!("{}", report.summary());
    assert!(report.runs > 100, "the fuzzer ran: {}", report.summary());
    let rendered = report.counts.get(&("render", "ok")).copied().unwrap_or(0);
    assert!(rendered > 0, "some mutants render: {}", report.summary());
    assert!(
        report.crashers.is_empty(),
        "crashers (saved in {}): {:?}",
        out.display(),
        report.crashers
    );
}
