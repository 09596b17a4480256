//! Temporary files of atomic writes, named so that one left behind by a killed process can
//! be recognised and removed later.
//!
//! A write of `dir/NAME` goes to `dir/.NAME.herd-tmp-PID-RAND` (PID: the writing process,
//! RAND: random letters from `tempfile`) and is renamed onto `dir/NAME` when complete. A
//! process killed by SIGKILL cannot remove its temporary file, so the next write of the same
//! target calls [`remove_stale`]: it removes the temporary files of that target whose
//! process no longer exists and which belong to the current user — never a file of a
//! running process, of another user, or of another name.

use std::path::{Path, PathBuf};

/// The part of this process's temporary name for a target named `file_name` before the
/// random letters: `.NAME.herd-tmp-PID-` (a `tempfile::Builder` prefix).
pub fn prefix(file_name: &str) -> String {
    format!(".{file_name}.herd-tmp-{}-", std::process::id())
}

/// Creates this process's temporary file for `target`, beside it: `.NAME.herd-tmp-PID-RAND`
/// (see [`prefix`]), with the permissions of any new file (0o666 less the umask), not the
/// private 0o600 of `tempfile`'s default, since it is renamed onto `target` when complete.
/// It is removed when the returned value is dropped, unless kept or persisted. Call
/// [`remove_stale`] first to clear what killed writers of `target` left.
pub fn create_beside(target: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let file_name = target.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
    })?;
    let prefix = prefix(&file_name.to_string_lossy());
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    builder.tempfile_in(directory(target))
}

/// The pattern of this process's temporary names for `target`
/// (`dir/.NAME.herd-tmp-PID-*`), for error messages about a temporary file not created.
pub fn pattern(target: &Path) -> PathBuf {
    let file_name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    directory(target).join(format!("{}*", prefix(&file_name)))
}

/// The directory a target lives in (`.` for a bare file name).
fn directory(target: &Path) -> &Path {
    match target.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    }
}

/// The target's file name `NAME` when `candidate` is a temporary name
/// (`.NAME.herd-tmp-PID-RAND`) of any process, else `None`.
pub fn temporary_target(candidate: &str) -> Option<&str> {
    let (target, _) = candidate.strip_prefix('.')?.rsplit_once(".herd-tmp-")?;
    writer_pid(candidate, target).map(|_| target)
}

/// Whether `candidate` is a temporary name of this process (for any target).
pub fn is_own_temporary(candidate: &str) -> bool {
    temporary_target(candidate)
        .and_then(|target| writer_pid(candidate, target))
        .is_some_and(|pid| pid == std::process::id())
}

/// The process id in a temporary name of `file_name` (`.NAME.herd-tmp-PID-RAND`), if the
/// name is one.
fn writer_pid(candidate: &str, file_name: &str) -> Option<u32> {
    let rest = candidate
        .strip_prefix('.')?
        .strip_prefix(file_name)?
        .strip_prefix(".herd-tmp-")?;
    let (pid, random) = rest.split_once('-')?;
    if random.is_empty() || !random.bytes().all(|b| b.is_ascii_alphanumeric()) {
        return None;
    }
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether a process with this id exists (or may exist: any answer but "no such process"
/// counts as alive, so a file is never removed on a doubt).
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return true;
        };
        if pid <= 0 {
            return true;
        }
        // SAFETY: signal 0 only checks that `pid` names a process we could signal; nothing
        // is sent and no memory is touched.
        let result = unsafe { libc::kill(pid, 0) };
        if result != 0 {
            return std::io::Error::last_os_error().raw_os_error() != Some(libc::ESRCH);
        }
        // A killed writer whose parent has not reaped it yet still answers signal 0 but can
        // write nothing: a zombie counts as gone (Linux's /proc; elsewhere, alive).
        !zombie(pid)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Whether `pid` is a zombie (exited, not yet reaped), read from `/proc/PID/stat` on Linux.
#[cfg(unix)]
fn zombie(pid: libc::pid_t) -> bool {
    let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
        return false;
    };
    // After the command in parentheses comes the state letter.
    stat.rsplit_once(')')
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .is_some_and(|state| state == "Z" || state == "X")
}

