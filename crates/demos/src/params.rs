use herd_sim::{ArmEnvConfig, Task};

/// What the scripted demonstrator knows besides the observation: the static geometry of its
/// task (table height, object size, the tool box), the episode length and its gains. Nothing
/// here changes during an episode; every state quantity comes from the observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptParams {
    pub task: Task,
    /// Height of the table top, m.
    pub table_height: f64,
    /// Half height of the objects (block half edge, or the puck's half height), m.
    pub object_half_height: f64,
    /// Half width of the objects in the horizontal plane (block half edge, puck radius), m.
    pub object_half_width: f64,
    /// Number of blocks (Stack) or objects.
    pub objects: usize,
    /// Episode limit, steps.
    pub episode_steps: usize,
    /// Proportional gain on the position error, action units per metre. Default 6 (the
    /// reference demonstrator).
    pub gain: f64,
    /// Deceleration of a sliding puck, m/s² (Coulomb friction times g, the two frictions
    /// averaged as rapier does), used to choose Slide's strike speed.
    pub slide_deceleration: f64,
    /// Ratio of the speed a pushed puck leaves the fingers with to the hand's speed (the
    /// contact pushes it out ahead). Default 1.65, tuned on herd-sim's Slide (with the
    /// time-aware strike speed of the script).
    pub slide_kick: f64,
    /// Slide goals at least this far from the puck (m) get one calibrated hit from rest
    /// instead of the push: the hand is too slow far out to add speed to a moving puck.
    /// Default 0.7.
    pub slide_hit_distance: f64,
    /// Fraction of the needed speed that hit aims at (the puck slides a little further than
    /// `v² / 2a` predicts from its measured speed). Default 0.92.
    pub slide_hit_aim: f64,
    /// Half extents (x, y) of the closed finger pair's footprint in the tool frame, m (the
    /// corner Slide strikes with). Default (0.011, 0.016), the two 22 × 16 mm finger boxes of
    /// `configs/robots/panda.urdf` side by side.
    pub pusher_half_extents: [f64; 2],
    /// The tool box of the Cartesian controller (world frame, m).
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    /// Tool displacement per unit action, m. Default 0.05.
    pub action_scale: f64,
    /// Duration of one step, s. Default 0.04.
    pub step_duration: f64,
}

impl ScriptParams {
    /// The parameters of an environment built from `config`.
    pub fn from_config(config: &ArmEnvConfig) -> Self {
        let o = &config.objects;
        let (half_height, half_width) = if config.task == Task::Slide {
            (o.puck_half_height, o.puck_radius)
        } else {
            (o.block_half_size, o.block_half_size)
        };
        let friction = 0.5 * (o.puck_friction + o.slide_table_friction);
        ScriptParams {
            task: config.task,
            table_height: o.table_height,
            object_half_height: half_height,
            object_half_width: half_width,
            objects: config.object_count(),
            episode_steps: config.episode_steps(),
            gain: 6.0,
            slide_deceleration: friction * config.physics.gravity.abs(),
            slide_kick: 1.65,
            slide_hit_distance: 0.7,
            slide_hit_aim: 0.92,
            pusher_half_extents: [0.011, 0.016],
            workspace_min: config.control.workspace_min,
            workspace_max: config.control.workspace_max,
            action_scale: config.control.action_scale,
            step_duration: config.physics.control_period,
        }
    }
}
