//! Physical honesty of the world: resting blocks stay put, a grasp holds, pushing moves a
//! block, a struck puck slides.

mod common;

use common::*;
use herd_core::Env;
use herd_sim::Task;

#[test]
fn block_left_on_the_table_drifts_less_than_a_millimetre_in_ten_seconds() {
    let mut env = env(Task::PickPlace);
    env.reset(Some(3));
    let start = env.object_positions()[0];
    // 10 s = 250 control steps, the arm holding still above.
    let steps = (10.0 / env.config().physics.control_period).round() as usize;
    for _ in 0..steps {
        let step = env.step(&[0.0, 0.0, 0.0, 1.0]);
        assert!(!step.info.diverged);
    }
    let end = env.object_positions()[0];
    let drift = distance(start, end);
    eprintln!("block drift over 10 s: {:.4} mm", drift * 1000.0);
    assert!(drift < 1e-3, "drift {drift} m");
}

/// Opens above the block, descends around it, closes; returns the env holding it.
fn grasp(env: &mut herd_sim::ArmEnv) -> [f64; 3] {
    let block = env.object_positions()[0];
    let above = [block[0], block[1], block[2] + 0.1];
    move_to(env, above, 1.0, 30, 5);
    move_to(env, block, 1.0, 30, 8);
    for _ in 0..10 {
        env.step(&action_toward(env, block, -1.0));
    }
    block
}

#[test]
fn closed_gripper_lifts_a_block_ten_centimetres_and_holds_it_five_seconds() {
    let mut env = env(Task::PickPlace);
    env.reset(Some(5));
    let block = grasp(&mut env);
    let opening = env.finger_opening();
    eprintln!("finger opening on the block: {opening:.4} m");
    assert!(
        (opening - 0.05).abs() < 0.004,
        "fingers should rest on the 5 cm block, opening {opening}"
    );
    let lifted = [block[0], block[1], block[2] + 0.1];
    move_to(&mut env, lifted, -1.0, 30, 10);
    let b = env.object_positions()[0];
    assert!(
        b[2] > block[2] + 0.09,
        "block lifted to {b:?} from {block:?}"
    );
    let relative = |env: &herd_sim::ArmEnv| {
        let b = env.object_positions()[0];
        let g = env.gripper_position();
        [b[0] - g[0], b[1] - g[1], b[2] - g[2]]
    };
    let before = relative(&env);
    let steps = (5.0 / env.config().physics.control_period).round() as usize;
    for _ in 0..steps {
        let step = env.step(&action_toward(&env, lifted, -1.0));
        assert!(!step.info.diverged);
    }
    let after = relative(&env);
    let slip = distance(before, after);
    eprintln!(
        "slip relative to the hand over 5 s: {:.3} mm (block z {:.4})",
        slip * 1000.0,
        env.object_positions()[0][2]
    );
    assert!(slip < 5e-3, "slip {slip} m");
    assert!(env.object_positions()[0][2] > block[2] + 0.09);
}

#[test]
fn pushing_moves_the_block() {
    let mut env = env(Task::Push);
    env.reset(Some(2));
    let block = env.object_positions()[0];
    let start = env.gripper_position();
    move_to(&mut env, [start[0], start[1], start[2] + 0.1], -1.0, 30, 6);
    let behind = [block[0] - 0.08, block[1], block[2] + 0.1];
    move_to(&mut env, behind, -1.0, 30, 3);
    move_to(&mut env, [behind[0], behind[1], block[2]], -1.0, 30, 3);
    assert!(
        distance(env.object_positions()[0], block) < 0.005,
        "block disturbed before the push"
    );
    move_to(&mut env, [block[0] + 0.08, block[1], block[2]], -1.0, 30, 3);
    let moved = env.object_positions()[0];
    eprintln!("pushed block from {block:?} to {moved:?}");
    assert!(
        moved[0] - block[0] > 0.05,
        "block moved only {} m",
        moved[0] - block[0]
    );
    assert!(
        (moved[2] - block[2]).abs() < 0.01,
        "block left the table surface: {moved:?}"
    );
}

#[test]
fn a_struck_puck_slides_beyond_the_hand() {
    let mut env = env(Task::Slide);
    env.reset(Some(4));
    let puck = env.object_positions()[0];
    let start = env.gripper_position();
    move_to(&mut env, [start[0], start[1], start[2] + 0.1], -1.0, 30, 6);
    let behind = [puck[0] - 0.07, puck[1], puck[2] + 0.1];
    move_to(&mut env, behind, -1.0, 30, 3);
    move_to(&mut env, [behind[0], behind[1], puck[2]], -1.0, 30, 5);
    // Strike: half speed (0.6 m/s) along +x for a few steps, then stop. (At Slide's full
    // 1.25 m/s the puck leaves at about 1.7 m/s and slides off the 1.4 m table.)
    let mut hand_end = 0.0;
    for _ in 0..4 {
        env.step(&[0.5, 0.0, 0.0, -1.0]);
        hand_end = env.gripper_position()[0];
    }
    for _ in 0..40 {
        env.step(&[0.0, 0.0, 0.0, -1.0]);
    }
    let end = env.object_positions()[0];
    let hand = env.gripper_position()[0];
    eprintln!(
        "puck from {puck:?} to {end:?}; hand stopped at x = {hand:.3} (after strike {hand_end:.3})"
    );
    assert!(
        end[0] - puck[0] > 0.15,
        "puck moved only {} m",
        end[0] - puck[0]
    );
    assert!(
        end[0] > hand + 0.1,
        "the puck should slide ahead of the hand"
    );
    assert!(
        (end[2] - puck[2]).abs() < 0.01,
        "puck left the table: {end:?}"
    );
}
