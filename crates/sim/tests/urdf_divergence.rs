//! Robot files whose every value is legal but whose physics diverges, kept in
//! `tests/data/diverging/`: each is the bundled Panda URDF with one number changed (a joint
//! origin moved by a metre or ten, a collision cylinder made a metre wide or ten long), found
//! by a sweep that replaced every number of the file by 0, -1, 1e-300, 1 and 10 and stepped
//! the environment. A non-finite physics state reaching rapier's next step makes it panic;
//! loading these files either fails with an error naming the file or gives an environment
//! whose steps never panic and never hand out a non-finite observation: once the physics
//! diverges, the step says so (`info.diverged`, truncated) and keeps the last finite
//! observation.

mod common;

use std::path::PathBuf;

use herd_core::{Env, GoalObs};
use herd_sim::{ArmEnv, Task};

fn fixtures() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/diverging");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "urdf"))
        .collect();
    files.sort();
    files
}

fn finite(obs: &GoalObs) -> bool {
    obs.first_non_finite().is_none()
}

#[test]
fn diverging_robot_files_never_panic_and_report_divergence() {
    let files = fixtures();
    assert!(!files.is_empty(), "no fixtures");
    let mut diverged = 0;
    for path in &files {
        for task in [Task::PickPlace, Task::Reach] {
            let mut config = common::config(task);
            config.robot.urdf = Some(path.clone());
            let mut env = match ArmEnv::new(config) {
                Ok(env) => env,
                Err(e) => {
                    assert!(
                        e.to_string().contains(&path.display().to_string())
                            || matches!(e, herd_sim::SimError::Config { .. }),
                        "{}: {e}",
                        path.display()
                    );
                    continue;
                }
            };
            let obs = env.reset(Some(1));
            assert!(finite(&obs), "{}: reset", path.display());
            let mut seen = false;
            for t in 0..20 {
                let sign = if t % 2 == 0 { 1.0 } else { -1.0 };
                let step = env.step(&[0.5 * sign, -0.5, -0.5 * sign, -1.0]);
                assert!(finite(&step.obs), "{}: step {t}", path.display());
                assert!(step.reward.is_finite(), "{}: step {t}", path.display());
                if step.info.diverged {
                    assert!(step.truncated, "{}: step {t}", path.display());
                    seen = true;
                }
            }
            diverged += seen as usize;
            // A new episode starts from the home state again.
            assert!(finite(&env.reset(Some(2))), "{}", path.display());
        }
    }
    assert!(diverged > 0, "none of the fixtures diverged any more");
}