/// Whether the file belongs to the current user.
fn ours(metadata: &std::fs::Metadata) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        // SAFETY: `geteuid` has no preconditions and cannot fail.
        metadata.uid() == unsafe { libc::geteuid() }
    }
    #[cfg(not(unix))]
    {
        let _ = metadata;
        false
    }
}

/// Removes the temporary files that killed writers of `target` left beside it (see the
/// module documentation for which files qualify) and returns them. Errors reading the
/// directory or removing a file are ignored: the stale file then simply stays.
pub fn remove_stale(target: &Path) -> Vec<PathBuf> {
    let Some(file_name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Vec::new();
    };
    let Ok(entries) = std::fs::read_dir(directory(target)) else {
        return Vec::new();
    };
    let own = std::process::id();
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(|n| writer_pid(n, &file_name)) else {
            continue;
        };
        if pid == own || alive(pid) {
            continue;
        }
        let path = entry.path();
        match std::fs::symlink_metadata(&path) {
            Ok(meta) if meta.is_file() && ours(&meta) => {}
            _ => continue,
        }
        if std::fs::remove_file(&path).is_ok() {
            removed.push(path);
        }
    }
    removed.sort();
    removed
}

/// [`remove_stale`], saying on standard error what it removed (a write error there is
/// dropped: the message is informative only).
pub(crate) fn remove_stale_and_say(target: &Path) {
    use std::io::Write;
    for path in remove_stale(target) {
        let _ = writeln!(
            std::io::stderr(),
            "removed {}: a temporary file left by a writer that no longer runs",
            path.display()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_recognised_only_for_their_target() {
        assert_eq!(writer_pid(".d.mcap.herd-tmp-42-aB3x9Z", "d.mcap"), Some(42));
        assert_eq!(writer_pid(".d.mcap.herd-tmp-42-aB3x9Z", "e.mcap"), None);
        assert_eq!(writer_pid(".d.mcap.herd-tmp-42-", "d.mcap"), None);
        assert_eq!(writer_pid(".d.mcap.herd-tmp--abc", "d.mcap"), None);
        assert_eq!(writer_pid(".d.mcap.herd-tmp-4x2-abc", "d.mcap"), None);
        assert_eq!(writer_pid(".d.mcap.herd-tmp-42-ab/c", "d.mcap"), None);
        assert_eq!(writer_pid("d.mcap.herd-tmp-42-abc", "d.mcap"), None);
        assert_eq!(writer_pid(".d.mcap.12345.tmp", "d.mcap"), None);
        let own = prefix("d.mcap");
        assert_eq!(
            writer_pid(&format!("{own}xyz"), "d.mcap"),
            Some(std::process::id())
        );
        assert_eq!(
            temporary_target(".state.herd.herd-tmp-42-aB3"),
            Some("state.herd")
        );
        assert_eq!(temporary_target(".state.herd.herd-tmp-42-"), None);
        assert_eq!(temporary_target("state.herd.tmp"), None);
        assert!(is_own_temporary(&format!("{own}xyz")));
        assert!(!is_own_temporary(".d.mcap.herd-tmp-42-aB3x9Z") || std::process::id() == 42);
    }

    #[test]
    fn only_files_of_dead_writers_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("d.mcap");
        // A process that has exited: its id is free (reuse within this test is unlikely,
        // and would only keep the file, never remove a wrong one).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = dir.path().join(format!(".d.mcap.herd-tmp-{dead}-abc123"));
        let running = dir
            .path()
            .join(format!(".d.mcap.herd-tmp-{}-abc123", std::process::id()));
        let other_target = dir.path().join(format!(".e.mcap.herd-tmp-{dead}-abc123"));
        let unrelated = dir.path().join(format!(".d.mcap.{dead}.tmp"));
        for path in [&stale, &running, &other_target, &unrelated] {
            std::fs::write(path, b"x").unwrap();
        }
        assert_eq!(remove_stale(&target), vec![stale.clone()]);
        assert!(!stale.exists());
        for path in [&running, &other_target, &unrelated] {
            assert!(path.exists(), "{} was removed", path.display());
        }
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn an_exited_unreaped_writer_counts_as_gone() {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        // Not waited for yet: the process is a zombie once it has exited.
        let start = std::time::Instant::now();
        while alive(pid) {
            assert!(
                start.elapsed() < std::time::Duration::from_secs(10),
                "an exited child still counts as alive"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        child.wait().unwrap();
        assert!(alive(std::process::id()));
    }
}
