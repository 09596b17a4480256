//! The full state of an `ArmEnv`, restored bit for bit.

use serde::{Deserialize, Serialize};

use crate::env::TaskState;
use crate::{SimError, Task};

/// The full state of an [`crate::ArmEnv`]: the rapier world (bincode) and the task state
/// (goal, step count, controller commands, random generator, last observation).
///
/// Restoring it and stepping is bit-identical to stepping the original. It is also how a
/// state of a demonstration is reloaded for resets to demo states: keep the snapshot of the
/// demo step, `restore` it, then `set_desired_goal` if the goal should change.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub(crate) task: Task,
    pub(crate) physics: Vec<u8>,
    pub(crate) state: TaskState,
}

impl Snapshot {
    /// The task of the environment the snapshot was taken from.
    pub fn task(&self) -> Task {
        self.task
    }

    /// Steps taken in the episode at the time of the snapshot.
    pub fn elapsed_steps(&self) -> usize {
        self.state.steps
    }

    /// Encodes the snapshot (bincode).
    pub fn to_bytes(&self) -> Vec<u8> {
        bincode::serialize(self).expect("snapshot serialises")
    }

    /// Decodes a snapshot made by [`Snapshot::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Snapshot, SimError> {
        bincode::deserialize(bytes).map_err(|e| SimError::Snapshot(format!("cannot decode: {e}")))
    }
}
