//! A demo file goes through the run's demo buffer unchanged: MCAP → `Demos::load` (validation,
//! demo buffer) → the buffer's episodes → MCAP gives the same bytes.

use herd_core::Env;
use herd_demos::{DemoOptions, generate, write_demo_file};
use herd_record::{DemoWriter, Expect, ReadMode, read_demo_file};
use herd_runner::config::{DemoSettings, EnvConfig};
use herd_runner::demos::Demos;
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

/// `n` clean demos of `arm` from `seed` without scenes, generated on `threads`, written to `path`.
fn demo_file(arm: &ArmEnvConfig, n: usize, seed: u64, threads: usize, path: &std::path::Path) {
    let options = DemoOptions {
        record_scene: false,
        ..Default::default()
    };
    let generated = generate(arm, n, seed, &options, threads, None).unwrap();
    write_demo_file(path, arm, seed, &options, &generated).unwrap();
}

/// Writes `file`'s episodes to `path` under `meta` (a file as another writer would have made it).
fn rewrite(file: &herd_record::DemoFile, meta: &herd_record::DemoMeta, path: &std::path::Path) {
    let mut writer = DemoWriter::create(path, meta).unwrap();
    for (episode, seed) in file.episodes.iter().zip(&file.seeds) {
        writer.write_episode(episode, *seed, None).unwrap();
    }
    writer.finish().unwrap();
}

#[test]
fn mcap_to_demo_buffer_to_mcap_is_byte_identical() {
    let arm = ArmEnvConfig::for_task(Task::PickPlace);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pick.mcap");
    demo_file(&arm, 4, 3, 2, &path);

    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();
    let env = EnvConfig::Arm(arm);
    let settings: DemoSettings = toml::from_str(&format!("file = {path:?}")).unwrap();
    let demos = Demos::load(&settings, &env, &spec).unwrap();
    assert_eq!(demos.buffer.len_episodes(), 4);

    let meta = read_demo_file(&path, &Expect::default(), ReadMode::Strict)
        .unwrap()
        .meta;
    let again = dir.path().join("again.mcap");
    let mut writer = DemoWriter::create(&again, &meta).unwrap();
    for (episode, seed) in demos.buffer.episodes().zip(&demos.seeds) {
        writer.write_episode(episode, *seed, None).unwrap();
    }
    writer.finish().unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
}

#[test]
fn demos_recorded_with_another_robot_are_refused_naming_both_hashes() {
    let arm = ArmEnvConfig::for_task(Task::Reach);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("reach.mcap");
    demo_file(&arm, 2, 5, 1, &path);
    let recorded = herd_record::sha256_hex(herd_sim::PANDA_URDF.as_bytes());
    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();
    let settings: DemoSettings = toml::from_str(&format!("file = {path:?}")).unwrap();

    // The same robot loads.
    Demos::load(&settings, &EnvConfig::Arm(arm.clone()), &spec).unwrap();

    // The same geometry under another file's bytes (a comment added) is another robot.
    let other = dir.path().join("other_panda.urdf");
    let text = herd_sim::PANDA_URDF;
    std::fs::write(&other, format!("{text}\n<!-- edited -->\n")).unwrap();
    let theirs = herd_record::sha256_file(&other).unwrap();
    assert_ne!(recorded, theirs);
    let mut changed = arm.clone();
    changed.robot.urdf = Some(other.clone());
    let error = Demos::load(&settings, &EnvConfig::Arm(changed), &spec)
        .err()
        .expect("another robot is refused")
        .to_string();
    for word in [
        path.display().to_string(),
        other.display().to_string(),
        recorded,
        theirs,
    ] {
        assert!(error.contains(&word), "`{error}` does not name `{word}`");
    }
    // The file's path is named once, not twice.
    assert_eq!(
        error.matches(&path.display().to_string()).count(),
        1,
        "{error}"
    );
}

