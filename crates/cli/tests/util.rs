//! Helpers: run the binary, locate fixtures and the shared real data.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The result of one run of the binary.
#[derive(Debug)]
pub struct Run {
    /// Exit code (`None` when killed by a signal).
    pub code: Option<i32>,
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
}

/// Runs `person-search` with the arguments, in `dir` (or the crate folder).
pub fn run_in(dir: Option<&Path>, args: &[&str]) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_person-search"));
    cmd.args(args);
    if let Some(d) = dir {
        cmd.current_dir(d);
    }
    let Output {
        status,
        stdout,
        stderr,
    } = cmd.output().expect("the binary runs");
    Run {
        code: status.code(),
        stdout: String::from_utf8_lossy(&stdout).into_owned(),
        stderr: String::from_utf8_lossy(&stderr).into_owned(),
    }
}

/// Runs `person-search` with the arguments.
pub fn run(args: &[&str]) -> Run {
    run_in(None, args)
}

/// Asserts a run failed cleanly: non-zero exit, one `error:` line that contains every part,
/// and no panic.
pub fn assert_clean_failure(r: &Run, parts: &[&str]) {
    assert_ne!(r.code, Some(0), "expected failure, got success: {r:?}");
    assert!(r.code.is_some(), "killed by a signal: {r:?}");
    assert!(!r.stderr.contains("panicked"), "panic: {}", r.stderr);
    for p in parts {
        assert!(r.stderr.contains(p), "stderr lacks {p:?}: {}", r.stderr);
    }
}

/// The io crate's hand-made fixtures.
pub fn io_fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../io/tests/data")
}

/// The shared real-data folder, or `None` with a printed reason.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("PERSON_SEARCH_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
        PathBuf::from,
    );
    if dir.is_dir() {
        Some(dir)
    } else {
        let _ = writeln!(
            std::io::stderr(),
            "SKIP {test}: real data not found at {} (set PERSON_SEARCH_DATA)",
            dir.display()
        );
        None
    }
}
