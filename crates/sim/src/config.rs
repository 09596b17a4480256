//! The configuration of an `ArmEnv`, and the bundled robot description.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use herd_core::RewardKind;
use serde::{Deserialize, Serialize};

use crate::{SimError, Task};

/// How the action slice is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// 4-d `(dx, dy, dz, gripper)` in [-1, 1]: the tool target moves by
    /// `action_scale` metres per unit, the gripper points down (Fetch).
    #[default]
    Cartesian,
    /// `(dof + 1)`-d: joint target increments of `joint_action_scale` rad per unit, then the
    /// gripper command. For research use.
    Joint,
}

impl ActionMode {
    /// The mode's name in config and demo files (`cartesian`, `joint`).
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Cartesian => "cartesian",
            ActionMode::Joint => "joint",
        }
    }
}

/// Sparse, dense or step reward, as in config files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RewardConfig {
    /// `-(d > distance_threshold)`.
    #[default]
    Sparse,
    /// `-d` (summed over blocks for Stack).
    Dense,
    /// Minus the fraction of blocks not within `distance_threshold` of their goal (Nair et
    /// al.'s step reward for stacking; the same as `sparse` with one block). Success is
    /// unchanged: every block at its goal.
    Step,
}

impl From<RewardConfig> for RewardKind {
    fn from(r: RewardConfig) -> Self {
        match r {
            RewardConfig::Sparse => RewardKind::Sparse,
            RewardConfig::Dense => RewardKind::Dense,
            RewardConfig::Step => RewardKind::Step,
        }
    }
}

/// Values `observe_tool_target` appends to the observation (the commanded tool target minus
/// the gripper position, x y z).
pub const TOOL_TARGET_DIM: usize = 3;

/// Whether `v` is a number above zero (NaN is not).
fn positive(v: f64) -> bool {
    v > 0.0
}

/// Configuration of an [`crate::ArmEnv`]. Every field has a default (given in its doc), so an
/// empty TOML table is a valid config (PickAndPlace with the Panda); unknown keys are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArmEnvConfig {
    /// Task to run. Default `pick_place`.
    pub task: Task,
    /// Action layout. Default `cartesian`.
    pub action_mode: ActionMode,
    /// Reward kind. Default `sparse`.
    pub reward: RewardConfig,
    /// Number of blocks of the Stack task (other object tasks use one). Default 2.
    pub n_blocks: usize,
    /// Episode limit of the single-object tasks and Reach, in steps. Default 50 (Fetch).
    pub max_episode_steps: usize,
    /// Extra steps of the Stack episode per block beyond the first. Default 50.
    pub extra_steps_per_block: usize,
    /// Success / sparse-reward distance threshold, metres. Default 0.05 (Fetch).
    pub distance_threshold: f64,
    /// Stack, sparse and step rewards only: a block above the first counts as placed only
    /// while its centre is also within this horizontal distance, metres, of the centre of the
    /// block beneath it (a block let go far off centre tips off the tower a few steps later;
    /// this rewards only the releases that stay). Success is unchanged: every block within
    /// `distance_threshold` of its goal. Default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stack_alignment: Option<f64>,
    /// Append the controller's commanded tool target, relative to the gripper (3 values,
    /// metres), to the end of the observation. The Cartesian controller keeps a target that
    /// leads the hand by up to `control.max_lead` (the hand lags its command while it
    /// accelerates); Fetch's observation shows where the hand is, this shows where it is
    /// going. Default false (Fetch's layout). In joint mode the target is the gripper, so the
    /// values are 0.
    pub observe_tool_target: bool,
    /// The robot description.
    pub robot: RobotConfig,
    /// Physics stepping.
    pub physics: PhysicsConfig,
    /// Motor gains.
    pub gains: GainsConfig,
    /// Table, blocks and puck.
    pub objects: ObjectsConfig,
    /// Cartesian controller.
    pub control: ControlConfig,
}

impl Default for ArmEnvConfig {
    fn default() -> Self {
        ArmEnvConfig {
            task: Task::PickPlace,
            action_mode: ActionMode::Cartesian,
            reward: RewardConfig::Sparse,
            n_blocks: 2,
            max_episode_steps: 50,
            extra_steps_per_block: 50,
            distance_threshold: 0.05,
            stack_alignment: None,
            observe_tool_target: false,
            robot: RobotConfig::default(),
            physics: PhysicsConfig::default(),
            gains: GainsConfig::default(),
            objects: ObjectsConfig::default(),
            control: ControlConfig::default(),
        }
    }
}

