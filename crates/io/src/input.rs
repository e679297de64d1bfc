//! Reading input files with bounded memory: the one place where the size limits live.
//!
//! Every reader in this crate (and the binary's own readers) goes through [`read_limited`] or
//! [`read_text_limited`]. An input must be a regular file (a symbolic link to one is followed);
//! a device such as `/dev/zero`, a FIFO or a directory is refused before it is opened, and a
//! file larger than its kind's limit is refused before it is read. The limits:
//!
//! | kind | limit | what |
//! |---|---|---|
//! | [`InputKind::MapYaml`] | 1 MiB | a ROS `map_server` YAML |
//! | [`InputKind::Image`] | 256 MiB | a map image (PGM or PNG) |
//! | [`InputKind::Model`] | 1 GiB | a people model JSON |
//! | [`InputKind::Csv`] | 4 GiB | robot logs (poses, tracks) and dataset importer inputs |
//! | [`InputKind::Config`] | 1 MiB | a configuration TOML |
//! | [`InputKind::Tree`] | 64 MiB | an SBT tree JSON or a plan JSON |
//! | [`InputKind::World`] | 64 MiB | the demo world's `truth.json` and `places.json` |

use std::io::{self, Read as _};
use std::path::Path;

const MIB: u64 = 1024 * 1024;

/// What an input file is, which sets its size limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A ROS `map_server` YAML.
    MapYaml,
    /// A map image (PGM or PNG).
    Image,
    /// A people model JSON.
    Model,
    /// Robot logs or dataset importer inputs (CSV and similar text tables).
    Csv,
    /// A configuration TOML.
    Config,
    /// An SBT tree JSON or a plan JSON.
    Tree,
    /// The demo world's truth or places JSON.
    World,
}

impl InputKind {
    /// The largest accepted file, in bytes.
    #[must_use]
    pub const fn limit(self) -> u64 {
        match self {
            Self::MapYaml | Self::Config => MIB,
            Self::Image => 256 * MIB,
            Self::Model => 1024 * MIB,
            Self::Csv => 4096 * MIB,
            Self::Tree | Self::World => 64 * MIB,
        }
    }

    /// A short name for messages.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::MapYaml => "map YAML",
            Self::Image => "map image",
            Self::Model => "model JSON",
            Self::Csv => "CSV log",
            Self::Config => "configuration",
            Self::Tree => "tree JSON",
            Self::World => "world JSON",
        }
    }
}

/// A byte count for messages: `1 MiB`, `4096 MiB`, or bytes below 1 MiB.
fn size_text(bytes: u64) -> String {
    if bytes >= MIB && bytes.is_multiple_of(MIB) {
        format!("{} MiB", bytes / MIB)
    } else {
        format!("{bytes} bytes")
    }
}

fn too_large(kind: InputKind, size: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::FileTooLarge,
        format!(
            "{size} is over the {} limit for a {}",
            size_text(kind.limit()),
            kind.name()
        ),
    )
}

/// Reads a whole input file of the given kind.
///
/// # Errors
/// An [`io::Error`] when the path is not a regular file (kind `InvalidInput`), the file is
/// larger than [`InputKind::limit`] (kind `FileTooLarge`; the message names the limit) or it
/// cannot be read. Callers wrap the error with the file's name.
pub fn read_limited(path: &Path, kind: InputKind) -> io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "a device, FIFO or socket"
        };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("not a regular file ({what}); a {} must be one", kind.name()),
        ));
    }
    let limit = kind.limit();
    if meta.len() > limit {
        return Err(too_large(kind, &size_text(meta.len())));
    }
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    // The file may grow between the check and the read: never read past the limit.
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(kind, "the file"));
    }
    Ok(bytes)
}

/// The most characters of an input value an error message echoes.
pub const EXCERPT_CHARS: usize = 64;

/// An input value for an error message: whole when short, else its first [`EXCERPT_CHARS`]
/// characters and how long it was (a 2 MB field is not echoed whole).
#[must_use]
pub fn excerpt(text: &str) -> String {
    if text.chars().count() <= EXCERPT_CHARS {
        return text.to_string();
    }
    let head: String = text.chars().take(EXCERPT_CHARS).collect();
    format!("{head}… ({} bytes)", text.len())
}

/// Reads a whole UTF-8 input file of the given kind (see [`read_limited`]).
///
/// # Errors
/// As [`read_limited`], and kind `InvalidData` when the file is not UTF-8.
pub fn read_text_limited(path: &Path, kind: InputKind) -> io::Result<String> {
    let mut text = String::from_utf8(read_limited(path, kind)?).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (expected a {}; a binary file, such as a map image given where \
                 its YAML is asked for?)",
                kind.name()
            ),
        )
    })?;
    // A byte-order mark (written by some Windows editors) is not part of the text.
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_devices_directories_and_large_files() {
        let e = read_limited(Path::new("/dev/zero"), InputKind::Model).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput, "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_limited(dir.path(), InputKind::Tree).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        let big = dir.path().join("big.yaml");
        std::fs::write(&big, vec![b'#'; 1024 * 1024 + 1]).unwrap();
        let e = read_limited(&big, InputKind::MapYaml).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert!(e.to_string().contains("1 MiB limit for a map YAML"), "{e}");
        std::fs::write(&big, "ok").unwrap();
        assert_eq!(read_text_limited(&big, InputKind::MapYaml).unwrap(), "ok");
        std::fs::write(&big, "\u{feff}{\"a\": 1}").unwrap();
        assert_eq!(
            read_text_limited(&big, InputKind::Model).unwrap(),
            "{\"a\": 1}"
        );
        std::fs::write(&big, b"P5\n2 1\n255\n\xff\xfe").unwrap();
        let e = read_text_limited(&big, InputKind::MapYaml).unwrap_err();
        assert!(
            e.to_string()
                .contains("not UTF-8 text (expected a map YAML"),
            "{e}"
        );
    }
}
