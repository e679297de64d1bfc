//! No import circles between source files (issue 16): within every crate of the workspace, the
//! graph "file A names an item of file B" (`use crate::…`, `super::…` paths outside comments and
//! test modules) has no cycle. A module's `mod.rs` naming its own children is not an edge (it
//! declares and re-exports them).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file under `src` (`model/learn.rs` → `["model", "learn"]`).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|l| l == "mod") {
        parts.pop();
    }
    if parts == ["lib"] || parts == ["main"] {
        parts.clear();
    }
    parts
}

/// The file that defines the longest prefix of `path`, if any.
fn file_of(src: &Path, path: &[String]) -> Option<PathBuf> {
    (1..=path.len()).rev().find_map(|k| {
        let base = path[..k].iter().fold(src.to_path_buf(), |b, p| b.join(p));
        [base.with_extension("rs"), base.join("mod.rs")]
            .into_iter()
            .find(|c| c.is_file())
    })
}

/// The text of a file without comment lines and without its `#[cfg(test)] mod tests { … }`.
fn code(text: &str) -> String {
    let text = text
        .split("#[cfg(test)]\nmod tests {")
        .next()
        .unwrap_or(text);
    text.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// `crate::a::b` and `super::a` paths in `text`, as written (without the leading keyword).
fn paths(text: &str) -> Vec<(bool, Vec<String>)> {
    let mut out = Vec::new();
    for (kw, is_crate) in [("crate::", true), ("super::", false)] {
        let mut rest = text;
        while let Some(k) = rest.find(kw) {
            let before = rest[..k].chars().next_back();
            rest = &rest[k + kw.len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let mut parts = Vec::new();
            let mut r = rest;
            loop {
                let n = r
                    .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .unwrap_or(r.len());
                if n == 0 {
                    break;
                }
                parts.push(r[..n].to_string());
                match r[n..].strip_prefix("::") {
                    Some(next) => r = next,
                    None => break,
                }
            }
            out.push((is_crate, parts));
        }
    }
    out
}

/// The cycles (strongly connected components of more than one file) of `graph`.
fn cycles(graph: &BTreeMap<PathBuf, Vec<PathBuf>>) -> Vec<Vec<PathBuf>> {
    // Kosaraju: order by finish time, then collect on the reversed graph.
    fn visit(
        v: &PathBuf,
        g: &BTreeMap<PathBuf, Vec<PathBuf>>,
        seen: &mut Vec<PathBuf>,
        order: &mut Vec<PathBuf>,
    ) {
        if seen.contains(v) {
            return;
        }
        seen.push(v.clone());
        for w in g.get(v).into_iter().flatten() {
            visit(w, g, seen, order);
        }
        order.push(v.clone());
    }
    let mut seen = Vec::new();
    let mut order = Vec::new();
    for v in graph.keys() {
        visit(v, graph, &mut seen, &mut order);
    }
    let mut reversed: BTreeMap<PathBuf, Vec<PathBuf>> = BTreeMap::new();
    for (v, ws) in graph {
        for w in ws {
            reversed.entry(w.clone()).or_default().push(v.clone());
        }
    }
    let mut assigned = Vec::new();
    let mut out = Vec::new();
    for v in order.iter().rev() {
        if assigned.contains(v) {
            continue;
        }
        let mut comp = Vec::new();
        visit(v, &reversed, &mut assigned, &mut comp);
        if comp.len() > 1 {
            comp.sort();
            out.push(comp);
        }
    }
    out
}

fn import_graph(src: &Path) -> BTreeMap<PathBuf, Vec<PathBuf>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut graph: BTreeMap<PathBuf, Vec<PathBuf>> = BTreeMap::new();
    for f in &files {
        let module = module_of(src, f);
        let is_mod = f.file_name().is_some_and(|n| n == "mod.rs");
        let own_dir = f.parent().unwrap().to_path_buf();
        let mut targets = Vec::new();
        for (is_crate, parts) in paths(&code(&std::fs::read_to_string(f).unwrap())) {
            let full: Vec<String> = if is_crate {
                parts
            } else {
                let parent = &module[..module.len().saturating_sub(1)];
                parent.iter().cloned().chain(parts).collect()
            };
            let Some(t) = file_of(src, &full) else {
                continue;
            };
            if &t == f || (is_mod && t.starts_with(&own_dir)) {
                continue;
            }
            if !targets.contains(&t) {
                targets.push(t);
            }
        }
        graph.insert(f.clone(), targets);
    }
    graph
}

#[test]
fn no_file_imports_form_a_circle() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut checked = 0;
    let mut found = Vec::new();
    for entry in std::fs::read_dir(&crates).unwrap() {
        let src = entry.unwrap().path().join("src");
        if !src.is_dir() {
            continue;
        }
        let graph = import_graph(&src);
        checked += graph.len();
        found.extend(cycles(&graph));
    }
    assert!(checked > 100, "only {checked} source files found");
    assert!(found.is_empty(), "import circles: {found:#?}");
}

#[test]
fn the_checker_finds_a_circle() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("src");
    std::fs::create_dir_all(src.join("model")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod model;\n").unwrap();
    std::fs::write(
        src.join("model/mod.rs"),
        "pub mod a;\npub mod b;\npub use a::A;\n",
    )
    .unwrap();
    std::fs::write(src.join("model/a.rs"), "use super::b::B;\npub struct A;\n").unwrap();
    // b names a through the crate path; a comment and a test module do not count.
    std::fs::write(
        src.join("model/b.rs"),
        "// use super::a::A;\npub struct B(crate::model::a::A);\n",
    )
    .unwrap();
    let graph = import_graph(&src);
    assert_eq!(
        cycles(&graph),
        [vec![src.join("model/a.rs"), src.join("model/b.rs")]]
    );
    std::fs::write(
        src.join("model/b.rs"),
        "// use super::a::A;\npub struct B;\n",
    )
    .unwrap();
    assert!(cycles(&import_graph(&src)).is_empty());
}