impl ArmEnvConfig {
    /// The default config of `task`.
    pub fn for_task(task: Task) -> Self {
        ArmEnvConfig {
            task,
            ..Default::default()
        }
    }

    /// The part of this config a file of episodes depends on: the config with the settings that
    /// do not move the arm or the objects put back to their defaults (the reward kind and the
    /// success threshold, which a run recomputes from the goals, and the robot file's path,
    /// whose content a demo file's `robot_sha256` pins). Two configs with equal recorded
    /// configs step the same actions to the same states.
    pub fn recorded(&self) -> ArmEnvConfig {
        let defaults = ArmEnvConfig::default();
        let mut recorded = self.clone();
        recorded.reward = defaults.reward;
        recorded.distance_threshold = defaults.distance_threshold;
        recorded.stack_alignment = defaults.stack_alignment;
        recorded.robot.urdf = None;
        recorded
    }

    /// [`recorded`](Self::recorded) as JSON: the `env_config` metadata of demo files.
    pub fn recorded_json(&self) -> String {
        // A config of plain numbers, strings, booleans and arrays always serialises.
        serde_json::to_string(&self.recorded()).unwrap_or_default()
    }

    /// Number of objects on the table: 0 for Reach, `n_blocks` for Stack, 1 otherwise.
    pub fn object_count(&self) -> usize {
        match self.task {
            Task::Reach => 0,
            Task::Stack => self.n_blocks,
            _ => 1,
        }
    }

    /// Values of an observation: Fetch's layout (10 for Reach, `10 + 15 n` for `n` objects,
    /// docs/fetch-tasks.md), plus [`TOOL_TARGET_DIM`] with `observe_tool_target`.
    pub fn observation_dim(&self) -> usize {
        let fetch = if self.task == Task::Reach {
            10
        } else {
            10 + 15 * self.object_count()
        };
        fetch
            + if self.observe_tool_target {
                TOOL_TARGET_DIM
            } else {
                0
            }
    }

    /// Episode limit: `max_episode_steps`, plus `extra_steps_per_block` per block beyond the
    /// first for Stack.
    pub fn episode_steps(&self) -> usize {
        match self.task {
            Task::Stack => {
                self.max_episode_steps
                    + self.extra_steps_per_block * self.n_blocks.saturating_sub(1)
            }
            _ => self.max_episode_steps,
        }
    }

    /// Checks value domains.
    pub fn validate(&self) -> Result<(), SimError> {
        fn bad(field: &'static str, expected: &str, found: impl ToString) -> SimError {
            SimError::Config {
                field,
                expected: expected.to_string(),
                found: found.to_string(),
            }
        }
        if self.task == Task::Stack && !(1..=6).contains(&self.n_blocks) {
            return Err(bad("n_blocks", "1..=6", self.n_blocks));
        }
        if self.max_episode_steps == 0 {
            return Err(bad("max_episode_steps", "> 0", 0));
        }
        if self.physics.substeps == 0 {
            return Err(bad("physics.substeps", "> 0", 0));
        }
        if self.physics.solver_iterations == 0 {
            return Err(bad("physics.solver_iterations", "> 0", 0));
        }
        if !positive(self.physics.control_period) {
            return Err(bad(
                "physics.control_period",
                "> 0",
                self.physics.control_period,
            ));
        }
        if !positive(self.distance_threshold) {
            return Err(bad("distance_threshold", "> 0", self.distance_threshold));
        }
        if let Some(r) = self.stack_alignment {
            if !(positive(r) && r.is_finite()) {
                return Err(bad("stack_alignment", "> 0 (metres)", r));
            }
            if self.task != Task::Stack || self.reward == RewardConfig::Dense {
                return Err(bad(
                    "stack_alignment",
                    "only with task = \"stack\" and a sparse or step reward",
                    format!("task {:?}, reward {:?}", self.task, self.reward),
                ));
            }
        }
        for (field, value) in [
            ("objects.block_mass", self.objects.block_mass),
            ("objects.puck_mass", self.objects.puck_mass),
            ("objects.block_half_size", self.objects.block_half_size),
            ("gains.arm_stiffness", self.gains.arm_stiffness),
            ("gains.finger_stiffness", self.gains.finger_stiffness),
            ("gains.finger_max_force", self.gains.finger_max_force),
            ("gains.finger_speed", self.gains.finger_speed),
            ("control.max_lead", self.control.max_lead),
            ("control.joint_speed_scale", self.control.joint_speed_scale),
        ] {
            if !positive(value) {
                return Err(bad(field, "> 0", value));
            }
        }
        let w = &self.control.workspace_min;
        let x = &self.control.workspace_max;
        if (0..3).any(|i| !positive(x[i] - w[i])) {
            return Err(bad(
                "control.workspace_min",
                "< workspace_max on every axis",
                format!("{w:?} vs {x:?}"),
            ));
        }
        let margin = self.control.collision_margin;
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(bad("control.collision_margin", ">= 0", margin));
        }
        let influence = self.control.collision_influence;
        if !(influence.is_finite() && influence > margin && influence <= 0.5) {
            return Err(bad(
                "control.collision_influence",
                "> collision_margin and <= 0.5 m",
                influence,
            ));
        }
        Ok(())
    }
}

