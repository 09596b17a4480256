//! The Q-filter probe (`herd_runner::probe`): its figures are consistent and repeatable, the
//! critic it reads is the one the policy acts with, and demo files that do not replay in the
//! checkpoint's environment are refused naming the file.

use std::path::Path;

use herd_core::Env;
use herd_demos::{DemoOptions, generate, write_demo_file};
use herd_runner::agent::Agent;
use herd_runner::config::TrainConfig;
use herd_runner::probe::probe_q_filter;
use herd_runner::train::{RunOptions, train};
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

/// A tiny Reach run with demos and behaviour cloning (one short epoch).
fn tiny_reach(demos: &Path) -> TrainConfig {
    let text = format!(
        r#"
[env]
kind = "arm"
task = "reach"
[algo]
kind = "ddpg"
hidden = [32, 32]
[her]
strategy = "future"
[training]
n_epochs = 1
n_cycles = 2
n_envs = 2
n_batches = 4
batch_size = 32
n_test_rollouts = 1
seed = 5
[demos]
file = {demos:?}
n_demos = 2
demo_batch_size = 8
[demos.behaviour_cloning]
q_filter = true
"#
    );
    TrainConfig::from_toml(&text, Path::new("probe.toml")).unwrap()
}

fn demo_file(path: &Path, arm: &ArmEnvConfig, n: usize) {
    let options = DemoOptions {
        record_scene: false,
        ..Default::default()
    };
    let generated = generate(arm, n, 11, &options, 1, None).unwrap();
    write_demo_file(path, arm, 11, &options, &generated).unwrap();
}

#[test]
fn probe_figures_are_consistent_repeatable_and_refuse_foreign_demos() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("reach.mcap");
    let arm = ArmEnvConfig::for_task(Task::Reach);
    demo_file(&demos, &arm, 3);
    let run = dir.path().join("run");
    train(&tiny_reach(&demos), &run, &RunOptions::default()).unwrap();
    let ckpt = run.join("latest.safetensors");

    let p = probe_q_filter(&ckpt, None, 7, 2, false).unwrap();
    assert_eq!(p.states, 7);
    // The run trained on the first 2 of the file's 3 demos: every episode is drawn from
    // unless only the training demos are asked for.
    assert_eq!((p.episodes, p.training_demos_only), (3, false));
    let fit = probe_q_filter(&ckpt, None, 7, 2, true).unwrap();
    assert_eq!((fit.episodes, fit.training_demos_only), (2, true));
    assert_eq!(p.demos, demos);
    assert!((p.gamma - (1.0 - 1.0 / 50.0)).abs() < 1e-6, "γ {}", p.gamma);
    for (name, rate) in [
        ("accept", p.accept_rate),
        ("demo better", p.demo_better_rate),
        ("policy better", p.policy_better_rate),
        ("tie", p.tie_rate),
        ("policy success", p.policy_success),
        ("demo then policy success", p.demo_then_policy_success),
    ] {
        assert!((0.0..=1.0).contains(&rate), "{name} rate {rate}");
    }
    let total = p.demo_better_rate + p.policy_better_rate + p.tie_rate;
    assert!((total - 1.0).abs() < 1e-9, "rates sum to {total}");
    assert!(p.demo_q_error >= p.demo_q_bias.abs() - 1e-9);
    assert!(p.policy_q_error >= p.policy_q_bias.abs() - 1e-9);
    // Reach's sparse rewards are −1 or 0: every return lies in [−1/(1−γ), 0].
    assert!(p.mean_return_gap <= 1.0 / (1.0 - p.gamma as f64));

    // The same draw gives the same figures; another seed draws other states.
    let again = probe_q_filter(&ckpt, None, 7, 2, false).unwrap();
    assert_eq!(
        (p.accept_rate, p.demo_q_bias, p.policy_q_bias),
        (again.accept_rate, again.demo_q_bias, again.policy_q_bias)
    );
    let other = probe_q_filter(&ckpt, None, 7, 3, false).unwrap();
    assert_ne!(p.demo_q_bias, other.demo_q_bias);

    // Demos made under other motor gains do not replay to their recorded states.
    let mut soft = arm.clone();
    soft.gains.arm_stiffness *= 0.5;
    let foreign = dir.path().join("soft.mcap");
    demo_file(&foreign, &soft, 2);
    let err = probe_q_filter(&ckpt, Some(&foreign), 3, 0, false)
        .expect_err("foreign demos are refused")
        .to_string();
    assert!(
        err.contains(&foreign.display().to_string()),
        "`{err}` does not name the demo file"
    );
    assert!(probe_q_filter(&ckpt, None, 0, 0, false).is_err());
}

#[test]
fn q_values_of_the_policys_actions_are_the_q_that_act_reports() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("reach.mcap");
    let arm = ArmEnvConfig::for_task(Task::Reach);
    demo_file(&demos, &arm, 2);
    let config = tiny_reach(&demos);
    let mut env = ArmEnv::new(arm).unwrap();
    let spec = env.spec().clone();
    let mut agent = Agent::new(&config.algo, &spec, None, 32, 1, 0).unwrap();
    let mut obs = Vec::new();
    let mut goals = Vec::new();
    for seed in 0..4 {
        let o = env.reset(Some(seed));
        obs.extend_from_slice(&o.observation);
        goals.extend_from_slice(&o.desired_goal);
    }
    let act = spec.action.slice_len();
    let mut pi = vec![0.0f32; 4 * act];
    let mut q_act = vec![0.0f32; 4];
    agent.act(&obs, &goals, 4, &mut pi, Some(&mut q_act));
    let mut q = vec![0.0f32; 4];
    let gamma = agent.q_values(&obs, &goals, &pi, 4, &mut q);
    assert_eq!(gamma, Some(1.0 - 1.0 / 50.0));
    assert_eq!(q, q_act);
    // Another action gets another value.
    let zero = vec![0.0f32; 4 * act];
    agent.q_values(&obs, &goals, &zero, 4, &mut q);
    assert_ne!(q, q_act);
}
