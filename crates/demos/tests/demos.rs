//! Scripted success, file round trips and determinism of demo generation.

use std::path::PathBuf;

use herd_core::{Env, Policy};
use herd_demos::{
    DemoError, DemoOptions, ScriptParams, ScriptedDemonstrator, gen_demos_with_config, generate,
    inspect_command, write_demo_file,
};
use herd_record::{DemoWriter, Expect, ReadMode, export_npz, import_npz, read_demo_file};
use herd_sim::{ArmEnv, Task};

// The examples' helpers: `config(task)` resolves the robot against the workspace root.
#[path = "../examples/common/mod.rs"]
#[allow(dead_code)]
mod common;
use common::config;

fn no_scene() -> DemoOptions {
    DemoOptions {
        record_scene: false,
        ..Default::default()
    }
}

fn expect(task: Task) -> Expect {
    let env = ArmEnv::new(config(task)).unwrap();
    Expect::from_spec(env.spec(), "cartesian")
}

/// The project's bars: 95 % on Reach, Push, PickAndPlace and Stack-2, 64 % on Slide (just
/// under the 65.9 % measured over 1,000 episodes since Slide has the same controller as every
/// task, the Panda's joint speed limits; `docs/arm.md`).
fn bar(task: Task) -> f64 {
    if task == Task::Slide { 0.64 } else { 0.95 }
}

/// What the default suite asks of 40 episodes: the bar minus 7.5 points. With a true rate at
/// the bar, 40 episodes fall that far below it with probability ≈ 2 % (binomial tail, about
/// 2.2 standard deviations), so a pass says the script is near its bar and a failure says it
/// regressed.
fn default_floor(task: Task) -> f64 {
    bar(task) - 0.075
}

#[test]
fn scripted_demonstrator_succeeds_on_every_task() {
    let n = 40;
    for task in Task::ALL {
        let generated = generate(&config(task), n, 1, &no_scene(), 2, None).unwrap();
        let rate = generated.report.success_rate;
        eprintln!("{task}: scripted success {rate:.3} over {n} episodes");
        assert!(
            rate >= default_floor(task),
            "{task}: success {rate} over {n} episodes"
        );
        assert_eq!(generated.report.attempted, n);
        assert!(generated.episodes.iter().all(|e| e.is_demo));
    }
}

/// Stack with three blocks: 363 of 400 measured episodes succeed (seeds 0 and 1, 200 each, 91 %); the
/// bar is 90 %, and 40 episodes must reach it minus 7.5 points. Before the empty hand crossed
/// the two-block tower high enough, the script knocked it over on the way to the third block
/// and succeeded in 45 of 100.
#[test]
fn scripted_demonstrator_stacks_three_blocks() {
    let mut stack3 = config(Task::Stack);
    stack3.n_blocks = 3;
    let n = 40;
    let generated = generate(&stack3, n, 1, &no_scene(), 2, None).unwrap();
    let rate = generated.report.success_rate;
    eprintln!("stack, 3 blocks: scripted success {rate:.3} over {n} episodes");
    assert!(
        rate >= 0.90 - 0.075,
        "stack, 3 blocks: success {rate} over {n} episodes"
    );
}

/// `HERD_LONG=1`: the demonstrator's success measurement, 1,000 seeded episodes per task.
#[test]
fn long_scripted_success_over_a_thousand_episodes() {
    if std::env::var("HERD_LONG").is_err() {
        eprintln!("skipped: set HERD_LONG=1 for 1,000 episodes per task");
        return;
    }
    let n = 1000;
    let mut failures = Vec::new();
    for task in Task::ALL {
        let start = std::time::Instant::now();
        let generated = generate(&config(task), n, 0, &no_scene(), 2, None).unwrap();
        let rate = generated.report.success_rate;
        println!(
            "{task}: scripted success {rate:.3} over {n} episodes (bar {}), {:.1} s",
            bar(task),
            start.elapsed().as_secs_f64()
        );
        if rate < bar(task) {
            failures.push(format!("{task}: {rate}"));
        }
    }
    assert!(failures.is_empty(), "below the bar: {failures:?}");
}

