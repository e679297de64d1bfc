//! Shared test helpers.

use std::io::Write;
use std::path::PathBuf;

/// The folder of hand-made fixtures.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// The shared real-data folder (`../shared/data` from the repository root, or
/// `$PERSON_SEARCH_DATA`), or `None` with a printed reason when it is absent.
pub fn shared_data(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("PERSON_SEARCH_DATA").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"),
        PathBuf::from,
    );
    if dir.is_dir() {
        Some(dir)
    } else {
        // Written straight to stderr so that the test harness does not capture it.
        let _ = writeln!(
            std::io::stderr(),
            "SKIP {test}: real data not found at {} (set PERSON_SEARCH_DATA)",
            dir.display()
        );
        None
    }
}
