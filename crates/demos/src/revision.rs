//! Which version of the scripted demonstrator made a demo file.
//!
//! The demonstrator changes as herd improves it (a Stack block set on the block beneath as it
//! stands, a Slide strike aimed differently, ...), and a demo file made before such a change
//! holds other demonstrations than a file made after it, with the same task, robot, settings
//! and seed. Each task's script therefore carries a revision number, recorded in the files it
//! makes as `generator.revision`; a run that names the settings its demos must have been made
//! with (`[demos.generator]`) refuses a file of another revision (herd-runner). The number is
//! raised with every change of what the script does for that task, and
//! `tests/revision.rs` holds a fingerprint of each task's demos, so that a change which forgets
//! to raise it fails the tests.
//!
//! Revision log (docs/demo-format.md keeps the same list):
//! * 0 — a file without `generator.revision`: made before revisions were recorded (the field
//!   was added on 24 December 2026), by some earlier script.
//! * 1, every task — the script of 24 December 2026: one controller for every task
//!   (docs/arm.md), Slide's closed-loop push, Stack's empty hand crossing a tower above its
//!   top and each block above the first set on the block beneath as it stands.

use herd_sim::Task;

/// The revision of the scripted demonstrator for `task` in this build (see the module docs).
pub const fn demonstrator_revision(task: Task) -> u32 {
    match task {
        Task::Reach | Task::Push | Task::Slide | Task::PickPlace | Task::Stack => 1,
    }
}

/// The revision a file's `generator.revision` metadata value stands for: absent is 0 (made
/// before revisions were recorded); `None` when the value is not a number.
pub fn recorded_revision(value: Option<&str>) -> Option<u32> {
    match value {
        None => Some(0),
        Some(v) => v.trim().parse().ok(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_absent_revision_is_zero_and_garbage_is_refused() {
        assert_eq!(recorded_revision(None), Some(0));
        assert_eq!(recorded_revision(Some("3")), Some(3));
        assert_eq!(recorded_revision(Some("three")), None);
        assert_eq!(recorded_revision(Some("-1")), None);
        assert!(demonstrator_revision(Task::Stack) >= 1);
    }
}
