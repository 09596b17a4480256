//! The Q-filter probe: how well a checkpoint's critic ranks the demonstrator's action against
//! the policy's at demonstration states, compared with what both actions really return
//! (docs/q_filter.md).
//!
//! Nair et al.'s Q-filter applies the behaviour-cloning loss to a demo row only where
//! `Q(s, a_E) > Q(s, π(s))`. Whether that choice is right depends on the true values
//! `Q^π(s, a_E)` (the demo's action, then the policy) and `V^π(s) = Q^π(s, π(s))` (the policy
//! from `s`). The probe measures both by rollouts from the demo's state: the environment is
//! reset with the demo's seed, the demo's actions are replayed up to step `t` (the same
//! replay that resets to demo states use), and the policy acts deterministically from there to
//! the end of the episode, once from `s_t` and once from `s_{t+1}` after the demo's action.
//! Returns are discounted with the learner's `γ` and cut at the episode's time limit (no
//! bootstrap), as the episodes the critic learnt from were.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::checkpoint;
use crate::config::DemoSettings;
use crate::demos::Demos;
use crate::error::RunError;
use crate::rollout::{Acting, Start};
use crate::train::build_rollouts;

/// Most demo states one probe draws (each costs two rollouts of up to an episode).
pub const MAX_PROBE_STATES: usize = 100_000;

/// Demo states probed per round of rollouts (two environments per state).
const STATES_PER_ROUND: usize = 5;

/// Largest difference allowed between a demo's recorded observation and the one its replay
/// reaches: beyond it the demo file does not belong to this environment's physics.
const REPLAY_TOLERANCE: f32 = 1e-3;

/// What the probe measured over its demo states.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QFilterProbe {
    /// The checkpoint probed.
    pub checkpoint: PathBuf,
    /// The demonstrations the states came from.
    pub demos: PathBuf,
    /// Demo states probed.
    pub states: usize,
    /// Demo episodes the states were drawn from.
    pub episodes: usize,
    /// Whether they were only the run's training demos (the config's first `n_demos`).
    pub training_demos_only: bool,
    /// Discount of the returns (the learner's `γ`).
    pub gamma: f32,
    /// Fraction of states where the filter keeps the BC term: `Q(s, a_E) > Q(s, π(s))`.
    pub accept_rate: f64,
    /// Fraction where the demo's action truly returns more: `Q^π(s, a_E) > V^π(s)`.
    pub demo_better_rate: f64,
    /// Fraction where the policy's action truly returns more.
    pub policy_better_rate: f64,
    /// Fraction where both return the same (within 1e-6): the filter's choice cannot matter.
    pub tie_rate: f64,
    /// Among states without a tie, the fraction where the critic ranks the two actions as
    /// their returns do (0.5 is a coin).
    pub agreement: f64,
    /// Mean `Q(s, a_E) − Q^π(s, a_E)` (the critic's bias on demo actions).
    pub demo_q_bias: f64,
    /// Mean `|Q(s, a_E) − Q^π(s, a_E)|`.
    pub demo_q_error: f64,
    /// Mean `Q(s, π(s)) − V^π(s)` (the critic's bias on the policy's actions).
    pub policy_q_bias: f64,
    /// Mean `|Q(s, π(s)) − V^π(s)|`.
    pub policy_q_error: f64,
    /// Mean `Q(s, a_E) − Q(s, π(s))`: the margin the filter decides on.
    pub mean_q_gap: f64,
    /// Mean `|Q^π(s, a_E) − V^π(s)|`: what the decision is worth.
    pub mean_return_gap: f64,
    /// Success rate of the policy from the demo states.
    pub policy_success: f64,
    /// Success rate of the demo's action followed by the policy.
    pub demo_then_policy_success: f64,
    /// Wall time, seconds.
    pub wall_s: f64,
}

