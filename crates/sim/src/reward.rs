//! The batched goal-distance reward of the arm tasks (docs/fetch-tasks.md).

use herd_core::{GoalReward, RewardKind};

/// The goal reward of the arm tasks: goals are `points` 3-d positions (1 for Reach, Push, Slide
/// and PickAndPlace, one per block for Stack), compared point by point.
///
/// Sparse: `-1` unless every point is within `threshold` (`-(d > threshold)` of docs/fetch-tasks.md
/// for one point), else `0`. Dense: `-sum_i d_i` (`-d` for one point). Step: minus the
/// fraction of points farther than `threshold` (the sparse reward for one point). Success:
/// every `d_i < threshold`. With `alignment`, the sparse and step rewards also count a point
/// after the first as off while its horizontal (x, y) distance from the point before it (the
/// block beneath, in tower order) exceeds `alignment`; success and the dense reward ignore it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalDistance {
    /// Number of 3-D points in a goal (1 for the Fetch tasks, one per block when stacking); a
    /// goal has `3 * points` values.
    pub points: usize,
    /// Success distance per point, metres (0.05 for the Fetch tasks).
    pub threshold: f32,
    /// Sparse or dense reward.
    pub kind: RewardKind,
    /// Stacking: horizontal distance, metres, within which a point must also lie of the point
    /// before it to count as placed in the sparse and step rewards (`None`: no such term).
    pub alignment: Option<f32>,
}

impl GoalDistance {
    fn distances<'a>(
        &self,
        achieved: &'a [f32],
        desired: &'a [f32],
    ) -> impl Iterator<Item = f32> + 'a {
        achieved
            .chunks_exact(3)
            .zip(desired.chunks_exact(3))
            .map(|(a, d)| {
                let dx = a[0] - d[0];
                let dy = a[1] - d[1];
                let dz = a[2] - d[2];
                (dx * dx + dy * dy + dz * dz).sqrt()
            })
    }

    /// Whether each point of one row counts as not placed in the sparse and step rewards:
    /// farther than `threshold` from its goal or, with `alignment`, off the point before it.
    fn points_off<'a>(
        &self,
        achieved: &'a [f32],
        desired: &'a [f32],
    ) -> impl Iterator<Item = bool> + 'a {
        let (threshold, alignment) = (self.threshold, self.alignment);
        self.distances(achieved, desired)
            .enumerate()
            .map(move |(i, d)| {
                d > threshold
                    || match alignment {
                        Some(r) if i > 0 => {
                            let dx = achieved[3 * i] - achieved[3 * (i - 1)];
                            let dy = achieved[3 * i + 1] - achieved[3 * (i - 1) + 1];
                            (dx * dx + dy * dy).sqrt() > r
                        }
                        _ => false,
                    }
            })
    }

    /// The first point of one row the step reward counts as not placed (farther than
    /// `threshold` from its goal, or off the point before it with `alignment`), `None` when
    /// every point is placed.
    pub fn first_point_off(&self, achieved: &[f32], desired: &[f32]) -> Option<usize> {
        self.points_off(achieved, desired).position(|off| off)
    }

    /// Reward of one row.
    pub fn reward(&self, achieved: &[f32], desired: &[f32]) -> f32 {
        match self.kind {
            RewardKind::Sparse => {
                if self.points_off(achieved, desired).any(|off| off) {
                    -1.0
                } else {
                    0.0
                }
            }
            RewardKind::Dense => -self.distances(achieved, desired).sum::<f32>(),
            RewardKind::Step => {
                let off = self
                    .points_off(achieved, desired)
                    .filter(|&off| off)
                    .count();
                -(off as f32) / self.points as f32
            }
        }
    }
}

impl GoalReward for GoalDistance {
    fn goal_dim(&self) -> usize {
        3 * self.points
    }

    fn compute_reward(&self, achieved: &[f32], desired: &[f32], rewards: &mut [f32]) {
        let width = self.goal_dim();
        assert_eq!(
            achieved.len(),
            rewards.len() * width,
            "achieved rows do not match rewards"
        );
        assert_eq!(
            desired.len(),
            rewards.len() * width,
            "desired rows do not match rewards"
        );
        for ((a, d), r) in achieved
            .chunks_exact(width)
            .zip(desired.chunks_exact(width))
            .zip(rewards.iter_mut())
        {
            *r = self.reward(a, d);
        }
    }

