//! Atomic output: every file is written to a temporary file in the same folder and renamed into
//! place, so a crash never leaves a half-written output; and a command's output folder is
//! written as a whole ([`OutputDir`]), so a reader sees the old set of files or the new one,
//! never a mix.
//!
//! **The output-folder rule.** A command that writes a folder `OUT` writes every file into a
//! hidden staging folder beside it, `.NAME.staging-PID` (`NAME` the last component of `OUT`,
//! `PID` the process id), and at the end puts the staging folder in `OUT`'s place with one
//! rename (on Linux an atomic exchange with the old folder, which is then deleted; elsewhere
//! two renames through `.NAME.old-PID`). Before any work it checks that `OUT` is a folder or
//! absent and that the staging folder can be created beside it (so an unwritable `--out` fails
//! at once). Entries of `OUT` that the command does not write are kept: files are hard-linked
//! into the new folder and folders recreated there with their files hard-linked, so the old set
//! stays whole until the swap (a results folder a user put inside an output folder survives the
//! next run; nothing is copied); an entry of an owned name but the other kind (a folder where
//! a file is written) is refused, not replaced. After an
//! error the staging folder is removed; after a kill (SIGKILL) it may stay, and the next command
//! writing beside it deletes every `.NAME.staging-PID` and `.NAME.old-PID` whose process is gone.

use std::io::Write;
use std::path::{Path, PathBuf};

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

/// Writes several files, each with [`write_atomic`], at the same time: one thread per file
/// (the first on the calling thread), so that their `fsync`s overlap instead of queueing
/// (about 0.7–1 ms each on this project's machines, a tenth of a small plan's run). The
/// files' contents do not depend on the order. On errors, every file that could be written is
/// written, and the error returned is that of the first failing file in `files`' order.
///
/// # Errors
/// Any I/O error; the message names the file.
pub fn write_atomic_all(files: &[(&Path, &[u8])]) -> std::io::Result<()> {
    let Some((&(first, first_bytes), rest)) = files.split_first() else {
        return Ok(());
    };
    std::thread::scope(|s| {
        let others: Vec<_> = rest
            .iter()
            .map(|&(path, bytes)| s.spawn(move || write_atomic(path, bytes)))
            .collect();
        let mut result = write_atomic(first, first_bytes);
        for handle in others {
            let r = handle
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            if result.is_ok() {
                result = r;
            }
        }
        result
    })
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

/// The part of staging folder names after `.NAME`.
const STAGING_TAG: &str = ".staging-";

/// The part of a replaced folder's name after `.NAME` (without an atomic exchange).
const OLD_TAG: &str = ".old-";

/// An output folder written as a whole (see the module's output-folder rule): the command
/// writes into [`OutputDir::path`] and calls [`OutputDir::commit`] at the end; dropping it
/// without a commit removes the staging folder.
#[derive(Debug)]
pub struct OutputDir {
    out: PathBuf,
    parent: PathBuf,
    name: String,
    staging: PathBuf,
    owned: Vec<String>,
    committed: bool,
}

fn named(path: &Path, what: &str, e: &std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {what}: {e}", path.display()))
}

/// Whether a name is a temporary file of [`write_atomic`].
fn is_temp_file(name: &str) -> bool {
    name.starts_with(".person-search-")
        && Path::new(name)
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("tmp"))
}

/// Whether process `pid` still runs (`None`: cannot tell on this system).
fn process_alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    if proc.join("self").exists() {
        Some(proc.join(pid.to_string()).exists())
    } else {
        None
    }
}