#[test]
fn the_demonstrator_is_a_policy_reading_only_the_observation() {
    // Driving the env by hand with the policy gives the same episode as `generate`.
    let config = config(Task::PickPlace);
    let generated = generate(&config, 1, 5, &no_scene(), 1, None).unwrap();
    let mut env = ArmEnv::new(config.clone()).unwrap();
    let mut obs = env.reset(Some(generated.seeds[0]));
    let mut policy = ScriptedDemonstrator::new(
        ScriptParams::from_config(&config),
        DemoOptions::default(),
        0,
    );
    policy.reset();
    let mut action = [0.0f32; 4];
    for t in 0..generated.episodes[0].len() {
        policy.act(&obs, &mut action);
        assert_eq!(&action[..], generated.episodes[0].action(t), "step {t}");
        obs = env.step(&action).obs;
    }
    assert!(generated.episodes[0].success());
}

#[test]
fn with_the_tool_target_observed_the_demonstrator_acts_the_same() {
    // The script reads the Fetch part of the observation: the three appended values change
    // neither its actions nor its episodes' other values, and the file's layout says them.
    let plain = config(Task::Stack);
    let mut observed = plain.clone();
    observed.observe_tool_target = true;
    let a = generate(&plain, 2, 5, &no_scene(), 1, None).unwrap();
    let b = generate(&observed, 2, 5, &no_scene(), 1, None).unwrap();
    let dim = plain.observation_dim();
    assert_eq!(
        b.episodes[0].observation_dim,
        dim + herd_sim::TOOL_TARGET_DIM
    );
    for (x, y) in a.episodes.iter().zip(&b.episodes) {
        assert_eq!(x.len(), y.len());
        assert!(y.success());
        for t in 0..x.len() {
            assert_eq!(x.action(t), y.action(t), "step {t}");
            assert_eq!(x.observation(t), &y.observation(t)[..dim], "step {t}");
        }
    }
}

fn temp(name: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    (dir, path)
}

#[test]
fn mcap_to_episodes_to_mcap_is_exact() {
    let config = config(Task::PickPlace);
    let options = DemoOptions::default();
    let generated = generate(&config, 3, 7, &options, 2, None).unwrap();
    assert_eq!(generated.scenes.as_ref().unwrap().len(), 3);
    let (dir, path) = temp("pick.mcap");
    write_demo_file(&path, &config, 7, &options, &generated).unwrap();
    let file = read_demo_file(&path, &expect(Task::PickPlace), ReadMode::Strict).unwrap();
    assert_eq!(file.episodes, generated.episodes);
    assert_eq!(
        file.seeds,
        generated.seeds.iter().map(|s| Some(*s)).collect::<Vec<_>>()
    );
    let scenes: Vec<_> = file.scenes.iter().map(|s| s.clone().unwrap()).collect();
    assert_eq!(&scenes, generated.scenes.as_ref().unwrap());
    assert_eq!(file.meta.seed, Some(7));
    assert_eq!(file.meta.generator["demonstrator"], "scripted");
    assert_eq!(file.meta.robot_sha256.len(), 64);

    let again = dir.path().join("again.mcap");
    let mut writer = DemoWriter::create(&again, &file.meta).unwrap();
    for i in 0..file.episodes.len() {
        writer
            .write_episode(&file.episodes[i], file.seeds[i], file.scenes[i].as_deref())
            .unwrap();
    }
    writer.finish().unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
}

#[test]
fn same_seed_gives_the_same_bytes_on_one_and_two_threads() {
    let config = config(Task::Stack);
    let options = DemoOptions {
        action_noise: 0.1,
        waypoint_jitter: 0.005,
        poor_fraction: 0.5,
        ..Default::default()
    };
    let (dir, one) = temp("one.mcap");
    let two = dir.path().join("two.mcap");
    let other = dir.path().join("other.mcap");
    let a = generate(&config, 3, 11, &options, 1, None).unwrap();
    let b = generate(&config, 3, 11, &options, 2, None).unwrap();
    let c = generate(&config, 3, 12, &options, 2, None).unwrap();
    write_demo_file(&one, &config, 11, &options, &a).unwrap();
    write_demo_file(&two, &config, 11, &options, &b).unwrap();
    write_demo_file(&other, &config, 12, &options, &c).unwrap();
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
    assert_ne!(std::fs::read(&one).unwrap(), std::fs::read(&other).unwrap());
    // Episode i does not depend on how many episodes are generated.
    let first = generate(&config, 1, 11, &options, 1, None).unwrap();
    assert_eq!(first.episodes[0], a.episodes[0]);
}

