//! Recording: `eval --record` writes what it scored (arm episodes with their scenes), and the
//! driving track's hand-coded driver makes demo files that a Zuo et al. run loads.

use std::path::Path;

use herd_record::{EpisodeKind, Expect, ReadMode, read_demo_file};
use herd_runner::config::{EnvConfig, TrainConfig};
use herd_runner::train::{RunOptions, train};

/// A Reach run of a single tiny epoch (the bundled robot).
fn reach_tiny() -> TrainConfig {
    let text = r#"
[env]
kind = "arm"
task = "reach"
[algo]
kind = "ddpg"
hidden = [16, 16]
[her]
strategy = "future"
[training]
n_epochs = 1
n_cycles = 1
n_envs = 1
n_batches = 2
batch_size = 32
n_test_rollouts = 1
seed = 4
"#;
    TrainConfig::from_toml(text, Path::new("reach_tiny.toml")).unwrap()
}

#[test]
fn eval_record_writes_the_scored_episodes_with_scenes() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(&reach_tiny(), &run, &RunOptions::default()).unwrap();
    let ckpt = run.join("latest.safetensors");
    let out = dir.path().join("eval.mcap");
    let summary = herd_runner::eval::evaluate_and_record(&ckpt, 3, 9, Some(&out)).unwrap();
    let plain = herd_runner::eval::evaluate(&ckpt, 3, 9).unwrap();
    assert_eq!(
        (summary.success_rate, summary.mean_return, summary.env_steps),
        (plain.success_rate, plain.mean_return, plain.env_steps),
        "recording must not change what is scored"
    );

    let file = read_demo_file(&out, &Expect::default(), ReadMode::Strict).unwrap();
    assert_eq!(file.meta.kind, EpisodeKind::Recording);
    assert_eq!(file.meta.task, "reach");
    assert_eq!(file.meta.action_mode, "cartesian");
    assert_eq!(file.meta.robot_sha256.len(), 64);
    assert_eq!(file.episodes.len(), 3);
    let steps: usize = file.episodes.iter().map(|e| e.len()).sum();
    assert_eq!(steps as u64, summary.env_steps);
    let mean_return = file
        .episodes
        .iter()
        .map(|e| e.episode_return() as f64)
        .sum::<f64>()
        / 3.0;
    assert!((mean_return - summary.mean_return).abs() < 1e-9);
    let seeds: Vec<Option<u64>> = (0..3)
        .map(|k| Some(herd_demos::episode_seed(9, k)))
        .collect();
    assert_eq!(file.seeds, seeds);
    for (e, scenes) in file.episodes.iter().zip(&file.scenes) {
        let scenes = scenes.as_ref().expect("arm recordings carry scenes");
        assert_eq!(scenes.len(), e.len() + 1);
        assert!(!scenes[0].entities.is_empty());
    }
    // Written atomically: nothing but the run directory and the recording is left behind.
    let mut left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(left, ["eval.mcap", "run"]);
}

