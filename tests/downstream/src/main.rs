//! herd used from outside its workspace: a PickAndPlace episode of herd-sim (bundled robot)
//! driven by an untrained herd-learner actor, recorded with herd-record and read back, and a
//! PNG of the last state. Everything is written to a fresh directory under the system's
//! temporary directory (printed), so repeated runs never overwrite anything.

use herd_core::{Env, Episode};
use herd_learner::{Ddpg, DdpgConfig};
use herd_record::{DemoMeta, DemoWriter, EpisodeKind, Expect, ReadMode, read_demo_file};
use herd_sim::{ArmEnv, ArmEnvConfig, PANDA_URDF_LABEL, Task};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::temp_dir().join(format!("herd-downstream-{}", std::process::id()));
    std::fs::create_dir(&out)?;

    let config = ArmEnvConfig::for_task(Task::PickPlace);
    let source = config.robot.urdf_source()?;
    assert_eq!(source.label.to_str(), Some(PANDA_URDF_LABEL));
    let mut env = ArmEnv::new(config)?;
    let spec = env.spec().clone();

    let mut ddpg_config = DdpgConfig::reference(spec.observation_dim, spec.goal_dim, 4, 50);
    ddpg_config.hidden = vec![64, 64];
    let mut actor = Ddpg::new(ddpg_config)?;

    let mut obs = env.reset(Some(0));
    let mut episode = Episode::start(&spec, &obs)?;
    let mut action = [0.0f32; 4];
    loop {
        actor.act(&obs.observation, &obs.desired_goal, 1, &mut action, None);
        let step = env.step(&action);
        episode.push(&obs.desired_goal, &action, &step)?;
        obs = step.obs.clone();
        if step.done() {
            break;
        }
    }
    assert_eq!(episode.len(), 50);

    let file = out.join("episode.mcap");
    let mut meta = DemoMeta::new(&spec.name, spec.observation_dim, spec.goal_dim, 4);
    meta.kind = EpisodeKind::Recording;
    meta.robot = source.label.display().to_string();
    let mut writer = DemoWriter::create(&file, &meta)?;
    writer.write_episode(&episode, Some(0), None)?;
    writer.finish()?;
    let back = read_demo_file(&file, &Expect::default(), ReadMode::Strict)?;
    assert_eq!(back.episodes, vec![episode]);

    let png = out.join("pick_place.png");
    env.render_png(&png)?;
    let bytes = std::fs::read(&png)?;
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG");
    println!(
        "downstream: 50 PickAndPlace steps recorded and read back ({}), PNG of {} bytes: {}",
        file.display(),
        bytes.len(),
        png.display()
    );
    Ok(())
}
