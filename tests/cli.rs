//! The `bounce` binary end to end: outputs, refusals and error messages.

mod common;

use common::*;
use std::path::Path;
use std::process::{Command, Output};

/// Runs the binary headless: without a display, plain `bounce` renders
/// instead of opening a window.
fn bounce(args: &[&str], dir: &Path) -> Output {
    // The cost cache (`cli/costs.rs`) of these tests, not the user's: on a
    // device without built-in costs it is measured once for all of them.
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli-cache");
    bounce_cached(args, dir, &cache)
}

fn bounce_cached(args: &[&str], dir: &Path, cache: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_CACHE_HOME", cache)
        .output()
        .expect("runs the binary")
}

/// `bounce calibrate` measures the device's costs into the cache, and
/// `--shadows auto` then weighs the cache's constants: made to say that
/// rays cost nothing, the Cornell box (kept hemicubes by the built-in
/// constants) takes rays, and with rays that cost a second it takes
/// hemicubes. Mutation-checked: with `costs::apply` not
/// called in `render`, the note stays "exact".
#[test]
fn calibrate_measures_the_device_and_auto_weighs_its_costs() {
    let _gpu = common::device();
    let dir = temp_dir("cli-calibrate");
    let cache = dir.join("cache");
    let o = bounce_cached(&["calibrate"], &dir, &cache);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("measured: hemicube") && out.contains("kept in"),
        "{out}"
    );
    let file = cache.join("bounce/costs.tsv");
    let text = std::fs::read_to_string(&file).unwrap();
    let line: Vec<&str> = text.trim_end().split('\t').collect();
    assert_eq!(line.len(), 5, "{text}");
    for v in &line[1..] {
        let v: f64 = v.parse().unwrap();
        assert!(v.is_finite() && v > 0.0, "{text}");
    }
    let render = [
        "render",
        "cornell_box",
        "--size",
        "32x24",
        "--vpls",
        "64",
        "--out",
        "f",
        "--force",
    ];
    let o = bounce_cached(&render, &dir, &cache);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("cached in"), "{}", stderr(&o));
    // Rays that cost nothing, then rays that cost a second: auto must
    // follow the cache both ways.
    for (ray_ns, mode) in [("1e-9", "rays"), ("1e9", "exact")] {
        std::fs::write(&file, format!("{}\t1e5\t400\t50\t{ray_ns}\n", line[0])).unwrap();
        let o = bounce_cached(&render, &dir, &cache);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!("note: shadows: {mode}")),
            "{}",
            stderr(&o)
        );
    }
    // A cache it cannot read is said, and the render goes on.
    std::fs::write(&file, "not a cost line\n").unwrap();
    let o = bounce_cached(&render, &dir, &cache);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: the cost cache"),
        "{}",
        stderr(&o)
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn reference_writes_exr_and_png_and_refuses_to_overwrite() {
    let dir = temp_dir("cli-ref");
    let args = [
        "reference",
        "cornell_box",
        "--size",
        "16x12",
        "--spp",
        "2",
        "--out",
        "r/ref.exr",
    ];
    let o = bounce(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = bounce::frame::Frame::read_exr(&dir.join("r/ref.exr")).unwrap();
    assert_eq!((img.width, img.height), (16, 12));
    assert!(img.mean() > 0.0);
    assert!(dir.join("r/ref.png").exists());
    let before = std::fs::read(dir.join("r/ref.exr")).unwrap();

    let o = bounce(&args, &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("already exists") && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read(dir.join("r/ref.exr")).unwrap(),
        before,
        "the refused run must not touch the file"
    );

    let mut forced = args.to_vec();
    forced.extend(["--force", "--seed", "9"]);
    let o = bounce(&forced, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(dir.join("r/ref.exr")).unwrap(), before);

    // compare: identical images have zero error.
    let o = bounce(&["compare", "r/ref.exr", "r/ref.exr"], &dir);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("rmse   0.000000e0") && out.contains("flip   0.000000e0"),
        "{out}"
    );
}

