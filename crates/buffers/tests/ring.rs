//! Storage of `ReplayBuffer`: eviction by transitions, variable lengths, terminated vs truncated.

mod common;

use common::{EqualityReward, binomial_tolerance, episode, row_origin};
use herd_buffers::{BufferError, HerConfig, ReplayBuffer, demo_buffer_from};
use herd_core::{Batch, CoreError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn ids_in(buffer: &ReplayBuffer) -> Vec<usize> {
    buffer
        .episodes()
        .map(|e| e.observation(0)[0] as usize)
        .collect()
}

#[test]
fn oldest_episodes_are_dropped_by_transition_count() {
    let mut buffer = ReplayBuffer::new(100, common::OBS_DIM, 1, 1).unwrap();
    buffer.store_episode(episode(0, 30, false)).unwrap();
    buffer.store_episode(episode(1, 40, false)).unwrap();
    assert_eq!((buffer.len_transitions(), buffer.len_episodes()), (70, 2));
    buffer.store_episode(episode(2, 50, false)).unwrap();
    assert_eq!((buffer.len_transitions(), buffer.len_episodes()), (90, 2));
    assert_eq!(ids_in(&buffer), vec![1, 2]);
    buffer.store_episode(episode(3, 10, false)).unwrap();
    assert_eq!((buffer.len_transitions(), buffer.len_episodes()), (100, 3));
    buffer.store_episode(episode(4, 45, false)).unwrap();
    assert_eq!(ids_in(&buffer), vec![3, 4]);
    assert_eq!(buffer.len_transitions(), 55);

    let result = buffer.store_episode(episode(5, 101, false));
    assert_eq!(
        result,
        Err(BufferError::EpisodeTooLong {
            buffer: "replay",
            length: 101,
            capacity: 100
        })
    );
    assert_eq!(
        ids_in(&buffer),
        vec![3, 4],
        "a refused episode evicts nothing"
    );

    // Samples come only from the episodes still stored, at valid steps.
    let mut batch = buffer.new_batch(500);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    buffer
        .sample(
            &mut rng,
            500,
            &HerConfig::future(4.0),
            Some(&EqualityReward::default()),
            false,
            &mut batch,
        )
        .unwrap();
    for i in 0..batch.len() {
        let (id, t) = row_origin(&batch, i);
        assert!(
            (id == 3 && t < 10) || (id == 4 && t < 45),
            "row {i}: episode {id} step {t}"
        );
        assert_eq!(batch.next_observation(i), &[id as f32, (t + 1) as f32]);
        assert_eq!(batch.action(i), &[t as f32]);
    }
}

#[test]
fn transitions_are_uniform_over_variable_length_episodes() {
    let mut buffer = ReplayBuffer::new(1000, common::OBS_DIM, 1, 1).unwrap();
    buffer.store_episode(episode(0, 10, false)).unwrap();
    buffer.store_episode(episode(1, 90, false)).unwrap();
    let rows = 10_000;
    let mut batch = buffer.new_batch(rows);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    buffer
        .sample(&mut rng, rows, &HerConfig::none(), None, false, &mut batch)
        .unwrap();
    let from_long = (0..rows).filter(|&i| row_origin(&batch, i).0 == 1).count();
    let expected = 0.9 * rows as f64;
    let tolerance = binomial_tolerance(rows, 0.9);
    assert!(
        (from_long as f64 - expected).abs() < tolerance,
        "{from_long} rows from the long episode"
    );
    // Every step of the short episode is reachable.
    let mut seen = [false; 10];
    for i in 0..rows {
        if let (0, t) = row_origin(&batch, i) {
            seen[t] = true;
        }
    }
    assert!(seen.iter().all(|&s| s));
}

#[test]
fn terminated_is_carried_and_truncation_is_not() {
    let mut buffer = ReplayBuffer::new(1000, common::OBS_DIM, 1, 1).unwrap();
    buffer.store_episode(episode(0, 5, true)).unwrap();
    buffer.store_episode(episode(1, 5, false)).unwrap();
    assert!(buffer.episodes().nth(1).unwrap().truncated);
    let mut batch = buffer.new_batch(400);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    buffer
        .sample(
            &mut rng,
            400,
            &HerConfig::future(4.0),
            Some(&EqualityReward::default()),
            false,
            &mut batch,
        )
        .unwrap();
    let mut terminal_rows = 0;
    for i in 0..batch.len() {
        let (id, t) = row_origin(&batch, i);
        let expected = if id == 0 && t == 4 { 1.0 } else { 0.0 };
        assert_eq!(
            batch.terminated[i], expected,
            "row {i}: episode {id} step {t}"
        );
        terminal_rows += usize::from(expected == 1.0);
    }
    assert!(terminal_rows > 0);
}

#[test]
fn sample_appends_and_flags_demo_rows() {
    let mut buffer = ReplayBuffer::new(1000, common::OBS_DIM, 1, 1).unwrap();
    buffer.store_episode(episode(0, 5, false)).unwrap();
    let demo = demo_buffer_from(vec![episode(7, 8, false), episode(8, 4, false)]).unwrap();
    assert_eq!(
        (
            demo.len_transitions(),
            demo.capacity_transitions(),
            demo.name()
        ),
        (12, 12, "demo")
    );
    let reward = EqualityReward::default();
    let mut batch = buffer.new_batch(16);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    buffer
        .sample(
            &mut rng,
            10,
            &HerConfig::future(4.0),
            Some(&reward),
            false,
            &mut batch,
        )
        .unwrap();
    let head = batch.clone();
    demo.sample(
        &mut rng,
        6,
        &HerConfig::future(4.0),
        Some(&reward),
        true,
        &mut batch,
    )
    .unwrap();
    assert_eq!(batch.len(), 16);
    assert_eq!(batch.demo_rows(), 6);
    assert_eq!(
        &batch.observations[..head.observations.len()],
        &head.observations[..]
    );
    assert_eq!(&batch.rewards[..10], &head.rewards[..]);
    for i in 10..16 {
        assert!(batch.is_demo[i] && row_origin(&batch, i).0 >= 7);
    }
    assert_eq!(
        demo_buffer_from(Vec::new()).unwrap_err(),
        BufferError::NoEpisodes { buffer: "demo" }
    );
}

#[test]
fn bad_episodes_and_batches_are_refused() {
    let mut buffer = ReplayBuffer::new(100, common::OBS_DIM, 1, 1).unwrap();
    let mut broken = episode(0, 5, false);
    broken.observations[3] = f32::NAN;
    assert_eq!(
        buffer.store_episode(broken),
        Err(BufferError::InvalidEpisode {
            buffer: "replay",
            source: CoreError::NotFinite {
                what: "observations",
                index: 3
            }
        })
    );
    let mut short = episode(0, 5, false);
    short.actions.pop();
    assert!(matches!(
        buffer.store_episode(short),
        Err(BufferError::InvalidEpisode { .. })
    ));
    let mut wide = episode(0, 5, false);
    wide.action_dim = 2;
    assert!(matches!(
        buffer.store_episode(wide),
        Err(BufferError::Dimension {
            what: "episode.action_dim",
            expected: 1,
            found: 2,
            ..
        })
    ));
    assert_eq!(buffer.len_episodes(), 0);

    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut batch = buffer.new_batch(4);
    assert!(matches!(
        buffer.sample(&mut rng, 4, &HerConfig::none(), None, false, &mut batch),
        Err(BufferError::Empty { rows: 4, .. })
    ));
    buffer.store_episode(episode(0, 5, false)).unwrap();
    let mut wrong = Batch::with_capacity(3, 1, 1, 4);
    assert!(matches!(
        buffer.sample(&mut rng, 4, &HerConfig::none(), None, false, &mut wrong),
        Err(BufferError::Dimension {
            what: "batch.observation_dim",
            ..
        })
    ));
    assert_eq!(
        ReplayBuffer::new(0, 1, 1, 1).unwrap_err(),
        BufferError::ZeroCapacity { buffer: "replay" }
    );
}

#[test]
fn sampling_keeps_its_capacity() {
    let mut buffer = ReplayBuffer::new(1000, common::OBS_DIM, 1, 1).unwrap();
    for id in 0..5 {
        buffer.store_episode(episode(id, 20, false)).unwrap();
    }
    let reward = EqualityReward::default();
    let mut batch = buffer.new_batch(256);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    buffer
        .sample(
            &mut rng,
            256,
            &HerConfig::future(4.0),
            Some(&reward),
            false,
            &mut batch,
        )
        .unwrap();
    let capacities = |b: &Batch| {
        [
            b.observations.capacity(),
            b.desired_goals.capacity(),
            b.rewards.capacity(),
            b.is_demo.capacity(),
        ]
    };
    let (before, scratch) = (capacities(&batch), buffer.scratch_capacity());
    for _ in 0..50 {
        batch.clear();
        buffer
            .sample(
                &mut rng,
                256,
                &HerConfig::future(4.0),
                Some(&reward),
                false,
                &mut batch,
            )
            .unwrap();
    }
    assert_eq!(capacities(&batch), before);
    assert_eq!(buffer.scratch_capacity(), scratch);
}

#[test]
fn a_buffer_rebuilt_from_its_episodes_samples_the_same() {
    // What a checkpoint resume does: store `episodes()` into a fresh buffer.
    let mut original = ReplayBuffer::new(100, common::OBS_DIM, 1, 1).unwrap();
    for (id, len) in [(0, 30), (1, 40), (2, 50), (3, 20)] {
        original.store_episode(episode(id, len, id == 2)).unwrap();
    }
    let mut restored = ReplayBuffer::new(100, common::OBS_DIM, 1, 1).unwrap();
    for e in original.episodes() {
        restored.store_episode(e.clone()).unwrap();
    }
    assert_eq!(restored.len_transitions(), original.len_transitions());
    let reward = EqualityReward::default();
    let draw = |buffer: &ReplayBuffer| {
        let mut batch = buffer.new_batch(300);
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        buffer
            .sample(
                &mut rng,
                300,
                &HerConfig::future(4.0),
                Some(&reward),
                false,
                &mut batch,
            )
            .unwrap();
        batch
    };
    assert_eq!(draw(&original), draw(&restored));
}
