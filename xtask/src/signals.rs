//! Ctrl-C and SIGTERM: the first raises the stop flag the trainer checks after every cycle;
//! a second exits at once with status 130, removing this process's temporary files in the run
//! directory being written (its last complete files and state stay, they are written
//! atomically).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The run directory whose temporary files a second signal removes.
static RUN_DIR: Mutex<Option<PathBuf>> = Mutex::new(None);

/// Names the run directory being written.
pub fn watch_run_dir(dir: &std::path::Path) {
    if let Ok(mut guard) = RUN_DIR.lock() {
        *guard = Some(dir.to_path_buf());
    }
}

fn remove_temporary_files() {
    let Ok(guard) = RUN_DIR.try_lock() else {
        return;
    };
    let Some(dir) = guard.as_ref() else {
        return;
    };
    if let Ok(entries) = std::fs::read_dir(dir) {
        for entry in entries.flatten() {
            if herd_record::temp::is_own_temporary(&entry.file_name().to_string_lossy()) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Installs the handler and returns the stop flag. Without a handler (it could not be
/// installed) the flag simply never rises and signals end the process as usual.
pub fn install() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let result = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            remove_temporary_files();
            std::process::exit(130);
        }
        crate::output::eprint(
            "stopping after the current cycle (press Ctrl-C again to exit at once)",
        );
    });
    if let Err(e) = result {
        crate::output::eprint(format_args!("warning: no Ctrl-C handler: {e}"));
    }
    stop
}
