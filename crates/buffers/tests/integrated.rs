//! Zuo et al.'s integrated replay: D_good by threshold, D_best per episode, switch rule,
//! mixing proportions.

mod common;

use common::{EqualityReward, episode, row_origin};
use herd_buffers::{
    BufferError, GoodSource, HerConfig, IntegratedConfig, IntegratedReplay, MixProportions,
};
use herd_core::Episode;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// An episode `id` whose step t has reward `rewards[t]`.
fn with_rewards(id: usize, rewards: &[f32]) -> Episode {
    let mut e = episode(id, rewards.len(), false);
    e.rewards.copy_from_slice(rewards);
    e
}

fn integrated(threshold: f32) -> IntegratedReplay {
    let config = IntegratedConfig {
        replay_capacity: 1000,
        demo_capacity: 1000,
        good_capacity: 100,
        best_capacity: 100,
        reward_threshold: threshold,
    };
    IntegratedReplay::new(config, common::OBS_DIM, 1, 1).unwrap()
}

#[test]
fn best_replaces_good_until_good_holds_more() {
    let mut replay = integrated(0.5);
    // No transition above r_th: D_good empty, D_best holds step 2 (the maximum, first of ties).
    replay
        .store_episode(with_rewards(0, &[0.1, 0.2, 0.4, 0.4, 0.0]))
        .unwrap();
    assert_eq!(
        (
            replay.good().len_transitions(),
            replay.best().len_transitions()
        ),
        (0, 1)
    );
    assert_eq!(replay.good_source(), GoodSource::Best);
    let mut batch = replay.replay().new_batch(32);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    replay
        .best()
        .sample(&mut rng, 32, false, &mut batch)
        .unwrap();
    assert!((0..32).all(|i| row_origin(&batch, i) == (0, 2) && batch.rewards[i] == 0.4));

    // Two good transitions, two best: still equal, still D_best.
    replay
        .store_episode(with_rewards(1, &[0.9, 0.0, 0.8, 0.0]))
        .unwrap();
    assert_eq!(
        (
            replay.good().len_transitions(),
            replay.best().len_transitions()
        ),
        (2, 2)
    );
    assert_eq!(replay.good_source(), GoodSource::Best);
    // Three more good, one more best: 5 > 3 switches to D_good.
    replay
        .store_episode(with_rewards(2, &[0.6, 0.7, 1.0]))
        .unwrap();
    assert_eq!(
        (
            replay.good().len_transitions(),
            replay.best().len_transitions()
        ),
        (5, 3)
    );
    assert_eq!(replay.good_source(), GoodSource::Good);
    assert_eq!(replay.replay().len_transitions(), 12);

    batch.clear();
    let mix = MixProportions::new(0.0, 0.0, 1.0).unwrap();
    let rows = replay
        .sample_mixed(&mut rng, 64, &mix, &HerConfig::none(), None, &mut batch)
        .unwrap();
    assert_eq!(rows.good_source, GoodSource::Good);
    assert!(
        batch.rewards.iter().all(|&r| r > 0.5),
        "good rows are above r_th"
    );
    assert_eq!(batch.demo_rows(), 0);
}

#[test]
fn mixed_batches_have_the_requested_rows() {
    let mut replay = integrated(-0.5);
    for id in 0..4 {
        replay
            .store_episode(with_rewards(id, &[-1.0, 0.0, -1.0, 0.0, -1.0]))
            .unwrap();
        replay
            .store_demo_episode(episode(100 + id, 6, false))
            .unwrap();
    }
    assert_eq!(replay.demo().len_episodes(), 4);
    let mix = MixProportions::new(0.5, 0.25, 0.25).unwrap();
    let reward = EqualityReward::default();
    let mut batch = replay.replay().new_batch(256);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let rows = replay
        .sample_mixed(
            &mut rng,
            256,
            &mix,
            &HerConfig::future(4.0),
            Some(&reward),
            &mut batch,
        )
        .unwrap();
    assert_eq!((rows.replay, rows.demo, rows.good), (128, 64, 64));
    assert_eq!(batch.len(), 256);
    assert_eq!(batch.demo_rows(), 64);
    for i in 0..256 {
        let (id, _) = row_origin(&batch, i);
        match i {
            0..128 => assert!(id < 4 && !batch.is_demo[i]),
            128..192 => assert!(id >= 100 && batch.is_demo[i]),
            _ => assert!(id < 4 && batch.rewards[i] == 0.0 && !batch.is_demo[i]),
        }
    }
    // Same seed, same batch.
    let mut again = replay.replay().new_batch(256);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    replay
        .sample_mixed(
            &mut rng,
            256,
            &mix,
            &HerConfig::future(4.0),
            Some(&reward),
            &mut again,
        )
        .unwrap();
    assert_eq!(batch, again);
}

