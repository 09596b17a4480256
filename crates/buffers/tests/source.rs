//! `BatchSource`: the three batch compositions, and buffer contents saved and restored so that
//! sampling continues exactly.

mod common;

use common::{EqualityReward, episode, goal_index};
use herd_buffers::{
    BatchSource, BufferError, GoalStrategy, HerConfig, IntegratedConfig, IntegratedReplay,
    MixProportions, ReplayBuffer, RingState,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn her() -> HerConfig {
    HerConfig {
        strategy: GoalStrategy::Future,
        replay_k: 4.0,
        relabel_only_if_object_moved: None,
    }
}

fn replay_with(ids: std::ops::Range<usize>) -> ReplayBuffer {
    let mut b = ReplayBuffer::new(1000, common::OBS_DIM, 1, 1).unwrap();
    for id in ids {
        b.store_episode(episode(id, 10, false)).unwrap();
    }
    b
}

#[test]
fn with_demos_puts_the_demo_rows_last_and_flags_them() {
    let reward = EqualityReward::default();
    let demo = replay_with(100..102);
    let source = BatchSource::WithDemos {
        replay: replay_with(0..3),
        demo,
        demo_rows: 3,
        demo_her: None,
    };
    let mut batch = source.new_batch(8);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    source
        .sample_into(&mut rng, 8, &her(), Some(&reward), &mut batch)
        .unwrap();
    assert_eq!(batch.len(), 8);
    assert_eq!(
        batch.is_demo,
        [false, false, false, false, false, true, true, true]
    );
    // Demo rows come from the demo episodes (ids 100, 101), the others from the own replay.
    for i in 0..8 {
        let id = common::row_origin(&batch, i).0;
        assert_eq!(id >= 100, batch.is_demo[i], "row {i} from episode {id}");
    }
    assert_eq!(source.len_transitions(), 30);
    // More demo rows than rows is an error, not a panic.
    let err = source
        .sample_into(&mut rng, 2, &her(), Some(&reward), &mut batch)
        .unwrap_err();
    assert_eq!(
        err,
        BufferError::DemoRows {
            demo_rows: 3,
            rows: 2
        }
    );
}

#[test]
fn demo_rows_keep_their_goals_when_their_relabelling_is_none() {
    let reward = EqualityReward::default();
    let source = |demo_her| BatchSource::WithDemos {
        replay: replay_with(0..3),
        demo: replay_with(100..102),
        demo_rows: 200,
        demo_her,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let relabelled = |source: &BatchSource, rng: &mut ChaCha8Rng| {
        let mut batch = source.new_batch(400);
        source
            .sample_into(rng, 400, &her(), Some(&reward), &mut batch)
            .unwrap();
        let count = |demo: bool| {
            (0..400)
                .filter(|&i| batch.is_demo[i] == demo && goal_index(&batch, i).is_some())
                .count()
        };
        (count(false), count(true))
    };
    // The batch's relabelling (future_p = 0.8) for both parts of the batch ...
    let (own, demo) = relabelled(&source(None), &mut rng);
    let tolerance = common::binomial_tolerance(200, 0.8) as usize;
    assert!(own.abs_diff(160) <= tolerance && demo.abs_diff(160) <= tolerance);
    // ... or none for the demo rows, the own rows as before.
    let (own, demo) = relabelled(&source(Some(HerConfig::none())), &mut rng);
    assert!(own.abs_diff(160) <= tolerance, "{own}");
    assert_eq!(demo, 0);
}

#[test]
fn restored_buffers_sample_exactly_as_the_saved_ones() {
    let reward = EqualityReward::default();
    let config = IntegratedConfig {
        replay_capacity: 500,
        demo_capacity: 100,
        good_capacity: 7,
        best_capacity: 7,
        reward_threshold: -0.5,
    };
    let mut original = IntegratedReplay::new(config, common::OBS_DIM, 1, 1).unwrap();
    original
        .store_demo_episode(episode(100, 10, false))
        .unwrap();
    for id in 0..12 {
        original
            .store_episode(episode(id, 5 + id % 4, id % 3 == 0))
            .unwrap();
    }
    let mut restored = IntegratedReplay::new(config, common::OBS_DIM, 1, 1).unwrap();
    restored
        .store_demo_episode(episode(100, 10, false))
        .unwrap();
    restored
        .import_state(
            original.replay().episodes().cloned().collect(),
            original.good().export_state(),
            original.best().export_state(),
        )
        .unwrap();
    let mix = MixProportions::new(0.5, 0.25, 0.25).unwrap();
    let sample = |buffers: &IntegratedReplay| {
        let source = BatchSource::Integrated {
            replay: Box::new(buffers.clone()),
            mix,
        };
        let mut batch = source.new_batch(64);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        source
            .sample_into(&mut rng, 64, &her(), Some(&reward), &mut batch)
            .unwrap();
        batch
    };
    assert_eq!(sample(&original), sample(&restored));

    // A ring state that does not fit is refused naming the buffer.
    let mut bad = original.best().export_state();
    assert_eq!(bad.rewards.len(), 7, "D_best is full");
    bad.actions.pop();
    let err = restored
        .import_state(Vec::new(), RingState::default(), bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("best") && err.contains("actions"), "{err}");
    // Episodes beyond the capacity are refused.
    let mut small = ReplayBuffer::new(20, common::OBS_DIM, 1, 1).unwrap();
    let err = small
        .import_episodes(replay_with(0..3).episodes().cloned().collect())
        .unwrap_err()
        .to_string();
    assert!(err.contains("exceed the capacity"), "{err}");
}