#[test]
fn driving_demos_are_deterministic_and_feed_a_zuo_run() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.mcap");
    let b = dir.path().join("b.mcap");
    let summary = herd_runner::record::gen_driving_demos(3, 120, &a, 5, false).unwrap();
    // The one entry of demo generation gives the same file for the driver.
    use herd_runner::record::{DemoSource, generate_demos};
    let driver = DemoSource::by_name("driving", 120).unwrap();
    assert_eq!(
        driver,
        DemoSource::for_env(&EnvConfig::Driving { max_steps: 120 }).unwrap()
    );
    let options = herd_demos::DemoOptions::default();
    generate_demos(&driver, 3, &b, 5, 2, &options, false).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // The arm's spoiling options are refused for the driver, naming the option.
    let noisy = herd_demos::DemoOptions {
        waypoint_jitter: 0.1,
        ..Default::default()
    };
    let err = generate_demos(&driver, 3, &dir.path().join("c.mcap"), 5, 1, &noisy, false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("waypoint_jitter"), "{err}");
    assert!(!dir.path().join("c.mcap").exists());
    let err = DemoSource::by_name("drive", 120).unwrap_err().to_string();
    assert!(err.contains("unknown task `drive`"), "{err}");
    assert!(matches!(
        DemoSource::by_name("push", 120).unwrap(),
        DemoSource::Scripted(arm) if arm.task == herd_sim::Task::Push
    ));
    assert!(DemoSource::for_env(&EnvConfig::Pendulum).is_none());
    assert_eq!((summary.episodes, summary.attempted), (3, 3));
    // The driver keeps the car on the track at 40 km/h: every step moves it forward.
    assert!(summary.mean_length == 120.0, "{summary:?}");
    assert!(summary.mean_return > 100.0, "{summary:?}");

    let env = EnvConfig::Driving { max_steps: 120 };
    let spec = herd_runner::make_env(&env, 0).unwrap().spec().clone();
    let file = read_demo_file(
        &a,
        &Expect::from_spec(&spec, "continuous"),
        ReadMode::Strict,
    )
    .unwrap();
    assert_eq!(file.episodes.len(), 3);
    assert!(file.scenes.iter().all(Option::is_none));

    let text = format!(
        r#"
[env]
kind = "driving"
max_steps = 120
[algo]
kind = "ddpg"
hidden = [16, 16]
[her]
strategy = "none"
[exploration]
noise = "ou"
[training]
n_epochs = 1
n_cycles = 10
n_envs = 1
n_batches = 4
batch_size = 32
n_test_rollouts = 1
[demos]
file = {a:?}
[demos.supervised_critic]
xi_episodes = 100
[demos.integrated_replay]
reward_threshold = 1.0
"#
    );
    let config = TrainConfig::from_toml(&text, Path::new("driving_zuo.toml")).unwrap();
    let run = dir.path().join("zuo");
    train(&config, &run, &RunOptions::default()).unwrap();
    let table = herd_runner::log::ProgressTable::parse(
        &std::fs::read_to_string(run.join("progress.csv")).unwrap(),
    )
    .unwrap();
    // The driver's style, measured the way eval reports it for a learned policy.
    let style = herd_runner::eval::DrivingStyle::of(&file.episodes).unwrap();
    assert!(
        (style.mean_track_pos - 0.5).abs() < 0.15,
        "the driver keeps to the left half: {style:?}"
    );
    assert!(
        style.mean_speed_kmh > 25.0 && style.mean_speed_kmh < 45.0,
        "{style:?}"
    );
    let best = run.join("latest.safetensors");
    let scored = herd_runner::eval::evaluate(&best, 1, 0).unwrap();
    assert!(scored.driving.is_some(), "{scored:?}");
    let supervised = table.column("supervised_loss").unwrap();
    let updates = table.column("updates").unwrap();
    assert!(updates[0] > 0.0, "{updates:?}");
    assert!(
        supervised[0].is_finite() && supervised[0] >= 0.0,
        "{supervised:?}"
    );
}

#[test]
fn eval_judges_success_at_another_threshold_and_scores_alike_on_any_thread_count() {
    use herd_runner::eval::{EvalOptions, evaluate, evaluate_with};
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(&reach_tiny(), &run, &RunOptions::default()).unwrap();
    let ckpt = run.join("latest.safetensors");
    let plain = evaluate(&ckpt, 4, 3).unwrap();
    assert_eq!(plain.distance_threshold, None);
    let at = |d: f64| {
        let options = EvalOptions {
            distance_threshold: Some(d),
            ..EvalOptions::default()
        };
        evaluate_with(&ckpt, 4, 3, &options).unwrap()
    };
    // Judged at the checkpoint's own 5 cm, the rescoring reproduces the environment's
    // reward and success step for step.
    let own = at(0.05);
    assert_eq!(own.distance_threshold, Some(0.05));
    assert_eq!(
        (own.success_rate, own.mean_return, own.env_steps),
        (plain.success_rate, plain.mean_return, plain.env_steps)
    );
    // Every goal of the workspace lies within 10 m, none within a micrometre.
    let wide = at(10.0);
    assert_eq!((wide.success_rate, wide.mean_return), (1.0, 0.0));
    let narrow = at(1e-6);
    assert_eq!(narrow.success_rate, 0.0);
    assert_eq!(narrow.mean_return, -(narrow.env_steps as f64) / 4.0);
    assert_eq!(
        narrow.env_steps, plain.env_steps,
        "the episodes are the same"
    );

    for threads in [1, 2, 3] {
        let options = EvalOptions {
            threads: Some(threads),
            ..EvalOptions::default()
        };
        let s = evaluate_with(&ckpt, 4, 3, &options).unwrap();
        assert_eq!(
            (s.success_rate, s.mean_return, s.env_steps),
            (plain.success_rate, plain.mean_return, plain.env_steps),
            "{threads} threads"
        );
    }

    for (options, needle) in [
        (
            EvalOptions {
                threads: Some(0),
                ..EvalOptions::default()
            },
            "`threads`: 0: must be in 1..=256",
        ),
        (
            EvalOptions {
                distance_threshold: Some(f64::NAN),
                ..EvalOptions::default()
            },
            "`distance_threshold`: NaN: must be a finite distance > 0",
        ),
        (
            EvalOptions {
                distance_threshold: Some(0.0),
                ..EvalOptions::default()
            },
            "`distance_threshold`: 0: must be a finite distance > 0",
        ),
    ] {
        let err = evaluate_with(&ckpt, 4, 3, &options)
            .unwrap_err()
            .to_string();
        assert!(err.contains(needle), "{err}");
    }
}
