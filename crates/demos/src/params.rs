//! The demonstrator's static parameters: table height, object size, gains, tool box.

use herd_sim::{ArmEnvConfig, Task};

/// What the scripted demonstrator knows besides the observation: the static geometry of its
/// task (table height, object size, the tool box), the episode length and its gains. Nothing
/// here changes during an episode; every state quantity comes from the observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptParams {
    /// The task the script is for.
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
    /// averaged as rapier does), used to predict where Slide's puck stops.
    pub slide_deceleration: f64,
    /// Slide's push runs the hand faster than the puck by its speed deficit (the speed it
    /// needs to reach the goal minus its measured speed) divided by this, while the puck
    /// would stop more than [`ScriptParams::slide_chase_switch`] short of the goal. Default
    /// 4, tuned on herd-sim's Slide.
    pub slide_chase_far: f64,
    /// The same divisor once the puck would stop within `slide_chase_switch` of the goal:
    /// gentler, since every contact throws the puck ahead with two to three times the
    /// speed difference. Default 8.
    pub slide_chase_near: f64,
    /// Shortfall (m) of the puck's stopping point below which the push uses
    /// `slide_chase_near`. Default 0.2.
    pub slide_chase_switch: f64,
    /// Most the push's commanded hand speed rises per step, action units. Default 0.05
    /// (0.06 m/s per step).
    pub slide_ramp: f64,
    /// Multiplier of the proportional gain while Slide's hand approaches its standing point
    /// behind the puck: a quicker approach leaves more time for the push. Default 1.5 (2
    /// measured no better and once made herd-sim diverge).
    pub slide_approach_gain: f64,
    /// Half extents (x, y) of the closed finger pair's footprint in the tool frame, m (the
    /// corner Slide strikes with). Default (0.011, 0.016), the two 22 × 16 mm finger boxes of
    /// `crates/sim/robots/panda.urdf` side by side.
    pub pusher_half_extents: [f64; 2],
    /// The tool box of the Cartesian controller (world frame, m).
    pub workspace_min: [f64; 3],
    /// Upper corner of the tool target box (x, y, z), metres; targets are clamped into it.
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
            slide_chase_far: 4.0,
            slide_chase_near: 8.0,
            slide_chase_switch: 0.2,
            slide_ramp: 0.05,
            slide_approach_gain: 1.5,
            pusher_half_extents: [0.011, 0.016],
            workspace_min: config.control.workspace_min,
            workspace_max: config.control.workspace_max,
            action_scale: config.control.action_scale,
            step_duration: config.physics.control_period,
        }
    }
}
