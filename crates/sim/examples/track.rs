use herd_core::Env;
use herd_sim::*;

#[path = "../tests/common/mod.rs"]
mod common;
use common::*;

fn main() {
    let mut env = env(Task::Reach);
    env.reset(Some(0));
    let home = env.home_tool_position();
    let goal = [home[0] - 0.15, home[1] - 0.15, home[2] - 0.15];
    for i in 0..40 {
        env.step(&action_toward(&env, goal, -1.0));
        let (q, _) = env.joint_state();
        let dq: Vec<f64> = q.iter().zip(env.arm_command()).map(|(a, b)| (a - b) * 1000.0).collect();
        println!("{i}: err {:.3} mm cmd0 {:.4} q-cmd mrad {:.2?}", distance(env.gripper_position(), goal) * 1e3, env.arm_command()[0], dq);
    }
}
