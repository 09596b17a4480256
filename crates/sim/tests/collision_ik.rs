//! The controller's collision rows (`control.avoid_collisions`): the IK keeps the hand and the
//! links off the table and off each other where the commanded tool target would drive them in,
//! and changes nothing where no pair comes within the influence distance.

use herd_core::Env;
use herd_sim::{ArmEnv, ArmEnvConfig, Clearance, Task};

/// Steps `env` with `action` for `steps` control steps; returns the closest clearance met at the
/// commanded posture, the closest at the measured posture (where the motors took the arm), and
/// the lowest measured tool height.
fn drive(env: &mut ArmEnv, action: [f32; 4], steps: usize) -> (Clearance, Clearance, f64) {
    let closer = |best: Option<Clearance>, c: Clearance| match best {
        Some(b) if b.distance <= c.distance => Some(b),
        _ => Some(c),
    };
    let mut commanded: Option<Clearance> = None;
    let mut measured: Option<Clearance> = None;
    let mut lowest = f64::INFINITY;
    for _ in 0..steps {
        env.step(&action);
        let c = env
            .collision_clearance()
            .expect("the Panda has collision shapes");
        commanded = closer(commanded, c);
        let q = env.joint_state().0;
        let c = env.collision_clearance_at(&q).unwrap().unwrap();
        measured = closer(measured, c);
        lowest = lowest.min(env.gripper_position()[2]);
    }
    (commanded.unwrap(), measured.unwrap(), lowest)
}

fn env_with(avoid: bool, edit: impl Fn(&mut ArmEnvConfig)) -> ArmEnv {
    let mut config = ArmEnvConfig {
        task: Task::Reach,
        ..ArmEnvConfig::default()
    };
    config.control.avoid_collisions = avoid;
    edit(&mut config);
    ArmEnv::new(config).unwrap()
}

/// The hand over the table's side edge (the fingers past it, the hand's wide body above it),
/// driven down to a target below the table top: without the rows the commanded posture takes
/// the hand 39 mm into the table and the motors press it 9 mm in; with them the commanded hand
/// keeps the margin and the measured one stays above the top (it slides outward over the edge
/// as it goes down, which the rows allow: they only forbid approaching).
#[test]
fn the_hand_stops_above_the_table_edge() {
    let edit = |c: &mut ArmEnvConfig| {
        c.control.workspace_max[1] = 0.6;
        c.control.workspace_min[2] = 0.25;
    };
    let mut results = Vec::new();
    for avoid in [false, true] {
        let mut env = env_with(avoid, edit);
        env.reset(Some(0));
        // Out to y = 0.52 (the table's edge is at 0.45) at the start height, then down.
        for _ in 0..30 {
            let gap = 0.52 - env.tool_target()[1];
            let a = (gap / 0.05).clamp(-1.0, 1.0) as f32;
            env.step(&[0.0, a, 0.0, -1.0]);
        }
        let (closest, measured, lowest) = drive(&mut env, [0.0, 0.0, -1.0, -1.0], 30);
        println!(
            "rows {avoid}: closest commanded {:.1} mm ({} / {}), measured {:.1} mm, lowest tool height {:.3} m",
            closest.distance * 1e3,
            closest.link,
            closest.other,
            measured.distance * 1e3,
            lowest
        );
        results.push((closest, measured));
    }
    let (without, pressed_without) = &results[0];
    let (with, pressed_with) = &results[1];
    assert_eq!(without.other, "table", "{without:?}");
    assert!(without.distance < 0.0, "{without:?}");
    assert!(with.distance > 0.008, "{with:?}");
    // The motors lag the commanded posture; without the rows they press the hand into the
    // table's soft contact.
    assert!(pressed_without.distance < 0.0, "{pressed_without:?}");
    assert!(pressed_with.distance > 0.0, "{pressed_with:?}");
}

/// The hand driven back toward the robot's base at a low height: without the rows the commanded
/// posture folds link 7 32 mm into the base (the physics stops it there); with them every
/// watched pair keeps the margin, commanded and measured.
#[test]
fn the_hand_stops_short_of_the_base() {
    let edit = |c: &mut ArmEnvConfig| {
        c.control.workspace_min[0] = -0.3;
    };
    let mut results = Vec::new();
    for avoid in [false, true] {
        let mut env = env_with(avoid, edit);
        env.reset(Some(0));
        let (closest, pressed, _) = drive(&mut env, [-1.0, 0.0, -0.3, -1.0], 40);
        println!(
            "rows {avoid}: closest commanded {:.1} mm ({} / {}), measured {:.1} mm ({} / {})",
            closest.distance * 1e3,
            closest.link,
            closest.other,
            pressed.distance * 1e3,
            pressed.link,
            pressed.other,
        );
        results.push((closest, pressed));
    }
    let (without, pressed_without) = &results[0];
    let (with, pressed_with) = &results[1];
    assert!(without.distance < 0.0, "{without:?}");
    assert!(with.distance > 0.008, "{with:?}");
    assert!(pressed_with.distance > 0.005, "{pressed_with:?}");
    assert!(
        pressed_with.distance > pressed_without.distance + 0.005,
        "{pressed_with:?} {pressed_without:?}"
    );
}

/// Inside a task's workspace the rows never bind (a row enters the QP only when the step
/// without it would break it): PickAndPlace episodes swept over the action box step to the same
/// bits with and without them.
#[test]
fn the_rows_change_nothing_inside_the_workspace() {
    let run = |avoid: bool| {
        let mut config = ArmEnvConfig::default();
        config.control.avoid_collisions = avoid;
        let mut env = ArmEnv::new(config).unwrap();
        let mut observations = Vec::new();
        let mut closest = f64::INFINITY;
        for episode in 0..2u64 {
            env.reset(Some(episode));
            for t in 0..env.max_episode_steps() {
                // A deterministic sweep of the action box (all corners and the gripper).
                let k = (t as u64 + 7 * episode) as f32;
                let action = [
                    (k * 0.37).sin(),
                    (k * 0.23).cos(),
                    (k * 0.51).sin(),
                    (k * 0.13).sin(),
                ];
                observations.push(env.step(&action).obs.observation);
                closest = closest.min(env.collision_clearance().unwrap().distance);
            }
        }
        (observations, closest)
    };
    let (with, closest) = run(true);
    let (without, _) = run(false);
    let influence = ArmEnvConfig::default().control.collision_influence;
    println!("closest clearance {:.1} mm", closest * 1e3);
    assert!(
        closest > ArmEnvConfig::default().control.collision_margin,
        "{closest}"
    );
    assert!(
        with == without,
        "the rows changed an episode that never came within {influence} m"
    );
}
