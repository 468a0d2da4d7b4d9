//! The fuzzing engine behind `examples/fuzz` and `tests/fuzz.rs`: seeds from
//! glTF files, structure-aware mutations of their JSON (also inside GLB
//! containers), raw byte mutations, and runs of the loader in-process and of
//! the command line as a subprocess, sorted into outcomes.

#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

pub type FuzzRng = rand_pcg::Pcg64;

pub fn rng(seed: u64) -> FuzzRng {
    FuzzRng::seed_from_u64(seed)
}

/// A file mutations start from.
#[derive(Clone, Debug)]
pub struct Seed {
    pub name: String,
    pub bytes: Vec<u8>,
    pub glb: bool,
}

/// Every .gltf and .glb file under `paths` (files or folders), plus a GLB
/// container made from each self-contained .gltf, so that the binary path
/// is fuzzed even when the corpus has no .glb file.
pub fn load_corpus(paths: &[PathBuf]) -> std::io::Result<Vec<Seed>> {
    let mut files = Vec::new();
    for p in paths {
        collect(p, &mut files)?;
    }
    files.sort();
    let mut seeds = Vec::new();
    for f in files {
        let bytes = std::fs::read(&f)?;
        let name = f.display().to_string();
        let glb = f.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
        if !glb && let Some(g) = to_glb(&bytes) {
            seeds.push(Seed {
                name: format!("{name} (as GLB)"),
                bytes: g,
                glb: true,
            });
        }
        seeds.push(Seed { name, bytes, glb });
    }
    Ok(seeds)
}

fn collect(p: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if p.is_dir() {
        for e in std::fs::read_dir(p)? {
            collect(&e?.path(), out)?;
        }
    } else if p
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
    {
        out.push(p.to_owned());
    }
    Ok(())
}

/// A GLB container of a .gltf whose first buffer is a base64 data URI: that
/// buffer becomes the BIN chunk.
pub fn to_glb(gltf: &[u8]) -> Option<Vec<u8>> {
    use base64::Engine;
    let mut v: Value = serde_json::from_slice(gltf).ok()?;
    let uri = v.pointer("/buffers/0/uri")?.as_str()?.to_string();
    let data = uri.split_once(";base64,")?.1;
    let bin = base64::engine::general_purpose::STANDARD
        .decode(data)
        .ok()?;
    v.pointer_mut("/buffers/0")?.as_object_mut()?.remove("uri");
    Some(glb(&serde_json::to_vec(&v).ok()?, Some(&bin)))
}

