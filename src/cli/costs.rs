//! The running device's cost constants for `--shadows auto`
//! (`render/cost.rs`): measured once per device by `render/calibrate.rs`
//! and kept in a cache file, `$XDG_CACHE_HOME/bounce/costs.tsv` (or
//! `~/.cache/bounce/costs.tsv`), one line per device:
//! `KEY<TAB>map_fixed_ns<TAB>map_per_triangle_ns<TAB>lookup_ns<TAB>ray_per_level_ns`,
//! where KEY names the adapter, backend, driver and driver version.
//!
//! Where the constants come from, first that applies: the cache's line for
//! this device; the built-in [`Constants::LAVAPIPE`] on the device they
//! were measured on; a measurement now (about 10 s on a software device,
//! under one on a GPU), written to the cache. A cache that cannot be read
//! or written is said in a warning and the constants are used all the same;
//! a measurement that fails falls back to the built-in ones, with a warning.
//! Every frame a renderer draws is reproducible for given constants; the
//! cache keeps them fixed from run to run on one device.

use crate::gpu::Gpu;
use crate::render::Renderer;
use crate::render::calibrate::{self, STEPS};
use crate::render::cost::Constants;
use std::path::{Path, PathBuf};

/// Where this device's constants came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// Measured earlier on this device, read from the cache.
    Cached(PathBuf),
    /// Built in, measured on this device kind by hand.
    BuiltIn,
    /// Measured now (and cached where the path is given).
    Measured(Option<PathBuf>),
    /// The measurement failed; the built-in ones are used.
    Fallback,
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Cached(p) => write!(f, "measured on this device (cached in {})", p.display()),
            Self::BuiltIn => write!(
                f,
                "built in, measured on this device kind (lavapipe, Mesa 25.0.7)"
            ),
            Self::Measured(_) => write!(f, "measured on this device now"),
            Self::Fallback => write!(f, "lavapipe's built-in ones (the measurement failed)"),
        }
    }
}

/// The cache file, from the environment; none without a home.
pub fn cache_path() -> Option<PathBuf> {
    let base = match std::env::var_os("XDG_CACHE_HOME") {
        Some(d) if !d.is_empty() => PathBuf::from(d),
        _ => PathBuf::from(std::env::var_os("HOME").filter(|h| !h.is_empty())?).join(".cache"),
    };
    Some(base.join("bounce").join("costs.tsv"))
}

/// The cache's key of a device: adapter, backend, driver, driver version.
pub fn device_key(info: &wgpu::AdapterInfo) -> String {
    format!(
        "{} | {:?} | {} | {}",
        info.name, info.backend, info.driver, info.driver_info
    )
    .replace(['\t', '\n', '\r'], " ")
}

/// The cache's lines, parsed; a line that does not parse is skipped and
/// counted.
fn read_cache(text: &str) -> (Vec<(String, Constants)>, usize) {
    let mut bad = 0;
    let mut out = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split('\t').collect();
        let nums: Option<Vec<f64>> = f
            .get(1..)
            .and_then(|v| v.iter().map(|x| x.trim().parse().ok()).collect());
        match nums.and_then(|n| <[f64; 4]>::try_from(n).ok()) {
            Some(a) if Constants::from_array(a).is_valid() => {
                out.push((f[0].to_string(), Constants::from_array(a)))
            }
            _ => bad += 1,
        }
    }
    (out, bad)
}

