//! The HER convention of `ReplayBuffer::sample`, pinned (docs/ddpg-her.md).

mod common;

use common::{EqualityReward, binomial_tolerance, episode, goal_index, row_origin};
use herd_buffers::{BufferError, GoalStrategy, HerConfig, ReplayBuffer};
use herd_core::{Batch, Episode};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const HORIZON: usize = 10;

fn buffer_of(episodes: usize) -> ReplayBuffer {
    let mut buffer = ReplayBuffer::new(10_000, common::OBS_DIM, 1, 1).unwrap();
    for id in 0..episodes {
        buffer.store_episode(episode(id, HORIZON, false)).unwrap();
    }
    buffer
}

fn sample(buffer: &ReplayBuffer, her: HerConfig, rows: usize, seed: u64) -> Batch {
    let reward = EqualityReward::default();
    let mut batch = buffer.new_batch(rows);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    buffer
        .sample(&mut rng, rows, &her, Some(&reward), false, &mut batch)
        .unwrap();
    assert_eq!(
        reward.calls(),
        1,
        "rewards are recomputed in one batched call"
    );
    assert_eq!(reward.rows(), rows);
    batch
}

#[test]
fn future_goal_is_a_later_achieved_goal() {
    let batch = sample(&buffer_of(4), HerConfig::future(4.0), 4000, 1);
    let mut saw_next = false;
    let mut saw_last = false;
    for i in 0..batch.len() {
        let (_, t) = row_origin(&batch, i);
        if let Some(t_goal) = goal_index(&batch, i) {
            assert!(
                t_goal > t && t_goal <= HORIZON,
                "row {i}: t = {t}, goal index {t_goal}"
            );
            saw_next |= t_goal == t + 1;
            saw_last |= t_goal == HORIZON && t + 1 < HORIZON;
        }
    }
    assert!(saw_next && saw_last, "both ends of t+1..=T are drawn");
}

#[test]
fn final_goal_is_the_last_achieved_goal() {
    let her = HerConfig {
        strategy: GoalStrategy::Final,
        ..HerConfig::future(4.0)
    };
    let batch = sample(&buffer_of(3), her, 2000, 2);
    let relabelled = (0..batch.len())
        .filter_map(|i| goal_index(&batch, i))
        .collect::<Vec<_>>();
    assert!(!relabelled.is_empty());
    assert!(relabelled.iter().all(|&t_goal| t_goal == HORIZON));
}

#[test]
fn episode_goal_is_any_achieved_goal_after_the_start() {
    let her = HerConfig {
        strategy: GoalStrategy::Episode,
        ..HerConfig::future(4.0)
    };
    let batch = sample(&buffer_of(3), her, 4000, 3);
    let mut saw_earlier = false;
    for i in 0..batch.len() {
        let (_, t) = row_origin(&batch, i);
        if let Some(t_goal) = goal_index(&batch, i) {
            assert!((1..=HORIZON).contains(&t_goal), "goal index {t_goal}");
            saw_earlier |= t_goal <= t;
        }
    }
    assert!(saw_earlier, "`episode` also draws goals from before t");
}

#[test]
fn none_keeps_every_goal_and_reward() {
    let batch = sample(&buffer_of(3), HerConfig::none(), 1000, 4);
    assert!((0..batch.len()).all(|i| goal_index(&batch, i).is_none()));
    assert!(batch.rewards.iter().all(|&r| r == -1.0));
    // k = 0 with `future` is the same as no relabelling.
    let batch = sample(&buffer_of(3), HerConfig::future(0.0), 1000, 4);
    assert!((0..batch.len()).all(|i| goal_index(&batch, i).is_none()));
}

#[test]
fn relabel_fraction_matches_future_p() {
    let rows = 20_000;
    for replay_k in [4.0f32, 1.0] {
        let her = HerConfig::future(replay_k);
        let batch = sample(&buffer_of(5), her, rows, 5);
        let relabelled = (0..rows)
            .filter(|&i| goal_index(&batch, i).is_some())
            .count();
        let p = her.future_p() as f64;
        let expected = rows as f64 * p;
        let tolerance = binomial_tolerance(rows, p);
        assert!(
            (relabelled as f64 - expected).abs() < tolerance,
            "k = {replay_k}: {relabelled} relabelled, expected {expected} ± {tolerance}"
        );
    }
}