/// Packs JSON and an optional BIN chunk into a GLB file.
pub fn glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let pad = |n: usize| n.next_multiple_of(4);
    let jl = pad(json.len());
    let bl = bin.map_or(0, |b| 8 + pad(b.len()));
    let mut out = Vec::with_capacity(12 + 8 + jl + bl);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + jl + bl) as u32).to_le_bytes());
    out.extend_from_slice(&(jl as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.resize(20 + jl, b' ');
    if let Some(b) = bin {
        out.extend_from_slice(&(pad(b.len()) as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(b);
        out.resize(20 + jl + bl, 0);
    }
    out
}

/// The JSON and BIN chunks of a well-formed GLB, if it is one.
pub fn split_glb(b: &[u8]) -> Option<(Vec<u8>, Option<Vec<u8>>)> {
    let u32_at = |o: usize| Some(u32::from_le_bytes(b.get(o..o + 4)?.try_into().ok()?) as usize);
    if b.get(0..4)? != b"glTF" {
        return None;
    }
    let jl = u32_at(12)?;
    let json = b.get(20..20 + jl)?.to_vec();
    let rest = 20 + jl;
    let bin = u32_at(rest).and_then(|bl| b.get(rest + 8..rest + 8 + bl).map(<[u8]>::to_vec));
    Some((json, bin))
}

/// Numbers that break things: zero, signs, huge, tiny, NaN-like strings,
/// off-by-one indices.
fn interesting(rng: &mut FuzzRng) -> Value {
    match rng.random_range(0..18) {
        0 => Value::from(0),
        1 => Value::from(-1),
        2 => Value::from(1),
        3 => Value::from(7),
        4 => Value::from(255),
        5 => Value::from(65_536),
        6 => Value::from(u32::MAX),
        7 => Value::from(1_000_000_000u64),
        8 => Value::from(u64::MAX),
        9 => serde_json::json!(1e308),
        10 => serde_json::json!(-1e308),
        11 => serde_json::json!(1e-300),
        12 => serde_json::json!(std::f64::consts::PI),
        13 => Value::Null,
        14 => Value::from("NaN"),
        15 => Value::Array(vec![]),
        16 => serde_json::json!({}),
        _ => Value::Bool(true),
    }
}

/// Every path (object keys, array indices) in `v`, parents before children.
fn paths(v: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => {
            for (k, c) in m {
                prefix.push(k.clone());
                out.push(prefix.clone());
                paths(c, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, c) in a.iter().enumerate() {
                prefix.push(i.to_string());
                out.push(prefix.clone());
                paths(c, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn pointer(path: &[String]) -> String {
    path.iter()
        .map(|p| format!("/{}", p.replace('~', "~0").replace('/', "~1")))
        .collect()
}

/// One to four structural edits of a glTF JSON document.
pub fn mutate_json(v: &mut Value, rng: &mut FuzzRng) {
    for _ in 0..rng.random_range(1..=4) {
        let mut all = Vec::new();
        paths(v, &mut Vec::new(), &mut all);
        if all.is_empty() {
            *v = interesting(rng);
            return;
        }
        let path = all[rng.random_range(0..all.len())].clone();
        let ptr = pointer(&path);
        let (parent_ptr, last) = (
            pointer(&path[..path.len() - 1]),
            path.last().unwrap().clone(),
        );
        match rng.random_range(0..8) {
            // Replace with an interesting value.
            0..=2 => {
                if let Some(t) = v.pointer_mut(&ptr) {
                    *t = interesting(rng);
                }
            }
            // Delete the field or element.
            3 => match v.pointer_mut(&parent_ptr) {
                Some(Value::Object(m)) => {
                    m.remove(&last);
                }
                Some(Value::Array(a)) => {
                    if let Ok(i) = last.parse::<usize>()
                        && i < a.len()
                    {
                        a.remove(i);
                    }
                }
                _ => {}
            },
            // Duplicate an array element (or a subtree under a new key).
            4 => {
                let copy = v.pointer(&ptr).cloned();
                match (v.pointer_mut(&parent_ptr), copy) {
                    (Some(Value::Array(a)), Some(c)) => a.push(c),
                    (Some(Value::Object(m)), Some(c)) => {
                        m.insert(format!("{last}_dup"), c);
                    }
                    _ => {}
                }
            }
            // Off-by-n on a number.
            5 => {
                if let Some(t) = v.pointer_mut(&ptr)
                    && let Some(n) = t.as_i64()
                {
                    *t = Value::from(n + rng.random_range(-3..=3));
                }
            }
            // Truncate a string (data URIs above all).
            6 => {
                if let Some(Value::String(s)) = v.pointer_mut(&ptr) {
                    let cut = rng.random_range(0..=s.len());
                    let cut = s.floor_char_boundary(cut);
                    s.truncate(cut);
                }
            }
            // Move a subtree somewhere else.
            _ => {
                let other = all[rng.random_range(0..all.len())].clone();
                if let Some(c) = v.pointer(&pointer(&other)).cloned()
                    && !other.starts_with(&path)
                    && let Some(t) = v.pointer_mut(&ptr)
                {
                    *t = c;
                }
            }
        }
    }
}

/// Raw byte edits: bit flips, truncation, insertions, overwritten words.
pub fn mutate_bytes(b: &mut Vec<u8>, rng: &mut FuzzRng) {
    for _ in 0..rng.random_range(1..=4) {
        if b.is_empty() {
            b.push(rng.random());
            continue;
        }
        let at = rng.random_range(0..b.len());
        match rng.random_range(0..5) {
            0 => b[at] ^= 1 << rng.random_range(0..8),
            1 => b.truncate(at),
            2 => {
                let n = rng.random_range(1..16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                b.splice(at..at, bytes);
            }
            3 => {
                let word = [0u32, 1, 0xffff_ffff, 0x7fff_ffff, 0x8000_0000, 12, 20]
                    [rng.random_range(0..7)];
                for (i, x) in word.to_le_bytes().iter().enumerate() {
                    if let Some(y) = b.get_mut(at + i) {
                        *y = *x;
                    }
                }
            }
            _ => b[at] = rng.random(),
        }
    }
}

/// A mutant of `seed`: structure-aware most of the time, raw bytes otherwise.
pub fn mutate(seed: &Seed, rng: &mut FuzzRng) -> Vec<u8> {
    let structural = rng.random_bool(0.75);
    if structural {
        if seed.glb {
            if let Some((json, bin)) = split_glb(&seed.bytes)
                && let Ok(mut v) = serde_json::from_slice::<Value>(&json)
            {
                mutate_json(&mut v, rng);
                let mut bin = bin;
                if let Some(b) = bin.as_mut().filter(|_| rng.random_bool(0.2)) {
                    mutate_bytes(b, rng);
                }
                return glb(&serde_json::to_vec(&v).unwrap_or_default(), bin.as_deref());
            }
        } else if let Ok(mut v) = serde_json::from_slice::<Value>(&seed.bytes) {
            mutate_json(&mut v, rng);
            return serde_json::to_vec(&v).unwrap_or_default();
        }
    }
    let mut b = seed.bytes.clone();
    mutate_bytes(&mut b, rng);
    b
}

/// How one run ended.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Outcome {
    /// Loaded (or rendered) fine.
    Ok,
    /// Refused with a clean error.
    Error,
    /// A clean error, but not one `error:` line naming the file.
    BadMessage(String),
    /// A panic (in-process, or exit 101 from the CLI).
    Panic(String),
    /// Killed by a signal or aborted (out of memory and the like).
    Abort(String),
    /// Did not finish within the time limit.
    Hang,
}

impl Outcome {
    pub fn is_failure(&self) -> bool {
        !matches!(self, Outcome::Ok | Outcome::Error)
    }

    pub fn kind(&self) -> &'static str {
        match self {
            Outcome::Ok => "ok",
            Outcome::Error => "error",
            Outcome::BadMessage(_) => "bad message",
            Outcome::Panic(_) => "panic",
            Outcome::Abort(_) => "abort",
            Outcome::Hang => "hang",
        }
    }
}

/// Loads `bytes` with the library, instances the scene at two times and
/// builds its emitters: what every command does before rendering. Runs on a
/// thread so that a hang is seen (the thread is then left behind).
pub fn run_in_process(bytes: Vec<u8>, limit: Duration) -> Outcome {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(|| {
            let path = Path::new("fuzz-input.gltf");
            match bounce::scene::load_bytes(&bytes, path, Path::new("."), "fuzz".into()) {
                Ok(scene) => {
                    for t in [0.0, 0.5 * scene.duration()] {
                        let world = scene.world(t);
                        let _ = bounce::scene::emitters::Emitters::new(&world);
                        let _ = world.camera(None);
                    }
                    Outcome::Ok
                }
                Err(_) => Outcome::Error,
            }
        });
        let _ = tx.send(r.unwrap_or_else(|p| Outcome::Panic(panic_message(&p))));
    });
    rx.recv_timeout(limit).unwrap_or(Outcome::Hang)
}

pub fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `bounce ARGS...` on `file` (which ARGS name), under a time limit and
/// an address-space limit of 8 GiB, and classifies the exit.
pub fn run_cli(bounce: &Path, args: &[&str], file: &Path, limit: Duration) -> Outcome {
    let child = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 8388608 2>/dev/null; exec \"$@\"")
        .arg("sh")
        .arg(bounce)
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    let Ok(mut child) = child else {
        return Outcome::Abort("cannot start bounce".into());
    };
    // Read stderr while the child runs: a long message must not fill the
    // pipe and stall the child.
    let reader = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            use std::io::Read;
            let mut s = String::new();
            let _ = e.read_to_string(&mut s);
            s
        })
    });
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s,
            Ok(None) if start.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                return Outcome::Hang;
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(2)),
            Err(e) => return Outcome::Abort(e.to_string()),
        }
    };
    let err = reader.and_then(|r| r.join().ok()).unwrap_or_default();
    use std::os::unix::process::ExitStatusExt;
    match status.code() {
        Some(0) => Outcome::Ok,
        Some(1) => {
            let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
            let name = file.display().to_string();
            if lines.len() == 1 && lines[0].contains(&name) && !err.contains("panicked") {
                Outcome::Error
            } else {
                Outcome::BadMessage(err.lines().last().unwrap_or_default().to_string())
            }
        }
        Some(101) => Outcome::Panic(
            err.lines()
                .find(|l| l.contains("panicked"))
                .unwrap_or("exit 101")
                .to_string(),
        ),
        Some(c) => Outcome::Abort(format!(
            "exit {c}: {}",
            err.lines().last().unwrap_or_default()
        )),
        None => Outcome::Abort(format!("signal {}", status.signal().unwrap_or(0))),
    }
}

