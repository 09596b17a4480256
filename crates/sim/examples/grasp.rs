use herd_core::Env;
use herd_sim::*;

#[path = "../tests/common/mod.rs"]
mod common;
use common::*;

fn main() {
    let mut env = env(Task::PickPlace);
    env.reset(Some(5));
    let block = env.object_positions()[0];
    println!("block {block:?} tool {:?}", env.gripper_position());
    let above = [block[0], block[1], block[2] + 0.1];
    move_to(&mut env, above, 1.0, 30, 5);
    println!("above: tool {:?} fingers {:?} rot {:?}", env.gripper_position(), env.finger_positions(), env.gripper_rotation());
    move_to(&mut env, block, 1.0, 30, 8);
    println!("down: tool {:?} fingers {:?} block {:?}", env.gripper_position(), env.finger_positions(), env.object_positions()[0]);
    for i in 0..10 {
        env.step(&action_toward(&env, block, -1.0));
        println!("close {i}: fingers {:?} block {:?}", env.finger_positions(), env.object_states()[0].position);
    }
    let lifted = [block[0], block[1], block[2] + 0.1];
    for i in 0..60 {
        env.step(&action_toward(&env, lifted, -1.0));
        let o = env.object_states()[0];
        if i % 3 == 0 { println!("lift {i}: tool {:?} fingers {:?} block {:?} v {:?}", env.gripper_position(), env.finger_positions(), o.position, o.linear_velocity); }
    }
    env.render_png(std::path::Path::new("/tmp/grasp.png")).unwrap();
    let mut env = common::env(Task::Slide);
    env.reset(Some(4));
    let puck = env.object_positions()[0];
    println!("puck {puck:?} tool {:?}", env.gripper_position());
    let behind = [puck[0] - 0.07, puck[1], puck[2] + 0.1];
    for _ in 0..15 {
        env.step(&action_toward(&env, behind, -1.0));
        println!("tool {:?} target {:?} puck {:?}", env.gripper_position(), env.tool_target(), env.object_positions()[0]);
    }
    env.render_png(std::path::Path::new("/tmp/slide.png")).unwrap();
}