/// `demos.reset_window` narrows where in a demo the reset states are drawn: with `[0.5, 1]`
/// every drawn start replays at least half of its demo, and the default window draws from
/// the first step on.
#[test]
fn reset_states_come_from_the_reset_window() {
    use herd_runner::rollout::Start;
    use rand::SeedableRng;
    let arm = ArmEnvConfig::for_task(Task::PickPlace);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pick.mcap");
    demo_file(&arm, 3, 11, 1, &path);
    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();
    let settings: DemoSettings = toml::from_str(&format!("file = {path:?}")).unwrap();
    assert_eq!(settings.reset_window, [0.0, 1.0]);
    let demos = Demos::load(&settings, &EnvConfig::Arm(arm), &spec).unwrap();
    let steps = demos.episodes[0].len();
    let action_dim = match spec.action {
        herd_core::ActionSpace::Continuous { dim, .. } => dim,
        herd_core::ActionSpace::Discrete { .. } => unreachable!("the arm's actions are continuous"),
    };
    let replayed = |window: [f32; 2]| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        (0..400)
            .map(|_| match demos.draw_start(1.0, window, &mut rng) {
                Start::Demo { actions, .. } => actions.len() / action_dim,
                other => panic!("{other:?}"),
            })
            .collect::<Vec<usize>>()
    };
    let second_half = replayed([0.5, 1.0]);
    assert!(
        second_half.iter().all(|&t| t >= steps / 2 && t < steps),
        "{second_half:?}"
    );
    assert!(second_half.contains(&(steps / 2)) && second_half.contains(&(steps - 1)));
    let whole = replayed([0.0, 1.0]);
    assert!(whole.contains(&0) && whole.iter().any(|&t| t < steps / 2));
    // The window is checked where the config is.
    let err = herd_runner::config::TrainConfig::from_toml(
        &format!(
            "[env]\nkind = \"arm\"\n[algo]\nkind = \"ddpg\"\n[demos]\nfile = {path:?}\nreset_window = [0.6, 0.4]\n"
        ),
        std::path::Path::new("window.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("reset_window"), "{err}");
}

/// A demo file records the environment settings it was made with; a run with other settings
/// (here the controller's joint speed) refuses it before training, naming the file and the
/// setting, while settings that do not move anything (the reward kind) may differ, and a file
/// that records no settings is read as before.
#[test]
fn demos_recorded_with_other_env_settings_are_refused_naming_the_setting() {
    let mut arm = ArmEnvConfig::for_task(Task::Reach);
    arm.control.joint_speed_scale = 3.0;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fast_reach.mcap");
    demo_file(&arm, 2, 5, 1, &path);
    let settings: DemoSettings = toml::from_str(&format!("file = {path:?}")).unwrap();
    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();

    Demos::load(&settings, &EnvConfig::Arm(arm.clone()), &spec).unwrap();
    let mut step_reward = arm.clone();
    step_reward.reward = herd_sim::RewardConfig::Step;
    Demos::load(&settings, &EnvConfig::Arm(step_reward), &spec).unwrap();

    let default = ArmEnvConfig::for_task(Task::Reach);
    let err = Demos::load(&settings, &EnvConfig::Arm(default.clone()), &spec)
        .err()
        .expect("other controller settings are refused")
        .to_string();
    assert!(err.contains("fast_reach.mcap"), "{err}");
    assert!(
        err.contains("control.joint_speed_scale = 3.0 in the demos, 1.0 in this run"),
        "{err}"
    );

    // The same episodes without the recorded settings (as files from before) still load.
    let mut file = read_demo_file(&path, &Expect::default(), ReadMode::Strict).unwrap();
    file.meta.env_config.clear();
    let old = dir.path().join("old.mcap");
    rewrite(&file, &file.meta, &old);
    let settings: DemoSettings = toml::from_str(&format!("file = {old:?}")).unwrap();
    Demos::load(&settings, &EnvConfig::Arm(default), &spec).unwrap();
}

#[test]
fn demos_of_another_demonstrator_revision_are_refused_when_the_config_names_the_generator() {
    let arm = ArmEnvConfig::for_task(Task::Reach);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("reach.mcap");
    demo_file(&arm, 2, 5, 1, &path);
    let file = read_demo_file(&path, &Expect::default(), ReadMode::Strict).unwrap();
    let ours = herd_demos::demonstrator_revision(Task::Reach).to_string();
    assert_eq!(file.meta.generator.get("revision"), Some(&ours));
    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();
    let env = EnvConfig::Arm(arm);
    let load = |path: &std::path::Path, generator: bool| {
        let table = if generator { "\n[generator]\n" } else { "" };
        let settings: DemoSettings = toml::from_str(&format!("file = {path:?}{table}")).unwrap();
        Demos::load(&settings, &env, &spec)
            .err()
            .map(|e| e.to_string())
    };
    assert_eq!(load(&path, true), None, "this build's revision loads");

    // The same episodes under another revision, no revision (files from before) and garbage.
    for (name, revision) in [
        ("older", Some("0")),
        ("unversioned", None),
        ("garbage", Some("x")),
    ] {
        let mut meta = file.meta.clone();
        match revision {
            Some(r) => meta.generator.insert("revision".into(), r.into()),
            None => meta.generator.remove("revision"),
        };
        let other = dir.path().join(format!("{name}.mcap"));
        rewrite(&file, &meta, &other);
        let err = load(&other, true).expect("another revision is refused");
        assert!(err.contains(&format!("{name}.mcap")), "{err}");
        assert!(err.contains("generator.revision"), "{err}");
        assert!(err.contains(&format!("revision {ours}")), "{err}");
        // Without [demos.generator] the config makes no claim about the demonstrator.
        assert_eq!(load(&other, false), None, "{name} loads unchecked");
    }
    // A file that does not say herd's script made it (Python's `herd.demos.save`, other
    // tools) has no revision to check.
    let mut meta = file.meta.clone();
    meta.generator.clear();
    let foreign = dir.path().join("foreign.mcap");
    rewrite(&file, &meta, &foreign);
    assert_eq!(
        load(&foreign, true),
        None,
        "a file of another demonstrator loads"
    );
}

/// A file that records the demonstrator's intended actions (DART's labels) is not replayed
/// from its own actions: its resets replay the executed ones, regenerated at load from each
/// episode's seed with `[demos.generator]`, and reach the file's states bit for bit; the
/// file's own actions would not. Without `[demos.generator]` such resets are refused, naming
/// the file and the setting.
#[test]
fn resets_to_the_states_of_intended_action_demos_replay_the_executed_actions() {
    use herd_runner::rollout::Start;
    use rand::SeedableRng;
    let arm = ArmEnvConfig::for_task(Task::PickPlace);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dart.mcap");
    let options = DemoOptions {
        action_noise: 0.1,
        record_intended: true,
        record_scene: false,
        ..Default::default()
    };
    let generated = generate(&arm, 2, 4, &options, 1, None).unwrap();
    write_demo_file(&path, &arm, 4, &options, &generated).unwrap();
    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();
    let env = EnvConfig::Arm(arm.clone());
    let with = |generator: &str| -> DemoSettings {
        toml::from_str(&format!(
            "file = {path:?}\nreset_fraction = 0.5\n{generator}"
        ))
        .unwrap()
    };
    let settings = with("[generator]\naction_noise = 0.1\nrecord_intended = true\n");
    let demos = Demos::load(&settings, &env, &spec).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut checked = 0;
    while checked < 6 {
        let Start::Demo { seed, actions, .. } = demos.draw_start(1.0, [0.2, 1.0], &mut rng) else {
            continue;
        };
        let i = demos.seeds.iter().position(|s| *s == Some(seed)).unwrap();
        let e = &demos.episodes[i];
        let t = actions.len() / 4;
        let replay = |actions: &[f32]| {
            let mut env = ArmEnv::new(arm.clone()).unwrap();
            let mut obs = env.reset(Some(seed));
            for a in actions.chunks_exact(4) {
                obs = env.step(a).obs;
            }
            obs.observation
        };
        assert_eq!(replay(&actions), e.observation(t), "episode {i}, step {t}");
        assert_ne!(
            replay(&e.actions[..t * 4]),
            e.observation(t),
            "episode {i}, step {t}"
        );
        checked += 1;
    }
    // The same file without the settings to regenerate it: refused for resets.
    let Err(err) = Demos::load(&with(""), &env, &spec) else {
        panic!("resets to intended-action demos without [demos.generator] were accepted");
    };
    let err = err.to_string();
    assert!(
        err.contains("dart.mcap") && err.contains("record_intended"),
        "{err}"
    );
    // Without resets nothing is regenerated.
    let no_resets: DemoSettings = toml::from_str(&format!("file = {path:?}")).unwrap();
    assert!(
        Demos::load(&no_resets, &env, &spec)
            .unwrap()
            .reset_actions
            .is_none()
    );
}
