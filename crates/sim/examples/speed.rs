use herd_core::Env;
use herd_sim::*;
use std::time::Instant;

fn main() {
    let task: Task = std::env::args().nth(1).unwrap_or("pick_place".into()).parse().unwrap();
    let mode = std::env::args().nth(2).unwrap_or("cartesian".into());
    let substeps: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(4);
    let iters: usize = std::env::args().nth(4).map(|s| s.parse().unwrap()).unwrap_or(4);
    let mut config = ArmEnvConfig::for_task(task);
    config.robot.urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/robots/panda.urdf").into();
    config.physics.substeps = substeps;
    config.physics.solver_iterations = iters;
    if let Some(p) = std::env::args().nth(5) { config.physics.pgs_iterations = p.parse().unwrap(); }
    if mode == "joint" { config.action_mode = ActionMode::Joint; }
    let mut env = ArmEnv::new(config).unwrap();
    env.reset(Some(1));
    let dim = env.spec().action.slice_len();
    let n = 2000;
    let start = Instant::now();
    let mut rng = 12345u64;
    for _ in 0..n {
        let mut a = vec![0.0f32; dim];
        for v in a.iter_mut() {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            *v = ((rng >> 33) as f64 / (1u64 << 31) as f64 * 2.0 - 1.0) as f32 * 0.2;
        }
        let s = env.step(&a);
        if s.truncated { env.reset(None); }
    }
    println!("{task} {mode} substeps {substeps} iters {iters}: {:.0} steps/s", n as f64 / start.elapsed().as_secs_f64());
}
