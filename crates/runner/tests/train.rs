//! End-to-end behaviour of the runner: determinism of logs and checkpoints, DQN + HER on bit
//! flipping (and its failure without relabelling), checkpoint validation, eval.

use std::path::Path;

use herd_runner::checkpoint;
use herd_runner::checkpoint::FileWriter;
use herd_runner::config::{EnvConfig, GoalStrategy, TrainConfig};
use herd_runner::train::{Hook, RunOptions, resume, train};

fn config(text: &str) -> TrainConfig {
    TrainConfig::from_toml(text, Path::new("test.toml")).unwrap()
}

const PENDULUM_TINY: &str = r#"
[env]
kind = "pendulum"
[algo]
kind = "ddpg"
hidden = [32, 32]
polyak = 0.99
target_update = "update"
action_l2 = 0.0
clip_target = false
[her]
strategy = "none"
[exploration]
noise_eps = 0.1
random_eps = 0.1
warmup_steps = 200
[training]
n_epochs = 2
n_cycles = 2
n_envs = 2
n_batches = 20
batch_size = 64
n_test_rollouts = 2
seed = 3
save_every = 1
"#;

/// `progress.csv` without the wall-time column (the only field that may differ).
fn csv_without_wall_time(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("progress.csv")).unwrap();
    let wall = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == "wall_s")
        .unwrap();
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn same_config_and_seed_give_identical_logs_and_checkpoints() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for threads in [1, 2] {
        let mut c = config(PENDULUM_TINY);
        c.training.threads = threads;
        // The second thread count trains over the first one's runs.
        let over = RunOptions {
            overwrite: true,
            ..RunOptions::default()
        };
        train(&c, &a, &over).unwrap();
        train(&c, &b, &over).unwrap();
        assert_eq!(
            csv_without_wall_time(&a),
            csv_without_wall_time(&b),
            "threads {threads}"
        );
        for file in [
            "latest.safetensors",
            "best.safetensors",
            "epoch_0000.safetensors",
            "epoch_0001.safetensors",
            "config.toml",
        ] {
            let (x, y) = (
                std::fs::read(a.join(file)).unwrap(),
                std::fs::read(b.join(file)).unwrap(),
            );
            assert!(
                x == y,
                "{file} differs between identical runs (threads {threads})"
            );
        }
        assert!(a.join("learning_curve.png").exists());
    }
    // Another seed gives other weights.
    let mut c = config(PENDULUM_TINY);
    c.training.seed = 4;
    let other = dir.path().join("c");
    train(&c, &other, &RunOptions::default()).unwrap();
    assert_ne!(
        std::fs::read(a.join("latest.safetensors")).unwrap(),
        std::fs::read(other.join("latest.safetensors")).unwrap()
    );
}

/// Stack-2, one short epoch: enough to train, checkpoint and evaluate.
const STACK_TINY: &str = r#"
[env]
kind = "arm"
task = "stack"
n_blocks = 2
[algo]
kind = "ddpg"
hidden = [16]
focus_features = true
[training]
n_epochs = 1
n_cycles = 1
n_envs = 1
n_batches = 4
batch_size = 32
n_test_rollouts = 1
seed = 5
"#;

#[test]
fn focus_features_widen_the_input_train_deterministically_and_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, plain) = (
        dir.path().join("a"),
        dir.path().join("b"),
        dir.path().join("p"),
    );
    let c = config(STACK_TINY);
    train(&c, &a, &RunOptions::default()).unwrap();
    train(&c, &b, &RunOptions::default()).unwrap();
    assert_eq!(csv_without_wall_time(&a), csv_without_wall_time(&b));
    let latest = |d: &Path| std::fs::read(d.join("latest.safetensors")).unwrap();
    assert!(
        latest(&a) == latest(&b),
        "identical runs, identical checkpoints"
    );
    // Stack-2 observations hold 40 values; the observation normaliser covers 40 + 6.
    let ckpt = checkpoint::load(&a.join("latest.safetensors")).unwrap();
    assert_eq!(ckpt.tensors["obs_norm.sum"].shape, vec![46]);
    let summary = herd_runner::eval::evaluate(&a.join("latest.safetensors"), 1, 0).unwrap();
    assert_eq!(summary.episodes, 1);
    // Without the features: 40 inputs and other weights.
    let off = config(&STACK_TINY.replace("focus_features = true", "focus_features = false"));
    train(&off, &plain, &RunOptions::default()).unwrap();
    let ckpt = checkpoint::load(&plain.join("latest.safetensors")).unwrap();
    assert_eq!(ckpt.tensors["obs_norm.sum"].shape, vec![40]);
    // With `focus_below`: three more, and a checkpoint that evaluates with them.
    let below = dir.path().join("below");
    let with_below = config(&STACK_TINY.replace(
        "focus_features = true",
        "focus_features = true\nfocus_below = true",
    ));
    train(&with_below, &below, &RunOptions::default()).unwrap();
    let ckpt = checkpoint::load(&below.join("latest.safetensors")).unwrap();
    assert_eq!(ckpt.tensors["obs_norm.sum"].shape, vec![49]);
    let summary = herd_runner::eval::evaluate(&below.join("latest.safetensors"), 1, 0).unwrap();
    assert_eq!(summary.episodes, 1);
}

