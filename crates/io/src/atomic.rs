//! Atomic file output: every file is written to a temporary file in the same folder and renamed
//! into place, so a crash never leaves a half-written output.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
///
/// # Errors
/// Any I/O error; the message names the file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let with_name = |e: std::io::Error| {
        std::io::Error::new(
            e.kind(),
            format!("{}: cannot write the file: {e}", path.display()),
        )
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".person-search-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(with_name)?;
    tmp.write_all(bytes).map_err(with_name)?;
    // Temporary files are private (0600); outputs are ordinary files.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        tmp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(with_name)?;
    }
    tmp.as_file().sync_all().map_err(with_name)?;
    tmp.persist(path).map_err(|e| with_name(e.error))?;
    Ok(())
}

/// Creates a folder and its parents, with the folder's name in the error.
///
/// # Errors
/// Any I/O error.
pub fn create_dir(path: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(path).map_err(|e| {
        std::io::Error::new(
            e.kind(),
            format!("{}: cannot create the folder: {e}", path.display()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        let err = write_atomic(&dir.path().join("missing/x.txt"), b"x").unwrap_err();
        assert!(err.to_string().contains("missing/x.txt"));
    }
}
