use herd_core::Env;
use herd_sim::*;

#[path = "../tests/common/mod.rs"]
mod common;
use common::*;

fn main() {
    let mut env = env(Task::Slide);
    env.reset(Some(4));
    let puck = env.object_positions()[0];
    let start = env.gripper_position();
    let goals = [[start[0], start[1], start[2] + 0.1], [puck[0] - 0.07, puck[1], puck[2] + 0.1], [puck[0] - 0.07, puck[1], puck[2]]];
    for g in goals {
        for i in 0..25 {
            env.step(&action_toward(&env, g, -1.0));
            if i % 4 == 0 { println!("goal {g:.3?} tool {:.3?} puck {:.3?}", env.gripper_position(), env.object_positions()[0]); }
        }
    }
    env.render_png(std::path::Path::new("/tmp/slide.png")).unwrap();
}
