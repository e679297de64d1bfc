//! Hostile input (issue 12): every command ends within `util::HOSTILE_TIMEOUT` under
//! `util::HOSTILE_MEMORY_KIB` with either a clean result or exactly one `error:` line naming the
//! file, flag or key.

use std::path::{Path, PathBuf};

use crate::plan::small_world;
use crate::util::{io_fixtures, run_limited, s};

const TREE: &str = r#"{"type": "sequence", "children": [
  {"type": "action", "name": "A1", "p_success": 0.8, "mu": 0.1, "nu": 0.5},
  {"type": "action", "name": "A2", "p_success": 0.6, "mu": 0.05, "nu": 0.2}]}"#;

/// A small world (map, model) and an SBT tree in `dir`.
fn inputs(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (map, model) = small_world(dir);
    let tree = dir.join("tree.json");
    std::fs::write(&tree, TREE).unwrap();
    (map, model, tree)
}

#[test]
fn hostile_closed_stdout_ends_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let (map, model, tree) = inputs(dir.path());
    let p5 = io_fixtures().join("room_p5.yaml");
    let cases: &[&[&str]] = &[
        &["config"],
        &["map", "info", s(&map)],
        &["map", "info", s(&p5), "--json"],
        &["model", "info", s(&model)],
        &["model", "info", s(&model), "--json"],
        &["analyze", s(&tree)],
        &["analyze", s(&tree), "--json"],
    ];
    for args in cases {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let r = run_limited(args, Some(writer.into()));
        assert_eq!(r.code, Some(0), "{args:?}: {r:?}");
        assert!(r.stderr.is_empty(), "{args:?}: {r:?}");
    }
}
