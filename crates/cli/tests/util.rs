//! Helpers: run the binary, locate fixtures and the shared real data.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid};
use person_search_core::model::RateField;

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
    let errors = r.stderr.lines().filter(|l| l.starts_with("error:")).count();
    assert_eq!(errors, 1, "expected one `error:` line: {}", r.stderr);
    for p in parts {
        assert!(r.stderr.contains(p), "stderr lacks {p:?}: {}", r.stderr);
    }
}

/// A path as the `&str` an argument list takes.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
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

/// A small floor for tests: 20 m × 10 m at 0.1 m, outer walls, and a wall at x = 10 with a door
/// at y 4–5.5.
pub fn small_floor() -> OccupancyGrid {
    let g = GridGeometry::new(200, 100, 0.1, [0.0; 3]).unwrap();
    OccupancyGrid::from_fn(g, |c| {
        let outer = c.x < 0.2 || c.x > 19.8 || c.y < 0.2 || c.y > 9.8;
        let wall = (9.9..=10.1).contains(&c.x) && !(4.0..=5.5).contains(&c.y);
        if outer || wall {
            Occupancy::Occupied
        } else {
            Occupancy::Free
        }
    })
}

/// The people rate over [`small_floor`] (1 m cells, events per second): quiet on the left,
/// busy around x = 16 m.
pub fn small_rate(x: f64) -> f64 {
    0.0005 + 0.01 * (-(x - 16.0).powi(2) / 6.0).exp()
}

/// [`small_rate`] as a rate field.
pub fn small_rates() -> RateField {
    let mg = GridGeometry::new(20, 10, 1.0, [0.0; 3]).unwrap();
    let rates = (0..mg.len())
        .map(|k| small_rate(mg.index_centre(k).x))
        .collect();
    RateField::new(mg, 0, rates)
}

/// How a hostile-input run may use memory: 2 GiB of address space.
pub const HOSTILE_MEMORY_KIB: u64 = 2 * 1024 * 1024;

/// How long a hostile-input run may take before it is killed and the test fails.
pub const HOSTILE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// Runs `person-search` under `ulimit -v` ([`HOSTILE_MEMORY_KIB`]) with `stdout` as its
/// standard output (`None`: captured), killing it and panicking after [`HOSTILE_TIMEOUT`].
pub fn run_limited(args: &[&str], stdout: Option<std::process::Stdio>) -> Run {
    use std::io::Read as _;
    use std::process::Stdio;
    let mut cmd = Command::new("bash");
    cmd.arg("-c")
        .arg(format!(
            "ulimit -v {HOSTILE_MEMORY_KIB}; exec \"$0\" \"$@\""
        ))
        .arg(env!("CARGO_BIN_EXE_person-search"))
        .args(args)
        .stdin(Stdio::null())
        .stderr(Stdio::piped());
    let captured = stdout.is_none();
    cmd.stdout(stdout.unwrap_or_else(Stdio::piped));
    let start = std::time::Instant::now();
    let mut child = cmd.spawn().expect("bash runs");
    // Read both pipes on threads so a chatty child cannot block on a full pipe.
    let mut err_pipe = child.stderr.take().unwrap();
    let err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err_pipe.read_to_end(&mut s);
        s
    });
    let out = child.stdout.take().filter(|_| captured).map(|mut p| {
        std::thread::spawn(move || {
            let mut s = Vec::new();
            let _ = p.read_to_end(&mut s);
            s
        })
    });
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if start.elapsed() > HOSTILE_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("person-search {args:?} took longer than {HOSTILE_TIMEOUT:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let stdout = out.map(|t| t.join().unwrap()).unwrap_or_default();
    let stderr = err.join().unwrap();
    Run {
        code: status.code(),
        stdout: String::from_utf8_lossy(&stdout).into_owned(),
        stderr: String::from_utf8_lossy(&stderr).into_owned(),
    }
}
