//! The task contract: dimensions, episode limits, goal sampling, rewards, determinism,
//! snapshots, divergence handling.

mod common;

use common::*;
use herd_core::{ActionSpace, Env};
use herd_sim::vec3::sub;
use herd_sim::{ActionMode, ArmEnv, Snapshot, Task};

#[test]
fn dimensions_follow_the_fetch_layout() {
    for (task, obs, goal) in [
        (Task::Reach, 10, 3),
        (Task::Push, 25, 3),
        (Task::Slide, 25, 3),
        (Task::PickPlace, 25, 3),
        (Task::Stack, 40, 6),
    ] {
        let mut env = env(task);
        let spec = env.spec().clone();
        assert_eq!((spec.observation_dim, spec.goal_dim), (obs, goal), "{task}");
        assert_eq!(spec.action, ActionSpace::Continuous { dim: 4, max_u: 1.0 });
        assert_eq!(spec.name, task.name());
        let o = env.reset(Some(1));
        assert_eq!(
            (
                o.observation.len(),
                o.achieved_goal.len(),
                o.desired_goal.len()
            ),
            (obs, goal, goal)
        );
        // Layout: gripper position first; for object tasks the object position and its
        // offset from the gripper follow.
        let g = env.gripper_position();
        assert_eq!(&o.observation[..3], &g.map(|v| v as f32)[..]);
        if task == Task::Reach {
            assert_eq!(o.achieved_goal, o.observation[..3].to_vec());
        } else {
            let p = env.object_positions()[0];
            assert_eq!(&o.observation[3..6], &p.map(|v| v as f32)[..]);
            let n = env.object_positions().len();
            let rel = 3 + 3 * n;
            assert!((o.observation[rel] - (p[0] - g[0]) as f32).abs() < 1e-6);
            assert_eq!(&o.achieved_goal[..3], &o.observation[3..6]);
        }
    }
}

#[test]
fn observing_the_tool_target_appends_its_lead_and_changes_nothing_else() {
    for task in [Task::Reach, Task::Stack] {
        let mut plain = env(task);
        let mut config = common::config(task);
        config.observe_tool_target = true;
        let mut with = ArmEnv::new(config).unwrap();
        let dim = plain.spec().observation_dim;
        assert_eq!(with.spec().observation_dim, dim + herd_sim::TOOL_TARGET_DIM);
        assert_eq!(with.spec().observation_dim, with.config().observation_dim());
        let (a, b) = (plain.reset(Some(3)), with.reset(Some(3)));
        assert_eq!(a.observation[..], b.observation[..dim], "{task}");
        let mut lcg = Lcg(4);
        let mut largest = 0.0f32;
        for t in 0..40 {
            let action = lcg.action(4);
            let (a, b) = (plain.step(&action).obs, with.step(&action).obs);
            assert_eq!(a.observation[..], b.observation[..dim], "{task} step {t}");
            assert_eq!(
                (a.achieved_goal, a.desired_goal),
                (b.achieved_goal, b.desired_goal)
            );
            let lead = sub(with.tool_target(), with.gripper_position());
            for (k, l) in lead.iter().enumerate() {
                assert_eq!(b.observation[dim + k], *l as f32, "{task} step {t}");
                largest = largest.max(b.observation[dim + k].abs());
            }
        }
        // The hand lags its command under random actions: the values are not all zero.
        assert!(largest > 1e-3, "{task}: largest lead {largest}");
    }
}

#[test]
fn episodes_are_truncated_at_the_limit_and_never_terminated() {
    let mut env = env(Task::Push);
    assert_eq!(env.max_episode_steps(), 50);
    env.reset(Some(2));
    let mut lcg = Lcg(9);
    for t in 1..=50 {
        let step = env.step(&lcg.action(4));
        assert!(!step.terminated);
        assert_eq!(step.truncated, t == 50, "step {t}");
    }
    let mut config = config(Task::Stack);
    config.n_blocks = 3;
    config.extra_steps_per_block = 20;
    let env = ArmEnv::new(config).unwrap();
    assert_eq!(env.max_episode_steps(), 90);
    assert_eq!(env.spec().observation_dim, 55);
    assert_eq!(env.spec().goal_dim, 9);
}