    fn is_success(&self, achieved: &[f32], desired: &[f32]) -> bool {
        self.distances(achieved, desired)
            .all(|d| d < self.threshold)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_point_off_is_the_first_block_the_step_reward_counts_off() {
        let r = GoalDistance {
            points: 3,
            threshold: 0.05,
            kind: RewardKind::Step,
            alignment: None,
        };
        let goal = [0.0; 9];
        let at = |d: [f32; 3]| [0.0, 0.0, d[0], 0.0, 0.0, d[1], 0.0, 0.0, d[2]];
        assert_eq!(r.first_point_off(&at([0.01, 0.2, 0.3]), &goal), Some(1));
        assert_eq!(r.first_point_off(&at([0.2, 0.0, 0.0]), &goal), Some(0));
        assert_eq!(r.first_point_off(&at([0.01, 0.02, 0.03]), &goal), None);
        assert_eq!(r.reward(&at([0.01, 0.2, 0.3]), &goal), -2.0 / 3.0);
    }

    #[test]
    fn batched_multi_block_rewards() {
        let sparse = GoalDistance {
            points: 2,
            threshold: 0.05,
            kind: RewardKind::Sparse,
            alignment: None,
        };
        let dense = GoalDistance {
            kind: RewardKind::Dense,
            ..sparse
        };
        // Row 0: both blocks on target; row 1: the second block 0.1 away; row 2: both 0.03 away.
        let desired = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0].repeat(3);
        let achieved = [
            [0.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            [0.0, 0.0, 0.0, 1.1, 1.0, 1.0],
            [0.03, 0.0, 0.0, 1.0, 1.03, 1.0],
        ]
        .concat();
        let mut rewards = [9.0; 3];
        sparse.compute_reward(&achieved, &desired, &mut rewards);
        assert_eq!(rewards, [0.0, -1.0, 0.0]);
        dense.compute_reward(&achieved, &desired, &mut rewards);
        assert!(
            (rewards[1] + 0.1).abs() < 1e-6 && (rewards[2] + 0.06).abs() < 1e-6,
            "{rewards:?}"
        );
        let step = GoalDistance {
            kind: RewardKind::Step,
            ..sparse
        };
        let far = [[0.1, 0.0, 0.0, 1.2, 1.0, 1.0]].concat();
        let all = [achieved.clone(), far].concat();
        let mut rewards = [9.0; 4];
        step.compute_reward(
            &all,
            &[desired.clone(), desired[..6].to_vec()].concat(),
            &mut rewards,
        );
        assert_eq!(rewards, [0.0, -0.5, 0.0, -1.0]);
        let one = GoalDistance { points: 1, ..step };
        let one_sparse = GoalDistance {
            points: 1,
            ..sparse
        };
        for (a, d) in [
            ([0.0f32, 0.0, 0.0], [0.0f32, 0.0, 0.04]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, 0.06]),
        ] {
            assert_eq!(one.reward(&a, &d), one_sparse.reward(&a, &d));
        }
        assert!(sparse.is_success(&achieved[12..], &desired[12..]));
        assert!(!sparse.is_success(&achieved[6..12], &desired[6..12]));
    }

    #[test]
    fn alignment_counts_a_block_off_the_one_beneath_as_not_placed_without_changing_success() {
        // Block 0 at its goal; block 1 3 cm from its goal and 3 cm (in x) off block 0's centre.
        let goal = [0.0, 0.0, 0.0, 0.0, 0.0, 0.05];
        let off_centre = [0.0, 0.0, 0.0, 0.03, 0.0, 0.05];
        let centred = [0.01, 0.0, 0.0, 0.015, 0.0, 0.05];
        let sparse = GoalDistance {
            points: 2,
            threshold: 0.05,
            kind: RewardKind::Sparse,
            alignment: None,
        };
        assert_eq!(sparse.reward(&off_centre, &goal), 0.0);
        let aligned = GoalDistance {
            alignment: Some(0.02),
            ..sparse
        };
        assert_eq!(aligned.reward(&off_centre, &goal), -1.0);
        assert_eq!(aligned.first_point_off(&off_centre, &goal), Some(1));
        // 0.5 cm off block 0 (which is 1 cm off its own goal): placed.
        assert_eq!(aligned.reward(&centred, &goal), 0.0);
        assert_eq!(aligned.first_point_off(&centred, &goal), None);
        // The height does not count, only x and y.
        let high = [0.0, 0.0, 0.0, 0.0, 0.0, 0.09];
        assert_eq!(aligned.reward(&high, &goal), 0.0);
        // Success is the task's: every block within the threshold of its goal.
        assert!(aligned.is_success(&off_centre, &goal));
        let step = GoalDistance {
            kind: RewardKind::Step,
            ..aligned
        };
        let mut rewards = [9.0; 2];
        step.compute_reward(
            &[off_centre, centred].concat(),
            &[goal, goal].concat(),
            &mut rewards,
        );
        assert_eq!(rewards, [-0.5, 0.0]);
        // The first block has nothing beneath it: only its goal distance counts.
        let one = GoalDistance {
            points: 1,
            ..aligned
        };
        assert_eq!(one.reward(&[0.04, 0.0, 0.0], &[0.0, 0.0, 0.0]), 0.0);
    }
}