#[test]
fn checkpoint_for_another_network_is_refused_naming_file_and_tensor() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut c = config(PENDULUM_TINY);
    c.training.n_epochs = 1;
    train(&c, &run, &RunOptions::default()).unwrap();
    let ckpt = run.join("latest.safetensors");
    // Resume a wider network from it.
    let wide = config(&PENDULUM_TINY.replace("hidden = [32, 32]", "hidden = [48, 32]"));
    let err = train(
        &wide,
        &dir.path().join("wide"),
        &RunOptions {
            init_from: Some(ckpt.clone()),
            ..RunOptions::default()
        },
    )
    .expect_err("a mismatched checkpoint must be refused")
    .to_string();
    assert!(
        err.contains("latest.safetensors") && err.contains("algo.hidden"),
        "{err}"
    );
    // A file that is not a checkpoint.
    let junk = dir.path().join("junk.safetensors");
    std::fs::write(&junk, b"not a checkpoint").unwrap();
    let err = checkpoint::load(&junk).err().unwrap().to_string();
    assert!(err.contains("junk.safetensors"), "{err}");
    // Eval reads the run's own config from the checkpoint.
    let summary = herd_runner::eval::evaluate(&ckpt, 3, 0).unwrap();
    assert_eq!(summary.episodes, 3);
    assert_eq!(summary.env_steps, 600);
    // A goal distance means nothing to Pendulum: refused, naming the checkpoint.
    let options = herd_runner::eval::EvalOptions {
        distance_threshold: Some(0.05),
        ..Default::default()
    };
    let err = herd_runner::eval::evaluate_with(&ckpt, 3, 0, &options)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("distance_threshold")
            && err.contains("arm")
            && err.contains("latest.safetensors"),
        "{err}"
    );
    assert!(summary.mean_return < 0.0);
}

fn bitflip(n: usize, strategy: GoalStrategy, epochs: usize) -> TrainConfig {
    let mut c = TrainConfig::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/bitflip_dqn_her.toml"),
    )
    .unwrap();
    c.env = EnvConfig::BitFlip { n };
    c.her.strategy = strategy;
    c.training.n_epochs = epochs;
    c.training.n_cycles = 20;
    c.training.n_test_rollouts = 50;
    c.training.seed = 7;
    c
}

/// The quick version of the student report's result: with relabelling DQN solves 12-bit
/// flipping in a few epochs; without, the same budget leaves it near zero.
#[test]
fn dqn_with_her_solves_bit_flipping_and_fails_without() {
    let dir = tempfile::tempdir().unwrap();
    let with = train(
        &bitflip(12, GoalStrategy::Future, 6),
        &dir.path().join("her"),
        &RunOptions::default(),
    )
    .unwrap();
    let without = train(
        &bitflip(12, GoalStrategy::None, 6),
        &dir.path().join("none"),
        &RunOptions::default(),
    )
    .unwrap();
    assert!(
        with.best_success_rate >= Some(0.9) && with.success_rate >= Some(0.8),
        "DQN + HER: {with:?}"
    );
    assert!(
        without.best_success_rate <= Some(0.1),
        "DQN alone: {without:?}"
    );
}