impl OutputDir {
    /// Starts writing the folder `out`, whose top-level entries this command may write are
    /// `owned`: file names, and folder names written with a trailing `/` (`"plans/"`). An
    /// entry of `out` of an owned name but the other kind (a folder where the command writes
    /// a file, or a file where it writes a folder) is refused rather than replaced: it is not
    /// an earlier output of the command.
    ///
    /// # Errors
    /// `out` is not a folder name, exists and is not a folder (or is a symbolic link), or the
    /// staging folder cannot be created beside it. Every message names `out`.
    pub fn begin(out: &Path, owned: &[&str]) -> std::io::Result<Self> {
        let invalid = |reason: String| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                format!("{}: {reason}", out.display()),
            )
        };
        let Some(name) = out.file_name().and_then(|n| n.to_str()) else {
            return Err(invalid(
                "expected the name of an output folder (not `.`, `..` or `/`)".into(),
            ));
        };
        let name = name.to_string();
        let parent = match out.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| {
            named(
                out,
                &format!("cannot create the folder {}", parent.display()),
                &e,
            )
        })?;
        match std::fs::symlink_metadata(out) {
            Ok(m) if m.file_type().is_symlink() => {
                return Err(invalid(
                    "is a symbolic link (expected the output folder itself)".into(),
                ));
            }
            Ok(m) if !m.is_dir() => {
                return Err(invalid("exists and is not a folder".into()));
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(named(out, "cannot read", &e)),
        }
        for own in owned {
            let (entry, folder) = match own.strip_suffix('/') {
                Some(n) => (n, true),
                None => (*own, false),
            };
            if let Ok(m) = std::fs::symlink_metadata(out.join(entry))
                && m.is_dir() != folder
            {
                return Err(invalid(format!(
                    "holds {entry} as a {}, where this command writes a {} (move it away or \
                     choose another output folder)",
                    if m.is_dir() { "folder" } else { "file" },
                    if folder { "folder" } else { "file" }
                )));
            }
        }
        clean_stale(&parent, &name);
        let staging = parent.join(format!(".{name}{STAGING_TAG}{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(|e| named(&staging, "cannot remove the old staging folder", &e))?;
        }
        std::fs::create_dir(&staging).map_err(|e| {
            named(
                out,
                &format!("cannot create the staging folder {}", staging.display()),
                &e,
            )
        })?;
        Ok(Self {
            out: out.to_path_buf(),
            parent,
            name,
            staging,
            owned: owned
                .iter()
                .map(|s| s.trim_end_matches('/').to_string())
                .collect(),
            committed: false,
        })
    }

    /// The folder to write into (the staging folder).
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The final folder.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// Puts the written set in place of the old one.
    ///
    /// # Errors
    /// Any I/O error, naming the folder; the old set is then still in place.
    pub fn commit(mut self) -> std::io::Result<()> {
        let out = self.out.clone();
        let exists = std::fs::symlink_metadata(&out).is_ok_and(|m| m.is_dir());
        if exists {
            self.carry_foreign()?;
            if !exchange(&self.staging, &out)? {
                let old =
                    self.parent
                        .join(format!(".{}{OLD_TAG}{}", self.name, std::process::id()));
                std::fs::rename(&out, &old)
                    .map_err(|e| named(&out, "cannot replace the folder", &e))?;
                if let Err(e) = std::fs::rename(&self.staging, &out) {
                    let _ = std::fs::rename(&old, &out);
                    return Err(named(&out, "cannot replace the folder", &e));
                }
                self.committed = true;
                let _ = std::fs::remove_dir_all(&old);
                return Ok(());
            }
            // The staging path now holds the old set.
            self.committed = true;
            let _ = std::fs::remove_dir_all(&self.staging);
        } else {
            std::fs::rename(&self.staging, &out)
                .map_err(|e| named(&out, "cannot create the folder", &e))?;
            self.committed = true;
        }
        Ok(())
    }

    /// Hard-links the files of `out` that this command does not write into the staging folder,
    /// and recreates its folders there the same way, so that they survive the replacement.
    fn carry_foreign(&self) -> std::io::Result<()> {
        for entry in
            std::fs::read_dir(&self.out).map_err(|e| named(&self.out, "cannot read", &e))?
        {
            let entry = entry.map_err(|e| named(&self.out, "cannot read", &e))?;
            let n = entry.file_name().to_string_lossy().into_owned();
            if self.owned.contains(&n) || is_temp_file(&n) {
                continue;
            }
            let target = self.staging.join(entry.file_name());
            if std::fs::symlink_metadata(&target).is_ok() {
                continue;
            }
            link_tree(&entry.path(), &target)?;
        }
        Ok(())
    }
}

