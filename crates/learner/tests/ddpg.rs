//! DDPG / TD3 / DQN behaviour: gradient checks of whole losses, determinism, checkpoints,
//! allocation-free updates, NaN handling.

mod common;

use common::random_batch;
use herd_core::Batch;
use herd_learner::ddpg::{ActorTerms, SupervisedTerms, actor_loss_output_grad, critic_loss};
use herd_learner::ddpg::{MAX_SHARD_ROWS, MIN_SHARD_ROWS};
use herd_learner::{
    BehaviourCloning, Ddpg, DdpgConfig, Dqn, DqnConfig, LearnerError, NormSettings,
    SupervisedCritic, Td3Options, TdLoss,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn small_config() -> DdpgConfig {
    let mut c = DdpgConfig::reference(5, 2, 2, 50);
    c.hidden = vec![16, 12];
    c.max_u = 1.5;
    c.batch_capacity = 32;
    c.seed = 11;
    c
}

/// Central finite differences of `loss(params)` against `grad` over 80 random coordinates.
///
/// ReLU kinks make a few coordinates' differences meaningless (a unit switches inside the
/// ±eps window), so the check asks for agreement of the whole sampled gradient (cosine
/// similarity) and for 90 % of coordinates to agree individually.
fn fd_check(
    ddpg: &mut Ddpg,
    which: fn(&mut Ddpg) -> &mut [f32],
    loss: &dyn Fn(&mut Ddpg) -> f64,
    grad: &[f32],
    seed: u64,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let eps = 1e-3f32;
    let (mut dot, mut nf, mut ng, mut good, n) = (0.0f64, 0.0f64, 0.0f64, 0, 80);
    for _ in 0..n {
        let i = rng.random_range(0..grad.len());
        let orig = which(ddpg)[i];
        which(ddpg)[i] = orig + eps;
        let lp = loss(ddpg);
        which(ddpg)[i] = orig - eps;
        let lm = loss(ddpg);
        which(ddpg)[i] = orig;
        let fd = (lp - lm) / (2.0 * eps as f64);
        let g = grad[i] as f64;
        dot += fd * g;
        nf += fd * fd;
        ng += g * g;
        if (fd - g).abs() <= 2e-4 + 2e-2 * fd.abs().max(g.abs()) {
            good += 1;
        }
    }
    let cosine = dot / (nf.sqrt() * ng.sqrt());
    assert!(ng > 0.0, "gradient is zero");
    assert!(cosine > 0.995, "cosine similarity {cosine}");
    assert!(good * 10 >= n * 9, "only {good} of {n} coordinates agree");
}

#[test]
fn critic_loss_gradient_matches_finite_differences() {
    let c = small_config();
    let batch = random_batch(6, 0, &c, 1);
    let mut ddpg = Ddpg::new(c).unwrap();
    ddpg.compute_gradients(&batch, false).unwrap();
    let grad = ddpg.critic_gradient().to_vec();
    fd_check(
        &mut ddpg,
        |d| d.critic_mut().params_mut(),
        &|d| d.compute_gradients(&batch, false).unwrap().critic_loss as f64,
        &grad,
        2,
    );
}

#[test]
fn actor_loss_with_bc_and_q_filter_matches_finite_differences() {
    let mut c = small_config();
    c.behaviour_cloning = Some(BehaviourCloning {
        lambda1: 0.5,
        lambda2: 0.2,
        q_filter: true,
    });
    let batch = random_batch(6, 3, &c, 3);
    let mut ddpg = Ddpg::new(c).unwrap();
    let stats = ddpg.compute_gradients(&batch, false).unwrap();
    assert!(stats.q_filter_accept.is_some());
    let grad = ddpg.actor_gradient().to_vec();
    fd_check(
        &mut ddpg,
        |d| d.actor_mut().params_mut(),
        &|d| {
            d.compute_gradients(&batch, false)
                .unwrap()
                .actor_loss
                .unwrap() as f64
        },
        &grad,
        4,
    );
}

#[test]
fn plain_actor_loss_matches_finite_differences() {
    let c = small_config();
    let batch = random_batch(6, 0, &c, 5);
    let mut ddpg = Ddpg::new(c).unwrap();
    ddpg.compute_gradients(&batch, false).unwrap();
    let grad = ddpg.actor_gradient().to_vec();
    fd_check(
        &mut ddpg,
        |d| d.actor_mut().params_mut(),
        &|d| {
            d.compute_gradients(&batch, false)
                .unwrap()
                .actor_loss
                .unwrap() as f64
        },
        &grad,
        6,
    );
}

#[test]
fn supervised_critic_loss_gradient_wrt_q() {
    // J = mean (q − y)² + λ mean_demo (Q_sup − q)², Q_sup = H + Q'(s, π(s)) held fixed.
    let q = [0.3f32, -0.7, -1.2, 0.1];
    let y = [-0.5f32, -0.2, -1.0, 0.0];
    let q_pi_target = [0.2f32, -0.9, -1.0, 0.4];
    let pi = [0.5f32, 0.0, 0.9, -0.2]; // 4 rows × 1 action, column-major
    let actions = [0.52f32, 0.5, 0.9, 0.0];
    let is_demo = [true, true, false, true];
    let settings = SupervisedCritic {
        epsilon: 0.1,
        margin: 0.8,
        lambda: 0.5,
    };
    let loss_of = |q: &[f32]| {
        let mut d = [0.0f32; 4];
        let terms = SupervisedTerms {
            settings,
            is_demo: &is_demo,
            q_pi_target: &q_pi_target,
            pi: &pi,
            actions: &actions,
            action_dim: 1,
        };
        critic_loss(q, &y, Some(terms), &mut d)
    };
    let mut d_q = [0.0f32; 4];
    let terms = SupervisedTerms {
        settings,
        is_demo: &is_demo,
        q_pi_target: &q_pi_target,
        pi: &pi,
        actions: &actions,
        action_dim: 1,
    };
    let (loss, j_sup) = critic_loss(&q, &y, Some(terms), &mut d_q);
    // Hand computation: rows 0 (|0.5−0.52| < ε → H = 0), 1 (H = 0.8), 3 (H = 0.8).
    let j_sup_hand =
        ((0.2f32 - 0.3).powi(2) + (0.8f32 - 0.9 + 0.7).powi(2) + (0.8f32 + 0.4 - 0.1).powi(2))
            / 3.0;
    let td_hand = ((0.8f32).powi(2) + 0.5f32.powi(2) + 0.2f32.powi(2) + 0.1f32.powi(2)) / 4.0;
    assert!((j_sup - j_sup_hand).abs() < 1e-5);
    assert!((loss - (td_hand + 0.5 * j_sup_hand)).abs() < 1e-5);
    for i in 0..4 {
        let mut qp = q;
        qp[i] += 1e-3;
        let mut qm = q;
        qm[i] -= 1e-3;
        let fd = (loss_of(&qp).0 - loss_of(&qm).0) / 2e-3;
        assert!((fd - d_q[i]).abs() < 1e-3, "row {i}: {fd} vs {}", d_q[i]);
    }
}

#[test]
fn bc_loss_is_a_sum_over_accepted_demo_rows() {
    // 3 rows × 1 action; rows 0 and 1 are demos, row 1 fails the Q-filter.
    let pi = [0.5f32, -0.5, 0.0];
    let actions = [0.0f32, 0.5, 1.0];
    let terms = ActorTerms {
        lambda1: 0.0,
        lambda2: 1.0,
        action_l2: 0.0,
        max_u: 1.0,
        q_filter: true,
        is_demo: &[true, true, false],
        q_sa: &[1.0, -1.0, 0.0],
        q_pi: &[0.0, 0.0, 0.0],
        actions: &actions,
    };
    let mut d_pi = [0.0f32; 3];
    let out = actor_loss_output_grad(&pi, &[0.0; 3], &terms, &mut d_pi);
    assert_eq!(out.bc_loss, 0.25);
    assert_eq!(out.q_filter_accept, Some(0.5));
    assert_eq!(d_pi, [1.0, 0.0, 0.0]);
}

#[test]
fn same_seed_same_parameters_bit_for_bit() {
    let run = |threads: usize| {
        let mut c = small_config();
        c.td3 = Some(Td3Options::default());
        c.threads = threads;
        let mut ddpg = Ddpg::new(c.clone()).unwrap();
        for i in 0..20 {
            let batch = random_batch(32, 4, &c, 100 + i);
            ddpg.update(&batch, false).unwrap();
            if i % 5 == 4 {
                ddpg.update_target();
            }
        }
        ddpg.export_tensors()
    };
    assert_eq!(run(1), run(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (a, b) = pool.install(|| (run(2), run(2)));
    assert_eq!(a, b);
    // A batch this small (below 2 × MIN_SHARD_ROWS rows) is not split between the threads:
    // the two-thread result is the one-thread result, bit for bit.
    assert_eq!(a, run(1));
}

/// Every option on, and a batch large enough to be split between threads.
fn split_config(threads: usize) -> DdpgConfig {
    let mut c = small_config();
    c.batch_capacity = 3 * MIN_SHARD_ROWS;
    c.threads = threads;
    c.td3 = Some(Td3Options::default());
    c.behaviour_cloning = Some(BehaviourCloning {
        lambda1: 0.5,
        lambda2: 0.2,
        q_filter: true,
    });
    c.supervised_critic = Some(SupervisedCritic {
        epsilon: 0.1,
        margin: 0.5,
        lambda: 1.0,
    });
    c
}

fn assert_close(what: &str, a: &[f32], b: &[f32]) {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    assert!(scale > 0.0, "{what}: all zero");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-4 * scale,
            "{what}[{i}]: {x} split vs {y} whole (scale {scale})"
        );
    }
}

#[test]
fn split_batch_update_matches_the_one_thread_update() {
    // 2 × MIN_SHARD_ROWS + 1 rows: two uneven shards with 2 threads, three with 3.
    let rows = 2 * MIN_SHARD_ROWS + 1;
    let batch = random_batch(rows, 40, &split_config(1), 21);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let mut whole = Ddpg::new(split_config(1)).unwrap();
    assert_eq!(whole.shards_for(rows), 1);
    let w = whole.compute_gradients(&batch, true).unwrap();
    for threads in [2, 3] {
        let mut split = Ddpg::new(split_config(threads)).unwrap();
        assert_eq!(split.shards_for(rows), 2);
        let s = pool.install(|| split.compute_gradients(&batch, true).unwrap());
        assert_close(
            "critic gradient",
            split.critic_gradient(),
            whole.critic_gradient(),
        );
        assert_close(
            "actor gradient",
            split.actor_gradient(),
            whole.actor_gradient(),
        );
        let pairs = [
            (s.critic_loss, w.critic_loss),
            (s.actor_loss.unwrap(), w.actor_loss.unwrap()),
            (s.bc_loss, w.bc_loss),
            (s.supervised_loss, w.supervised_loss),
            (s.mean_q, w.mean_q),
        ];
        for (a, b) in pairs {
            assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{a} vs {b}");
        }
        assert_eq!(s.q_filter_accept, w.q_filter_accept);
    }
    // Three shards of a larger batch.
    let rows = 3 * MIN_SHARD_ROWS;
    let batch = random_batch(rows, 40, &split_config(1), 22);
    let mut split = Ddpg::new(split_config(3)).unwrap();
    assert_eq!(split.shards_for(rows), 3);
    pool.install(|| split.compute_gradients(&batch, true).unwrap());
    // A fresh learner: the TD3 smoothing noise of a second update would differ.
    let mut whole = Ddpg::new(split_config(1)).unwrap();
    whole.compute_gradients(&batch, true).unwrap();
    assert_close(
        "critic gradient",
        split.critic_gradient(),
        whole.critic_gradient(),
    );
    assert_close(
        "actor gradient",
        split.actor_gradient(),
        whole.actor_gradient(),
    );
}

#[test]
fn split_batch_training_is_bit_identical_run_to_run_and_close_to_one_thread() {
    let rows = 2 * MIN_SHARD_ROWS + 7;
    let run = |threads: usize| {
        let c = split_config(threads);
        let mut ddpg = Ddpg::new(c.clone()).unwrap();
        for i in 0..12 {
            let batch = random_batch(rows, 30, &c, 300 + i);
            ddpg.update(&batch, i < 6).unwrap();
            if i % 4 == 3 {
                ddpg.update_target();
            }
        }
        ddpg
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (a, b) = pool.install(|| (run(2), run(2)));
    assert_eq!(a.export_tensors(), b.export_tensors());
    // Outside a two-thread pool (rayon's global pool, or none) the same shards give the same
    // bits.
    assert_eq!(a.export_tensors(), run(2).export_tensors());
    let one = run(1);
    assert_ne!(
        a.export_tensors(),
        one.export_tensors(),
        "the batch was not split"
    );
    assert_close("actor", a.actor().params(), one.actor().params());
    assert_close("critic", a.critic().params(), one.critic().params());
}

#[test]
fn checkpoint_round_trip_and_mismatch() {
    let c = small_config();
    let mut a = Ddpg::new(c.clone()).unwrap();
    a.update(&random_batch(16, 0, &c, 9), false).unwrap();
    let saved = a.export_tensors();
    let mut b = Ddpg::new(DdpgConfig {
        seed: 99,
        ..c.clone()
    })
    .unwrap();
    b.import_tensors(&saved).unwrap();
    let back = b.export_tensors();
    for (k, v) in &saved {
        assert_eq!(back.get(k), Some(v), "tensor {k}");
    }
    assert_eq!(back, saved);
    // Identical continuation after a restore.
    let batch = random_batch(16, 0, &c, 10);
    assert_eq!(
        a.update(&batch, false).unwrap(),
        b.update(&batch, false).unwrap()
    );
    // A network of another width is refused, naming the tensor.
    let mut wide = Ddpg::new(DdpgConfig {
        hidden: vec![32, 12],
        ..c
    })
    .unwrap();
    match wide.import_tensors(&saved) {
        Err(LearnerError::TensorShape { name, .. }) => assert_eq!(name, "actor.l0.weight"),
        other => panic!("expected a shape error, got {other:?}"),
    }
}

#[test]
fn nan_in_batch_is_reported_and_parameters_kept() {
    let c = small_config();
    let mut ddpg = Ddpg::new(c.clone()).unwrap();
    let before = ddpg.export_tensors();
    let mut batch = random_batch(16, 0, &c, 12);
    batch.rewards[3] = f32::NAN;
    let err = ddpg.update(&batch, false).unwrap_err();
    assert!(
        matches!(
            err,
            LearnerError::NonFinite {
                what: "critic loss",
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(ddpg.export_tensors(), before);
}

#[test]
fn td3_delays_the_actor() {
    let mut c = small_config();
    c.td3 = Some(Td3Options {
        policy_delay: 2,
        ..Default::default()
    });
    let mut ddpg = Ddpg::new(c.clone()).unwrap();
    let batch = random_batch(16, 0, &c, 13);
    assert!(ddpg.update(&batch, false).unwrap().actor_loss.is_some());
    assert!(ddpg.update(&batch, false).unwrap().actor_loss.is_none());
    assert!(ddpg.update(&batch, false).unwrap().actor_loss.is_some());
}

#[test]
fn critic_learns_a_constant_target() {
    // With terminated = 1 everywhere the target is the reward: Q must regress onto it.
    let mut c = small_config();
    c.target_clip = None;
    let mut ddpg = Ddpg::new(c.clone()).unwrap();
    let mut batch = random_batch(32, 0, &c, 14);
    batch.terminated.iter_mut().for_each(|t| *t = 1.0);
    batch.rewards.iter_mut().for_each(|r| *r = -0.7);
    let first = ddpg.update(&batch, false).unwrap().critic_loss;
    let mut last = first;
    for _ in 0..300 {
        last = ddpg.update(&batch, false).unwrap().critic_loss;
    }
    assert!(last < 0.01 * first, "critic loss {first} -> {last}");
}

#[test]
fn supervised_critic_target_comes_from_the_target_critic() {
    // Demo rows only, TD target 0 (terminated, reward 0), J_sup weight λ = 10 with the margin
    // always applied, and the target networks never updated. Per row the critic's fixed
    // point is q = λ (H + Q'(s, π(s))) / (1 + λ) ≈ 0.9 with the frozen target critic; with a
    // target read from the online critic, which generalises from a to π(s), it would be
    // q = λ (H + q) / (1 + λ), i.e. q → λ H = 10.
    let mut c = small_config();
    c.target_clip = None;
    let mut ddpg = Ddpg::new(c.clone()).unwrap();
    ddpg.set_supervised_critic(Some(SupervisedCritic {
        epsilon: 0.0,
        margin: 1.0,
        lambda: 10.0,
    }));
    let mut batch = random_batch(32, 32, &c, 21);
    batch.terminated.iter_mut().for_each(|t| *t = 1.0);
    batch.rewards.iter_mut().for_each(|r| *r = 0.0);
    let mut mean_q = Vec::new();
    for _ in 0..600 {
        let stats = ddpg.update(&batch, true).unwrap();
        assert!(stats.supervised_loss.is_finite());
        mean_q.push(stats.mean_q);
    }
    let last = *mean_q.last().unwrap();
    assert!(last > 0.3 && last < 2.0, "mean Q(s_E, a_E) = {last}");
    // Settled, not drifting.
    let before = mean_q[mean_q.len() - 100];
    assert!((last - before).abs() < 0.1, "{before} -> {last}");
}

#[test]
fn dqn_regresses_and_round_trips() {
    let config = DqnConfig {
        observation_dim: 3,
        goal_dim: 3,
        n_actions: 3,
        hidden: vec![16],
        lr: 1e-2,
        gamma: 0.9,
        polyak: 0.95,
        double_dqn: true,
        loss: TdLoss::Huber,
        target_clip: Some((-10.0, 0.0)),
        norm: NormSettings::default(),
        batch_capacity: 8,
        threads: 1,
        seed: 5,
    };
    let mut dqn = Dqn::new(config.clone()).unwrap();
    let mut b = Batch::with_capacity(3, 3, 1, 8);
    for r in 0..8 {
        b.observations.extend([r as f32 * 0.1, 0.5, -0.2]);
        b.next_observations.extend([0.0, 0.0, 0.0]);
        b.desired_goals.extend([1.0, 0.0, 1.0]);
        b.actions.push((r % 3) as f32);
        b.rewards.push(-1.0);
        b.terminated.push(1.0);
        b.is_demo.push(false);
    }
    let first = dqn.update(&b).unwrap().loss;
    let mut last = first;
    for _ in 0..300 {
        last = dqn.update(&b).unwrap().loss;
    }
    assert!(last < 0.05 * first, "{first} -> {last}");
    let saved = dqn.export_tensors();
    let mut other = Dqn::new(DqnConfig { seed: 6, ..config }).unwrap();
    other.import_tensors(&saved).unwrap();
    assert_eq!(other.export_tensors(), saved);
    b.actions[0] = 7.0;
    assert!(matches!(
        dqn.update(&b),
        Err(LearnerError::Dimension { .. })
    ));
}

/// The settings structs read and write as plain data (`--features serde`); missing fields of
/// the structs with defaults take them, unknown fields are refused.
#[cfg(feature = "serde")]
#[test]
fn settings_round_trip_through_serde() {
    let mut c = small_config();
    c.td3 = Some(Td3Options::default());
    c.behaviour_cloning = Some(BehaviourCloning {
        lambda1: 0.001,
        lambda2: 0.0078,
        q_filter: true,
    });
    c.supervised_critic = Some(SupervisedCritic {
        epsilon: 0.1,
        margin: 0.5,
        lambda: 1.0,
    });
    let text = serde_json::to_string(&c).unwrap();
    let back: DdpgConfig = serde_json::from_str(&text).unwrap();
    assert_eq!(back, c);
    let norm: NormSettings = serde_json::from_str(r#"{"norm_clip": 3.0}"#).unwrap();
    assert_eq!(
        norm,
        NormSettings {
            norm_clip: 3.0,
            ..NormSettings::default()
        }
    );
    assert!(serde_json::from_str::<Td3Options>(r#"{"policy_nois": 0.1}"#).is_err());
    let bc: BehaviourCloning = serde_json::from_str(r#"{"q_filter": false}"#).unwrap();
    assert_eq!(
        bc,
        BehaviourCloning {
            q_filter: false,
            ..BehaviourCloning::default()
        }
    );
    let sc: SupervisedCritic = serde_json::from_str(r#"{"margin": 0.8}"#).unwrap();
    assert_eq!(
        (sc.epsilon, sc.margin),
        (SupervisedCritic::default().epsilon, 0.8)
    );
    assert!(serde_json::from_str::<SupervisedCritic>(r#"{"xi_episodes": 5}"#).is_err());
    let loss: TdLoss = serde_json::from_str(r#""huber""#).unwrap();
    assert_eq!(loss, TdLoss::Huber);
    let dqn = DqnConfig {
        observation_dim: 3,
        goal_dim: 1,
        n_actions: 2,
        hidden: vec![8],
        lr: 1e-3,
        gamma: 0.9,
        polyak: 0.95,
        double_dqn: true,
        loss: TdLoss::MeanSquared,
        target_clip: None,
        norm: NormSettings::default(),
        batch_capacity: 4,
        threads: 1,
        seed: 0,
    };
    let back: DqnConfig = serde_json::from_str(&serde_json::to_string(&dqn).unwrap()).unwrap();
    assert_eq!(back, dqn);
}

#[test]
fn size_capped_shards_match_the_unsplit_update_and_repeat_bit_for_bit() {
    // 2 × MAX_SHARD_ROWS + 3 rows: three shards on one thread (by size), four on two (by
    // size, rounded up to a multiple of the threads).
    let rows = 2 * MAX_SHARD_ROWS + 3;
    let config = |threads| {
        let mut c = split_config(threads);
        c.batch_capacity = rows;
        c
    };
    let batch = random_batch(rows, 40, &config(1), 23);
    let mut whole = Ddpg::new(config(1)).unwrap();
    whole.set_max_shard_rows(usize::MAX);
    assert_eq!(whole.shards_for(rows), 1);
    let w = whole.compute_gradients(&batch, true).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for (threads, shards) in [(1, 3), (2, 4)] {
        let run = || {
            let mut split = Ddpg::new(config(threads)).unwrap();
            assert_eq!(split.shards_for(rows), shards);
            let s = pool.install(|| split.compute_gradients(&batch, true).unwrap());
            (split, s)
        };
        let (split, s) = run();
        assert_close(
            "critic gradient",
            split.critic_gradient(),
            whole.critic_gradient(),
        );
        assert_close(
            "actor gradient",
            split.actor_gradient(),
            whole.actor_gradient(),
        );
        assert!((s.critic_loss - w.critic_loss).abs() <= 1e-5 * w.critic_loss.abs().max(1.0));
        assert_eq!(s.q_filter_accept, w.q_filter_accept);
        let (again, _) = run();
        assert_eq!(split.critic_gradient(), again.critic_gradient());
        assert_eq!(split.actor_gradient(), again.actor_gradient());
    }
}