/// Silences the default panic message while the fuzzer runs the loader
/// in-process (its panics are caught and counted).
pub fn quiet_panics() {
    std::panic::set_hook(Box::new(|_| {}));
}

/// Settings of a fuzzing run.
pub struct Plan {
    pub seconds: f64,
    pub seed: u64,
    /// The bounce binary for the subprocess runs.
    pub bounce: PathBuf,
    /// Where crashers go.
    pub out: PathBuf,
    /// One input in this many also runs `bounce render` when it loads.
    pub render_every: u64,
}

#[derive(Default)]
pub struct Report {
    pub runs: u64,
    pub cli_runs: u64,
    /// (where, outcome kind) → count
    pub counts: std::collections::BTreeMap<(&'static str, &'static str), u64>,
    /// Saved crashers: (path, where, outcome).
    pub crashers: Vec<(PathBuf, &'static str, Outcome)>,
}

impl Report {
    pub fn failures(&self) -> usize {
        self.crashers.len()
    }

    pub fn summary(&self) -> String {
        let mut s = format!("{} inputs, {} CLI runs;", self.runs, self.cli_runs);
        for ((w, k), n) in &self.counts {
            s.push_str(&format!(" {w} {k}: {n};"));
        }
        s.push_str(&format!(" {} crasher(s)", self.crashers.len()));
        s
    }
}

/// Mutates the corpus for `plan.seconds`, running every mutant in-process
/// and through `bounce info`, and loadable ones (one in `render_every`)
/// through `bounce render`. Every failure is saved under `plan.out`.
pub fn fuzz(seeds: &[Seed], plan: &Plan, progress: &dyn Fn(&Report)) -> std::io::Result<Report> {
    let mut rng = rng(plan.seed);
    let mut report = Report::default();
    let work = std::env::temp_dir().join(format!("bounce-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    // A private copy of the binary: a rebuild during the run must not turn
    // into failed runs.
    let bounce = work.join("bounce");
    std::fs::copy(&plan.bounce, &bounce)?;
    let start = Instant::now();
    let limit = Duration::from_secs(20);
    let mut last = Instant::now();
    while start.elapsed().as_secs_f64() < plan.seconds && !seeds.is_empty() {
        let seed = &seeds[rng.random_range(0..seeds.len())];
        let bytes = mutate(seed, &mut rng);
        let ext = if seed.glb { "glb" } else { "gltf" };
        report.runs += 1;
        let record = |report: &mut Report, place: &'static str, o: Outcome| {
            *report.counts.entry((place, o.kind())).or_default() += 1;
            if o.is_failure() {
                std::fs::create_dir_all(&plan.out)?;
                let p = plan.out.join(format!(
                    "{}-{}-{:06}.{ext}",
                    place.replace(' ', "-"),
                    o.kind().replace(' ', "-"),
                    report.runs
                ));
                std::fs::write(&p, &bytes)?;
                report.crashers.push((p, place, o));
            }
            Ok::<(), std::io::Error>(())
        };
        let o = run_in_process(bytes.clone(), limit);
        let loaded = o == Outcome::Ok;
        record(&mut report, "in-process", o)?;
        let file = work.join(format!("input.{ext}"));
        std::fs::write(&file, &bytes)?;
        let f = file.to_string_lossy().into_owned();
        report.cli_runs += 1;
        let o = run_cli(&bounce, &["info", &f], &file, limit);
        record(&mut report, "info", o)?;
        if loaded && report.runs % plan.render_every.max(1) == 0 {
            report.cli_runs += 1;
            let out = work.join("frames");
            let o = run_cli(
                &bounce,
                &[
                    "render",
                    &f,
                    "--size",
                    "16x16",
                    "--vpls",
                    "8",
                    "--out",
                    &out.to_string_lossy(),
                    "--force",
                ],
                &file,
                limit,
            );
            record(&mut report, "render", o)?;
        }
        if last.elapsed() > Duration::from_secs(5) {
            progress(&report);
            last = Instant::now();
        }
    }
    let _ = std::fs::remove_dir_all(&work);
    Ok(report)
}
