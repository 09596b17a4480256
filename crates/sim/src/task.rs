//! The arm tasks and their Fetch goal-sampling parameters (docs/fetch-tasks.md).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::SimError;

/// The manipulation tasks, named in snake_case (`reach`, `push`, `slide`, `pick_place`,
/// `stack`) in configs and on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// Move the tool centre point to a goal in the air (10-d observation, no object).
    Reach,
    /// Push a block to a goal on the table; fingers stay closed.
    Push,
    /// Strike a low-friction puck so that it slides to a goal out of reach; fingers stay closed.
    Slide,
    /// Pick a block and carry it to a goal on the table or in the air.
    #[default]
    PickPlace,
    /// Stack `n_blocks` blocks into a tower at a goal spot (Nair et al. 2018).
    Stack,
}

impl Task {
    /// Every task, in the order of the `Task` variants.
    pub const ALL: [Task; 5] = [
        Task::Reach,
        Task::Push,
        Task::Slide,
        Task::PickPlace,
        Task::Stack,
    ];

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            Task::Reach => "reach",
            Task::Push => "push",
            Task::Slide => "slide",
            Task::PickPlace => "pick_place",
            Task::Stack => "stack",
        }
    }

    /// Whether the fingers are held closed whatever the gripper action (as in Fetch).
    pub fn fingers_locked(self) -> bool {
        matches!(self, Task::Reach | Task::Push | Task::Slide)
    }

    /// Whether the task has objects on the table.
    pub fn has_objects(self) -> bool {
        self != Task::Reach
    }

    /// The goal-sampling parameters of Fetch (docs/fetch-tasks.md) for this task.
    pub fn params(self) -> TaskParams {
        match self {
            Task::Reach => TaskParams {
                gripper_extra_height: 0.2,
                target_in_the_air: true,
                target_offset: [0.0; 3],
                obj_range: 0.15,
                target_range: 0.15,
            },
            Task::Push => TaskParams {
                gripper_extra_height: 0.0,
                target_in_the_air: false,
                target_offset: [0.0; 3],
                obj_range: 0.15,
                target_range: 0.15,
            },
            Task::Slide => TaskParams {
                gripper_extra_height: -0.02,
                target_in_the_air: false,
                target_offset: [0.4, 0.0, 0.0],
                obj_range: 0.1,
                target_range: 0.3,
            },
            Task::PickPlace | Task::Stack => TaskParams {
                gripper_extra_height: 0.2,
                target_in_the_air: self == Task::PickPlace,
                target_offset: [0.0; 3],
                obj_range: 0.15,
                target_range: 0.15,
            },
        }
    }
}

impl fmt::Display for Task {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Task {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Task::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| SimError::UnknownTask(s.to_string()))
    }
}

/// Goal and object sampling parameters of a task (Gymnasium-Robotics Fetch names, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskParams {
    /// Height added to the base tool height at reset.
    pub gripper_extra_height: f64,
    /// Whether half of the goals are lifted by U(0, 0.45) m.
    pub target_in_the_air: bool,
    /// Added to every goal.
    pub target_offset: [f64; 3],
    /// Objects start at the tool xy + U(±obj_range).
    pub obj_range: f64,
    /// Goals are the initial tool position + U(±target_range).
    pub target_range: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for task in Task::ALL {
            assert_eq!(task.name().parse::<Task>().unwrap(), task);
        }
        assert!("pickandplace".parse::<Task>().is_err());
    }
}