#[test]
fn objects_and_goals_are_sampled_as_in_fetch() {
    for task in [
        Task::Push,
        Task::Slide,
        Task::PickPlace,
        Task::Reach,
        Task::Stack,
    ] {
        let mut env = env(task);
        let params = task.params();
        let home = env.home_tool_position();
        let table_z = env.table_top().0[2];
        let mut in_air = 0;
        let n = 60;
        for seed in 0..n {
            env.reset(Some(seed));
            let objects = env.object_positions();
            for (i, p) in objects.iter().enumerate() {
                let dxy = ((p[0] - home[0]).powi(2) + (p[1] - home[1]).powi(2)).sqrt();
                assert!(
                    dxy >= 0.1 - 1e-6,
                    "{task} seed {seed}: object {i} {dxy} from the gripper"
                );
                assert!(
                    (p[0] - home[0]).abs() <= params.obj_range + 1e-6
                        && (p[1] - home[1]).abs() <= params.obj_range + 1e-6
                );
                assert!((p[2] - table_z - env.object_shape().rest_height()).abs() < 1e-6);
                for q in &objects[..i] {
                    assert!(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() >= 0.1 - 1e-6);
                }
            }
            let goal = env.desired_goal().to_vec();
            for k in 0..2 {
                let centre = home[k] + params.target_offset[k];
                assert!(
                    (goal[k] - centre).abs() <= params.target_range + 1e-9,
                    "{task} goal {goal:?}"
                );
            }
            match task {
                Task::Reach => assert!((goal[2] - home[2]).abs() <= params.target_range + 1e-9),
                Task::Stack => {
                    for p in &objects {
                        let d = ((goal[0] - p[0]).powi(2) + (goal[1] - p[1]).powi(2)).sqrt();
                        assert!(
                            d >= 0.1 - 1e-6,
                            "{task} seed {seed}: tower spot {d} m from a block"
                        );
                    }
                    for (i, g) in goal.chunks(3).enumerate() {
                        assert_eq!((g[0], g[1]), (goal[0], goal[1]), "a tower");
                        assert!((g[2] - (table_z + 0.025 + 0.05 * i as f64)).abs() < 1e-9);
                    }
                }
                _ => {
                    let lift = goal[2] - (table_z + env.object_shape().rest_height());
                    assert!((-1e-9..0.45).contains(&lift));
                    if lift > 1e-9 {
                        in_air += 1;
                    }
                }
            }
        }
        match task {
            Task::PickPlace => assert!(
                (15..=45).contains(&in_air),
                "{in_air} of {n} goals in the air"
            ),
            Task::Push | Task::Slide => assert_eq!(in_air, 0),
            _ => {}
        }
    }
}

#[test]
fn step_rewards_match_the_batched_goal_reward() {
    for task in [Task::Reach, Task::Stack] {
        let mut env = env(task);
        let reward = env.goal_reward().expect("goal task");
        env.reset(Some(4));
        let mut lcg = Lcg(1);
        let (mut achieved, mut desired, mut rewards) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..10 {
            let step = env.step(&lcg.action(4));
            achieved.extend_from_slice(&step.obs.achieved_goal);
            desired.extend_from_slice(&step.obs.desired_goal);
            rewards.push(step.reward);
            assert_eq!(
                step.info.is_success,
                reward.is_success(&step.obs.achieved_goal, &step.obs.desired_goal)
            );
        }
        let mut batched = vec![0.0; rewards.len()];
        reward.compute_reward(&achieved, &desired, &mut batched);
        assert_eq!(batched, rewards);
        // Relabelled with its own achieved goal, every row succeeds.
        reward.compute_reward(&achieved, &achieved, &mut batched);
        assert!(batched.iter().all(|&r| r == 0.0));
    }
}

#[test]
fn stack_alignment_reaches_the_environments_reward_but_not_its_success() {
    let mut config = config(Task::Stack);
    config.stack_alignment = Some(0.02);
    let mut env = ArmEnv::new(config).expect("env builds");
    let reward = env.goal_reward().expect("goal task");
    let start = env.reset(Some(4));
    // The blocks start apart on the table: relabelled with its own achieved goal, every block
    // is at its goal, so the episode counts as a success, but block 1 is not on block 0, so
    // the reward does not count it placed.
    let own = &start.achieved_goal;
    let mut r = [9.0];
    reward.compute_reward(own, own, &mut r);
    assert_eq!(r, [-1.0]);
    assert!(reward.is_success(own, own));
    let step = env.step(&[0.0; 4]);
    reward.compute_reward(&step.obs.achieved_goal, &step.obs.desired_goal, &mut r);
    assert_eq!(step.reward, r[0]);
}

fn run(env: &mut ArmEnv, seed: u64, steps: usize) -> Vec<Vec<f32>> {
    let mut lcg = Lcg(seed);
    let dim = env.spec().action.slice_len();
    (0..steps)
        .map(|_| env.step(&lcg.action(dim)).obs.observation)
        .collect()
}

#[test]
fn snapshot_restore_step_is_bit_identical() {
    let mut env = env(Task::PickPlace);
    env.reset(Some(11));
    run(&mut env, 1, 15);
    let snapshot = env.snapshot();
    let first = run(&mut env, 2, 20);
    let after_first = env.snapshot();
    env.restore(&snapshot).unwrap();
    let second = run(&mut env, 2, 20);
    assert_eq!(first, second);
    assert_eq!(
        after_first.to_bytes(),
        env.snapshot().to_bytes(),
        "full state identical, byte for byte"
    );
    // Into another environment, through bytes.
    let mut other = common::env(Task::PickPlace);
    other
        .restore(&Snapshot::from_bytes(&snapshot.to_bytes()).unwrap())
        .unwrap();
    assert_eq!(run(&mut other, 2, 20), first);
    assert_eq!(other.snapshot().to_bytes(), after_first.to_bytes());
    // A snapshot of another task is refused.
    let mut push = common::env(Task::Push);
    let err = push.restore(&snapshot).unwrap_err();
    assert!(err.to_string().contains("pick_place"), "{err}");
}

