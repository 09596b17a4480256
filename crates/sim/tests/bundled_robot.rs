//! The bundled robot travels with the crate: a default config builds from a directory that
//! holds no robot file, and a config's `robot.urdf` replaces it.

use herd_core::Env;
use herd_sim::{ArmEnv, ArmEnvConfig, PANDA_URDF, PANDA_URDF_LABEL, Task};

#[test]
fn default_config_builds_from_an_empty_directory_and_an_override_replaces_it() {
    // The only test of this file (its own process): changing the working directory is safe.
    let dir = std::env::temp_dir().join(format!("herd-sim-bundled-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::env::set_current_dir(&dir).unwrap();

    let config = ArmEnvConfig::for_task(Task::PickPlace);
    assert_eq!(config.robot.urdf, None);
    let source = config.robot.urdf_source().unwrap();
    assert_eq!(source.label.to_str(), Some(PANDA_URDF_LABEL));
    assert_eq!(source.text, PANDA_URDF);
    let mut env = ArmEnv::new(config.clone()).expect("the bundled robot loads anywhere");
    let first = env.reset(Some(1));

    // The same bytes given as a file (a relative path, read from the working directory) give
    // the same episode start.
    std::fs::write(dir.join("arm.urdf"), PANDA_URDF).unwrap();
    let mut from_file = config.clone();
    from_file.robot.urdf = Some("arm.urdf".into());
    let mut other = ArmEnv::new(from_file).expect("the file override loads");
    assert_eq!(other.reset(Some(1)), first);

    // An override that does not exist is an error naming it, not a silent fallback.
    let mut missing = config;
    missing.robot.urdf = Some("no_such_robot.urdf".into());
    let message = ArmEnv::new(missing).err().expect("refused").to_string();
    assert!(message.contains("no_such_robot.urdf"), "{message}");
    std::fs::remove_dir_all(&dir).unwrap();
}
