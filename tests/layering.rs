//! The crate's structure, from its own `use` graph (CPU only):
//!
//! - no import circles among the files of `src/render/` or of `src/cli/`
//!   (an edge is a file naming a sibling module, by `use super::x`,
//!   `super::x::…` or `crate::render::x`; the folder's `mod.rs`, which
//!   declares and drives its children, is not a sibling);
//! - the layers hold: the ray layer (`trace`) names nothing of the scene
//!   model, and neither `gpu` nor `radiosity` names the renderer (what they
//!   share lives in `gpu/`).
//!
//! Mutation check: `use super::pass::Frame;` in `render/targets.rs` fails
//! the first test ("import circle pass → targets → pass"); `use
//! crate::scene::World;` in `trace/bvh.rs` fails the second. On e861288's
//! tree the first fails with ism → shadow → ism (one of the three circles
//! the structure issue lists) and the second with `trace/bvh.rs`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, recursively.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// A file's code without its `#[cfg(test)]` module and comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The names that `text` reaches through `prefix` (`super::` or
/// `crate::render::`): `prefix::name` and each first name inside a
/// `prefix::{a, b::c}` group.
fn reached(text: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    for (i, _) in text.match_indices(prefix) {
        let rest = &text[i + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for part in group[..end].split(',') {
                let name = ident(part.trim());
                if !name.is_empty() {
                    out.insert(name);
                }
            }
        } else {
            let name = ident(rest);
            if !name.is_empty() {
                out.insert(name);
            }
        }
    }
    out
}

/// The sibling edges of the files directly in `src/<folder>/`.
fn sibling_graph(folder: &str) -> BTreeMap<String, BTreeSet<String>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("src")
        .join(folder);
    let mut modules = BTreeSet::new();
    for p in std::fs::read_dir(&dir).unwrap() {
        let p = p.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if name != "mod" && (p.is_dir() || p.extension().is_some_and(|x| x == "rs")) {
            modules.insert(name);
        }
    }
    let mut graph = BTreeMap::new();
    for m in &modules {
        let file = dir.join(format!("{m}.rs"));
        let sources = if file.exists() {
            vec![file]
        } else {
            files(&dir.join(m))
        };
        let mut edges = BTreeSet::new();
        for f in sources {
            let text = code(&f);
            let names = reached(&text, "super::")
                .into_iter()
                .chain(reached(&text, &format!("crate::{folder}::")));
            edges.extend(names.filter(|n| modules.contains(n) && n != m));
        }
        graph.insert(m.clone(), edges);
    }
    graph
}

/// A circle in `graph`, if it has one.
fn circle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        g: &BTreeMap<String, BTreeSet<String>>,
        n: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut c = path[i..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for m in &g[n] {
            if let Some(c) = visit(g, m, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph
        .keys()
        .find_map(|n| visit(graph, n, &mut Vec::new(), &mut done))
}

#[test]
fn render_and_cli_have_no_import_circles() {
    for folder in ["render", "cli"] {
        let g = sibling_graph(folder);
        assert!(g.len() > 5, "src/{folder} has {} modules", g.len());
        if let Some(c) = circle(&g) {
            panic!("src/{folder}: import circle {}", c.join(" → "));
        }
    }
}

#[test]
fn the_layers_hold() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let rules = [
        ("trace", "crate::scene"),
        ("gpu", "crate::render"),
        ("radiosity", "crate::render"),
    ];
    for (layer, forbidden) in rules {
        for f in files(&src.join(layer)) {
            let text = code(&f);
            assert!(
                !text.contains(forbidden),
                "{} names {forbidden}: the {layer} layer sits below it",
                f.display()
            );
        }
    }
}