/// The full runs of issue 2 (40 and 50 bits); minutes, so only with HERD_LONG=1.
#[test]
fn dqn_with_her_solves_40_and_50_bits() {
    if std::env::var("HERD_LONG").is_err() {
        eprintln!("skipped: set HERD_LONG=1 to run the 40/50-bit bit-flipping runs");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // The budgets of configs/bitflip_dqn_her.toml (40 epochs) and bitflip50_dqn_her.toml (100).
    for (n, epochs) in [(40, 40), (50, 100)] {
        let mut c = bitflip(n, GoalStrategy::Future, epochs);
        c.training.n_cycles = 50;
        c.training.n_test_rollouts = 20;
        let s = train(
            &c,
            &dir.path().join(format!("her{n}")),
            &RunOptions::default(),
        )
        .unwrap();
        assert!(s.best_success_rate >= Some(0.9), "{n} bits: {s:?}");
    }
    let mut c = bitflip(40, GoalStrategy::None, 40);
    c.training.n_cycles = 50;
    let s = train(&c, &dir.path().join("none40"), &RunOptions::default()).unwrap();
    assert!(
        s.best_success_rate <= Some(0.1),
        "40 bits without HER: {s:?}"
    );
}

/// Every shipped experiment config parses and validates (typos in presets fail here).
#[test]
fn shipped_configs_are_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut dirs = vec![root];
    let mut checked = 0;
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                if path.file_name().is_some_and(|n| n != "robots") {
                    dirs.push(path);
                }
            } else if path.extension().is_some_and(|e| e == "toml") {
                TrainConfig::load(&path).unwrap_or_else(|e| panic!("{e}"));
                checked += 1;
            }
        }
    }
    assert!(checked >= 10, "only {checked} configs found");
}

/// A loss that turns non-finite stops training with a message naming the last good
/// checkpoint, which stays loadable (here: an absurd learning rate blows the networks up as
/// soon as updates start, in epoch 1).
#[test]
fn non_finite_loss_stops_training_and_keeps_the_last_good_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    // Epoch 0 collects 2 cycles × 2 envs × 200 steps = 800 steps: no update before epoch 1.
    let text = PENDULUM_TINY.replace("warmup_steps = 200", "warmup_steps = 801");
    let mut c = config(&text);
    c.training.n_epochs = 3;
    // Rates a config file may not hold (its validation refuses them), set after parsing to
    // drive the losses to infinity.
    if let herd_runner::config::AlgoConfig::Ddpg {
        actor_lr,
        critic_lr,
        ..
    } = &mut c.algo
    {
        *actor_lr = 1e30;
        *critic_lr = 1e30;
    }
    let run = dir.path().join("run");
    let err = train(&c, &run, &RunOptions::default()).expect_err("training must stop");
    let message = err.to_string();
    assert!(
        message.contains("not finite") && message.contains("latest.safetensors"),
        "{message}"
    );
    assert!(message.contains("epoch 1"), "{message}");
    // The kept checkpoint is epoch 0's; loading it refuses the out-of-range rates its config
    // holds, so its metadata is read directly.
    let latest = run.join("latest.safetensors");
    let bytes = std::fs::read(&latest).unwrap();
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let meta: serde_json::Value =
        serde_json::from_str(&header.metadata().as_ref().unwrap()["herd"]).unwrap();
    assert_eq!(meta["epoch"], 0, "{meta}");
    let refused = checkpoint::load(&latest)
        .err()
        .expect("out-of-range rates refused");
    assert!(refused.to_string().contains("[algo] actor_lr"), "{refused}");
}

/// Writes `n` random-action Pendulum episodes as a demo file for `task`.
fn pendulum_demo_file(path: &Path, task: &str, n: usize) {
    use herd_core::{Env, Episode};
    let mut env = herd_envs::Pendulum::new(11);
    let mut writer =
        herd_record::DemoWriter::create(path, &herd_record::DemoMeta::new(task, 3, 0, 1)).unwrap();
    for i in 0..n {
        let first = env.reset(Some(i as u64));
        let mut episode = Episode::start(env.spec(), &first).unwrap();
        let mut done = false;
        let mut t = 0;
        while !done {
            let action = [((t * 7 + i) % 5) as f32 - 2.0];
            let step = env.step(&action);
            episode.push(&[], &action, &step).unwrap();
            done = step.done();
            t += 1;
        }
        writer
            .write_episode(&episode, Some(i as u64), None)
            .unwrap();
    }
    writer.finish().unwrap();
}