#[test]
fn row_counts_round_by_largest_remainder() {
    let third = 1.0 / 3.0;
    let mix = MixProportions::new(third, third, third).unwrap();
    assert_eq!(mix.row_counts(10), [4, 3, 3]);
    assert_eq!(mix.row_counts(2), [1, 1, 0]);
    let mix = MixProportions::new(0.875, 0.125, 0.0).unwrap();
    assert_eq!(mix.row_counts(1024), [896, 128, 0]);
    assert_eq!(mix.row_counts(7), [6, 1, 0]);
    assert_eq!(
        MixProportions::new(0.0, 0.0, 1.0).unwrap().row_counts(5),
        [0, 0, 5]
    );
    for (a, b) in [(0.1f32, 0.3f32), (0.05, 0.9), (0.6, 0.2), (0.33, 0.33)] {
        let mix = MixProportions::new(1.0 - a - b, a, b).unwrap();
        for rows in [1, 3, 17, 255, 256, 1000] {
            let counts = mix.row_counts(rows);
            assert_eq!(
                counts.iter().sum::<usize>(),
                rows,
                "{mix:?} for {rows} rows"
            );
            for (count, fraction) in counts.iter().zip([mix.replay, mix.demo, mix.good]) {
                assert!((*count as f64 - fraction as f64 * rows as f64).abs() < 1.0 + 1e-6);
            }
        }
    }
}

#[test]
fn invalid_proportions_and_empty_sources_are_refused() {
    assert!(matches!(
        MixProportions::new(0.5, 0.5, 0.5),
        Err(BufferError::InvalidProportions { .. })
    ));
    assert!(MixProportions::new(1.2, -0.2, 0.0).is_err());
    assert!(MixProportions::new(f32::NAN, 0.5, 0.5).is_err());
    let mut replay = integrated(0.0);
    replay.store_episode(with_rewards(0, &[1.0, 2.0])).unwrap();
    let mut batch = replay.replay().new_batch(8);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mix = MixProportions::new(0.5, 0.5, 0.0).unwrap();
    let result = replay.sample_mixed(&mut rng, 8, &mix, &HerConfig::none(), None, &mut batch);
    assert!(
        matches!(result, Err(BufferError::Empty { buffer: "demo", .. })),
        "{result:?}"
    );
    let config = IntegratedConfig {
        reward_threshold: f32::NAN,
        ..IntegratedConfig::default()
    };
    assert!(IntegratedReplay::new(config, 2, 1, 1).is_err());
}

#[test]
fn good_ring_overwrites_its_oldest_transitions() {
    let config = IntegratedConfig {
        good_capacity: 3,
        ..IntegratedConfig::default()
    };
    let mut replay = IntegratedReplay::new(config, common::OBS_DIM, 1, 1).unwrap();
    replay
        .store_episode(with_rewards(0, &[1.0, 2.0, 3.0, 4.0, 5.0]))
        .unwrap();
    assert_eq!(replay.good().len_transitions(), 3);
    let mut stored: Vec<f32> = (0..3)
        .filter_map(|slot| replay.good().reward(slot))
        .collect();
    stored.sort_by(f32::total_cmp);
    assert_eq!(stored, vec![3.0, 4.0, 5.0]);
}
