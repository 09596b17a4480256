//! Robot files: a bad one fails with an error naming the file and the element; another arm
//! (renamed, or a different 6-DoF serial chain) loads and is controlled.

mod common;

use herd_sim::{ArmEnv, Task};

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn panda() -> String {
    herd_sim::PANDA_URDF.to_string()
}

fn error_for(path: std::path::PathBuf) -> String {
    let mut config = common::config(Task::PickPlace);
    config.robot.urdf = Some(path);
    match ArmEnv::new(config) {
        Ok(_) => panic!("the file should be refused"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn malformed_urdf_names_the_file() {
    let text = panda().replace("</robot>", "");
    let path = write("malformed.urdf", &text);
    let message = error_for(path);
    assert!(
        message.contains("malformed.urdf") && message.contains("malformed URDF"),
        "{message}"
    );
}

#[test]
fn missing_link_names_the_joint_and_link() {
    let text = panda().replace(
        "<child link=\"panda_link5\"/>",
        "<child link=\"panda_link5x\"/>",
    );
    let path = write("missing_link.urdf", &text);
    let message = error_for(path);
    assert!(
        message.contains("missing_link.urdf")
            && message.contains("panda_joint5")
            && message.contains("panda_link5x"),
        "{message}"
    );
}

#[test]
fn non_serial_chain_names_the_link() {
    // A second parent joint for link 3.
    let extra = r#"<joint name="extra_joint" type="fixed"><parent link="panda_link1"/><child link="panda_link3"/></joint></robot>"#;
    let text = panda().replace("</robot>", extra);
    let path = write("non_serial.urdf", &text);
    let message = error_for(path);
    assert!(
        message.contains("non_serial.urdf")
            && message.contains("panda_link3")
            && message.contains("extra_joint"),
        "{message}"
    );
}

#[test]
fn missing_tip_link_or_finger_joint_names_the_element() {
    let mut config = common::config(Task::PickPlace);
    config.robot.tip_link = "tool0".into();
    let message = ArmEnv::new(config).err().unwrap().to_string();
    assert!(
        message.contains("panda.urdf") && message.contains("tool0"),
        "{message}"
    );
    let mut config = common::config(Task::PickPlace);
    config.robot.finger_joints[1] = "panda_finger_joint9".into();
    let message = ArmEnv::new(config).err().unwrap().to_string();
    assert!(
        message.contains("panda.urdf") && message.contains("panda_finger_joint9"),
        "{message}"
    );
    let mut config = common::config(Task::PickPlace);
    config.robot.urdf = Some("/nonexistent/robot.urdf".into());
    let message = ArmEnv::new(config).err().unwrap().to_string();
    assert!(message.contains("/nonexistent/robot.urdf"), "{message}");
}

#[test]
fn the_robot_is_a_config_value_not_a_constant() {
    // The same arm under other names (and without the `<mimic>` tag) loads once the config
    // names its base, tip and finger elements.
    let text = panda()
        .replace("panda_", "arm_")
        .replace("<mimic joint=\"arm_finger_joint1\"/>", "");
    let path = write("renamed_arm.urdf", &text);
    let mut config = common::config(Task::PickPlace);
    config.robot.urdf = Some(path);
    config.robot.base_link = "arm_link0".into();
    config.robot.tip_link = "arm_tcp".into();
    config.robot.finger_joints = ["arm_finger_joint1".into(), "arm_finger_joint2".into()];
    config.robot.base_position = [0.0, 0.0, 0.45];
    let mut env = ArmEnv::new(config).expect("renamed robot loads");
    herd_core::Env::reset(&mut env, Some(3));
    let start = env.gripper_position();
    for _ in 0..10 {
        herd_core::Env::step(&mut env, &[0.0, 0.0, -0.5, 1.0]);
    }
    let end = env.gripper_position();
    assert!(
        start[2] - end[2] > 0.1,
        "tool moved from {start:?} to {end:?}"
    );
}

#[test]
fn another_serial_arm_loads_and_tracks_the_tool() {
    let mut config = common::config(Task::PickPlace);
    config.robot.urdf =
        Some(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/six_dof_arm.urdf").into());
    config.robot.base_link = "base_link".into();
    config.robot.tip_link = "tcp".into();
    config.robot.finger_joints = ["finger_left_joint".into(), "finger_right_joint".into()];
    // No rest posture: the middle of each joint's range.
    config.robot.rest_posture = Vec::new();
    let mut env = ArmEnv::new(config).expect("6-dof arm loads");
    assert_eq!(env.joint_state().0.len(), 6);
    herd_core::Env::reset(&mut env, Some(3));
    let home = env.home_tool_position();
    assert!(
        common::distance(env.gripper_position(), home) < 2e-3,
        "starts at home: {:?} vs {home:?}",
        env.gripper_position()
    );
    let goal = [home[0] + 0.05, home[1] - 0.05, home[2] - 0.1];
    common::move_to(&mut env, goal, 1.0, 20, 15);
    let error = common::distance(env.gripper_position(), goal);
    assert!(
        error < 2e-3,
        "tool at {:?}, goal {goal:?} ({:.2} mm)",
        env.gripper_position(),
        error * 1e3
    );
}
