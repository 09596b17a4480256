//! herd-demos on its own: scripted demos of every arm task generated in memory (no file),
//! with the demonstrator's success rate and the episode lengths:
//! `cargo run --release -p herd-demos --example in_memory -- [episodes per task] [threads]`.

use herd_demos::{DemoOptions, generate};
use herd_sim::{ArmEnvConfig, Task};

fn main() -> Result<(), herd_demos::DemoError> {
    let mut args = std::env::args().skip(1);
    let n: usize = args
        .next()
        .map_or(20, |s| s.parse().expect("episodes per task"));
    let threads: usize = args.next().map_or(2, |s| s.parse().expect("threads"));
    let options = DemoOptions {
        record_scene: false,
        ..DemoOptions::default()
    };
    for task in Task::ALL {
        let config = ArmEnvConfig::for_task(task);
        let demos = generate(&config, n, 0, &options, threads, None)?;
        let steps: usize = demos.episodes.iter().map(|e| e.len()).sum();
        println!(
            "{:<11} {} episodes, success rate {:.2}, {} steps each, mean return {:.1}",
            task.name(),
            demos.episodes.len(),
            demos.report.success_rate,
            steps / demos.episodes.len().max(1),
            demos
                .episodes
                .iter()
                .map(|e| e.episode_return())
                .sum::<f32>()
                / demos.episodes.len().max(1) as f32
        );
    }
    Ok(())
}
