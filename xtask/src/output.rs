//! What the writing commands check before they write: an existing target is replaced only
//! with `--overwrite`, never when it is not a regular file or is one of the command's own
//! inputs; and printing that survives a closed or full standard output.

use std::io::Write;
use std::path::Path;

use anyhow::{Result, bail};

/// Refuses to write `target` when it exists and `overwrite` is false, when it exists and is
/// not a regular file (a directory, a device node), or when it is the same file as one of
/// `inputs` (by device and inode, so a hard link or another spelling of the path counts).
/// `flag` names the option that gave `target`, e.g. `--out`.
pub fn check_target(target: &Path, flag: &str, overwrite: bool, inputs: &[&Path]) -> Result<()> {
    let Ok(existing) = std::fs::metadata(target) else {
        return Ok(());
    };
    for input in inputs {
        if same_file(target, input) {
            bail!(
                "{flag} {}: this is the input {}; refusing to write over it",
                target.display(),
                input.display()
            );
        }
    }
    if !existing.is_file() {
        bail!(
            "{flag} {}: exists and is not a regular file; refusing to write to it",
            target.display()
        );
    }
    if !overwrite {
        bail!(
            "{flag} {}: the file exists; pass --overwrite to replace it",
            target.display()
        );
    }
    Ok(())
}

/// Whether two paths name the same existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(a), Ok(b)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return a.dev() == b.dev() && a.ino() == b.ino();
        }
        false
    }
    #[cfg(not(unix))]
    {
        match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }
}

/// Prints `text` and a newline to standard output; a write error (a full disk behind a
/// redirection) is an error naming standard output instead of a panic. A closed pipe never
/// gets here: `main` restores the default SIGPIPE action, so the process ends quietly as a
/// Unix tool does.
pub fn print(text: impl std::fmt::Display) -> Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "{text}")
        .and_then(|()| out.flush())
        .map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))
}
