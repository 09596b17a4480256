//! Random actions never break the physics: no NaN, no divergence, no object through the
//! table (centre below the table top), no object out of the world, the tool never below the
//! table top. 1,000 steps of PickAndPlace by default; with
//! `HERD_LONG=1`, 10,000 steps of every task.

mod common;

use common::*;
use herd_core::Env;
use herd_sim::Task;

fn random_steps(task: Task, steps: usize, seed: u64) {
    let mut env = env(task);
    env.reset(Some(seed));
    let (top, half) = env.table_top();
    let rest = env.object_shape().rest_height();
    let mut lcg = Lcg(seed);
    let mut episodes = 0;
    let mut deepest: f64 = 0.0;
    for t in 0..steps {
        // Exploration-like actions: uniform, with stretches of full-scale pushes.
        let mut action = lcg.action(4);
        if (t / 7) % 3 == 0 {
            action.iter_mut().for_each(|a| *a = a.signum());
        }
        let step = env.step(&action);
        assert!(
            step.obs.first_non_finite().is_none(),
            "{task} step {t}: non-finite observation"
        );
        assert!(!step.info.diverged, "{task} step {t}: physics diverged");
        for (i, p) in env.object_positions().iter().enumerate() {
            let over_table =
                (p[0] - top[0]).abs() < half[0] - 0.01 && (p[1] - top[1]).abs() < half[1] - 0.01;
            if over_table {
                deepest = deepest.max(top[2] + rest - p[2]);
                // Tunnelling: the centre passing the table top. (A hand crushing a block onto
                // the table presses it in transiently, by up to ~1.5 cm; reported below.)
                assert!(
                    p[2] > top[2],
                    "{task} step {t}: object {i} tunnelled into the table: {p:?}"
                );
            }
            assert!(
                p[2] > -0.01 && p[0].abs() < 3.0 && p[1].abs() < 3.0,
                "{task} step {t}: object {i} left the world: {p:?}"
            );
        }
        let g = env.gripper_position();
        assert!(
            g[2] > top[2] - 0.005,
            "{task} step {t}: tool below the table top: {g:?}"
        );
        if step.truncated {
            episodes += 1;
            env.reset(None);
        }
    }
    eprintln!(
        "{task}: {steps} random steps, {episodes} episodes, all valid; deepest object sink into the table {:.2} mm",
        deepest * 1e3
    );
}

fn long(task: Task) {
    if std::env::var("HERD_LONG").is_err() {
        eprintln!("skipped: set HERD_LONG=1 for 10,000 random steps of {task}");
        return;
    }
    random_steps(task, 10_000, 7);
}

#[test]
fn random_actions_keep_the_world_valid_short() {
    random_steps(Task::PickPlace, 1_000, 7);
}

#[test]
fn long_random_reach() {
    long(Task::Reach);
}

#[test]
fn long_random_push() {
    long(Task::Push);
}

#[test]
fn long_random_slide() {
    long(Task::Slide);
}

#[test]
fn long_random_pick_place() {
    long(Task::PickPlace);
}

#[test]
fn long_random_stack() {
    long(Task::Stack);
}
