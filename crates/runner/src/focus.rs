//! Stack's focus features (`[algo] focus_features = true`, docs/harder-tasks.md): six values
//! appended to every row of the actor's and the critics' input, computed from the row's
//! observation and its goal: the position, relative to the gripper, of the first block (in
//! tower order) that is not within the distance threshold of its goal, and that block's goal
//! relative to the block. When every block is at its goal they describe the top block.
//!
//! herd-sim's Stack-N observation already holds every block's position relative to the
//! gripper, but each block in its own slots, so what a policy learns about grasping block 0
//! does not carry over to block 1. The focus features put the block that matters next in the
//! same six inputs whichever block it is. They depend on the goal, so they are computed after
//! hindsight relabelling, for the goal each row is trained with (and for the desired goal when
//! acting), never stored with the observation.
//!
//! With `[algo] focus_below = true` three more values follow: the focus block's position
//! relative to the centre of the top face of the block beneath it in the tower (block `b`
//! minus block `b - 1` minus one block height straight up), zeros when the focus block is
//! the bottom one. A block released more than half a block's width off that point tips off
//! the tower; the goal point alone does not say so, since it is set by the goal of the block
//! below, not by where that block came to rest.

use herd_core::{EnvSpec, RewardKind};
use herd_sim::GoalDistance;

use crate::RunError;
use crate::config::{AlgoConfig, EnvConfig, TrainConfig};

/// Values the focus features add to each input row.
pub const FOCUS_DIM: usize = 6;

/// Values `focus_below` adds after them.
pub const FOCUS_BELOW_DIM: usize = 3;

/// The focus features of one run: Stack's layout (herd-sim: the gripper position, then block
/// `i`'s position at `3 + 3 i`, which is also the achieved goal; goal `i` at `3 i`) and the
/// task's goal distance, which says when a block is at its goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StackFocus {
    /// Values of the environment's observation row.
    pub observation_dim: usize,
    /// The task's per-block goal distance (one point per block, the success threshold).
    pub goal: GoalDistance,
    /// With `focus_below`: a block's height (twice its half size), the lift from a block's
    /// centre to the centre of the one stacked on it.
    pub below: Option<f32>,
}

impl StackFocus {
    /// The focus features a config asks for (`None` without them), checked against the
    /// environment's `spec`: a Stack environment with goals of `3 N` values.
    pub fn of(config: &TrainConfig, spec: &EnvSpec) -> Result<Option<Self>, RunError> {
        let AlgoConfig::Ddpg {
            focus_features: true,
            focus_below,
            ..
        } = config.algo
        else {
            return Ok(None);
        };
        let EnvConfig::Arm(arm) = &config.env else {
            return Err(RunError::Env(
                "[algo] focus_features needs the arm's stack task".into(),
            ));
        };
        let blocks = arm.object_count();
        if arm.task != herd_sim::Task::Stack
            || spec.goal_dim != 3 * blocks
            || spec.observation_dim < 3 + 3 * blocks
        {
            return Err(RunError::Env(format!(
                "[algo] focus_features needs the stack task (this run's env is `{}`)",
                spec.name
            )));
        }
        Ok(Some(StackFocus {
            observation_dim: spec.observation_dim,
            goal: GoalDistance {
                points: blocks,
                threshold: arm.distance_threshold as f32,
                kind: RewardKind::Step,
                alignment: None,
            },
            below: focus_below.then_some(2.0 * arm.objects.block_half_size as f32),
        }))
    }

    /// Values of an input observation row: the environment's plus [`FOCUS_DIM`] (and
    /// [`FOCUS_BELOW_DIM`] with `focus_below`).
    pub fn input_dim(&self) -> usize {
        self.observation_dim + FOCUS_DIM + self.below.map_or(0, |_| FOCUS_BELOW_DIM)
    }

    /// The block the features describe for one observation row and goal row: the first the
    /// task's step reward counts as not placed, else the top one.
    pub fn block(&self, observation: &[f32], goal: &[f32]) -> usize {
        let blocks = self.goal.points;
        self.goal
            .first_point_off(&observation[3..3 + 3 * blocks], goal)
            .unwrap_or(blocks - 1)
    }

