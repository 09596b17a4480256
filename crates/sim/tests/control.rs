//! Cartesian control through the IK QP: steady-state tool position error below 2 mm with the
//! gripper pointing down across each task's workspace.

mod common;

use common::*;
use herd_core::Env;
use herd_sim::Task;

/// Angle between the tool z axis and world -z, rad.
fn tilt(rotation: [f64; 4]) -> f64 {
    let [x, y, _z, _w] = rotation;
    // z axis of the rotation: third column; its world z component is 1 - 2 (x² + y²).
    let zz = 1.0 - 2.0 * (x * x + y * y);
    (-zz).clamp(-1.0, 1.0).acos()
}

#[test]
fn tool_reaches_targets_across_each_task_workspace_within_two_millimetres() {
    for task in Task::ALL {
        let mut env = env(task);
        env.reset(Some(0));
        let params = task.params();
        let home = env.home_tool_position();
        let table_z = env.table_top().0[2];
        let r = params.obj_range.max(params.target_range).min(0.15);
        let low = table_z + 0.03;
        let heights: Vec<f64> = match task {
            Task::Reach => vec![home[2] - 0.15, home[2] + 0.15],
            Task::PickPlace => vec![low, table_z + 0.3],
            _ => vec![low, table_z + 0.15],
        };
        let mut worst: f64 = 0.0;
        let mut worst_tilt: f64 = 0.0;
        for &z in &heights {
            for dx in [-r, r] {
                for dy in [-r, r] {
                    let goal = [home[0] + dx, home[1] + dy, z];
                    // Rise first so the path does not sweep the table.
                    let p = env.gripper_position();
                    move_to(&mut env, [p[0], p[1], goal[2].max(p[2])], -1.0, 20, 0);
                    move_to(&mut env, goal, -1.0, 40, 12);
                    let error = distance(env.gripper_position(), goal);
                    worst = worst.max(error);
                    worst_tilt = worst_tilt.max(tilt(env.gripper_rotation()));
                    assert!(
                        error < 2e-3,
                        "{task}: target {goal:?} reached {:?} ({:.2} mm)",
                        env.gripper_position(),
                        error * 1e3
                    );
                }
            }
        }
        eprintln!(
            "{task}: worst steady-state error {:.3} mm, worst tilt {:.3} deg",
            worst * 1e3,
            worst_tilt.to_degrees()
        );
        assert!(
            worst_tilt < 1f64.to_radians(),
            "{task}: tool tilted {worst_tilt} rad"
        );
    }
}

#[test]
fn unreachable_targets_are_clipped_and_never_nan() {
    let mut env = env(Task::PickPlace);
    env.reset(Some(0));
    for _ in 0..40 {
        let step = env.step(&[1.0, 1.0, 1.0, 1.0]);
        assert!(step.obs.first_non_finite().is_none());
    }
    let p = env.gripper_position();
    let max = env.config().control.workspace_max;
    assert!(p.iter().all(|v| v.is_finite()));
    assert!(
        (0..3).all(|k| p[k] <= max[k] + 0.01),
        "{p:?} outside the workspace box"
    );
}

/// Tool x speeds (m/s) over 14 full-speed steps in +x after backing off to x = 0.25.
fn forward_speeds(task: Task) -> Vec<(f64, f64)> {
    let mut env = env(task);
    env.reset(Some(1));
    for _ in 0..10 {
        env.step(&[-1.0, 0.0, 0.0, 0.0]);
    }
    let period = env.config().physics.control_period;
    let mut previous = env.gripper_position()[0];
    (0..14)
        .map(|_| {
            env.step(&[1.0, 0.0, 0.0, 0.0]);
            let x = env.gripper_position()[0];
            let speed = (x - previous) / period;
            previous = x;
            (x, speed)
        })
        .collect()
}

#[test]
fn slide_hand_follows_the_full_action_speed_and_other_tasks_keep_the_panda_limits() {
    // Slide: 0.05 m per step (1.25 m/s) is followed within 10 % from x = 0.35 to x = 0.7.
    let slide = forward_speeds(Task::Slide);
    let full = slide.iter().filter(|(x, _)| (0.35..=0.7).contains(x));
    assert!(full.clone().count() >= 6, "{slide:?}");
    for &(x, speed) in full {
        assert!(
            speed > 1.1 && speed < 1.35,
            "Slide at x = {x:.2}: {speed:.2} m/s"
        );
    }
    // Push keeps the Panda's joint velocity limits: clearly slower at the same reach.
    let push = forward_speeds(Task::Push);
    let fastest = push
        .iter()
        .filter(|(x, _)| (0.45..=0.7).contains(x))
        .map(|&(_, speed)| speed)
        .fold(0.0, f64::max);
    assert!(fastest < 1.0, "Push: {push:?}");
}