/// Recreates `from` at `to`: files (and special files) hard-linked, folders created and filled
/// the same way, symbolic links copied as links.
fn link_tree(from: &Path, to: &Path) -> std::io::Result<()> {
    let t = std::fs::symlink_metadata(from)
        .map_err(|e| named(from, "cannot read", &e))?
        .file_type();
    if t.is_dir() {
        std::fs::create_dir(to).map_err(|e| named(to, "cannot create the folder", &e))?;
        for entry in std::fs::read_dir(from).map_err(|e| named(from, "cannot read", &e))? {
            let entry = entry.map_err(|e| named(from, "cannot read", &e))?;
            link_tree(&entry.path(), &to.join(entry.file_name()))?;
        }
        Ok(())
    } else if t.is_symlink() {
        copy_symlink(from, to)
    } else {
        std::fs::hard_link(from, to).map_err(|e| named(from, "cannot keep the file", &e))
    }
}

#[cfg(unix)]
fn copy_symlink(from: &Path, to: &Path) -> std::io::Result<()> {
    let target = std::fs::read_link(from).map_err(|e| named(from, "cannot read", &e))?;
    std::os::unix::fs::symlink(target, to).map_err(|e| named(from, "cannot keep the link", &e))
}

#[cfg(not(unix))]
fn copy_symlink(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::hard_link(from, to).map_err(|e| named(from, "cannot keep the file", &e))
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Swaps two folders atomically; `Ok(false)` when this system or file system cannot.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<bool> {
    use rustix::fs::{CWD, RenameFlags, renameat_with};
    match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
        Ok(()) => Ok(true),
        Err(e) if e == rustix::io::Errno::INVAL || e == rustix::io::Errno::NOSYS => Ok(false),
        Err(e) => Err(named(b, "cannot replace the folder", &e.into())),
    }
}

/// Swaps two folders atomically; `Ok(false)` when this system or file system cannot.
#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<bool> {
    Ok(false)
}

