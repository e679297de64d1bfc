//! `--threads`.

use anyhow::{Result, bail};

/// The most worker threads `--threads` may ask for: more only costs memory (each thread has its
/// own stack) and no machine this runs on has that many cores.
pub const MAX_THREADS: usize = 256;

/// Checks `--threads`: 1 to [`MAX_THREADS`], or absent (all cores).
pub fn check_threads(threads: Option<usize>) -> Result<()> {
    match threads {
        Some(0) => bail!("--threads 0: expected at least one thread"),
        Some(n) if n > MAX_THREADS => {
            bail!("--threads {n}: expected at most {MAX_THREADS} threads")
        }
        _ => Ok(()),
    }
}
