//! Helpers shared by the integration tests: default configs (the bundled robot), and a
//! proportional Cartesian driver.
//!
//! For tuning, `config` reads optional overrides from the environment: `HERD_SIM_SUBSTEPS`,
//! `HERD_SIM_ITERATIONS`, `HERD_SIM_PGS`, `HERD_SIM_DAMPING`, `HERD_SIM_CONTACT_ZETA`,
//! `HERD_SIM_CONTACT_HZ`, `HERD_SIM_FINGER_FORCE`, `HERD_SIM_MAX_TORQUE`,
//! `HERD_SIM_STIFFNESS` (unset: the defaults under test).
#![allow(dead_code)]

use herd_core::{Env, Step};
use herd_sim::{ArmEnv, ArmEnvConfig, Task};

pub fn config(task: Task) -> ArmEnvConfig {
    let mut config = ArmEnvConfig::for_task(task);
    if let Ok(s) = std::env::var("HERD_SIM_SUBSTEPS") {
        config.physics.substeps = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_ITERATIONS") {
        config.physics.solver_iterations = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_PGS") {
        config.physics.pgs_iterations = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_DAMPING") {
        config.gains.arm_damping = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_CONTACT_ZETA") {
        config.physics.contact_damping_ratio = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_CONTACT_HZ") {
        config.physics.contact_frequency = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_FINGER_FORCE") {
        config.gains.finger_max_force = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_MAX_TORQUE") {
        config.gains.arm_max_torque = s.parse().unwrap();
    }
    if let Ok(s) = std::env::var("HERD_SIM_STIFFNESS") {
        config.gains.arm_stiffness = s.parse().unwrap();
    }
    config
}

pub fn env(task: Task) -> ArmEnv {
    ArmEnv::new(config(task)).expect("env builds")
}

pub fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The Cartesian action that moves the commanded tool target toward `goal` by at most one
/// action step per axis.
pub fn action_toward(env: &ArmEnv, goal: [f64; 3], gripper: f32) -> [f32; 4] {
    let t = env.tool_target();
    let scale = env.config().control.action_scale;
    let a = [0, 1, 2].map(|k| (((goal[k] - t[k]) / scale) as f32).clamp(-1.0, 1.0));
    [a[0], a[1], a[2], gripper]
}

/// Drives the tool to `goal` (then holds `settle` more steps); returns the last step.
pub fn move_to(
    env: &mut ArmEnv,
    goal: [f64; 3],
    gripper: f32,
    max_steps: usize,
    settle: usize,
) -> Step {
    let mut last = None;
    for _ in 0..max_steps {
        let a = action_toward(env, goal, gripper);
        last = Some(env.step(&a));
        if distance(env.tool_target(), goal) < 1e-9 {
            break;
        }
    }
    for _ in 0..settle {
        let a = action_toward(env, goal, gripper);
        last = Some(env.step(&a));
    }
    last.expect("at least one step")
}

/// Tiny deterministic generator for test actions.
pub struct Lcg(pub u64);

impl Lcg {
    pub fn uniform(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) as f64 / (1u64 << 31) as f64 * 2.0 - 1.0) as f32
    }
    pub fn action(&mut self, dim: usize) -> Vec<f32> {
        (0..dim).map(|_| self.uniform()).collect()
    }
}

/// Resets with `seed` and also removes the step limit concern by returning the env ready.
pub fn reset(env: &mut ArmEnv, seed: u64) {
    env.reset(Some(seed));
}
