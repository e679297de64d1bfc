//! The committed fuzzing corpus (`tests/data/fuzz/<kind>/`): inputs that once broke a reader,
//! or stand for a class of hostile input, kept as files so that every run replays them. A file
//! named `ok-*` must be read; a file named `bad-*` must be refused with an error (not a panic,
//! not a silent success). Other files there are what those inputs refer to (images).
//!
//! Add a file here whenever fuzzing (`fuzz.rs`) or a user finds an input that misbehaves.

use std::path::{Path, PathBuf};

use person_search_io::model_file::parse_model;

fn corpus(kind: &str) -> Vec<(PathBuf, bool)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(kind);
    let mut out: Vec<(PathBuf, bool)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter_map(|p| {
            let name = p.file_name()?.to_str()?.to_string();
            if name.starts_with("ok-") {
                Some((p, true))
            } else if name.starts_with("bad-") {
                Some((p, false))
            } else {
                None
            }
        })
        .collect();
    out.sort();
    assert!(
        out.iter().any(|f| f.1) && out.iter().any(|f| !f.1),
        "{}: the corpus needs ok- and bad- files",
        dir.display()
    );
    out
}

fn text(p: &Path) -> String {
    String::from_utf8_lossy(&std::fs::read(p).unwrap()).into_owned()
}

/// Checks each file's verdict; `read` returns the error message, if any.
fn check(kind: &str, read: impl Fn(&Path) -> Result<(), String>) {
    for (p, ok) in corpus(kind) {
        let got = read(&p);
        match (ok, &got) {
            (true, Err(e)) => panic!("{} should be read, got: {e}", p.display()),
            (false, Ok(())) => panic!("{} should be refused, was read", p.display()),
            (false, Err(e)) => assert!(
                !e.is_empty() && e.len() < 600 && !e.contains('\n'),
                "{}: the error should be one short line, got {e:?}",
                p.display()
            ),
            (true, Ok(())) => {}
        }
    }
}

#[test]
fn map_corpus_is_read_or_refused() {
    check("map", |p| {
        person_search_io::map::load_map(p)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn model_corpus_is_read_or_refused() {
    check("model", |p| {
        parse_model(p, &text(p))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn tree_corpus_is_read_or_refused() {
    check("tree", |p| {
        let t = text(p);
        person_search_io::json::check_unique_keys(&t)?;
        person_search_sbt::json::parse_tree(&t)
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn config_corpus_is_read_or_refused() {
    check("config", |p| {
        person_search_io::config::parse_config(&p.display().to_string(), &text(p))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
}

#[test]
fn csv_corpus_is_read_or_refused() {
    check("csv", |p| {
        let t = std::fs::read(p).unwrap();
        let name = p.file_name().unwrap().to_str().unwrap();
        if name.contains("poses") {
            person_search_io::logs::parse_poses(p, &t)
                .map(|_| ())
                .map_err(|e| e.to_string())
        } else {
            person_search_io::logs::parse_tracks(p, &t)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
    });
}
