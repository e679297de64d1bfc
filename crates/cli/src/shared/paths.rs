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
    let Ok(out_meta) = std::fs::metadata(out) else {
        return Ok(());
    };
    for &(flag, input) in inputs {
        if let Ok(meta) = std::fs::metadata(input)
            && same_file(&out_meta, &meta, out, input)
        {
            bail!(
                "{out_flag} {}: is the same file as {flag} {} (writing it would replace the \
                 input; choose another output file)",
                out.display(),
                input.display()
            );
        }
    }
    Ok(())
}

#[cfg(unix)]
fn same_file(a: &std::fs::Metadata, b: &std::fs::Metadata, _: &Path, _: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_file(_: &std::fs::Metadata, _: &std::fs::Metadata, a: &Path, b: &Path) -> bool {
    matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
}
