//! Helpers shared by the commands for printing and writing results.
//!
//! Commands print through [`outln!`](crate::outln) and [`out!`](crate::out), never `println!`:
//! they write to a locked standard output and return the I/O error from the enclosing function,
//! so a closed pipe (`person-search config | head -1`) ends the command with
//! [`std::io::ErrorKind::BrokenPipe`], which `main` turns into a quiet exit with status 0.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use serde::Serialize;

/// Pretty JSON text of a value, with a final newline.
pub fn json_text<T: Serialize>(value: &T) -> Result<String> {
    let mut s = serde_json::to_string_pretty(value).context("cannot encode JSON")?;
    s.push('\n');
    Ok(s)
}

/// Writes a value as pretty JSON, atomically.
#[allow(dead_code, reason = "used by the commands that write JSON files")]
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    person_search_io::atomic::write_atomic(path, json_text(value)?.as_bytes())?;
    Ok(())
}

static QUIET: AtomicBool = AtomicBool::new(false);

/// `--quiet`: from now on [`outln!`](crate::outln) prints nothing and progress bars stay hidden
/// (errors, warnings and what [`out!`](crate::out) prints, such as `--json` output, remain).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Whether a progress bar should be drawn: standard error is a terminal and not `--quiet`.
pub fn show_progress() -> bool {
    use std::io::IsTerminal as _;
    !quiet() && std::io::stderr().is_terminal()
}

/// Writes formatted text to standard output, returning any I/O error.
pub fn write_stdout(args: std::fmt::Arguments<'_>) -> std::io::Result<()> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)?;
    out.flush()
}

/// Whether an error comes from writing to a closed pipe.
pub fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// Like `print!`, but returns the write error from the enclosing function (which must return
/// `anyhow::Result`).
#[macro_export]
macro_rules! out {
    ($($arg:tt)*) => {
        if let Err(e) = $crate::output::write_stdout(format_args!($($arg)*)) {
            return Err(e.into());
        }
    };
}

/// Like `println!`, but returns the write error from the enclosing function (which must return
/// `anyhow::Result`); prints nothing under `--quiet` (a command's summary, not its result).
#[macro_export]
macro_rules! outln {
    () => {
        if !$crate::output::quiet() {
            $crate::out!("\n")
        }
    };
    ($($arg:tt)*) => {
        if !$crate::output::quiet()
            && let Err(e) =
                $crate::output::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
        {
            return Err(e.into());
        }
    };
}