#[test]
fn same_seed_same_trajectory() {
    let mut a = env(Task::Stack);
    let mut b = env(Task::Stack);
    let first_a = a.reset(Some(21));
    let first_b = b.reset(Some(21));
    assert_eq!(first_a, first_b);
    assert_eq!(run(&mut a, 5, 30), run(&mut b, 5, 30));
    let other = b.reset(Some(22));
    assert_ne!(other.desired_goal, first_a.desired_goal);
}

#[test]
fn joint_mode_moves_the_joints() {
    let mut config = config(Task::PickPlace);
    config.action_mode = ActionMode::Joint;
    let mut env = ArmEnv::new(config).unwrap();
    assert_eq!(env.spec().action.slice_len(), 8);
    env.reset(Some(1));
    let q0 = env.joint_state().0;
    let mut action = vec![0.0f32; 8];
    action[0] = 1.0;
    for _ in 0..5 {
        env.step(&action);
    }
    let q1 = env.joint_state().0;
    assert!(
        (q1[0] - q0[0] - 0.25).abs() < 0.02,
        "joint 1 moved {} rad",
        q1[0] - q0[0]
    );
    assert!(
        env.try_step(&[0.0; 4]).is_err(),
        "a 4-d action is refused in joint mode"
    );
}

#[test]
fn diverged_physics_truncates_with_the_last_valid_observation() {
    // A speed bound so low that an ordinary push counts as divergence exercises the path.
    let mut config = config(Task::Push);
    config.physics.max_object_speed = 0.05;
    let mut env = ArmEnv::new(config).unwrap();
    env.reset(Some(2));
    let block = env.object_positions()[0];
    let start = env.gripper_position();
    move_to(&mut env, [start[0], start[1], start[2] + 0.1], -1.0, 30, 0);
    move_to(
        &mut env,
        [block[0] - 0.08, block[1], block[2] + 0.1],
        -1.0,
        30,
        2,
    );
    move_to(&mut env, [block[0] - 0.08, block[1], block[2]], -1.0, 30, 2);
    let mut last_valid = None;
    let mut diverged = None;
    for _ in 0..20 {
        let step = env.step(&[1.0, 0.0, 0.0, -1.0]);
        if step.info.diverged {
            diverged = Some(step);
            break;
        }
        last_valid = Some(step);
    }
    let diverged = diverged.expect("the push exceeds 0.05 m/s");
    assert!(diverged.truncated && !diverged.terminated);
    assert_eq!(diverged.obs, last_valid.unwrap().obs);
    // Further steps keep reporting it until the next reset.
    assert!(env.step(&[0.0; 4]).info.diverged);
    env.reset(Some(3));
    assert!(!env.step(&[0.0; 4]).info.diverged);
}

#[test]
fn gripper_command_is_the_finger_target_in_metres_as_in_fetch() {
    let mut env = env(Task::PickPlace);
    env.reset(Some(1));
    for (command, opening) in [(0.02f32, 0.04), (0.5, 0.08), (-0.3, 0.0), (0.04, 0.08)] {
        for _ in 0..8 {
            env.step(&[0.0, 0.0, 0.0, command]);
        }
        assert!(
            (env.finger_opening() - opening).abs() < 1e-3,
            "command {command}: opening {}",
            env.finger_opening()
        );
    }
    // Push keeps the fingers closed whatever the command.
    let mut push = common::env(Task::Push);
    push.reset(Some(1));
    for _ in 0..8 {
        push.step(&[0.0, 0.0, 0.0, 1.0]);
    }
    assert!(push.finger_opening() < 1e-3);
}

/// The finger motor targets move at most `gains.finger_speed`: a close command from fully
/// open takes several steps (a one-step jump slammed the pads into a block and shot it away),
/// and a config without the limit (a huge speed) closes within one step's travel of the
/// motors.
#[test]
fn fingers_close_no_faster_than_the_finger_speed() {
    let config = common::config(Task::PickPlace);
    let per_step = 2.0 * config.gains.finger_speed * config.physics.control_period;
    let mut env = ArmEnv::new(config.clone()).unwrap();
    env.reset(Some(1));
    let open = env.finger_opening();
    env.step(&[0.0, 0.0, 0.0, -1.0]);
    let closed_by = open - env.finger_opening();
    assert!(
        closed_by > 0.5 * per_step && closed_by <= per_step + 1e-3,
        "closed by {closed_by} in one step, limit {per_step}"
    );
    let mut fast = config;
    fast.gains.finger_speed = 1e3;
    let mut env = ArmEnv::new(fast).unwrap();
    env.reset(Some(1));
    env.step(&[0.0, 0.0, 0.0, -1.0]);
    assert!(
        open - env.finger_opening() > 1.5 * per_step,
        "without the limit: {}",
        open - env.finger_opening()
    );
}
