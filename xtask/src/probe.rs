//! `cargo xtask probe-q-filter`: how well a checkpoint's critic ranks demo actions against the
//! policy's, measured against rollouts from the demo states (docs/q_filter.md).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use herd_runner::probe::{MAX_PROBE_STATES, probe_q_filter};

/// Arguments of `cargo xtask probe-q-filter`.
#[derive(Args)]
pub struct ProbeArgs {
    /// Checkpoint to probe (a DDPG or TD3 policy of a goal task).
    #[arg(long)]
    checkpoint: PathBuf,
    /// Demo file whose states are probed [the one the checkpoint's config names].
    #[arg(long)]
    demos: Option<PathBuf>,
    /// Demo states drawn (each costs two rollouts to the end of its episode).
    #[arg(long, default_value_t = 200)]
    states: usize,
    /// Draw the states from the run's training demos only (its config's first `n_demos`
    /// episodes) [every episode of the file]: the critic's fit, not its generalisation.
    #[arg(long)]
    training_demos: bool,
    /// Seed of the draw.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print one JSON line instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Runs `cargo xtask probe-q-filter`.
pub fn run(args: ProbeArgs) -> Result<()> {
    anyhow::ensure!(
        (1..=MAX_PROBE_STATES).contains(&args.states),
        "--states {}: must be in 1..={MAX_PROBE_STATES}",
        args.states
    );
    let p = probe_q_filter(
        &args.checkpoint,
        args.demos.as_deref(),
        args.states,
        args.seed,
        args.training_demos,
    )?;
    if args.json {
        return crate::output::print(serde_json::to_string(&p)?);
    }
    crate::output::print(format_args!(
        "{}: {} demo states of {} ({} {}episodes, seed {}), γ = {}\n\
         filter keeps BC (Q(s,a_E) > Q(s,π(s))): {:.3}\n\
         truly better: demo action {:.3}, policy action {:.3}, tie {:.3}; critic agrees on {:.3} of the non-ties\n\
         critic bias / mean |error|: demo actions {:+.3} / {:.3}, policy actions {:+.3} / {:.3}\n\
         mean Q gap {:+.3} against mean |return gap| {:.3}; success from the states: policy {:.3}, demo action then policy {:.3} ({:.1} s)",
        p.checkpoint.display(),
        p.states,
        p.demos.display(),
        p.episodes,
        if p.training_demos_only {
            "training "
        } else {
            ""
        },
        args.seed,
        p.gamma,
        p.accept_rate,
        p.demo_better_rate,
        p.policy_better_rate,
        p.tie_rate,
        p.agreement,
        p.demo_q_bias,
        p.demo_q_error,
        p.policy_q_bias,
        p.policy_q_error,
        p.mean_q_gap,
        p.mean_return_gap,
        p.policy_success,
        p.demo_then_policy_success,
        p.wall_s,
    ))
}