/// Demos in a run: mixed into the batches by Zuo's integrated replay with BC on (the BC loss
/// is logged only when batches hold demo rows), and a file made for another task refused
/// before training, naming the file.
#[test]
fn demos_feed_batches_and_files_for_other_tasks_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("pendulum.mcap");
    pendulum_demo_file(&demos, "pendulum", 3);
    let with_demos = format!(
        "{PENDULUM_TINY}\n[demos]\nfile = {demos:?}\n[demos.behaviour_cloning]\n[demos.integrated_replay]\nreward_threshold = -1.0\n"
    );
    let c = config(&with_demos);
    let run = dir.path().join("run");
    train(&c, &run, &RunOptions::default()).unwrap();
    let text = std::fs::read_to_string(run.join("progress.csv")).unwrap();
    let table = herd_runner::log::ProgressTable::parse(&text).unwrap();
    let bc = table.column("bc_loss").unwrap();
    assert!(
        bc.iter().all(|v| v.is_finite() && *v >= 0.0),
        "bc_loss {bc:?}"
    );

    let other = dir.path().join("other.mcap");
    pendulum_demo_file(&other, "bit_flip", 1);
    let refused = config(&with_demos.replace(&format!("{demos:?}"), &format!("{other:?}")));
    let err = train(
        &refused,
        &dir.path().join("refused"),
        &RunOptions::default(),
    )
    .expect_err("refused")
    .to_string();
    assert!(err.contains("other.mcap") && err.contains("task"), "{err}");
    assert!(
        !dir.path().join("refused").exists(),
        "a refused run leaves no run directory behind"
    );
    // So the same command refuses for the same reason again, not for the directory.
    let again = train(
        &refused,
        &dir.path().join("refused"),
        &RunOptions::default(),
    )
    .expect_err("refused")
    .to_string();
    assert_eq!(again, err);
    // A directory that was there before stays, emptied of what the refused run wrote.
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.txt"), "mine").unwrap();
    train(&refused, &mine, &RunOptions::default()).expect_err("refused");
    assert_eq!(names(&mine), ["notes.txt"]);
}

/// The behaviour-cloning schedule: the Q-filter reports its acceptance only from
/// `q_filter_from` on, and a decaying λ2 leaves the epochs before `decay_from` as they were
/// and changes the ones after.
#[test]
fn the_behaviour_cloning_schedule_acts_at_the_epochs_it_names() {
    let dir = tempfile::tempdir().unwrap();
    let demos = dir.path().join("pendulum.mcap");
    pendulum_demo_file(&demos, "pendulum", 3);
    let base = PENDULUM_TINY.replace("n_epochs = 2", "n_epochs = 3");
    let run = |name: &str, bc: &str| {
        let c = config(&format!(
            "{base}\n[demos]\nfile = {demos:?}\n[demos.behaviour_cloning]\n{bc}"
        ));
        let dir = dir.path().join(name);
        train(&c, &dir, &RunOptions::default()).unwrap();
        let text = std::fs::read_to_string(dir.join("progress.csv")).unwrap();
        herd_runner::log::ProgressTable::parse(&text).unwrap()
    };
    let late = run("late", "q_filter_from = 2\n");
    let accept = late.column("q_filter_accept").unwrap();
    assert!(accept[0].is_nan() && accept[1].is_nan(), "{accept:?}");
    assert!((0.0..=1.0).contains(&accept[2]), "{accept:?}");

    let constant = run("constant", "q_filter = false\n");
    let decaying = run(
        "decaying",
        "q_filter = false\nlambda2_half_life = 0.1\ndecay_from = 1\n",
    );
    let (a, b) = (
        constant.column("bc_loss").unwrap(),
        decaying.column("bc_loss").unwrap(),
    );
    assert_eq!(
        a[0].to_bits(),
        b[0].to_bits(),
        "epoch 0 is before the decay"
    );
    assert_ne!(
        a[2].to_bits(),
        b[2].to_bits(),
        "epoch 2 has 1/1000 of lambda2"
    );
}

/// Every run file of a directory, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn a_run_directory_is_not_trained_over_without_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut long = config(PENDULUM_TINY);
    long.training.n_epochs = 3;
    long.training.n_cycles = 1;
    train(&long, &run, &RunOptions::default()).unwrap();
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    let before = std::fs::read(run.join("best.safetensors")).unwrap();
    let mut short = long.clone();
    short.training.n_epochs = 1;
    short.training.seed = 8;
    let err = train(&short, &run, &RunOptions::default())
        .expect_err("refused")
        .to_string();
    assert!(
        err.contains("--resume") && err.contains("--overwrite"),
        "{err}"
    );
    assert_eq!(std::fs::read(run.join("best.safetensors")).unwrap(), before);
    // --overwrite removes the old run's files first (no epoch_0002 of the longer run stays
    // mixed in) and leaves other files alone.
    let over = RunOptions {
        overwrite: true,
        ..RunOptions::default()
    };
    train(&short, &run, &over).unwrap();
    assert_eq!(
        names(&run),
        [
            "best.safetensors",
            "config.toml",
            "epoch_0000.safetensors",
            "latest.safetensors",
            "learning_curve.png",
            "notes.txt",
            "progress.csv",
            "state.herd"
        ]
    );
}

