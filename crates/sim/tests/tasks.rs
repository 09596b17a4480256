//! The tasks can be solved within their episode limits by a simple script on the state
//! queries the demonstrator will use (a check of the physics and the contract, not a
//! demonstrator).

mod common;

use common::*;
use herd_core::{Env, Step};
use herd_sim::{ArmEnv, Task};

/// Steps toward `goal` until the tool is within `tolerance` (or `max_steps`); returns the
/// steps used and the last step.
fn go(
    env: &mut ArmEnv,
    goal: [f64; 3],
    gripper: f32,
    tolerance: f64,
    max_steps: usize,
) -> (usize, Step) {
    let mut used = 0;
    loop {
        let step = env.step(&action_toward(env, goal, gripper));
        used += 1;
        if distance(env.gripper_position(), goal) < tolerance || used >= max_steps {
            return (used, step);
        }
    }
}

/// Picks object `i` and puts it at `target` (its centre), opening at the end if `release`.
fn pick_and_place(env: &mut ArmEnv, i: usize, target: [f64; 3], release: bool) -> (usize, Step) {
    let block = env.object_positions()[i];
    let mut used = 0;
    let lifted = block[2] + 0.08;
    let tool = env.gripper_position();
    used += go(env, [tool[0], tool[1], tool[2].max(lifted)], 1.0, 0.01, 10).0;
    used += go(
        env,
        [block[0], block[1], tool[2].max(lifted)],
        1.0,
        0.01,
        10,
    )
    .0;
    used += go(env, [block[0], block[1], block[2]], 1.0, 0.004, 12).0;
    for _ in 0..5 {
        env.step(&action_toward(env, [block[0], block[1], block[2]], -1.0));
        used += 1;
    }
    let carry = lifted.max(target[2] + 0.06);
    used += go(env, [block[0], block[1], carry], -1.0, 0.01, 10).0;
    used += go(env, [target[0], target[1], carry], -1.0, 0.01, 12).0;
    let (n, mut last) = go(env, target, -1.0, 0.004, 10);
    used += n;
    if release {
        for _ in 0..3 {
            env.step(&action_toward(env, target, 1.0));
            used += 1;
        }
        let (n, step) = go(env, [target[0], target[1], target[2] + 0.06], 1.0, 0.01, 6);
        used += n;
        last = step;
    }
    (used, last)
}

#[test]
fn scripted_pick_and_place_succeeds_within_fifty_steps() {
    let mut env = env(Task::PickPlace);
    let mut successes = 0;
    let seeds = 0..6;
    for seed in seeds.clone() {
        env.reset(Some(seed));
        let goal = env.desired_goal().to_vec();
        let (used, last) = pick_and_place(&mut env, 0, [goal[0], goal[1], goal[2]], false);
        eprintln!(
            "seed {seed}: {used} steps, success {}, block {:?}, goal {goal:?}",
            last.info.is_success,
            env.object_positions()[0]
        );
        if last.info.is_success && used <= env.max_episode_steps() {
            successes += 1;
        }
    }
    assert_eq!(
        successes,
        seeds.count(),
        "every scripted episode should succeed"
    );
}

#[test]
fn scripted_stack_of_two_succeeds_and_the_tower_stands() {
    let mut env = env(Task::Stack);
    for seed in [1, 2, 3] {
        env.reset(Some(seed));
        let goal = env.desired_goal().to_vec();
        let mut used = 0;
        let mut last = None;
        for i in 0..2 {
            let target = [goal[3 * i], goal[3 * i + 1], goal[3 * i + 2] + 0.003];
            let start = env.object_positions();
            let (n, step) = pick_and_place(&mut env, i, target, true);
            eprintln!(
                "  block {i}: objects {start:.3?} -> {:.3?}, target {target:.3?}",
                env.object_positions()
            );
            used += n;
            last = Some(step);
        }
        let last = last.unwrap();
        eprintln!(
            "seed {seed}: {used} steps, success {}, blocks {:?}",
            last.info.is_success,
            env.object_positions()
        );
        assert!(
            last.info.is_success,
            "seed {seed}: blocks {:?} goal {goal:?}",
            env.object_positions()
        );
        assert!(used <= env.max_episode_steps(), "seed {seed}: {used} steps");
        // The tower stands: after 0.4 s of settling, it moves < 2 mm in 2 s with the hand away.
        for _ in 0..10 {
            env.step(&[0.0, 0.0, 0.0, 1.0]);
        }
        let before = env.object_positions();
        for _ in 0..50 {
            env.step(&[0.0, 0.0, 0.0, 1.0]);
        }
        let after = env.object_positions();
        for k in 0..4 {
            for _ in 0..25 {
                env.step(&[0.0, 0.0, 0.0, 1.0]);
            }
            eprintln!("  +{} s: top block {:?}", k + 1, env.object_positions()[1]);
        }
        for (b, a) in before.iter().zip(&after) {
            assert!(
                distance(*a, *b) < 0.002,
                "seed {seed}: block moved from {b:?} to {a:?}"
            );
        }
    }
}