#[test]
fn rewards_are_recomputed_for_the_new_goal() {
    let batch = sample(&buffer_of(4), HerConfig::future(4.0), 4000, 6);
    let mut successes = 0;
    for i in 0..batch.len() {
        let (_, t) = row_origin(&batch, i);
        let expected = match goal_index(&batch, i) {
            // The transition t achieves achieved_goal[t + 1]: reward 0 exactly when that is the goal.
            Some(t_goal) if t_goal == t + 1 => 0.0,
            // Non-relabelled rows: the recomputed reward equals the stored one.
            _ => -1.0,
        };
        assert_eq!(batch.rewards[i], expected, "row {i}");
        successes += usize::from(expected == 0.0);
    }
    assert!(successes > 0);
}

#[test]
fn tasks_without_goals_keep_stored_rewards_and_never_call_the_reward() {
    let mut buffer = ReplayBuffer::new(1000, 3, 0, 1).unwrap();
    let mut pendulum_like = Episode {
        observation_dim: 3,
        goal_dim: 0,
        action_dim: 1,
        ..Default::default()
    };
    for t in 0..=20 {
        pendulum_like
            .observations
            .extend_from_slice(&[t as f32, 0.0, 1.0]);
        if t < 20 {
            pendulum_like.actions.push(0.5);
            pendulum_like.rewards.push(-(t as f32));
            pendulum_like.terminated.push(false);
            pendulum_like.is_success.push(false);
        }
    }
    pendulum_like.truncated = true;
    buffer.store_episode(pendulum_like).unwrap();
    let reward = EqualityReward::default();
    let mut batch = buffer.new_batch(100);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    buffer
        .sample(
            &mut rng,
            100,
            &HerConfig::future(4.0),
            Some(&reward),
            false,
            &mut batch,
        )
        .unwrap();
    assert_eq!(reward.calls(), 0);
    for i in 0..batch.len() {
        assert_eq!(batch.rewards[i], -batch.observation(i)[0]);
    }
    // And without any reward object.
    buffer
        .sample(
            &mut rng,
            10,
            &HerConfig::future(4.0),
            None,
            false,
            &mut batch,
        )
        .unwrap();
    assert_eq!(batch.len(), 110);
}

#[test]
fn goal_task_relabelling_without_reward_is_an_error() {
    let buffer = buffer_of(1);
    let mut batch = buffer.new_batch(8);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let result = buffer.sample(
        &mut rng,
        8,
        &HerConfig::future(4.0),
        None,
        false,
        &mut batch,
    );
    assert!(
        matches!(result, Err(BufferError::MissingGoalReward { .. })),
        "{result:?}"
    );
    // Without relabelling the stored rewards serve.
    buffer
        .sample(&mut rng, 8, &HerConfig::none(), None, false, &mut batch)
        .unwrap();
    assert!(batch.rewards.iter().all(|&r| r == -1.0));
}

#[test]
fn only_episodes_whose_object_moved_are_relabelled() {
    let mut buffer = ReplayBuffer::new(1000, common::OBS_DIM, 1, 1).unwrap();
    // Episode 0 moves its achieved goal by 10 units; episode 1 keeps it still.
    buffer.store_episode(episode(0, HORIZON, false)).unwrap();
    let mut still = episode(1, HORIZON, false);
    still
        .achieved_goals
        .iter_mut()
        .for_each(|g| *g = common::achieved(1, 0));
    buffer.store_episode(still).unwrap();
    let her = HerConfig {
        relabel_only_if_object_moved: Some(0.5),
        ..HerConfig::future(4.0)
    };
    let batch = sample(&buffer, her, 2000, 9);
    let mut moved_relabelled = 0;
    for i in 0..batch.len() {
        let (id, _) = row_origin(&batch, i);
        let relabelled = goal_index(&batch, i).is_some();
        if id == 1 {
            assert!(!relabelled, "row {i} of the still episode was relabelled");
        } else {
            moved_relabelled += usize::from(relabelled);
        }
    }
    assert!(moved_relabelled > 0);
}

#[test]
fn same_seed_gives_the_same_batch() {
    let buffer = buffer_of(6);
    let first = sample(&buffer, HerConfig::future(4.0), 512, 10);
    let again = sample(&buffer, HerConfig::future(4.0), 512, 10);
    let other = sample(&buffer, HerConfig::future(4.0), 512, 11);
    assert_eq!(first, again);
    assert_ne!(first, other);
    // A clone of the buffer samples the same too.
    assert_eq!(
        sample(&buffer.clone(), HerConfig::future(4.0), 512, 10),
        first
    );
}

#[test]
fn invalid_her_config_is_refused() {
    let buffer = buffer_of(1);
    let mut batch = buffer.new_batch(4);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let reward = EqualityReward::default();
    let result = buffer.sample(
        &mut rng,
        4,
        &HerConfig::future(-2.0),
        Some(&reward),
        false,
        &mut batch,
    );
    assert!(matches!(
        result,
        Err(BufferError::InvalidConfig {
            field: "replay_k",
            ..
        })
    ));
}