/// Which robot, and how it stands in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// URDF file replacing the bundled robot. Default none: the Panda-like arm of
    /// `crates/sim/robots/panda.urdf`, embedded in the crate ([`PANDA_URDF`]), so a config
    /// works from any directory. A relative path is read relative to the working directory
    /// (herd-runner resolves it against the config file that names it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
    /// Arm base link, fixed to the world. Default `panda_link0`.
    pub base_link: String,
    /// Tool centre point link (tip of the IK chain). Default `panda_tcp`.
    pub tip_link: String,
    /// The two prismatic finger joints (opening = sum of their positions). Default
    /// `panda_finger_joint1`, `panda_finger_joint2`.
    pub finger_joints: [String; 2],
    /// World position of the base link, metres. Default (0, 0, 0.4): the base stands at the
    /// height of the table top, 0.2 m behind the table's near edge.
    pub base_position: [f64; 3],
    /// Posture the IK is regularised toward and the arm starts from before its reset IK.
    /// Default the Panda's ready pose (0, -0.785, 0, -2.356, 0, 1.571, 0.785).
    pub rest_posture: Vec<f64>,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            urdf: None,
            base_link: "panda_link0".into(),
            tip_link: "panda_tcp".into(),
            finger_joints: ["panda_finger_joint1".into(), "panda_finger_joint2".into()],
            base_position: [0.0, 0.0, 0.4],
            rest_posture: vec![0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
        }
    }
}

/// The bundled robot description (`crates/sim/robots/panda.urdf`, documented in
/// `crates/sim/robots/README.md`): a 7-DoF Panda-like arm with a two-finger gripper, built
/// from primitive shapes. [`RobotConfig::default`] names its links and joints.
pub const PANDA_URDF: &str = include_str!("../robots/panda.urdf");

/// The name the bundled robot goes by in error messages and demo metadata.
pub const PANDA_URDF_LABEL: &str = "herd-sim/robots/panda.urdf (bundled)";

/// A robot description's text and the name it goes by (a file path, or
/// [`PANDA_URDF_LABEL`] for the bundled robot).
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfSource {
    /// The file the text was read from, or [`PANDA_URDF_LABEL`].
    pub label: PathBuf,
    /// The URDF document.
    pub text: Cow<'static, str>,
}

impl RobotConfig {
    /// The URDF text of this robot: the `urdf` file if one is set, else the bundled
    /// [`PANDA_URDF`]. Errors name the file.
    pub fn urdf_source(&self) -> Result<UrdfSource, SimError> {
        match &self.urdf {
            None => Ok(UrdfSource {
                label: PathBuf::from(PANDA_URDF_LABEL),
                text: Cow::Borrowed(PANDA_URDF),
            }),
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| SimError::Io {
                    path: path.clone(),
                    source,
                })?;
                Ok(UrdfSource {
                    label: path.clone(),
                    text: Cow::Owned(text),
                })
            }
        }
    }

    /// The robot file as a path, if the config overrides the bundled robot.
    pub fn urdf_path(&self) -> Option<&Path> {
        self.urdf.as_deref()
    }
}