#[test]
fn npz_to_mcap_to_npz_round_trips_generated_demos() {
    let config = config(Task::Push);
    let options = no_scene();
    let generated = generate(&config, 3, 3, &options, 2, None).unwrap();
    let (dir, npz) = temp("push.npz");
    export_npz(&npz, &generated.episodes).unwrap();
    let imported = import_npz(&npz).unwrap();
    assert_eq!(imported.len(), 3);
    for (a, b) in imported.iter().zip(&generated.episodes) {
        assert_eq!(a.observations, b.observations);
        assert_eq!(a.actions, b.actions);
        assert_eq!(a.rewards, b.rewards);
        assert_eq!(a.is_success, b.is_success);
    }
    let mcap = dir.path().join("push.mcap");
    let via = herd_demos::Generated {
        episodes: imported,
        ..generated.clone()
    };
    write_demo_file(&mcap, &config, 3, &options, &via).unwrap();
    let file = read_demo_file(&mcap, &expect(Task::Push), ReadMode::Strict).unwrap();
    let back = dir.path().join("back.npz");
    export_npz(&back, &file.episodes).unwrap();
    assert_eq!(std::fs::read(&npz).unwrap(), std::fs::read(&back).unwrap());
}

#[test]
fn a_file_for_another_task_is_refused_naming_the_file() {
    let config = config(Task::Reach);
    let (_dir, path) = temp("reach.mcap");
    let generated = generate(&config, 1, 0, &no_scene(), 1, None).unwrap();
    write_demo_file(&path, &config, 0, &no_scene(), &generated).unwrap();
    let err = read_demo_file(&path, &expect(Task::PickPlace), ReadMode::Strict).unwrap_err();
    let text = err.to_string();
    assert!(text.contains(&path.display().to_string()), "{text}");
    assert!(text.contains("task") && text.contains("reach"), "{text}");
}