    /// Writes `rows` input rows (each observation row followed by its focus features) into
    /// `out`, which is cleared first; `observations` and `goals` are row-major.
    pub fn extend_rows(
        &self,
        observations: &[f32],
        goals: &[f32],
        rows: usize,
        out: &mut Vec<f32>,
    ) {
        let (od, gd) = (self.observation_dim, 3 * self.goal.points);
        out.clear();
        for r in 0..rows {
            let o = &observations[r * od..(r + 1) * od];
            let g = &goals[r * gd..(r + 1) * gd];
            let b = self.block(o, g);
            out.extend_from_slice(o);
            out.extend((0..3).map(|k| o[3 + 3 * b + k] - o[k]));
            out.extend((0..3).map(|k| g[3 * b + k] - o[3 + 3 * b + k]));
            if let Some(height) = self.below {
                match b.checked_sub(1) {
                    None => out.extend([0.0; FOCUS_BELOW_DIM]),
                    Some(beneath) => {
                        let lift = [0.0, 0.0, height];
                        out.extend(
                            (0..3).map(|k| o[3 + 3 * b + k] - o[3 + 3 * beneath + k] - lift[k]),
                        );
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two blocks: observation = gripper, block 0, block 1 (then one padding value).
    fn focus() -> StackFocus {
        StackFocus {
            observation_dim: 10,
            goal: GoalDistance {
                points: 2,
                threshold: 0.05,
                kind: RewardKind::Step,
                alignment: None,
            },
            below: None,
        }
    }

    #[test]
    fn the_features_follow_the_first_block_not_at_its_goal() {
        let f = focus();
        let obs = [0.5, 0.0, 0.6, 0.4, 0.1, 0.425, 0.6, -0.1, 0.425, 9.0];
        // Block 0 away from its goal: block 0's offsets.
        let goal_far = [0.5, 0.2, 0.425, 0.5, 0.2, 0.475];
        // Block 0 at its goal (3 cm off): block 1's.
        let goal_placed = [0.43, 0.1, 0.425, 0.43, 0.1, 0.475];
        // Both at their goals: the top block's.
        let goal_done = [0.4, 0.1, 0.425, 0.6, -0.1, 0.44];
        let mut out = Vec::new();
        let obs2: Vec<f32> = obs.iter().chain(&obs).chain(&obs).copied().collect();
        let goals: Vec<f32> = goal_far
            .iter()
            .chain(&goal_placed)
            .chain(&goal_done)
            .copied()
            .collect();
        f.extend_rows(&obs2, &goals, 3, &mut out);
        assert_eq!(out.len(), 3 * f.input_dim());
        let row = |r: usize| &out[r * 16..(r + 1) * 16];
        for r in 0..3 {
            assert_eq!(
                &row(r)[..10],
                &obs[..],
                "the observation comes first, unchanged"
            );
        }
        let close = |a: &[f32], b: [f32; 6]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
        assert!(
            close(&row(0)[10..], [-0.1, 0.1, -0.175, 0.1, 0.1, 0.0]),
            "{:?}",
            row(0)
        );
        assert!(
            close(&row(1)[10..], [0.1, -0.1, -0.175, -0.17, 0.2, 0.05]),
            "{:?}",
            row(1)
        );
        assert!(
            close(&row(2)[10..], [0.1, -0.1, -0.175, 0.0, 0.0, 0.015]),
            "{:?}",
            row(2)
        );
    }

    #[test]
    fn a_relabelled_goal_changes_the_features_and_the_observation_does_not() {
        // The same observation with its episode's goal and with a hindsight goal (where the
        // blocks are now): different blocks in focus, so the features cannot be stored with
        // the observation.
        let f = focus();
        let obs = [0.5, 0.0, 0.6, 0.4, 0.1, 0.425, 0.6, -0.1, 0.425, 0.0];
        let desired = [0.5, 0.2, 0.425, 0.5, 0.2, 0.475];
        let hindsight = [0.4, 0.1, 0.425, 0.5, 0.2, 0.475];
        assert_eq!(f.block(&obs, &desired), 0);
        assert_eq!(f.block(&obs, &hindsight), 1);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        f.extend_rows(&obs, &desired, 1, &mut a);
        f.extend_rows(&obs, &hindsight, 1, &mut b);
        assert_eq!(a[..10], b[..10]);
        assert_ne!(a[10..], b[10..]);
    }

    #[test]
    fn below_adds_the_focus_blocks_offset_from_the_top_of_the_block_beneath() {
        let f = StackFocus {
            below: Some(0.05),
            ..focus()
        };
        assert_eq!(f.input_dim(), 10 + FOCUS_DIM + FOCUS_BELOW_DIM);
        // Block 1 resting 2 cm off block 0's centre in x, 1 cm too high.
        let obs = [0.5, 0.0, 0.6, 0.4, 0.1, 0.425, 0.42, 0.1, 0.485, 9.0];
        // Block 0 placed: block 1 in focus.
        let on_top = [0.41, 0.1, 0.425, 0.41, 0.1, 0.475];
        // Block 0 off its goal: block 0 in focus, zeros.
        let away = [0.5, 0.2, 0.425, 0.5, 0.2, 0.475];
        let goals: Vec<f32> = on_top.iter().chain(&away).copied().collect();
        let obs2: Vec<f32> = obs.iter().chain(&obs).copied().collect();
        let mut out = Vec::new();
        f.extend_rows(&obs2, &goals, 2, &mut out);
        let w = f.input_dim();
        assert_eq!(out.len(), 2 * w);
        let close = |a: &[f32], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
        assert!(close(&out[16..19], [0.02, 0.0, 0.01]), "{:?}", &out[..w]);
        assert_eq!(out[w + 16..2 * w], [0.0; 3]);
        // The six focus values are those without `below`.
        let mut plain = Vec::new();
        focus().extend_rows(&obs2, &goals, 2, &mut plain);
        assert_eq!(out[..16], plain[..16]);
        assert_eq!(out[w..w + 16], plain[16..32]);
    }
}