/// Physics stepping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicsConfig {
    /// Control period (one env step), seconds. Default 0.04 (25 Hz, as Fetch).
    pub control_period: f64,
    /// Physics steps (collision detection + solve) per control step; dt = control_period /
    /// substeps. Default 2 (dt = 20 ms; see the crate docs for why it is stable).
    pub substeps: usize,
    /// rapier solver iterations per physics step; each is a TGS sub-step with its own
    /// integration (dt / iterations = 4 ms by default). Default 5 (with 3, a block resting on
    /// another jitters by millimetres).
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel sweeps inside each solver iteration. Default 4: the seven coupled
    /// arm motors of the multibody need them (with rapier's default of 1 the base joint rings
    /// for a second after every move, whatever the gains).
    pub pgs_iterations: usize,
    /// Gravity along world z, m/s². Default -9.81.
    pub gravity: f64,
    /// A block faster than this (m/s) marks the physics as diverged. Default 20.
    pub max_object_speed: f64,
    /// rapier's length unit (m): scales its contact slop (0.005 units), prediction distance
    /// and corrective velocity. Default 0.1, the size of the objects handled.
    pub length_unit: f64,
    /// Natural frequency (Hz) and damping ratio of the contact constraints' softness (rapier
    /// defaults 30 Hz and 10, for piles; a firm grasp of light fingers needs stiffer contacts).
    /// Default 120 Hz and 10.
    pub contact_frequency: f64,
    /// Damping ratio of the contact constraints, paired with `contact_frequency` (dimensionless). Default 10.
    pub contact_damping_ratio: f64,
    /// Whether the arm's links collide with each other. Default true: every pair of links
    /// collides except a link and its parent (they overlap at the joint by design) and the
    /// two fingers (they touch when closed). `false` is the arm of earlier versions, which
    /// could fold through itself.
    pub self_collision: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            control_period: 0.04,
            substeps: 2,
            solver_iterations: 5,
            pgs_iterations: 4,
            gravity: -9.81,
            max_object_speed: 20.0,
            length_unit: 0.1,
            contact_frequency: 120.0,
            contact_damping_ratio: 10.0,
            self_collision: true,
        }
    }
}

/// Joint motor gains (force-based rapier motors: N m/rad or N/m, and per-velocity damping).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GainsConfig {
    /// Arm joint position stiffness, N m/rad. Default 1e4.
    pub arm_stiffness: f64,
    /// Arm joint damping, N m s/rad. Default 200.
    pub arm_damping: f64,
    /// Torque cap of every arm motor, N m. Default 100 (it also bounds how hard the hand can
    /// press a block into the table). (The URDF efforts are not used: the
    /// servo's damping term counts toward the cap, and the Panda's 12 N m wrist efforts would
    /// saturate it during ordinary motions.)
    pub arm_max_torque: f64,
    /// Finger position stiffness, N/m. Default 2000.
    pub finger_stiffness: f64,
    /// Finger damping, N s/m. Default 20.
    pub finger_damping: f64,
    /// Finger force cap, N (the grip force per finger). Default 20.
    pub finger_max_force: f64,
    /// Fastest the finger motor targets move, m/s per finger. Default 0.25 (4 cm in 4 steps).
    /// Without a limit the targets jumped in one step and the stiff motors slammed the pads
    /// into a block: a block off the fingers' centre line was shot out at 2–5 m/s.
    pub finger_speed: f64,
}

impl Default for GainsConfig {
    fn default() -> Self {
        GainsConfig {
            arm_stiffness: 1e4,
            arm_damping: 200.0,
            arm_max_torque: 100.0,
            finger_stiffness: 2000.0,
            finger_damping: 20.0,
            finger_max_force: 20.0,
            finger_speed: 0.25,
        }
    }
}

