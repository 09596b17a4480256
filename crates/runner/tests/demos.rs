//! A demo file goes through the run's demo buffer unchanged: MCAP → `Demos::load` (validation,
//! demo buffer) → the buffer's episodes → MCAP gives the same bytes.

use herd_core::Env;
use herd_demos::{DemoOptions, generate, write_demo_file};
use herd_record::{DemoWriter, Expect, ReadMode, read_demo_file};
use herd_runner::config::{DemoSettings, EnvConfig};
use herd_runner::demos::Demos;
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

#[test]
fn mcap_to_demo_buffer_to_mcap_is_byte_identical() {
    let arm = ArmEnvConfig::for_task(Task::PickPlace);
    let options = DemoOptions {
        record_scene: false,
        ..Default::default()
    };
    let generated = generate(&arm, 4, 3, &options, 2, None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pick.mcap");
    write_demo_file(&path, &arm, 3, &options, &generated).unwrap();

    let spec = ArmEnv::new(arm.clone()).unwrap().spec().clone();
    let env = EnvConfig::Arm(arm);
    let settings: DemoSettings = toml::from_str(&format!("file = {path:?}")).unwrap();
    let demos = Demos::load(&settings, &env, &spec).unwrap();
    assert_eq!(demos.buffer.len_episodes(), 4);

    let meta = read_demo_file(&path, &Expect::default(), ReadMode::Strict)
        .unwrap()
        .meta;
    let again = dir.path().join("again.mcap");
    let mut writer = DemoWriter::create(&again, &meta).unwrap();
    for (episode, seed) in demos.buffer.episodes().zip(&demos.seeds) {
        writer.write_episode(episode, *seed, None).unwrap();
    }
    writer.finish().unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&again).unwrap()
    );
}