#[test]
fn altered_checkpoints_and_nan_weights_are_refused_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut c = config(PENDULUM_TINY);
    c.training.n_epochs = 1;
    train(&c, &run, &RunOptions::default()).unwrap();
    let good = checkpoint::load(&run.join("latest.safetensors")).unwrap();
    // One flipped bit in the last tensor byte.
    let mut bytes = std::fs::read(run.join("latest.safetensors")).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    let altered = dir.path().join("altered.safetensors");
    std::fs::write(&altered, &bytes).unwrap();
    let err = checkpoint::load(&altered).err().unwrap().to_string();
    assert!(
        err.contains("altered.safetensors") && err.contains("checksum"),
        "{err}"
    );
    // NaN weights, with a valid checksum, are refused naming the tensor.
    let mut tensors = good.tensors.clone();
    if let herd_learner::TensorData::F32(v) = &mut tensors.get_mut("actor.l0.weight").unwrap().data
    {
        v[3] = f32::NAN;
    }
    let nan = dir.path().join("nan.safetensors");
    checkpoint::save(&nan, &tensors, &good.meta).unwrap();
    let err = checkpoint::load(&nan).err().unwrap().to_string();
    assert!(
        err.contains("nan.safetensors") && err.contains("actor.l0.weight"),
        "{err}"
    );
}

#[test]
fn init_from_a_checkpoint_of_another_config_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut c = config(PENDULUM_TINY);
    c.training.n_epochs = 1;
    train(&c, &run, &RunOptions::default()).unwrap();
    let other = config(&PENDULUM_TINY.replace("polyak = 0.99", "polyak = 0.99\nnormalize = false"));
    let err = train(
        &other,
        &dir.path().join("other"),
        &RunOptions {
            init_from: Some(run.join("latest.safetensors")),
            ..RunOptions::default()
        },
    )
    .expect_err("refused")
    .to_string();
    assert!(
        err.contains("latest.safetensors") && err.contains("algo.normalize"),
        "{err}"
    );
    // Same weights-relevant fields (another seed): accepted.
    let mut same = c.clone();
    same.training.seed = 11;
    train(
        &same,
        &dir.path().join("same"),
        &RunOptions {
            init_from: Some(run.join("latest.safetensors")),
            ..RunOptions::default()
        },
    )
    .unwrap();
}

/// A write failure (a full disk, injected) is an error naming the file; the last complete
/// checkpoint and state stay loadable, no temporary file is left, and resuming from that
/// state gives the run an uninterrupted one gives.
#[test]
fn a_failing_writer_leaves_the_last_checkpoint_and_state_loadable() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    let dir = tempfile::tempdir().unwrap();
    let c = config(PENDULUM_TINY);
    let reference = dir.path().join("reference");
    train(&c, &reference, &RunOptions::default()).unwrap();

    let run = dir.path().join("run");
    let full = Arc::new(AtomicBool::new(false));
    let (flag, set) = (full.clone(), full.clone());
    let options = RunOptions {
        writer: FileWriter::custom(Arc::new(move |path: &Path, bytes: &[u8]| {
            if flag.load(Ordering::SeqCst) {
                // Half the bytes reach the disk, then it is full.
                std::fs::write(path, &bytes[..bytes.len() / 2])?;
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "no space left on device",
                ));
            }
            std::fs::write(path, bytes)
        })),
        hook: Hook::new(Arc::new(move |point: &str| {
            if point == "epoch.state" {
                set.store(true, Ordering::SeqCst);
            }
        })),
        ..RunOptions::default()
    };
    let err = train(&c, &run, &options)
        .expect_err("the disk is full")
        .to_string();
    assert!(
        err.contains("latest.safetensors") && err.contains("no space"),
        "{err}"
    );
    assert!(
        names(&run).iter().all(|n| !n.contains(".herd-tmp-")),
        "{:?}",
        names(&run)
    );
    assert_eq!(
        checkpoint::load(&run.join("latest.safetensors"))
            .unwrap()
            .meta
            .epoch,
        0
    );
    resume(&c, &run, &RunOptions::default()).unwrap();
    assert_eq!(
        csv_without_wall_time(&reference),
        csv_without_wall_time(&run)
    );
    for file in [
        "latest.safetensors",
        "best.safetensors",
        "epoch_0001.safetensors",
    ] {
        assert!(
            std::fs::read(reference.join(file)).unwrap() == std::fs::read(run.join(file)).unwrap(),
            "{file}"
        );
    }
    // A damaged state is refused naming the file.
    let state = run.join("state.herd");
    let mut bytes = std::fs::read(&state).unwrap();
    bytes[100] ^= 0xff;
    std::fs::write(&state, bytes).unwrap();
    let err = resume(&c, &run, &RunOptions::default())
        .expect_err("damaged")
        .to_string();
    assert!(
        err.contains("state.herd") && err.contains("checksum"),
        "{err}"
    );
}