/// Table, blocks and puck. Lengths in metres, masses in kg, frictions are Coulomb coefficients
/// (rapier averages the two of a contact).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectsConfig {
    /// Height of the table top above the floor (z = 0). Default 0.4.
    pub table_height: f64,
    /// Table centre x and half extents (x, y) for every task but Slide. Default 0.55, (0.35, 0.45).
    pub table_center_x: f64,
    /// Half extents (x, y) of the table top, metres. Default (0.35, 0.45).
    pub table_half_extents: [f64; 2],
    /// Slide's longer table: centre x and half extents. Default 0.9, (0.7, 0.45).
    pub slide_table_center_x: f64,
    /// Half extents (x, y) of Slide's table top, metres. Default (0.7, 0.45).
    pub slide_table_half_extents: [f64; 2],
    /// Half edge of a block. Default 0.025 (5 cm cubes).
    pub block_half_size: f64,
    /// Block mass. Default 0.1 (a 5 cm cube of hard wood).
    pub block_mass: f64,
    /// Block friction. Default 1.0.
    pub block_friction: f64,
    /// Table friction. Default 0.5.
    pub table_friction: f64,
    /// Finger pad friction. Default 1.0.
    pub finger_friction: f64,
    /// Slide puck: radius, half height, mass and friction. Default 0.025, 0.02, 0.1, 0.1.
    pub puck_radius: f64,
    /// Half height of Slide's puck, metres. Default 0.02.
    pub puck_half_height: f64,
    /// Mass of Slide's puck, kg. Default 0.1.
    pub puck_mass: f64,
    /// Friction coefficient of Slide's puck. Default 0.1.
    pub puck_friction: f64,
    /// Friction of Slide's table. Default 0.1.
    pub slide_table_friction: f64,
    /// Minimum distance between a new object and the tool (xy), and between blocks. Default 0.1.
    pub min_object_distance: f64,
    /// rapier soft-CCD prediction distance of the arm links and objects, m: contacts are
    /// created this far ahead of fast bodies, so a hand moving 2.5 cm per physics step does
    /// not reach deep into a block before the contact exists. Default 0.03.
    pub soft_ccd_prediction: f64,
}

impl Default for ObjectsConfig {
    fn default() -> Self {
        ObjectsConfig {
            table_height: 0.4,
            table_center_x: 0.55,
            table_half_extents: [0.35, 0.45],
            slide_table_center_x: 0.9,
            slide_table_half_extents: [0.7, 0.45],
            block_half_size: 0.025,
            block_mass: 0.1,
            block_friction: 1.0,
            table_friction: 0.5,
            finger_friction: 1.0,
            puck_radius: 0.025,
            puck_half_height: 0.02,
            puck_mass: 0.1,
            puck_friction: 0.1,
            slide_table_friction: 0.1,
            min_object_distance: 0.1,
            soft_ccd_prediction: 0.03,
        }
    }
}