#[test]
fn imperfect_demos_are_imperfect_and_the_rate_is_reported() {
    let config = config(Task::PickPlace);
    let poor = DemoOptions {
        poor_fraction: 1.0,
        ..no_scene()
    };
    let generated = generate(&config, 12, 2, &poor, 2, None).unwrap();
    assert_eq!(generated.report.poor_episodes, 12);
    let clean = generate(&config, 12, 2, &no_scene(), 2, None).unwrap();
    assert!(
        generated.report.success_rate < clean.report.success_rate,
        "poor {} vs clean {}",
        generated.report.success_rate,
        clean.report.success_rate
    );
    // Noise changes the actions but the script still mostly succeeds.
    let noisy = DemoOptions {
        action_noise: 0.1,
        waypoint_jitter: 0.005,
        ..no_scene()
    };
    let noisy = generate(&config, 12, 2, &noisy, 2, None).unwrap();
    assert_ne!(noisy.episodes[0].actions, clean.episodes[0].actions);
    assert!(
        noisy.report.success_rate >= 0.75,
        "{}",
        noisy.report.success_rate
    );

    let only = DemoOptions {
        only_successful: true,
        poor_fraction: 0.5,
        ..no_scene()
    };
    let kept = generate(&config, 6, 2, &only, 2, None).unwrap();
    assert_eq!(kept.episodes.len(), 6);
    assert!(kept.episodes.iter().all(|e| e.success()));
    assert!(kept.report.attempted >= 6);
    assert!(kept.report.success_rate <= 1.0);

    let bad = DemoOptions {
        poor_fraction: 1.5,
        ..no_scene()
    };
    let err = generate(&config, 1, 0, &bad, 1, None).unwrap_err();
    assert!(
        matches!(
            err,
            DemoError::Option {
                field: "poor_fraction",
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn gen_demos_and_inspect_commands() {
    let config = config(Task::Reach);
    let (_dir, path) = temp("reach.mcap");
    let summary =
        gen_demos_with_config(&config, 4, &path, 9, 2, DemoOptions::default(), false).unwrap();
    assert_eq!(summary.episodes, 4);
    assert_eq!(summary.bytes, std::fs::metadata(&path).unwrap().len());
    assert!(summary.success_rate > 0.5);
    let text = inspect_command(&path).unwrap();
    assert!(text.contains("reach"), "{text}");
    let missing = path.with_file_name("missing.mcap");
    let err = inspect_command(&missing).unwrap_err().to_string();
    assert!(err.contains("missing.mcap"), "{err}");
    let err = herd_demos::gen_demos_command(
        "pickandplace",
        1,
        &path,
        0,
        1,
        DemoOptions::default(),
        false,
    )
    .unwrap_err();
    assert!(matches!(err, DemoError::UnknownTask(_)), "{err}");
}

/// The gripper's horizontal offset from the object at the first step the object is 2 cm above
/// its start, per episode that lifts it (PickAndPlace layout: gripper, then object).
fn grasp_offsets(episodes: &[herd_core::Episode]) -> Vec<f32> {
    episodes
        .iter()
        .filter_map(|e| {
            let start_z = e.observation(0)[5];
            (0..=e.len())
                .map(|t| e.observation(t))
                .find_map(|o| (o[5] > start_z + 0.02).then(|| (o[0] - o[3]).hypot(o[1] - o[4])))
        })
        .collect()
}

#[test]
fn grasp_jitter_holds_the_object_off_centre_and_still_places_it() {
    let config = config(Task::PickPlace);
    let clean = generate(&config, 8, 5, &no_scene(), 2, None).unwrap();
    let jittered = DemoOptions {
        grasp_jitter: 0.008,
        ..no_scene()
    };
    let jittered = generate(&config, 8, 5, &jittered, 2, None).unwrap();
    let (clean_offsets, offsets) = (
        grasp_offsets(&clean.episodes),
        grasp_offsets(&jittered.episodes),
    );
    // Clean grasps are centred to about a millimetre; the fingers re-centre the object
    // across them, so the jitter shows along them.
    assert!(
        clean_offsets.iter().all(|&d| d < 0.0015),
        "{clean_offsets:?}"
    );
    assert_eq!(offsets.len(), clean_offsets.len());
    assert!(
        offsets.iter().filter(|&&d| d > 0.0025).count() >= 4,
        "{offsets:?}"
    );
    assert!(
        offsets.iter().all(|&d| d <= 0.017),
        "clipped at 2 std: {offsets:?}"
    );
    assert!(
        jittered.report.success_rate >= 0.75,
        "{}",
        jittered.report.success_rate
    );
    // Unset, nothing is drawn: the clean demos are those of the default options.
    let default = generate(&config, 8, 5, &DemoOptions::default(), 2, None).unwrap();
    assert_eq!(default.episodes, clean.episodes);
    let bad = DemoOptions {
        grasp_jitter: f32::NAN,
        ..no_scene()
    };
    let err = generate(&config, 1, 0, &bad, 1, None).unwrap_err();
    assert!(err.to_string().contains("grasp_jitter"), "{err}");
}

#[test]
fn record_intended_keeps_the_noisy_states_and_labels_them_with_the_clean_actions() {
    // DART's labels: the same seed and noise visit the same states, and every recorded action
    // is what the clean demonstrator does at that state (not the noisy one that was executed).
    let config = config(Task::PickPlace);
    let noisy = DemoOptions {
        action_noise: 0.1,
        ..no_scene()
    };
    let intended = DemoOptions {
        record_intended: true,
        ..noisy.clone()
    };
    let executed = generate(&config, 2, 4, &noisy, 1, None).unwrap();
    let labelled = generate(&config, 2, 4, &intended, 1, None).unwrap();
    for (e, l) in executed.episodes.iter().zip(&labelled.episodes) {
        assert_eq!(e.observations, l.observations);
        assert_eq!(e.rewards, l.rewards);
        assert_ne!(e.actions, l.actions);
        let mut clean = ScriptedDemonstrator::new(
            ScriptParams::from_config(&config),
            DemoOptions::default(),
            0,
        );
        clean.reset();
        let mut action = [0.0f32; 4];
        for t in 0..l.len() {
            let obs = herd_core::GoalObs {
                observation: l.observation(t).to_vec(),
                achieved_goal: l.achieved_goal(t).to_vec(),
                desired_goal: l.desired_goal(t).to_vec(),
            };
            clean.act(&obs, &mut action);
            assert_eq!(&action[..], l.action(t), "step {t}");
        }
    }
    // Without noise there is nothing to label: refused, naming the field.
    let bad = DemoOptions {
        record_intended: true,
        ..no_scene()
    };
    let err = generate(&config, 1, 0, &bad, 1, None).unwrap_err();
    assert!(
        matches!(
            err,
            DemoError::Option {
                field: "record_intended",
                ..
            }
        ),
        "{err}"
    );
}
