//! Speed at equal error: `cargo bench --bench equal_error [-- --quick]
//! [--only SCENE@WxH] [--repeat R] [--out DIR] [--force] [--no-mitsuba]`.
//!
//! For each case (the still Cornell box at 128×96 and 256×192, light in
//! view; the indirect-only `corridor` at 128×96), relMSE against a
//! high-spp path-traced truth, as a function of render seconds, for:
//!
//! - **bounce at its defaults**, accumulating (`--accumulate`: new photons,
//!   VPLs and sub-pixel jitter every frame, `auto` visibility), timed by
//!   its frames' own wall time after a warm-up frame (start-up excluded);
//! - **bounce's CPU path tracer** (`bounce reference`) at 1, 2, 4, … spp,
//!   each image timed on its own;
//! - **Mitsuba 3** (`llvm_ad_rgb`, the same cores) through
//!   `examples/mitsuba/speed.py` where `python3` can import it (`pip
//!   install mitsuba`, and Debian's `libllvm19`), each image timed by its
//!   render call after a warm-up render.
//!
//! `--repeat R` (1 to 10, default 1) runs every estimator R times,
//! interleaved (bounce, its path tracer, Mitsuba, bounce, …), and keeps each
//! point's fastest time: this machine's speed drifts by up to 2× over
//! minutes, and a drift between two estimators' runs would otherwise be
//! read as a speed-up. The report gives each estimator's spread.
//!
//! Then the seconds each needs to reach relMSE 0.04, 0.02 and 0.01
//! (interpolated in log-log between the points around it) and bounce's
//! speed-up over each. Writes `DIR/equal-error.md`, `.csv` and one plot
//! per case, `DIR/equal-error-SCENE-WxH.png`. Default DIR:
//! `out/bench-equal-error`; an existing report is kept unless `--force`.

mod common;

use bounce::render::Settings;
use bounce::scene::open;
use common::{Curve, accumulate, arg, flag};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

const TARGETS: [f64; 3] = [0.04, 0.02, 0.01];

struct Case {
    scene: &'static str,
    size: (u32, u32),
    /// spp of the truth (its own relMSE is about 1/spp of one sample's).
    truth_spp: u32,
    /// Largest spp of the path tracers' curves, and seconds for one image.
    max_spp: u32,
    /// Most frames and seconds of bounce's curve.
    frames: (u32, f64),
}

const CASES: [Case; 3] = [
    Case {
        scene: "cornell_box",
        size: (128, 96),
        truth_spp: 8192,
        max_spp: 1024,
        frames: (1024, 60.0),
    },
    Case {
        scene: "cornell_box",
        size: (256, 192),
        truth_spp: 4096,
        max_spp: 512,
        frames: (512, 90.0),
    },
    Case {
        scene: "corridor",
        size: (128, 96),
        truth_spp: 16384,
        max_spp: 2048,
        frames: (1024, 60.0),
    },
];