/// The Cartesian controller. Positions are in the world frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlConfig {
    /// Tool displacement per unit action, metres. Default 0.05 (Fetch).
    pub action_scale: f64,
    /// Joint increment per unit action in joint mode, rad. Default 0.05.
    pub joint_action_scale: f64,
    /// Tool target box. Default x 0.25..0.8, y -0.35..0.35, z 0.412..0.9 (12 mm above the
    /// table, where the fingertips clear it by 3 mm).
    pub workspace_min: [f64; 3],
    /// Upper corner of the tool target box (x, y, z), metres; see `workspace_min`.
    pub workspace_max: [f64; 3],
    /// Largest distance the commanded tool target may lead the measured tool, metres
    /// (anti wind-up when the hand is blocked). Default 0.05, one action step.
    pub max_lead: f64,
    /// Tool x, y and base height (before `gripper_extra_height`) at reset for every task but
    /// Slide. Default (0.5, 0, table + 0.03).
    pub home: [f64; 3],
    /// Slide's tool start. Default (0.4, 0, table + 0.03).
    pub slide_home: [f64; 3],
    /// Rotation of the pointing-down tool about the vertical: its x axis is
    /// (cos yaw, sin yaw, 0), rad. Default 0 (the Panda's fingers then close along world y).
    pub tool_yaw: f64,
    /// Factor on the URDF joint velocity limits in the Cartesian controller's QP step, every
    /// task alike. Default 1: the Panda's published limits (2.175 rad/s on joints 1-4, 2.61 on
    /// 5-7), under which the hand follows the action contract's 0.05 m per step only where the
    /// arm's posture allows it (`docs/arm.md` has the measured speeds per task); 3 takes the
    /// joint limits out of the way (every measured run at 1.0 m/s or more), with an arm faster
    /// than a Panda.
    pub joint_speed_scale: f64,
    /// Keep the arm's links off the table and off each other in the Cartesian controller: each
    /// QP step gets a velocity-damper row for every pair of collision shapes closer than
    /// `collision_influence` (parry3d distances at the commanded posture; `docs/arm.md`).
    /// Default true. Inside every task's workspace no row binds (the closest pair, link 6 and
    /// the hand, stays 47 mm apart), so the tasks step exactly as without them; they act when a
    /// wider workspace lets the hand be driven into the table or the robot's base.
    pub avoid_collisions: bool,
    /// Distance the collision rows keep between two shapes (m). Default 0.01.
    pub collision_margin: f64,
    /// Distance below which a pair of shapes gets a collision row (m). Default 0.05.
    pub collision_influence: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            action_scale: 0.05,
            joint_action_scale: 0.05,
            workspace_min: [0.25, -0.35, 0.412],
            workspace_max: [0.8, 0.35, 0.9],
            max_lead: 0.05,
            home: [0.5, 0.0, 0.43],
            slide_home: [0.4, 0.0, 0.43],
            tool_yaw: 0.0,
            joint_speed_scale: 1.0,
            avoid_collisions: true,
            collision_margin: 0.01,
            collision_influence: 0.05,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_toml_is_default_and_unknown_keys_fail() {
        let c: ArmEnvConfig = toml::from_str("").unwrap();
        assert_eq!(c, ArmEnvConfig::default());
        let c: ArmEnvConfig =
            toml::from_str("task = \"stack\"\nn_blocks = 3\n[gains]\narm_stiffness = 5000.0\n")
                .unwrap();
        assert_eq!(c.task, Task::Stack);
        assert_eq!(c.episode_steps(), 150);
        let err = toml::from_str::<ArmEnvConfig>("[gains]\narm_stifness = 1.0\n").unwrap_err();
        assert!(err.to_string().contains("arm_stifness"), "{err}");
    }

    #[test]
    fn the_removed_slide_controller_keys_are_refused_by_name() {
        for key in ["slide_joint_speed_scale", "slide_max_lead"] {
            let text = format!("task = \"slide\"\n[control]\n{key} = 3.0\n");
            let err = toml::from_str::<ArmEnvConfig>(&text).unwrap_err();
            assert!(err.to_string().contains(key), "{key}: {err}");
        }
        let c: ArmEnvConfig =
            toml::from_str("task = \"slide\"\n[control]\njoint_speed_scale = 3.0\n").unwrap();
        assert_eq!(c.control.joint_speed_scale, 3.0);
        assert_eq!(c.control.max_lead, 0.05);
    }

    #[test]
    fn stack_alignment_needs_stack_a_sparse_or_step_reward_and_a_positive_distance() {
        let parse = |text: &str| toml::from_str::<ArmEnvConfig>(text).unwrap().validate();
        assert!(parse("task = \"stack\"\nstack_alignment = 0.02\n").is_ok());
        assert!(parse("task = \"stack\"\nreward = \"step\"\nstack_alignment = 0.02\n").is_ok());
        for text in [
            "task = \"pick_place\"\nstack_alignment = 0.02\n",
            "task = \"stack\"\nreward = \"dense\"\nstack_alignment = 0.02\n",
            "task = \"stack\"\nstack_alignment = 0.0\n",
            "task = \"stack\"\nstack_alignment = -0.01\n",
            "task = \"stack\"\nstack_alignment = nan\n",
            "task = \"stack\"\nstack_alignment = inf\n",
        ] {
            let err = parse(text).unwrap_err().to_string();
            assert!(err.contains("stack_alignment"), "{text}: {err}");
        }
        // Unset, the recorded config (demo files' `env_config`) is as before; set, it is
        // dropped there, since it changes no episode.
        let plain = ArmEnvConfig::for_task(Task::Stack);
        assert!(!plain.recorded_json().contains("stack_alignment"));
        let aligned = ArmEnvConfig {
            stack_alignment: Some(0.02),
            ..plain.clone()
        };
        assert_eq!(aligned.recorded_json(), plain.recorded_json());
    }
}
