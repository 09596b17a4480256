use herd_core::Env;
use herd_sim::*;
use std::time::Instant;

fn main() {
    let task: Task = std::env::args().nth(1).unwrap_or("pick_place".into()).parse().unwrap();
    let mut config = ArmEnvConfig::for_task(task);
    config.robot.urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/robots/panda.urdf").into();
    let mut env = ArmEnv::new(config).unwrap();
    let obs = env.reset(Some(1));
    println!("home tool {:?} target {:?}", env.gripper_position(), env.tool_target());
    println!("q {:?}", env.joint_state().0);
    println!("cmd {:?}", env.arm_command());
    println!("objects {:?} goal {:?}", env.object_positions(), env.desired_goal());
    println!("obs {:?}", obs.observation);
    for t in 0..50 {
        let s = env.step(&[0.0, 0.0, 0.0, 0.0]);
        if t % 10 == 9 {
            println!("t {t} tool {:?} rot {:?} fingers {:?} obj {:?} div {}", env.gripper_position(), env.gripper_rotation(), env.finger_positions(), env.object_positions(), s.info.diverged);
        }
    }
    // move +x then hold
    for (name, a) in [("+x", [1.0, 0.0, 0.0, 0.0]), ("-z", [0.0, 0.0, -1.0, 0.0]), ("+y", [0.0, 1.0, 0.0, 0.0])] {
        for _ in 0..3 {
            env.step(&a);
        }
        for k in 0..10 {
            env.step(&[0.0, 0.0, 0.0, 0.0]);
            let p = env.gripper_position();
            let t = env.tool_target();
            if k == 0 || k == 9 {
                println!("{name} hold {k}: err {:.2} mm  tool {:?}", ((p[0]-t[0]).powi(2)+(p[1]-t[1]).powi(2)+(p[2]-t[2]).powi(2)).sqrt()*1000.0, p);
            }
        }
    }
    let n = 2000;
    let start = Instant::now();
    let mut rng = 12345u64;
    for _ in 0..n {
        let mut a = [0.0f32; 4];
        for v in a.iter_mut() {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            *v = ((rng >> 33) as f64 / (1u64 << 31) as f64 * 2.0 - 1.0) as f32;
        }
        let s = env.step(&a);
        if s.truncated {
            env.reset(None);
        }
    }
    println!("{:.0} steps/s", n as f64 / start.elapsed().as_secs_f64());
}
