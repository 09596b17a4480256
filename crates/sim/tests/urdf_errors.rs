//! A bad robot file fails with an error naming the file and the element.

mod common;

use herd_sim::{ArmEnv, Task};

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn panda() -> String {
    std::fs::read_to_string(common::urdf()).unwrap()
}

fn error_for(path: std::path::PathBuf) -> String {
    let mut config = common::config(Task::PickPlace);
    config.robot.urdf = path;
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
    config.robot.urdf = "/nonexistent/robot.urdf".into();
    let message = ArmEnv::new(config).err().unwrap().to_string();
    assert!(message.contains("/nonexistent/robot.urdf"), "{message}");
}