/// Removes the staging and replaced folders of `.NAME` in `parent` whose process is gone.
fn clean_stale(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let prefix = format!(".{name}");
    for entry in entries.flatten() {
        let n = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = n.strip_prefix(&prefix) else {
            continue;
        };
        let Some(pid) = rest
            .strip_prefix(STAGING_TAG)
            .or_else(|| rest.strip_prefix(OLD_TAG))
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        let gone = pid == std::process::id() || process_alive(pid) == Some(false);
        if gone && entry.file_type().is_ok_and(|t| t.is_dir()) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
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

    #[test]
    fn several_files_at_once_write_them_all_and_report_the_first_error_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (
            dir.path().join("a.txt"),
            dir.path().join("b.txt"),
            dir.path().join("c.txt"),
        );
        write_atomic_all(&[]).unwrap();
        write_atomic_all(&[(&a, b"one"), (&b, b"two"), (&c, b"three")]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"one");
        assert_eq!(std::fs::read(&b).unwrap(), b"two");
        assert_eq!(std::fs::read(&c).unwrap(), b"three");
        assert_eq!(listing(dir.path()), ["a.txt", "b.txt", "c.txt"]);
        // Two files that cannot be written: the error names the first of them in the list,
        // whichever thread fails first; the file that can be written is.
        let (m1, m2) = (dir.path().join("m1/x.txt"), dir.path().join("m2/y.txt"));
        for _ in 0..20 {
            let err = write_atomic_all(&[(&a, b"four"), (&m1, b"x"), (&m2, b"y")]).unwrap_err();
            assert!(err.to_string().contains("m1/x.txt"), "{err}");
        }
        assert_eq!(std::fs::read(&a).unwrap(), b"four");
        assert_eq!(listing(dir.path()), ["a.txt", "b.txt", "c.txt"]);
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn output_dirs_replace_the_whole_set() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let owned = ["a.txt", "b.txt"];
        // A new folder.
        let o = OutputDir::begin(&out, &owned).unwrap();
        write_atomic(&o.path().join("a.txt"), b"1").unwrap();
        write_atomic(&o.path().join("b.txt"), b"1").unwrap();
        assert!(!out.exists());
        o.commit().unwrap();
        assert_eq!(listing(&out), ["a.txt", "b.txt"]);
        // A second set without b.txt replaces the first; a foreign file stays.
        std::fs::write(out.join("notes.md"), "mine").unwrap();
        let o = OutputDir::begin(&out, &owned).unwrap();
        write_atomic(&o.path().join("a.txt"), b"2").unwrap();
        o.commit().unwrap();
        assert_eq!(listing(&out), ["a.txt", "notes.md"]);
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"2");
        assert_eq!(listing(dir.path()), ["out"]);
        // Dropped without commit: nothing changes and nothing stays.
        let o = OutputDir::begin(&out, &owned).unwrap();
        write_atomic(&o.path().join("a.txt"), b"3").unwrap();
        drop(o);
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"2");
        assert_eq!(listing(dir.path()), ["out"]);
        // A foreign folder is kept with what it holds (links included); a file given as the
        // folder is refused.
        std::fs::create_dir_all(out.join("sub/deeper")).unwrap();
        std::fs::write(out.join("sub/deeper/runs.csv"), "kept").unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink("deeper/runs.csv", out.join("sub/link")).unwrap();
        let o = OutputDir::begin(&out, &owned).unwrap();
        write_atomic(&o.path().join("a.txt"), b"4").unwrap();
        o.commit().unwrap();
        assert_eq!(listing(&out), ["a.txt", "notes.md", "sub"]);
        assert_eq!(
            std::fs::read(out.join("sub/deeper/runs.csv")).unwrap(),
            b"kept"
        );
        #[cfg(unix)]
        assert_eq!(std::fs::read(out.join("sub/link")).unwrap(), b"kept");
        assert_eq!(listing(dir.path()), ["out"]);
        let e = OutputDir::begin(&out.join("a.txt"), &owned).unwrap_err();
        assert!(e.to_string().contains("not a folder"), "{e}");
        // A folder where a file is written, or a file where a folder is, is refused and kept.
        std::fs::remove_file(out.join("a.txt")).unwrap();
        std::fs::create_dir(out.join("a.txt")).unwrap();
        std::fs::write(out.join("a.txt/important"), "keep").unwrap();
        let e = OutputDir::begin(&out, &owned).unwrap_err();
        assert!(
            e.to_string()
                .contains("holds a.txt as a folder, where this command writes a file"),
            "{e}"
        );
        assert_eq!(std::fs::read(out.join("a.txt/important")).unwrap(), b"keep");
        std::fs::write(out.join("plans"), "mine").unwrap();
        let e = OutputDir::begin(&out, &["plans/"]).unwrap_err();
        assert!(e.to_string().contains("holds plans as a file"), "{e}");
        assert_eq!(listing(dir.path()), ["out"]);
        let e = OutputDir::begin(&out.join("notes.md"), &owned).unwrap_err();
        assert!(e.to_string().contains("not a folder"), "{e}");
    }

    #[test]
    fn stale_staging_folders_of_dead_processes_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        // No process has id u32::MAX - 1 (Linux caps ids at 2^22).
        let stale = dir
            .path()
            .join(format!(".out{STAGING_TAG}{}", u32::MAX - 1));
        std::fs::create_dir(&stale).unwrap();
        std::fs::write(stale.join("a.txt"), "x").unwrap();
        let o = OutputDir::begin(&out, &["a.txt"]).unwrap();
        o.commit().unwrap();
        if process_alive(1).is_some() {
            assert_eq!(listing(dir.path()), ["out"]);
        }
    }
}
