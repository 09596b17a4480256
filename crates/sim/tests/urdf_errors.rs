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

/// The Panda file with the first occurrence of `from` replaced by `to`, refused with a
/// message naming the file and every word of `words`.
fn refused(name: &str, from: &str, to: &str, words: &[&str]) {
    let text = panda();
    assert!(text.contains(from), "fixture lacks `{from}`");
    let path = write(name, &text.replacen(from, to, 1));
    let message = error_for(path);
    assert!(message.contains(name), "{message}");
    for word in words {
        assert!(message.contains(word), "`{message}` does not name `{word}`");
    }
}

#[test]
fn nan_zero_or_negative_masses_are_refused_naming_the_link() {
    // panda_link3 is moved by panda_joint3; each value used to reach the physics step.
    for (name, mass, detail) in [
        ("nan_mass.urdf", "NaN", "NaN"),
        ("negative_mass.urdf", "-2.25", "-2.25"),
        ("zero_mass.urdf", "0", "panda_joint3"),
    ] {
        refused(
            name,
            r#"<mass value="2.25"/>"#,
            &format!(r#"<mass value="{mass}"/>"#),
            &["link `panda_link3`", "<mass>", detail],
        );
    }
}

#[test]
fn bad_inertias_are_refused_naming_the_link() {
    let from =
        r#"<inertia ixx="1.356e-02" ixy="0" ixz="0" iyy="1.356e-02" iyz="0" izz="5.513e-03"/>"#;
    for (name, to, detail) in [
        (
            "nan_inertia.urdf",
            r#"<inertia ixx="NaN" ixy="0" ixz="0" iyy="1.356e-02" iyz="0" izz="5.513e-03"/>"#,
            "non-finite",
        ),
        (
            "negative_inertia.urdf",
            r#"<inertia ixx="-1.356e-02" ixy="0" ixz="0" iyy="1.356e-02" iyz="0" izz="5.513e-03"/>"#,
            "positive definite",
        ),
        (
            "zero_inertia.urdf",
            r#"<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#,
            "positive definite",
        ),
        (
            "triangle_inertia.urdf",
            r#"<inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="5e-2"/>"#,
            "triangle inequality",
        ),
    ] {
        refused(name, from, to, &["link `panda_link3`", "<inertia>", detail]);
    }
}

#[test]
fn finger_limit_lower_above_upper_is_refused_naming_the_joint() {
    refused(
        "finger_limits.urdf",
        r#"<limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>"#,
        r#"<limit lower="0.05" upper="0.04" effort="20" velocity="0.2"/>"#,
        &[
            "joint `panda_finger_joint1`",
            "<limit>",
            "lower 0.05 upper 0.04",
        ],
    );
    refused(
        "finger_nan_limit.urdf",
        r#"<limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>"#,
        r#"<limit lower="0.0" upper="NaN" effort="20" velocity="0.2"/>"#,
        &["joint `panda_finger_joint1`", "<limit>"],
    );
    refused(
        "finger_nan_effort.urdf",
        r#"<limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>"#,
        r#"<limit lower="0.0" upper="0.04" effort="inf" velocity="0.2"/>"#,
        &["joint `panda_finger_joint1`", "<limit effort>"],
    );
}

#[test]
fn non_finite_origins_axes_and_sizes_are_refused_naming_the_element() {
    refused(
        "finger_axis.urdf",
        r#"<axis xyz="0 1 0"/>"#,
        r#"<axis xyz="0 NaN 0"/>"#,
        &["joint `panda_finger_joint1`", "<axis xyz>"],
    );
    refused(
        "finger_origin.urdf",
        r#"<origin xyz="0 0 0.0584" rpy="0 0 0"/>"#,
        r#"<origin xyz="0 0 inf" rpy="0 0 0"/>"#,
        &["joint `panda_finger_joint1`", "<origin>"],
    );
    refused(
        "finger_box.urdf",
        r#"<geometry><box size="0.022 0.016 0.054"/></geometry>"#,
        r#"<geometry><box size="0.022 -0.016 0.054"/></geometry>"#,
        &["link `panda_leftfinger`", "<box size>"],
    );
    refused(
        "inertial_origin.urdf",
        r#"<origin xyz="0 0.008 0.027" rpy="0 0 0"/>"#,
        r#"<origin xyz="0 0.008 0.027" rpy="NaN 0 0"/>"#,
        &["link `panda_leftfinger`", "<inertial> <origin>"],
    );
}

#[test]
fn duplicate_link_or_joint_names_are_refused() {
    refused(
        "duplicate_link.urdf",
        r#"<link name="panda_tcp"/>"#,
        r#"<link name="panda_tcp"/><link name="panda_tcp"/>"#,
        &["link `panda_tcp`", "twice"],
    );
    let extra = r#"<link name="spare"/><joint name="panda_joint4" type="fixed"><parent link="panda_hand"/><child link="spare"/></joint></robot>"#;
    let path = write("duplicate_joint.urdf", &panda().replace("</robot>", extra));
    let message = error_for(path);
    assert!(
        message.contains("duplicate_joint.urdf")
            && message.contains("joint `panda_joint4`")
            && message.contains("twice"),
        "{message}"
    );
}

#[test]
fn values_beyond_f32_physics_are_refused_naming_the_element() {
    // Both found by the fuzz test (`fuzz_urdf.rs`); each panicked in a clamp inside the
    // physics step: a finite f64 that is infinite in f32, and a moment of inertia lost next
    // to the other two in f32.
    refused(
        "huge_origin.urdf",
        r#"<origin xyz="0 0 0.035" rpy="0 0 0"/>"#,
        r#"<origin xyz="0 0 0.035" rpy="0 0 1e300"/>"#,
        &["<origin>", "1e6"],
    );
    refused(
        "tiny_inertia.urdf",
        r#"iyy="6.223e-03""#,
        r#"iyy="1e-300""#,
        &["link `panda_link2`", "<inertial>", "moments"],
    );
    refused(
        "tiny_mass.urdf",
        r#"<mass value="2.25"/>"#,
        r#"<mass value="1e-9"/>"#,
        &["link `panda_link3`", "<inertial>", "mass"],
    );
}
