//! herd-kinematics on its own: a URDF given as a string (a 3-DoF arm), inverse kinematics for
//! a grid of tip positions, each solved from the same start posture, with the residual error:
//! `cargo run -p herd-kinematics --example ik_from_string`.

use herd_kinematics::{Chain, IkSettings, IkSolver, IkTarget};

const URDF: &str = r#"<robot name="three_link">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="2" effort="1"/></joint>
  <joint name="shoulder" type="revolute"><parent link="l1"/><child link="l2"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" velocity="2" effort="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" velocity="2" effort="1"/></joint>
  <joint name="tool" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0.25 0 0"/></joint>
</robot>"#;

fn main() -> Result<(), herd_kinematics::KinematicsError> {
    let chain = Chain::from_urdf_str(URDF, "three_link.urdf", "base", "tip")?;
    println!(
        "joints {:?}, limits {:?}",
        chain.joint_names(),
        chain.limits()
    );
    let mut solver = IkSolver::new(chain, IkSettings::default());
    let start = [0.0, -0.3, 0.8];
    for x in [0.2, 0.35, 0.5] {
        for y in [-0.2, 0.0, 0.2] {
            let target = IkTarget {
                position: [x, y, 0.2],
                tool_down: false,
                yaw: None,
            };
            let s = solver.solve(&start, &target)?;
            let q: Vec<String> = s.q.iter().map(|v| format!("{v:+.3}")).collect();
            println!(
                "target ({x:.2}, {y:+.2}, 0.20): converged {} in {:>3} steps, error {:.2e} m, q = [{}]",
                s.converged,
                s.iterations,
                s.position_error,
                q.join(", ")
            );
        }
    }
    Ok(())
}
