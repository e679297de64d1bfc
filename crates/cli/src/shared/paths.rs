//! Output paths checked against the inputs before any work.

use std::path::Path;

use anyhow::{Result, bail};

/// Refuses an output file that is one of the command's input files: writing it would replace
/// the input (the tracks, the model, the map) with the output, without a word. `inputs` are
/// (flag or argument name, path); absent inputs and an absent output pass.
///
/// # Errors
/// One message naming both flags and the file.
pub fn check_out_is_not_input(out_flag: &str, out: &Path, inputs: &[(&str, &Path)]) -> Result<()> {
    if let Some(&(flag, input)) = inputs.iter().find(|(_, input)| same_file(out, input)) {
        bail!(
            "{out_flag} {}: is the same file as {flag} {} (writing it would replace the input; \
             choose another output file)",
            out.display(),
            input.display()
        );
    }
    Ok(())
}

/// Whether both paths exist and name one file (the same device and inode on Unix, the same
/// canonical path elsewhere).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        matches!(
            (std::fs::metadata(a), std::fs::metadata(b)),
            (Ok(x), Ok(y)) if x.dev() == y.dev() && x.ino() == y.ino()
        )
    }
    #[cfg(not(unix))]
    {
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}