fn write_cache(path: &Path, entries: &[(String, Constants)]) -> std::io::Result<()> {
    let mut text = String::new();
    for (k, c) in entries {
        let [a, b, l, r] = c.to_array();
        text += &format!("{k}\t{a:e}\t{b:e}\t{l:e}\t{r:e}\n");
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    // Atomically: a temporary beside it, then renamed over it.
    let tmp = path.with_extension(format!("tsv.{}.tmp", std::process::id()));
    std::fs::write(&tmp, text)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// This device's line in the cache at `path`, with any warning.
fn cached(path: &Path, key: &str) -> (Option<Constants>, Vec<String>) {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return (None, vec![]),
        Err(e) => {
            return (
                None,
                vec![format!(
                    "cannot read the cost cache '{}': {e}",
                    path.display()
                )],
            );
        }
    };
    let (entries, bad) = read_cache(&text);
    let mut warnings = vec![];
    if bad > 0 {
        warnings.push(format!(
            "the cost cache '{}' has {bad} unreadable line(s); they are ignored",
            path.display()
        ));
    }
    let found = entries
        .into_iter()
        .rev()
        .find(|(k, _)| k == key)
        .map(|(_, c)| c);
    (found, warnings)
}

/// Measures this device's constants with a progress bar, and writes them
/// to the cache at `path` (replacing this device's line). Returns them
/// and any warning.
pub fn measure(gpu: &Gpu, path: Option<&Path>) -> anyhow::Result<(Constants, Vec<String>)> {
    let pb = super::progress_bar(STEPS.len() as u64, "measuring visibility costs", "runs");
    let c = calibrate::measure(gpu, &mut |i| {
        pb.set_position(i as u64);
        pb.set_message(STEPS[i]);
    });
    pb.finish_and_clear();
    let c = c?;
    let mut warnings = vec![];
    if let Some(path) = path {
        let key = device_key(&gpu.info);
        let mut entries = match std::fs::read_to_string(path) {
            Ok(t) => read_cache(&t).0,
            Err(_) => vec![],
        };
        entries.retain(|(k, _)| *k != key);
        entries.push((key, c));
        if let Err(e) = write_cache(path, &entries) {
            warnings.push(format!(
                "cannot write the cost cache '{}': {e}",
                path.display()
            ));
        }
    }
    Ok((c, warnings))
}

/// The constants `--shadows auto` should use on `gpu` (see the module
/// doc), where they came from, and warnings for the terminal.
pub fn resolve(gpu: &Gpu) -> (Constants, Source, Vec<String>) {
    let path = cache_path();
    let key = device_key(&gpu.info);
    let mut warnings = vec![];
    if let Some(p) = &path {
        let (c, w) = cached(p, &key);
        warnings.extend(w);
        if let Some(c) = c {
            return (c, Source::Cached(p.clone()), warnings);
        }
    }
    if Constants::lavapipe_matches(&gpu.info) {
        return (Constants::LAVAPIPE, Source::BuiltIn, warnings);
    }
    eprintln!(
        "note: measuring the visibility costs of {} once, for --shadows auto{}",
        gpu.describe(),
        path.as_ref()
            .map(|p| format!(" (kept in {})", p.display()))
            .unwrap_or_default()
    );
    match measure(gpu, path.as_deref()) {
        Ok((c, w)) => {
            warnings.extend(w);
            (c, Source::Measured(path), warnings)
        }
        Err(e) => {
            warnings.push(format!(
                "measuring the visibility costs failed ({e}); using lavapipe's"
            ));
            (Constants::LAVAPIPE, Source::Fallback, warnings)
        }
    }
}

/// `bounce calibrate`: measures, prints the constants beside the built-in
/// ones and what `auto` now picks, and writes the cache.
pub fn calibrate() -> anyhow::Result<()> {
    use crate::render::cost::{Method, Scale, choose};
    let gpu = Gpu::new()?;
    eprintln!("device: {}", gpu.describe());
    let path = cache_path();
    let (c, warnings) = measure(&gpu, path.as_deref())?;
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let b = Constants::LAVAPIPE;
    println!("measured: {c}");
    println!("built in: {b} (lavapipe, Mesa 25.0.7)");
    // Where auto's crossover now lies at the defaults (kept VPLs).
    let at = |w: u32, h: u32| {
        let mut t = 8usize;
        let scale = |t| Scale {
            triangles: t,
            vpls: 1024,
            pixels: (w * h) as usize,
            interleave: crate::render::settings::DEFAULT_INTERLEAVE,
            accumulate: false,
            survival: None,
            costs: c,
        };
        while t < 1 << 26 && choose(&scale(t)) == Method::Rays {
            t *= 2;
        }
        while t < 1 << 26 && choose(&scale(t)) == Method::Maps {
            t += t / 16;
        }
        t
    };
    println!(
        "--shadows auto: kept hemicubes up to about {} triangles at 128x96 and {} at 1920x1080 (1024 VPLs, K = 4); rays above",
        at(128, 96),
        at(1920, 1080)
    );
    if warnings.is_empty()
        && let Some(p) = path
    {
        println!("kept in {}", p.display());
    }
    Ok(())
}

/// Gives `renderer` its device's constants when its shadows are `auto`
/// (the only mode that weighs them), and says where they came from;
/// prints warnings.
pub fn apply(renderer: &mut Renderer) -> Option<Source> {
    use crate::render::settings::Visibility;
    if renderer.settings().visibility != Visibility::Auto {
        return None;
    }
    let (c, source, warnings) = resolve(renderer.gpu());
    for w in warnings {
        eprintln!("warning: {w}");
    }
    renderer.set_costs(c);
    Some(source)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cache_keeps_each_devices_line_and_skips_bad_ones() {
        let dir = std::env::temp_dir().join(format!("bounce-costs-{}", std::process::id()));
        let path = dir.join("costs.tsv");
        let a = Constants::LAVAPIPE;
        let b = Constants::from_array([1.5, 2.25e-3, 0.125, 7.0]);
        write_cache(&path, &[("gpu a".into(), a), ("gpu b".into(), b)]).unwrap();
        assert_eq!(cached(&path, "gpu b"), (Some(b), vec![]));
        assert_eq!(cached(&path, "gpu c").0, None);
        // Bad lines are skipped, and said.
        let text =
            std::fs::read_to_string(&path).unwrap() + "junk\ngpu d\t1\t2\t-3\t4\ngpu e\t1\t2\n";
        std::fs::write(&path, text).unwrap();
        let (c, w) = cached(&path, "gpu a");
        assert_eq!(c, Some(a));
        assert!(w.len() == 1 && w[0].contains("3 unreadable"), "{w:?}");
        assert_eq!(cached(&path, "gpu d").0, None);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_device_key_stays_on_one_line_and_field() {
        let info = wgpu::AdapterInfo {
            name: "a\tb\nc".into(),
            ..wgpu::AdapterInfo::new(wgpu::DeviceType::Cpu, wgpu::Backend::Vulkan)
        };
        let k = device_key(&info);
        assert!(!k.contains(['\t', '\n']));
    }
}