/// Whether `python3` has Mitsuba 3's LLVM variant.
fn mitsuba_present() -> bool {
    Command::new("python3")
        .args(["-c", "import mitsuba as mi; mi.set_variant('llvm_ad_rgb')"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Mitsuba's curve from `speed.py`'s table: `| spp | s/image | relMSE |`.
fn mitsuba_curve(
    scene: &str,
    (w, h): (u32, u32),
    truth: &Path,
    max_spp: u32,
) -> anyhow::Result<Curve> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spps: Vec<String> = (0..)
        .map(|i| 1u32 << i)
        .take_while(|&s| s <= max_spp)
        .map(|s| s.to_string())
        .collect();
    let o = Command::new("python3")
        .arg(root.join("examples/mitsuba/speed.py"))
        .arg(root.join(format!("scenes/{scene}.gltf")))
        .arg(format!("{w}x{h}"))
        .arg(truth)
        .arg(spps.join(","))
        .output()?;
    if !o.status.success() {
        anyhow::bail!("speed.py: {}", String::from_utf8_lossy(&o.stderr));
    }
    let mut points = Vec::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        let f: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if let [spp, s, e] = f[..]
            && let (Ok(spp), Ok(s), Ok(e)) = (spp.parse(), s.parse(), e.parse())
        {
            points.push((s, e, spp));
        }
    }
    Ok(Curve {
        name: "Mitsuba 3 (llvm_ad_rgb path tracer)".into(),
        points,
    })
}

fn seconds(t: Option<(f64, bool)>) -> String {
    match t {
        Some((s, false)) => format!("{s:.2}"),
        Some((s, true)) => format!("≤ {s:.2}"),
        None => "not reached".into(),
    }
}

fn ratio(other: Option<(f64, bool)>, ours: Option<(f64, bool)>) -> String {
    match (other, ours) {
        (Some((o, _)), Some((b, _))) => format!("{:.2}×", o / b),
        (None, Some(_)) => "bounce only".into(),
        _ => "—".into(),
    }
}

fn main() -> anyhow::Result<()> {
    let quick = flag("--quick");
    let force = flag("--force");
    let dir = std::path::PathBuf::from(arg("--out").unwrap_or("out/bench-equal-error".into()));
    let report_path = dir.join("equal-error.md");
    if !force && report_path.exists() {
        anyhow::bail!(
            "'{}' exists (add --force to overwrite)",
            report_path.display()
        );
    }
    std::fs::create_dir_all(&dir)?;
    let only = arg("--only");
    let repeat: u32 = match arg("--repeat") {
        Some(r) => r
            .parse()
            .ok()
            .filter(|&r| (1..=10).contains(&r))
            .ok_or_else(|| anyhow::anyhow!("--repeat {r}: must be 1 to 10"))?,
        None => 1,
    };
    let mitsuba = !flag("--no-mitsuba") && mitsuba_present();
    let device = common::gpu().describe();
    let mut report = String::new();
    writeln!(
        report,
        "# Speed at equal error\n\nbounce on {device}; the path tracers on the same CPU cores ({} threads). Mitsuba 3: {}.\n",
        std::thread::available_parallelism().map_or(0, |n| n.get()),
        if mitsuba {
            "llvm_ad_rgb"
        } else {
            "not installed (skipped)"
        }
    )?;
    let mut all = Vec::new();
    for c in &CASES {
        let label = format!("{}@{}x{}", c.scene, c.size.0, c.size.1);
        if only.as_deref().is_some_and(|o| o != label) {
            continue;
        }
        let q = |n: u32| if quick { (n / 8).max(1) } else { n };
        let scene = open(c.scene)?;
        let world = scene.world(0.0);
        let bvh = world.bvh();
        eprintln!("{label}: truth at {} spp", q(c.truth_spp));
        let truth = common::reference(&world, &bvh, c.size, q(c.truth_spp), 12345, true);
        let truth_path = dir.join(format!("truth-{}-{}x{}.exr", c.scene, c.size.0, c.size.1));
        truth.write_exr(&truth_path, true)?;
        let s = Settings {
            width: c.size.0,
            height: c.size.1,
            accumulate: true,
            ..Settings::default()
        };
        let limit = if quick { c.frames.1 / 6.0 } else { c.frames.1 };
        // Every estimator `repeat` times, interleaved, so that a drift of
        // the machine's speed over minutes reaches them alike; each point
        // keeps its fastest time (the errors repeat exactly: every method
        // is seeded).
        let mut curves: Vec<Curve> = Vec::new();
        let mut spread: Vec<f64> = Vec::new();
        for round in 1..=repeat {
            eprintln!("{label}: bounce at the defaults (round {round} of {repeat})");
            let mut run = vec![accumulate(
                &scene,
                &world,
                &truth,
                s.clone(),
                (q(c.frames.0), limit),
                "bounce, defaults, accumulating",
            )?];
            eprintln!("{label}: bounce reference");
            run.push(common::reference_curve(
                &world,
                &bvh,
                c.size,
                &truth,
                (q(c.max_spp), limit),
                7,
            )?);
            if mitsuba {
                eprintln!("{label}: Mitsuba");
                match mitsuba_curve(c.scene, c.size, &truth_path, q(c.max_spp)) {
                    Ok(m) => run.push(m),
                    Err(e) => eprintln!("warning: Mitsuba failed: {e}"),
                }
            }
            if curves.is_empty() {
                spread = vec![1.0; run.len()];
                curves = run;
            } else {
                for ((kept, new), sp) in curves.iter_mut().zip(&run).zip(&mut spread) {
                    *sp = sp.max(kept.fastest(new));
                }
            }
        }
        writeln!(
            report,
            "\n## {} {}×{} (truth: bounce reference at {} spp, box-filtered)\n",
            c.scene,
            c.size.0,
            c.size.1,
            q(c.truth_spp)
        )?;
        writeln!(
            report,
            "| relMSE | {} | bounce vs its path tracer{} |",
            curves
                .iter()
                .map(|c| format!("{} (s)", c.name))
                .collect::<Vec<_>>()
                .join(" | "),
            if curves.len() > 2 {
                " | bounce vs Mitsuba"
            } else {
                ""
            }
        )?;
        writeln!(
            report,
            "|---|{}---|{}",
            "---|".repeat(curves.len()),
            if curves.len() > 2 { "---|" } else { "" }
        )?;
        for t in TARGETS {
            let times: Vec<_> = curves.iter().map(|c| c.time_to(t)).collect();
            let mut row = format!("| {t} |");
            for x in &times {
                row += &format!(" {} |", seconds(*x));
            }
            row += &format!(" {} |", ratio(times[1], times[0]));
            if times.len() > 2 {
                row += &format!(" {} |", ratio(times[2], times[0]));
            }
            writeln!(report, "{row}")?;
        }
        if repeat > 1 {
            writeln!(
                report,
                "\nEach estimator ran {repeat} times, interleaved; each point keeps its fastest time. The slowest run of a point against its fastest: {}.",
                curves
                    .iter()
                    .zip(&spread)
                    .map(|(c, s)| format!("{} {s:.2}×", c.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            )?;
        }
        writeln!(
            report,
            "\nPoints (count: frames or spp):\n\n| estimator | count | seconds | relMSE |\n|---|---|---|---|"
        )?;
        for cv in &curves {
            for p in &cv.points {
                writeln!(
                    report,
                    "| {} | {} | {:.3} | {:.5} |",
                    cv.name, p.2, p.0, p.1
                )?;
            }
        }
        common::plot(
            &dir.join(format!(
                "equal-error-{}-{}x{}.png",
                c.scene, c.size.0, c.size.1
            )),
            &format!(
                "relMSE against seconds, {} {}x{}",
                c.scene, c.size.0, c.size.1
            ),
            &curves,
            force,
        )?;
        for mut cv in curves {
            cv.name = format!("{label}: {}", cv.name);
            all.push(cv);
        }
        eprintln!("{report}");
    }
    common::write_text(&dir.join("equal-error.csv"), force, &common::csv(&all))?;
    common::write_text(&report_path, force, &report)?;
    println!("{report}\nwrote {}", report_path.display());
    Ok(())
}
