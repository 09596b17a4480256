//! Median IK solve time over a grid of tool-down targets in the Panda's tabletop workspace.
//!
//! `cargo run --release -p herd-kinematics --example ik_bench [-- <per_axis> <z_table> <x_min> <x_max> <y_half>]`
//!
//! The default box (arm base frame): x ∈ [0.35, 0.65], y ∈ [-0.2, 0.2],
//! z ∈ [z_table + 0.02, z_table + 0.45] with z_table = 0; each target is solved from the ready
//! pose, one thread. Then a tracking run: 2,000 targets along a curve in the same box, about
//! 2 cm apart, each solved from the previous solution (as the Cartesian controller does).

use std::path::Path;

use herd_kinematics::bench::{grid_targets, ik_solve_time, ik_tracking_time, tracking_targets};
use herd_kinematics::{Chain, IkSettings, IkSolver};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let per_axis: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(10);
    let z_table: f64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(0.0);
    let x_min: f64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(0.35);
    let x_max: f64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(0.65);
    let y_half: f64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(0.2);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim/robots/panda.urdf");
    let chain = Chain::from_urdf_file(&path, "panda_link0", "panda_tcp")?;
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let settings = IkSettings {
        rest_posture: Some(ready.to_vec()),
        ..IkSettings::default()
    };
    let mut solver = IkSolver::new(chain, settings);
    let targets = grid_targets(
        [x_min, -y_half, z_table + 0.02],
        [x_max, y_half, z_table + 0.45],
        per_axis,
    );
    let report = ik_solve_time(&mut solver, &ready, &targets)?;
    // Targets that did not converge, with a necessary condition for reachability: with the tool
    // down, link7's origin is 0.2104 m above the TCP and the wrist centre 0.088 m from it
    // horizontally, so the shoulder (0.333 m up) to wrist distance is at least
    // |(r − 0.088, z + 0.2104 − 0.333)|, r the TCP's distance from the base axis; the arm
    // cannot stretch it beyond 0.3266 + 0.3928 = 0.7194 m.
    for target in &targets {
        let solution = solver.solve(&ready, target)?;
        if !solution.converged {
            let [x, y, z] = target.position;
            let r = (x * x + y * y).sqrt();
            let wrist = ((r - 0.088).powi(2) + (z + 0.2104 - 0.333).powi(2)).sqrt();
            println!(
                "not converged: {:?} error {:.4} m; shoulder-wrist distance needed >= {wrist:.4} m (max 0.7194)",
                target.position, solution.position_error
            );
        }
    }
    println!(
        "box x [{x_min}, {x_max}] y [-{y_half}, {y_half}] z [{}, {}], {} targets",
        z_table + 0.02,
        z_table + 0.45,
        targets.len()
    );
    println!("{report:#?}");
    let (min, max) = (
        [x_min, -y_half, z_table + 0.02],
        [x_max, y_half, z_table + 0.45],
    );
    let path = tracking_targets(min, max, 2000, 0.02);
    let tracking = ik_tracking_time(&mut solver, &ready, &path)?;
    println!(
        "tracking, {} targets 0.02 m apart, warm-started:",
        path.len()
    );
    println!("{tracking:#?}");
    Ok(())
}
