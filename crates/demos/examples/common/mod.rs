//! Shared by the measure and trace examples: a task's config (the bundled robot), and the
//! Slide tuning knobs read from the environment.

use herd_demos::ScriptParams;
use herd_sim::{ArmEnvConfig, Task};

/// The default config of `task`.
pub fn config(task: Task) -> ArmEnvConfig {
    ArmEnvConfig::for_task(task)
}

/// `ScriptParams::from_config`, with the Slide constants overridden by `HERD_SLIDE_CHASE_FAR`,
/// `HERD_SLIDE_CHASE_NEAR`, `HERD_SLIDE_CHASE_SWITCH`, `HERD_SLIDE_RAMP` and
/// `HERD_SLIDE_APPROACH` where set (for tuning).
pub fn params(config: &ArmEnvConfig) -> ScriptParams {
    let mut params = ScriptParams::from_config(config);
    let knob = |name: &str, value: &mut f64| {
        if let Ok(text) = std::env::var(name) {
            *value = text.parse().expect(name);
        }
    };
    knob("HERD_SLIDE_CHASE_FAR", &mut params.slide_chase_far);
    knob("HERD_SLIDE_CHASE_NEAR", &mut params.slide_chase_near);
    knob("HERD_SLIDE_CHASE_SWITCH", &mut params.slide_chase_switch);
    knob("HERD_SLIDE_RAMP", &mut params.slide_ramp);
    knob("HERD_SLIDE_APPROACH", &mut params.slide_approach_gain);
    params
}