/// Zero test episodes are "no data": empty cells, no success rate, no best checkpoint.
#[test]
fn zero_test_rollouts_report_no_data_and_choose_no_best() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut c = config(PENDULUM_TINY);
    c.training.n_test_rollouts = 0;
    let summary = train(&c, &run, &RunOptions::default()).unwrap();
    assert_eq!(summary.success_rate, None);
    assert_eq!(summary.best_success_rate, None);
    assert!(!run.join("best.safetensors").exists());
    let table = herd_runner::log::ProgressTable::parse(
        &std::fs::read_to_string(run.join("progress.csv")).unwrap(),
    )
    .unwrap();
    assert!(
        table
            .column("test_success")
            .unwrap()
            .iter()
            .all(|v| v.is_nan())
    );
    // Such a run can only be made by building the config in code: config files refuse
    // `n_test_rollouts = 0` (it is bounded to 1..), and so does loading its checkpoint.
    let refused = checkpoint::load(&run.join("latest.safetensors"))
        .err()
        .expect("a checkpoint of a config out of bounds is refused")
        .to_string();
    assert!(refused.contains("n_test_rollouts"), "{refused}");
}

/// A checkpoint's relative robot path that does not resolve says it came from the checkpoint.
#[test]
fn a_missing_robot_path_from_a_checkpoint_says_where_it_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let text = PENDULUM_TINY.replace(
        "[env]\nkind = \"pendulum\"",
        "[env]\nkind = \"arm\"\ntask = \"reach\"\n[env.robot]\nurdf = \"no/such/panda.urdf\"",
    );
    let c = config(&text);
    let meta = checkpoint::CheckpointMeta {
        format: checkpoint::FORMAT.into(),
        config: c.to_toml(),
        epoch: 0,
        env_steps: 0,
        test_success: None,
        sha256: String::new(),
    };
    let path = dir.path().join("arm.safetensors");
    checkpoint::save(&path, &herd_learner::TensorMap::new(), &meta).unwrap();
    let err = checkpoint::load(&path).err().unwrap().to_string();
    assert!(
        err.contains("arm.safetensors")
            && err.contains("no/such/panda.urdf")
            && err.contains("checkpoint's stored config")
            && err.contains("relative"),
        "{err}"
    );
}

/// `--epochs` may extend a finished run: the resumed log equals an uninterrupted longer run's.
#[test]
fn a_finished_run_can_be_extended() {
    let dir = tempfile::tempdir().unwrap();
    let mut c = config(PENDULUM_TINY);
    c.training.n_cycles = 1;
    let mut longer = c.clone();
    longer.training.n_epochs = 3;
    let (run, reference) = (dir.path().join("run"), dir.path().join("reference"));
    train(&longer, &reference, &RunOptions::default()).unwrap();
    train(&c, &run, &RunOptions::default()).unwrap();
    let summary = resume(&longer, &run, &RunOptions::default()).unwrap();
    assert_eq!(summary.epochs, 3);
    assert_eq!(
        csv_without_wall_time(&reference),
        csv_without_wall_time(&run)
    );
    assert!(
        std::fs::read(reference.join("latest.safetensors")).unwrap()
            == std::fs::read(run.join("latest.safetensors")).unwrap()
    );
    // Any other change is refused naming the field.
    let mut other = longer.clone();
    other.training.batch_size = 32;
    let err = resume(&other, &run, &RunOptions::default())
        .expect_err("refused")
        .to_string();
    assert!(
        err.contains("training.batch_size") && err.contains("config.toml"),
        "{err}"
    );
}