#[test]
fn bad_sizes_are_clear_errors() {
    let dir = temp_dir("cli-size");
    for (size, needle) in [
        ("0x16", "at least 1"),
        ("20000x20000", "too large"),
        ("16", "WIDTHxHEIGHT"),
        ("axb", "width"),
    ] {
        let o = bounce(&["reference", "--size", size, "--out", "x.exr"], &dir);
        assert_eq!(o.status.code(), Some(2), "{size}");
        assert!(stderr(&o).contains(needle), "{size}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    assert!(!dir.join("x.exr").exists());
}

#[test]
fn bad_scenes_are_clear_errors() {
    let dir = temp_dir("cli-scene");
    std::fs::write(dir.join("broken.gltf"), "{ \"asset\": ").unwrap();
    for (scene, needle) in [
        ("missing.gltf", "missing.gltf"),
        ("broken.gltf", "broken.gltf"),
        ("not_a_scene", "built-ins"),
        ("family:seven", "not a scene number"),
        ("family:7:spin", "unknown motion 'spin'"),
    ] {
        let o = bounce(
            &[
                "reference",
                scene,
                "--size",
                "8x8",
                "--spp",
                "1",
                "--out",
                "x.exr",
            ],
            &dir,
        );
        assert_eq!(o.status.code(), Some(1), "{scene}");
        let e = stderr(&o);
        assert!(
            e.starts_with("error:") && e.contains(needle),
            "{scene}: {e}"
        );
        assert!(!e.contains("panicked"));
    }
    // A family scene renders by its name.
    let o = bounce(
        &[
            "reference",
            "family:7:light",
            "--size",
            "8x8",
            "--spp",
            "1",
            "--out",
            "f.exr",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("f.exr").exists());
    let o = bounce(&["reference", "--out", "x.png"], &dir);
    assert!(stderr(&o).contains(".exr"));
    let o = bounce(&["compare", "nope.exr", "nope2.exr"], &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nope.exr"));
}

#[test]
fn unsupported_features_are_reported_in_one_line() {
    let dir = temp_dir("cli-info");
    let skin = samples_dir().join("SimpleSkin.gltf");
    let o = bounce(&["info", skin.to_str().unwrap()], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    let lines: Vec<&str> = e.lines().filter(|l| l.contains("ignored")).collect();
    assert_eq!(lines.len(), 1, "{e}");
    assert!(lines[0].contains("skins"));
    // No light of its own: the default sky and sun, said in one note, and
    // `info` lists them.
    assert_eq!(e.matches("added the default").count(), 1, "{e}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("sky ") && out.contains("sun at azimuth"),
        "{out}"
    );
    // Without the default: a warning, and the render is black but succeeds.
    let o = bounce(
        &[
            "reference",
            skin.to_str().unwrap(),
            "--size",
            "8x8",
            "--spp",
            "1",
            "--out",
            "s.exr",
            "--no-default-light",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("no light"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("added the default"));
    assert_eq!(
        bounce::frame::Frame::read_exr(&dir.join("s.exr"))
            .unwrap()
            .mean(),
        0.0
    );
}

/// Every Khronos sample renders non-black out of the box on the GPU, with
/// the default light's note; a file with its own light (the Cornell box)
/// gets no default. Fails if the default is not added (the samples have no
/// light) or the sky does not reach the image.
#[test]
fn khronos_samples_are_lit_by_default() {
    let dir = temp_dir("cli-samples");
    let mut seen = 0;
    for entry in std::fs::read_dir(samples_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "gltf") {
            continue;
        }
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let o = bounce(
            &[
                "render",
                path.to_str().unwrap(),
                "--size",
                "16x16",
                "--vpls",
                "16",
                "--out",
                &stem,
            ],
            &dir,
        );
        assert!(o.status.success(), "{stem}: {}", stderr(&o));
        assert_eq!(
            stderr(&o).matches("added the default").count(),
            1,
            "{stem}: {}",
            stderr(&o)
        );
        let img =
            bounce::frame::Frame::read_exr(&dir.join(format!("{stem}/frame_0000.exr"))).unwrap();
        assert!(img.is_finite() && img.mean() > 0.0, "{stem} renders black");
        seen += 1;
    }
    assert!(seen >= 10, "only {seen} samples");
    let o = bounce(&["info", "cornell_box"], &dir);
    assert!(o.status.success());
    assert!(!stderr(&o).contains("added the default"), "{}", stderr(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("sky "));
}

/// Output into a pipe whose reader is gone (`bounce info ... | head -0`)
/// ends the run quietly with 141, as SIGPIPE ends a C tool: no panic
/// message. Mutation check: without `quiet_on_closed_stdout` in
/// `cli::main`, `println!` panics ("failed printing to stdout") with 101.
#[test]
fn a_closed_pipe_ends_output_quietly() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args(["info", "cornell_box"])
        .stdout(writer)
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(141), "{e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn help_describes_the_commands() {
    let o = bounce(&["--help"], Path::new("."));
    let out = String::from_utf8_lossy(&o.stdout);
    for word in ["reference", "compare", "info", "cornell_box"] {
        assert!(out.contains(word), "--help lacks {word}: {out}");
    }
}

#[test]
fn render_writes_a_frame_set_and_refuses_to_overwrite_it() {
    let dir = temp_dir("cli-render");
    let args = [
        "render",
        "cornell_box_animated",
        "--size",
        "16x12",
        "--vpls",
        "8",
        "--frames",
        "2",
        "--out",
        "f",
        "--stats",
    ];
    let o = bounce(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    for i in 0..2 {
        let img = bounce::frame::Frame::read_exr(&dir.join(format!("f/frame_{i:04}.exr"))).unwrap();
        assert_eq!((img.width, img.height), (16, 12));
        assert!(img.is_finite() && img.mean() > 0.0);
        assert!(dir.join(format!("f/frame_{i:04}.png")).exists());
    }
    assert!(
        stderr(&o).contains("mean ms/frame"),
        "--stats prints timings: {}",
        stderr(&o)
    );
    let before = std::fs::read(dir.join("f/frame_0000.exr")).unwrap();
    let o = bounce(&args, &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.join("f/frame_0000.exr")).unwrap(), before);
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(bounce(&forced, &dir).status.success());
}

#[test]
fn the_main_job_renders_the_cornell_box() {
    // The README's main job, and plain `bounce` without a display.
    for (name, args) in [("cli-main", &["render"][..]), ("cli-plain", &[][..])] {
        let dir = temp_dir(name);
        let o = bounce(args, &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        let img =
            bounce::frame::Frame::read_exr(&dir.join("out/cornell_box/frame_0000.exr")).unwrap();
        assert_eq!((img.width, img.height), (256, 256));
        assert!(img.mean() > 0.05);
    }
}

fn bounce_env(args: &[&str], dir: &Path, env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_bounce"));
    c.args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("runs the binary")
}

/// The GL fallback draws the same frame as Vulkan (measured mean FLIP 6e-5
/// between the two on llvmpipe).
#[test]
fn gl_fallback_matches_vulkan() {
    let dir = temp_dir("cli-gl");
    let mut frames = Vec::new();
    for backend in ["vulkan", "gl"] {
        let args = [
            "render", "--size", "32x32", "--vpls", "32", "--out", backend,
        ];
        let o = bounce_env(&args, &dir, &[("WGPU_BACKEND", backend)]);
        assert!(o.status.success(), "{backend}: {}", stderr(&o));
        assert!(
            stderr(&o)
                .to_lowercase()
                .contains(if backend == "gl" { "gl" } else { "vulkan" })
        );
        frames.push(
            bounce::frame::Frame::read_exr(&dir.join(backend).join("frame_0000.exr")).unwrap(),
        );
    }
    let flip = bounce::metrics::flip(&frames[1], &frames[0]).unwrap();
    assert!(flip < 0.01, "GL and Vulkan frames differ: FLIP {flip}");
}

#[test]
fn bad_adapter_choices_are_clear_errors() {
    let dir = temp_dir("cli-adapter");
    let args = ["render", "--size", "8x8", "--out", "x"];
    let o = bounce_env(&args, &dir, &[("WGPU_BACKEND", "nonsense")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("WGPU_BACKEND"), "{}", stderr(&o));
    let o = bounce_env(
        &args,
        &dir,
        &[("WGPU_ADAPTER_NAME", "no-such-gpu-anywhere")],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("matches no adapter"), "{}", stderr(&o));
    // No adapter at all (Metal does not exist here): say what to install.
    let o = bounce_env(&args, &dir, &[("WGPU_BACKEND", "metal")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("mesa-vulkan-drivers"), "{}", stderr(&o));
}

#[test]
fn flicker_reports_temporal_and_per_frame_error() {
    let dir = temp_dir("cli-flicker");
    let common = ["cornell_box_animated", "--frames", "3", "--size", "16x16"];
    let mut r = vec!["render"];
    r.extend(common);
    r.extend(["--vpls", "16", "--out", "f"]);
    assert!(bounce(&r, &dir).status.success());
    let mut p = vec!["reference"];
    p.extend(common);
    p.extend(["--spp", "8", "--pixel-centers", "--out", "ref"]);
    let o = bounce(&p, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("ref/frame_0002.exr").exists());
    let o = bounce(&["flicker", "f", "--reference", "ref"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("TE ") && out.contains("relMSE"), "{out}");
    // Without a reference: the static-view definition.
    let o = bounce(&["flicker", "f"], &dir);
    assert!(String::from_utf8_lossy(&o.stdout).contains("static view"));
    // Bad input: an empty folder, a missing one.
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let o = bounce(&["flicker", "empty"], &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no frame_NNNN.exr"), "{}", stderr(&o));
    let o = bounce(&["flicker", "missing"], &dir);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn bench_writes_csv_markdown_and_plot() {
    let dir = temp_dir("cli-bench");
    let args = [
        "bench",
        "--vpls",
        "16,32",
        "--interleave",
        "1,4",
        "--frames",
        "3",
        "--size",
        "16x16",
        "--spp",
        "8",
        "--seeds",
        "2",
        "--out",
        "b",
    ];
    let o = bounce(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("b/bench.csv")).unwrap();
    // 3 samplers × 2 K × 2 N.
    assert_eq!(csv.lines().count(), 1 + 3 * 2 * 2, "{csv}");
    for s in ["mh,", "cdf,", "stratified,"] {
        assert_eq!(csv.lines().filter(|l| l.starts_with(s)).count(), 4, "{csv}");
        for k in ["1,", "4,"] {
            let sk = format!("{s}{k}");
            assert_eq!(
                csv.lines().filter(|l| l.starts_with(&sk)).count(),
                2,
                "{csv}"
            );
        }
    }
    // Every row's VPLs by shadow route add up to all of them.
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let routes = ["vpls_hemicube", "vpls_rays", "vpls_ism"].map(col);
    for row in csv.lines().skip(1) {
        let f: Vec<f64> = row.split(',').skip(3).map(|v| v.parse().unwrap()).collect();
        let sum: f64 = routes.iter().map(|&i| f[i - 3]).sum();
        assert!((sum - 1.0).abs() < 1e-3, "{row}");
        assert!(f[col("compensate_ms") - 3] > 0.0, "{row}");
        // and its pairs by route: map, ray, edge ray or re-gathered.
        let pairs = [
            "pairs_map",
            "pairs_ray",
            "pairs_edge_ray",
            "pairs_past_slots",
        ]
        .map(col);
        let sum: f64 = pairs.iter().map(|&i| f[i - 3]).sum();
        assert!((sum - 1.0).abs() < 1e-3, "{row}");
    }
    let md = std::fs::read_to_string(dir.join("b/bench.md")).unwrap();
    assert!(
        md.contains("| mh | 1 | 16 |") && md.contains("| mh | 4 | 32 |"),
        "{md}"
    );
    let png = dir.join("b/bench.png");
    if std::path::Path::new("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf").exists() {
        assert!(image::open(&png).is_ok());
    }
    // A second run refuses to overwrite the report.
    let o = bounce(&args, &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--force"));
}

#[test]
fn view_without_a_display_is_a_clear_error() {
    let dir = temp_dir("cli-view-nodisplay");
    let o = bounce(&["view", "--frames", "1"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.starts_with("error: cannot open a window"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    // Bad values are refused before any window is tried.
    for (flag, value) in [("--vpls", "100000"), ("--scale", "0"), ("--vpls", "0")] {
        let o = bounce(&["view", flag, value], &dir);
        assert_eq!(o.status.code(), Some(1), "{flag} {value}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag), "{flag} {value}: {}", stderr(&o));
    }
}

/// Runs `bounce` headless with a time limit; `None` if it ran past it.
fn bounce_within(args: &[String], dir: &Path, secs: u64) -> Option<Output> {
    let child = Command::new(env!("CARGO_BIN_EXE_bounce"))
        .args(args)
        .current_dir(dir)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs the binary");
    let pid = child.id();
    // Waiting on another thread reads both pipes as the child writes.
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(std::time::Duration::from_secs(secs)) {
        Ok(o) => o.ok(),
        Err(_) => {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
            None
        }
    }
}

/// Every numeric option of every command, given 0, −1, 10⁹, NaN and inf
/// (and sizes made of them): each run ends within a minute with success, a
/// warned reduction, or a clean refusal (exit 1 with one `error:` line, or
/// clap's usage error, exit 2), never a panic, an abort or the OOM killer.
/// A bound taken away (say `Settings::VPLS`) makes `--vpls 1000000000`
/// allocate for minutes or abort, and this test fails.
#[test]
fn absurd_numbers_are_refused_cleanly() {
    let dir = temp_dir("cli-absurd");
    let small = |cmd: &str| -> Vec<(&'static str, &'static str)> {
        match cmd {
            "render" => vec![
                ("--size", "8x8"),
                ("--vpls", "4"),
                ("--out", "r"),
                ("--force", ""),
            ],
            "reference" => vec![
                ("--size", "8x8"),
                ("--spp", "1"),
                ("--out", "ref.exr"),
                ("--force", ""),
            ],
            "view" => vec![("--size", "8x8")],
            "bench" => vec![
                ("--vpls", "4"),
                ("--samplers", "cdf"),
                ("--frames", "2"),
                ("--size", "8x8"),
                ("--spp", "1"),
                ("--seeds", "1"),
                ("--out", "b"),
                ("--force", ""),
            ],
            _ => unreachable!(),
        }
    };
    let renderer = [
        "--vpls",
        "--paths",
        "--mh-rate",
        "--clamp",
        "--shadow-res",
        "--sky-shadow-res",
        "--normal-offset",
        "--view-points",
        "--interleave",
        "--seed",
    ];
    let mut cases: Vec<(&str, &str)> = Vec::new();
    for f in renderer.iter().chain(&[
        "--frames",
        "--fps",
        "--start",
        "--size",
        "--camera",
        "--exposure",
    ]) {
        cases.push(("render", f));
    }
    for f in [
        "--spp",
        "--size",
        "--max-bounces",
        "--seed",
        "--camera",
        "--time",
        "--frames",
        "--fps",
        "--exposure",
    ] {
        cases.push(("reference", f));
    }
    for f in renderer.iter().chain(&[
        "--size",
        "--scale",
        "--camera",
        "--time",
        "--exposure",
        "--frames",
        "--accumulate-limit",
    ]) {
        cases.push(("view", f));
    }
    for f in [
        "--vpls",
        "--interleave",
        "--frames",
        "--fps",
        "--size",
        "--spp",
        "--seeds",
    ] {
        cases.push(("bench", f));
    }
    let mut refused = 0;
    for (cmd, flag) in cases {
        let values: &[&str] = if flag == "--size" {
            &["0x0", "-1x8", "1000000000x8", "NaNx8", "infxinf"]
        } else {
            &["0", "-1", "1000000000", "NaN", "inf"]
        };
        for v in values {
            let mut args = vec![cmd.to_string()];
            for (f, x) in small(cmd).into_iter().filter(|(f, _)| f != &flag) {
                args.push(f.into());
                if !x.is_empty() {
                    args.push(x.into());
                }
            }
            args.push(format!("{flag}={v}"));
            let what = args.join(" ");
            let o =
                bounce_within(&args, &dir, 60).unwrap_or_else(|| panic!("{what}: ran past 60 s"));
            let err = stderr(&o);
            assert!(
                !err.contains("panicked") && !err.contains("memory allocation"),
                "{what}: {err}"
            );
            match o.status.code() {
                Some(0) => {}
                Some(1) => {
                    let lines: Vec<&str> =
                        err.lines().filter(|l| l.starts_with("error:")).collect();
                    assert_eq!(lines.len(), 1, "{what}: {err}");
                    refused += 1;
                }
                Some(2) => {
                    assert!(err.starts_with("error:"), "{what}: {err}");
                    refused += 1;
                }
                other => panic!("{what}: exit {other:?}: {err}"),
            }
        }
    }
    assert!(refused > 100, "most absurd values are refused ({refused})");
}

/// `bounce radiosity` solves, writes the EXR and PNG, says what it did
/// (elements, steps, the power books), refuses to overwrite without
/// --force, and refuses bad options in one `error:` line before any work.
#[test]
fn radiosity_writes_exr_and_png_and_refuses_bad_options() {
    let dir = temp_dir("cli-radiosity");
    let args = [
        "radiosity",
        "cornell_box",
        "--elements",
        "300",
        "--hemicube",
        "32",
        "--size",
        "24x16",
        "--out",
        "r/rad.exr",
    ];
    let o = bounce(&args, &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = bounce::frame::Frame::read_exr(&dir.join("r/rad.exr")).unwrap();
    assert_eq!((img.width, img.height), (24, 16));
    assert!(img.is_finite() && img.mean() > 0.01, "mean {}", img.mean());
    assert!(dir.join("r/rad.png").exists());
    let e = stderr(&o);
    assert!(e.contains("elements") && e.contains("escaped"), "{e}");
    let before = std::fs::read(dir.join("r/rad.exr")).unwrap();
    let o = bounce(&args, &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(dir.join("r/rad.exr")).unwrap(), before);
    for (flag, value, says) in [
        ("--element-size", "-1", "--element-size"),
        ("--hemicube", "33", "--hemicube"),
        ("--max-unshot", "1.5", "--max-unshot"),
        ("--elements", "1", "--elements"),
        ("--particles", "3", "--particles"),
        ("--link-error", "0", "--link-error"),
    ] {
        let o = bounce(
            &[
                "radiosity",
                "cornell_box",
                flag,
                value,
                "--out",
                "r/bad.exr",
            ],
            &dir,
        );
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{flag} {value}: {e}");
        assert!(
            e.starts_with("error:") && e.contains(says),
            "{flag} {value}: {e}"
        );
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(!dir.join("r/bad.exr").exists());
    }
    // The stochastic solver: no hemicube, the standard error reported.
    let o = bounce(
        &[
            "radiosity",
            "cornell_box",
            "--solver",
            "stochastic",
            "--particles",
            "50000",
            "--elements",
            "300",
            "--size",
            "24x16",
            "--out",
            "r/walk.exr",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("50000 particles") && e.contains("standard error"),
        "{e}"
    );
    let walk = bounce::frame::Frame::read_exr(&dir.join("r/walk.exr")).unwrap();
    assert!(walk.is_finite() && (walk.mean() / img.mean() - 1.0).abs() < 0.1);
    // The hierarchical solver: its links reported; it refines its own
    // hierarchy, so --adaptive is refused.
    let o = bounce(
        &[
            "radiosity",
            "cornell_box",
            "--solver",
            "hierarchical",
            "--link-error",
            "1e-3",
            "--elements",
            "300",
            "--size",
            "24x16",
            "--out",
            "r/hier.exr",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains(" links"), "{e}");
    let hier = bounce::frame::Frame::read_exr(&dir.join("r/hier.exr")).unwrap();
    assert!(hier.is_finite() && (hier.mean() / img.mean() - 1.0).abs() < 0.15);
    let o = bounce(
        &[
            "radiosity",
            "cornell_box",
            "--solver",
            "hierarchical",
            "--adaptive",
            "1",
            "--out",
            "r/bad.exr",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.starts_with("error:") && e.contains("--adaptive"), "{e}");
    assert!(!dir.join("r/bad.exr").exists());
    // A discontinuity mesh: its cuts reported, its edges drawn over the
    // PNG on request; the hierarchy refuses it.
    let o = bounce(
        &[
            "radiosity",
            "cornell_box",
            "--mesh",
            "discontinuity",
            "--elements",
            "300",
            "--size",
            "24x16",
            "--edges",
            "--out",
            "r/cut.exr",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("boundaries of direct light") && e.contains("pieces"),
        "{e}"
    );
    let cut = bounce::frame::Frame::read_exr(&dir.join("r/cut.exr")).unwrap();
    assert!(cut.is_finite() && (cut.mean() / img.mean() - 1.0).abs() < 0.1);
    assert!(dir.join("r/cut.png").exists());
    let o = bounce(
        &[
            "radiosity",
            "cornell_box",
            "--solver",
            "hierarchical",
            "--mesh",
            "discontinuity",
            "--out",
            "r/bad.exr",
        ],
        &dir,
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.starts_with("error:") && e.contains("--mesh discontinuity"),
        "{e}"
    );
    assert!(!dir.join("r/bad.exr").exists());
    // The solve's flags mean nothing to the window without --radiosity.
    let o = bounce(&["view", "cornell_box", "--elements", "300"], &dir);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("need --radiosity"), "{}", stderr(&o));
}