/// Probes the critic of `checkpoint_path` at `states` demo states drawn with `seed` from
/// `demo_file` (default: the demo file of the checkpoint's config): from every episode of the
/// file, or with `training_demos_only` from the episodes the run trained on (the config's
/// first `n_demos`; all of them when it names no count), which tells fit from
/// generalisation. The checkpoint must be a DDPG or TD3 policy of a goal environment, and the
/// demo file must carry the generator seed of each episode (files of `cargo xtask gen-demos`
/// do).
pub fn probe_q_filter(
    checkpoint_path: &Path,
    demo_file: Option<&Path>,
    states: usize,
    seed: u64,
    training_demos_only: bool,
) -> Result<QFilterProbe, RunError> {
    let start = Instant::now();
    let ckpt = checkpoint::load(checkpoint_path)?;
    let config = &ckpt.config;
    let refuse = |message: String| RunError::Config {
        file: checkpoint_path.to_path_buf(),
        message,
    };
    if !(1..=MAX_PROBE_STATES).contains(&states) {
        return Err(refuse(format!(
            "states {states}: must be in 1..={MAX_PROBE_STATES}"
        )));
    }
    let mut settings = match (&config.demos, demo_file) {
        (Some(settings), _) => settings.clone(),
        (None, Some(file)) => DemoSettings {
            file: file.to_path_buf(),
            n_demos: None,
            demo_batch_size: None,
            behaviour_cloning: None,
            reset_fraction: 0.0,
            reset_window: [0.0, 1.0],
            relabel: true,
            generator: None,
            supervised_critic: None,
            integrated_replay: None,
        },
        (None, None) => {
            return Err(refuse(
                "the checkpoint's config names no demo file: give one (`--demos`)".into(),
            ));
        }
    };
    if let Some(file) = demo_file {
        // Another file than the run's: whatever it was generated with is the question.
        settings.file = file.to_path_buf();
        settings.generator = None;
    }
    // Every episode may be drawn unless only the training demos are asked for; the seeds are
    // needed for the replays.
    if !training_demos_only {
        settings.n_demos = None;
    }
    settings.reset_fraction = 1.0;
    settings.reset_window = [0.0, 1.0];
    let mut rollouts = build_rollouts(config, 2 * STATES_PER_ROUND, seed)?;
    let spec = rollouts.spec().clone();
    let demos = Demos::load(&settings, &config.env, &spec)?;
    let mut agent = crate::eval::policy_of(&ckpt, checkpoint_path, &spec)?;
    let (obs_dim, goal_dim) = (spec.observation_dim, spec.goal_dim);
    let act_dim = spec.action.slice_len();
    let usable: Vec<usize> = (0..demos.episodes.len())
        .filter(|&i| demos.episodes[i].len() >= 2)
        .collect();
    if usable.is_empty() {
        return Err(RunError::Config {
            file: settings.file.clone(),
            message: "no demo episode has two steps or more".into(),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sums = Sums::default();
    let mut gamma = 0.0f32;
    let mut done = 0usize;
    // The critic's view of a round's states, filled before its rollouts (row-major).
    let (mut obs, mut goals, mut demo_actions) = (Vec::new(), Vec::new(), Vec::new());
    let mut pi = vec![0.0f32; STATES_PER_ROUND * act_dim];
    let (mut q_demo, mut q_pi) = ([0.0f32; STATES_PER_ROUND], [0.0f32; STATES_PER_ROUND]);
    while done < states {
        let n = STATES_PER_ROUND.min(states - done);
        let mut picks = Vec::with_capacity(n);
        let mut starts = Vec::with_capacity(2 * STATES_PER_ROUND);
        for _ in 0..n {
            let i = usable[rng.random_range(0..usable.len())];
            let e = &demos.episodes[i];
            // t < T − 1: the replay of the demo's action at t must not end the episode.
            let t = rng.random_range(0..e.len() - 1);
            let seed = demos.seeds[i].expect("Demos::load checks the seeds for resets");
            let goal = e.desired_goal(t).to_vec();
            // The state at t, and the one the demo's action at t leads to from it.
            let to_t = &demos.replay_actions(i)[..t * act_dim];
            starts.push(Start::Demo {
                seed,
                actions: to_t.to_vec(),
                goal: goal.clone(),
            });
            starts.push(Start::Demo {
                seed,
                actions: [to_t, e.action(t)].concat(),
                goal: goal.clone(),
            });
            picks.push((i, t));
        }
        // What the filter would decide, for all the round's states at once (and a DQN
        // checkpoint refused before any rollout).
        obs.clear();
        goals.clear();
        demo_actions.clear();
        for &(i, t) in &picks {
            let e = &demos.episodes[i];
            obs.extend_from_slice(e.observation(t));
            goals.extend_from_slice(e.desired_goal(t));
            demo_actions.extend_from_slice(e.action(t));
        }
        debug_assert_eq!((obs.len(), goals.len()), (n * obs_dim, n * goal_dim));
        gamma = agent
            .q_values(&obs, &goals, &demo_actions, n, &mut q_demo)
            .ok_or_else(|| refuse("the Q-filter probe needs a DDPG or TD3 checkpoint".into()))?;
        agent.act(&obs, &goals, n, &mut pi, Some(&mut q_pi));
        // The round needs a start per environment: pad with copies of the last pair.
        while starts.len() < 2 * STATES_PER_ROUND {
            let pad = starts[starts.len() - 2].clone();
            starts.push(pad);
        }
        let round = rollouts.round_from(&mut agent, Acting::Deterministic, &mut rng, &starts)?;
        for (k, &(i, t)) in picks.iter().enumerate() {
            let e = &demos.episodes[i];
            let from_s = &round.episodes[2 * k];
            let after_demo = &round.episodes[2 * k + 1];
            let reached = from_s.observation(0);
            let drift = reached
                .iter()
                .zip(e.observation(t))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            if !drift.is_finite() || drift > REPLAY_TOLERANCE {
                return Err(RunError::Config {
                    file: settings.file.clone(),
                    message: format!(
                        "episode {i}: replaying its actions to step {t} reaches an observation \
                         {drift} away from the recorded one (the file was made with other \
                         physics or another environment config)"
                    ),
                });
            }
            let v_pi = discounted(&from_s.rewards, gamma);
            let q_e = e.rewards[t] as f64 + gamma as f64 * discounted(&after_demo.rewards, gamma);
            sums.add(q_demo[k] as f64, q_pi[k] as f64, q_e, v_pi);
            sums.policy_success += from_s.success() as u8 as f64;
            sums.demo_success += after_demo.success() as u8 as f64;
        }
        done += n;
    }
    let n = states as f64;
    let decided = sums.demo_better + sums.policy_better;
    Ok(QFilterProbe {
        checkpoint: checkpoint_path.to_path_buf(),
        demos: settings.file.clone(),
        states,
        episodes: demos.episodes.len(),
        training_demos_only,
        gamma,
        accept_rate: sums.accepted / n,
        demo_better_rate: sums.demo_better / n,
        policy_better_rate: sums.policy_better / n,
        tie_rate: 1.0 - decided / n,
        agreement: if decided > 0.0 {
            sums.agreed / decided
        } else {
            f64::NAN
        },
        demo_q_bias: sums.demo_bias / n,
        demo_q_error: sums.demo_error / n,
        policy_q_bias: sums.policy_bias / n,
        policy_q_error: sums.policy_error / n,
        mean_q_gap: sums.q_gap / n,
        mean_return_gap: sums.return_gap / n,
        policy_success: sums.policy_success / n,
        demo_then_policy_success: sums.demo_success / n,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// `Σ_k γ^k r_k`.
fn discounted(rewards: &[f32], gamma: f32) -> f64 {
    rewards
        .iter()
        .rev()
        .fold(0.0f64, |acc, r| *r as f64 + gamma as f64 * acc)
}

/// Running sums of the probe's statistics.
#[derive(Default)]
struct Sums {
    accepted: f64,
    demo_better: f64,
    policy_better: f64,
    agreed: f64,
    demo_bias: f64,
    demo_error: f64,
    policy_bias: f64,
    policy_error: f64,
    q_gap: f64,
    return_gap: f64,
    policy_success: f64,
    demo_success: f64,
}

impl Sums {
    /// Adds one state: the critic's `Q(s, a_E)`, `Q(s, π(s))` and the measured returns.
    fn add(&mut self, q_demo: f64, q_pi: f64, ret_demo: f64, ret_pi: f64) {
        let accepted = q_demo > q_pi;
        self.accepted += accepted as u8 as f64;
        let diff = ret_demo - ret_pi;
        if diff.abs() > 1e-6 {
            let demo_better = diff > 0.0;
            self.demo_better += demo_better as u8 as f64;
            self.policy_better += !demo_better as u8 as f64;
            self.agreed += (accepted == demo_better) as u8 as f64;
        }
        self.demo_bias += q_demo - ret_demo;
        self.demo_error += (q_demo - ret_demo).abs();
        self.policy_bias += q_pi - ret_pi;
        self.policy_error += (q_pi - ret_pi).abs();
        self.q_gap += q_demo - q_pi;
        self.return_gap += diff.abs();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discounted_return_sums_backwards() {
        let r = [-1.0f32, -1.0, 0.0];
        let g = 0.5f32;
        assert!((discounted(&r, g) - (-1.0 - 0.5)).abs() < 1e-12);
        assert_eq!(discounted(&[], g), 0.0);
    }

    #[test]
    fn sums_count_agreement_only_without_ties() {
        let mut s = Sums::default();
        s.add(1.0, 0.0, -1.0, -2.0); // accepted, demo better: agree
        s.add(1.0, 0.0, -2.0, -1.0); // accepted, policy better: disagree
        s.add(0.0, 1.0, -1.0, -1.0); // rejected, tie
        assert_eq!(s.accepted, 2.0);
        assert_eq!((s.demo_better, s.policy_better, s.agreed), (1.0, 1.0, 1.0));
        assert!((s.return_gap - 2.0).abs() < 1e-12);
    }
}
