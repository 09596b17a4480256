//! The arm environment: reset, step, observations, snapshots.

use herd_core::{ActionSpace, Env, EnvSpec, GoalObs, GoalReward, Info, RewardKind, Step};
use herd_kinematics::vec3::{norm, sub};
use herd_kinematics::{Chain, IkConstraint, IkSettings, IkSolver, IkTarget, JointLimit};

use crate::avoid::{Clearance, CollisionModel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::reward::GoalDistance;
use crate::world::{ObjectState, World, v3};
use crate::{ActionMode, ArmEnvConfig, SimError, Snapshot, Task};

/// Everything of an episode that is not physics: the goal, the step count, the controller's
/// commands and the random generator. Part of a [`Snapshot`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) struct TaskState {
    pub rng: ChaCha8Rng,
    /// Desired goal, world frame (3 values per goal point).
    pub desired_goal: Vec<f64>,
    /// Steps taken in this episode.
    pub steps: usize,
    /// Commanded tool position (Cartesian mode), world frame.
    pub tool_target: [f64; 3],
    /// Arm joint commands (the kinematic posture the IK tracks), rad.
    pub arm_command: Vec<f64>,
    /// Finger target (each finger) the action asked for, m.
    pub finger_command: f64,
    /// Finger motor target (each finger), m: follows `finger_command` at most at
    /// `gains.finger_speed`, so the fingers close like a gripper's, not in one jump.
    pub finger_target: f64,
    /// The physics diverged in this episode; steps return the last valid observation.
    pub diverged: bool,
    /// The last valid observation.
    pub last_obs: (Vec<f32>, Vec<f32>, Vec<f32>),
}

/// One arm environment: the rapier world of a task, its Cartesian controller and its goals.
///
/// Observations follow Fetch (docs/fetch-tasks.md): for object tasks `[grip_pos(3), object_pos(3n),
/// object_rel_pos(3n), fingers(2), object_rot(3n), object_velp(3n), object_velr(3n),
/// grip_velp(3), finger_vel(2)]` (25-d for one object, `10 + 15 n` for Stack), for Reach
/// `[grip_pos, fingers, grip_velp, finger_vel]` (10-d); velocities are multiplied by the step
/// time, `object_velp` is relative to the gripper, rotations are XYZ Euler angles. With
/// `observe_tool_target` the commanded tool target relative to the gripper follows (3 more).
pub struct ArmEnv {
    config: ArmEnvConfig,
    spec: EnvSpec,
    world: World,
    ik: IkSolver,
    /// The links' collision shapes for the controller's collision rows.
    collisions: CollisionModel,
    limits: Vec<JointLimit>,
    /// Bincode of the physics world with the arm at its home posture and the objects parked.
    home_physics: Vec<u8>,
    home_posture: Vec<f64>,
    /// Initial tool position of every episode (Fetch's `initial_gripper_xpos`), world frame.
    home_tool: [f64; 3],
    base: [f64; 3],
    reward: GoalDistance,
    state: TaskState,
}

impl ArmEnv {
    /// Builds the world of `config`: reads and checks the URDF and the arm chain (errors name
    /// the file and the element), solves the home posture, and resets with seed 0.
    pub fn new(config: ArmEnvConfig) -> Result<ArmEnv, SimError> {
        config.validate()?;
        let robot = &config.robot;
        // The URDF is checked here first: the chain builder and the rapier loader assume a
        // well-formed tree.
        let source = robot.urdf_source()?;
        crate::robot::read_urdf(&source, robot)?;
        let chain = Chain::from_urdf_str(
            &source.text,
            &source.label.display().to_string(),
            &robot.base_link,
            &robot.tip_link,
        )?;
        let dof = chain.dof();
        let limits = chain.limits().to_vec();
        let joint_names = chain.joint_names().to_vec();
        let rest = if robot.rest_posture.len() == dof {
            robot.rest_posture.clone()
        } else if robot.rest_posture.is_empty() {
            limits.iter().map(|l| 0.5 * (l.lower + l.upper)).collect()
        } else {
            return Err(SimError::Config {
                field: "robot.rest_posture",
                expected: format!("{dof} values (the chain's dof) or none"),
                found: format!("{} values", robot.rest_posture.len()),
            });
        };
        let settings = IkSettings {
            rest_posture: Some(rest.clone()),
            // The QP bounds each joint's step by velocity · dt: scaling dt scales the limits.
            dt: config.physics.control_period * config.control.joint_speed_scale,
            safety_distance: config.control.collision_margin,
            influence_distance: config.control.collision_influence,
            ..IkSettings::default()
        };
        let mut ik = IkSolver::new(chain, settings);
        let mut world = World::build(&config, &joint_names)?;
        let base = robot.base_position;

        let params = config.task.params();
        let home = if config.task == Task::Slide {
            config.control.slide_home
        } else {
            config.control.home
        };
        let home_tool = clip_box(
            [home[0], home[1], home[2] + params.gripper_extra_height],
            config.control.workspace_min,
            config.control.workspace_max,
        );
        let target = IkTarget {
            position: sub(home_tool, base),
            tool_down: true,
            yaw: Some(config.control.tool_yaw),
        };
        // Home posture: first strongly regularised toward the rest posture (keeps the ready
        // pose's elbow-up branch, away from the joint-1/joint-3 alignment at q2 = 0), then
        // refined with the control settings from there.
        let control_settings = ik.settings().clone();
        ik.set_settings(IkSettings {
            rest_weight: 1.0,
            max_iterations: 200,
            ..control_settings.clone()
        });
        let rough = ik.solve(&rest, &target)?;
        ik.set_settings(control_settings);
        let solution = ik.solve(&rough.q, &target)?;
        let home_posture = solution.q;
        let fingers = if config.task.fingers_locked() {
            [0.0; 2]
        } else {
            world.arm.finger_upper
        };
        world.set_configuration(&home_posture, fingers);
        let home_physics =
            bincode::serialize(&world.physics).map_err(|e| SimError::Snapshot(e.to_string()))?;
        let measured_home = v3(world.tool_pose().translation);

        let points = match config.task {
            Task::Reach => 1,
            _ => config.object_count(),
        };
        let reward = GoalDistance {
            points,
            threshold: config.distance_threshold as f32,
            kind: RewardKind::from(config.reward),
            alignment: config.stack_alignment.map(|r| r as f32),
        };
        let observation_dim = config.observation_dim();
        let action_dim = match config.action_mode {
            ActionMode::Cartesian => 4,
            ActionMode::Joint => dof + 1,
        };
        let spec = EnvSpec {
            name: config.task.name().to_string(),
            observation_dim,
            goal_dim: 3 * points,
            action: ActionSpace::Continuous {
                dim: action_dim,
                max_u: 1.0,
            },
            max_episode_steps: config.episode_steps(),
        };
        let state = TaskState {
            rng: ChaCha8Rng::seed_from_u64(0),
            desired_goal: vec![0.0; 3 * points],
            steps: 0,
            tool_target: measured_home,
            arm_command: home_posture.clone(),
            finger_command: fingers[0],
            finger_target: fingers[0],
            diverged: false,
            last_obs: Default::default(),
        };
        let collisions = CollisionModel::new(ik.chain(), &world, base);
        let mut env = ArmEnv {
            config,
            spec,
            world,
            ik,
            collisions,
            limits,
            home_physics,
            home_posture,
            home_tool: measured_home,
            base,
            reward,
            state,
        };
        env.reset(Some(0));
        Ok(env)
    }

    /// The closest pair of collision shapes the controller watches (links of the arm that are
    /// not neighbours, and each moving link against the table) at the commanded posture, with
    /// its signed distance; `None` for a robot without collision shapes. The same pairs and
    /// shapes as the collision rows (`control.avoid_collisions`), measured whether or not
    /// they are on.
    pub fn collision_clearance(&mut self) -> Option<Clearance> {
        self.collisions
            .clearance(self.ik.chain(), &self.state.arm_command)
    }

    /// [`ArmEnv::collision_clearance`] at arm posture `q` (one value per arm joint, chain
    /// order), say the measured one of [`ArmEnv::joint_state`].
    pub fn collision_clearance_at(&mut self, q: &[f64]) -> Result<Option<Clearance>, SimError> {
        let dof = self.limits.len();
        if q.len() != dof || q.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Posture {
                expected: dof,
                found: format!("{q:?}"),
            });
        }
        Ok(self.collisions.clearance(self.ik.chain(), q))
    }

    /// The config this environment was built from.
    pub fn config(&self) -> &ArmEnvConfig {
        &self.config
    }

    /// The task.
    pub fn task(&self) -> Task {
        self.config.task
    }

    /// Episode limit in steps.
    pub fn max_episode_steps(&self) -> usize {
        self.spec.max_episode_steps
    }

    /// Steps taken in the current episode.
    pub fn elapsed_steps(&self) -> usize {
        self.state.steps
    }

    /// Tool centre point (gripper) position, world frame, m.
    pub fn gripper_position(&self) -> [f64; 3] {
        v3(self.world.tool_pose().translation)
    }

    /// Tool centre point orientation as a quaternion (x, y, z, w), world frame.
    pub fn gripper_rotation(&self) -> [f64; 4] {
        let q = self.world.tool_pose().rotation;
        [q.x as f64, q.y as f64, q.z as f64, q.w as f64]
    }

    /// Finger opening: the distance between the pads (sum of both finger positions), m.
    pub fn finger_opening(&self) -> f64 {
        let f = self.world.finger_positions();
        f[0] + f[1]
    }

    /// Largest finger opening, m.
    pub fn max_finger_opening(&self) -> f64 {
        self.world.arm.finger_upper[0] + self.world.arm.finger_upper[1]
    }

    /// Positions of the objects, world frame (empty for Reach).
    pub fn object_positions(&self) -> Vec<[f64; 3]> {
        (0..self.world.objects.len())
            .map(|i| self.world.object_state(i).position)
            .collect()
    }

    /// Full states of the objects.
    pub fn object_states(&self) -> Vec<ObjectState> {
        (0..self.world.objects.len())
            .map(|i| self.world.object_state(i))
            .collect()
    }

    /// The desired goal of the episode, world frame (3 values per goal point).
    pub fn desired_goal(&self) -> &[f64] {
        &self.state.desired_goal
    }

    /// Arm joint positions (rad) and velocities (rad/s), chain order.
    pub fn joint_state(&self) -> (Vec<f64>, Vec<f64>) {
        (self.world.arm_positions(), self.world.arm_velocities())
    }

    /// Finger joint positions (m).
    pub fn finger_positions(&self) -> [f64; 2] {
        self.world.finger_positions()
    }

    /// Arm joint commands of the controller (the posture the motors track), rad.
    pub fn arm_command(&self) -> &[f64] {
        &self.state.arm_command
    }

    /// Commanded tool position (Cartesian mode), world frame.
    pub fn tool_target(&self) -> [f64; 3] {
        self.state.tool_target
    }

    /// The tool position every episode starts from.
    pub fn home_tool_position(&self) -> [f64; 3] {
        self.home_tool
    }

    /// The table top: centre (x, y, z) and half extents (x, y).
    pub fn table_top(&self) -> ([f64; 3], [f64; 2]) {
        (self.world.table_top, self.world.table_half_extents)
    }

    /// Object shape of this task.
    pub fn object_shape(&self) -> crate::ObjectShape {
        self.world.object_shape
    }

    /// The goal reward (batched, multi-block aware).
    pub fn goal_distance(&self) -> GoalDistance {
        self.reward
    }

    /// Arm joint limits, chain order.
    pub fn joint_limits(&self) -> &[JointLimit] {
        &self.limits
    }

    /// The current observation.
    pub fn observe(&self) -> GoalObs {
        let (observation, achieved_goal) = self.observation();
        GoalObs {
            observation,
            achieved_goal,
            desired_goal: self.state.desired_goal.iter().map(|&v| v as f32).collect(),
        }
    }

    /// Replaces the desired goal (e.g. for resets to demo states: restore a demo snapshot,
    /// then set the demo's final achieved goal). `goal.len()` must be the goal dimension.
    pub fn set_desired_goal(&mut self, goal: &[f64]) -> Result<(), SimError> {
        if goal.len() != self.state.desired_goal.len() {
            return Err(SimError::Config {
                field: "desired_goal",
                expected: format!("{} values", self.state.desired_goal.len()),
                found: format!("{} values", goal.len()),
            });
        }
        self.state.desired_goal.copy_from_slice(goal);
        let obs = self.observe();
        self.state.last_obs = (obs.observation, obs.achieved_goal, obs.desired_goal);
        Ok(())
    }

    /// The full state: physics (bincode of the rapier world, incl. motor targets, contacts and
    /// islands) and the task state (goal, step count, controller commands, random generator).
    /// `restore(snapshot)` then `step(a)` is bit-identical to stepping from the moment of the
    /// snapshot.
    pub fn snapshot(&self) -> Snapshot {
        let physics = bincode::serialize(&self.world.physics).expect("rapier world serialises");
        Snapshot {
            task: self.config.task,
            physics,
            state: self.state.clone(),
        }
    }

    /// Puts the environment back into the state of `snapshot`, which must come from an
    /// environment of the same config.
    pub fn restore(&mut self, snapshot: &Snapshot) -> Result<(), SimError> {
        if snapshot.task != self.config.task
            || snapshot.state.desired_goal.len() != self.state.desired_goal.len()
        {
            return Err(SimError::Snapshot(format!(
                "taken on task {} with {} goal values, restored into task {} with {}",
                snapshot.task,
                snapshot.state.desired_goal.len(),
                self.config.task,
                self.state.desired_goal.len()
            )));
        }
        self.world.physics = bincode::deserialize(&snapshot.physics)
            .map_err(|e| SimError::Snapshot(e.to_string()))?;
        self.state = snapshot.state.clone();
        Ok(())
    }

    /// Steps with an action, rejecting a slice of the wrong length. Entries are clipped to
    /// [-1, 1] and non-finite entries count as 0 (the gripper entry is clipped to the finger
    /// range instead, see the crate docs).
    pub fn try_step(&mut self, action: &[f32]) -> Result<Step, SimError> {
        let expected = self.spec.action.slice_len();
        if action.len() != expected {
            return Err(SimError::ActionLength {
                expected,
                found: action.len(),
            });
        }
        Ok(self.step_inner(action))
    }

    /// Renders the current state to a PNG (front and top orthographic views side by side).
    /// Feature `render`.
    #[cfg(feature = "render")]
    pub fn render_png(&self, path: &std::path::Path) -> Result<(), SimError> {
        crate::render::render_png(&self.scene(), path)
    }

    /// Plain-data description of every shape in the world (links, fingers, table, objects,
    /// goal markers), for recordings.
    pub fn scene(&self) -> crate::Scene {
        crate::scene::scene_of(
            &self.world,
            &self.state.desired_goal,
            self.config.distance_threshold,
        )
    }

    fn sample_objects_and_goal(&mut self) {
        let params = self.config.task.params();
        let home = self.home_tool;
        let table_z = self.world.table_top[2];
        let rest = self.world.object_shape.rest_height();
        let min_distance = self.config.objects.min_object_distance;
        let rng = &mut self.state.rng;
        let mut placed: Vec<[f64; 3]> = Vec::new();
        for _ in 0..self.world.objects.len() {
            let position = loop {
                let x = home[0] + rng.random_range(-params.obj_range..=params.obj_range);
                let y = home[1] + rng.random_range(-params.obj_range..=params.obj_range);
                let far_from_tool =
                    ((x - home[0]).powi(2) + (y - home[1]).powi(2)).sqrt() >= min_distance;
                let far_from_others = placed
                    .iter()
                    .all(|p| ((x - p[0]).powi(2) + (y - p[1]).powi(2)).sqrt() >= min_distance);
                if far_from_tool && far_from_others {
                    break [x, y, table_z + rest];
                }
            };
            placed.push(position);
        }
        for (i, p) in placed.iter().enumerate() {
            self.world.place_object(i, *p);
        }
        let sample = |rng: &mut ChaCha8Rng| -> [f64; 3] {
            let r = params.target_range;
            [0, 1, 2].map(|k| home[k] + rng.random_range(-r..=r) + params.target_offset[k])
        };
        let goal: Vec<f64> = match self.config.task {
            Task::Reach => sample(rng).to_vec(),
            Task::Stack => {
                // The tower spot keeps clear of the blocks' start positions (else the first
                // block would be put onto another one); 100 draws at most.
                let mut spot = sample(rng);
                for _ in 0..100 {
                    let clear = placed.iter().all(|p| {
                        ((spot[0] - p[0]).powi(2) + (spot[1] - p[1]).powi(2)).sqrt() >= min_distance
                    });
                    if clear {
                        break;
                    }
                    spot = sample(rng);
                }
                let size = 2.0 * rest;
                (0..self.world.objects.len())
                    .flat_map(|i| [spot[0], spot[1], table_z + rest + size * i as f64])
                    .collect()
            }
            _ => {
                let mut g = sample(rng);
                g[2] = table_z + rest;
                if params.target_in_the_air && rng.random::<f64>() < 0.5 {
                    g[2] += rng.random_range(0.0..0.45);
                }
                g.to_vec()
            }
        };
        self.state.desired_goal = goal;
    }

    fn observation(&self) -> (Vec<f32>, Vec<f32>) {
        let dt = self.config.physics.control_period;
        let grip = self.gripper_position();
        let grip_velp = self.world.tool_velocity().map(|v| v * dt);
        let fingers = self.world.finger_positions();
        let finger_vel = self.world.finger_velocities().map(|v| v * dt);
        let mut obs: Vec<f64> = Vec::with_capacity(self.spec.observation_dim);
        obs.extend_from_slice(&grip);
        if self.config.task == Task::Reach {
            obs.extend_from_slice(&fingers);
            obs.extend_from_slice(&grip_velp);
            obs.extend_from_slice(&finger_vel);
            self.extend_tool_target(&mut obs, grip);
            return (
                obs.iter().map(|&v| v as f32).collect(),
                grip.iter().map(|&v| v as f32).collect(),
            );
        }
        let objects = self.object_states();
        for o in &objects {
            obs.extend_from_slice(&o.position);
        }
        for o in &objects {
            obs.extend((0..3).map(|k| o.position[k] - grip[k]));
        }
        obs.extend_from_slice(&fingers);
        for o in &objects {
            obs.extend_from_slice(&euler_xyz(o.rotation));
        }
        for o in &objects {
            obs.extend((0..3).map(|k| o.linear_velocity[k] * dt - grip_velp[k]));
        }
        for o in &objects {
            obs.extend(o.angular_velocity.iter().map(|w| w * dt));
        }
        obs.extend_from_slice(&grip_velp);
        obs.extend_from_slice(&finger_vel);
        self.extend_tool_target(&mut obs, grip);
        let achieved = objects
            .iter()
            .flat_map(|o| o.position)
            .map(|v| v as f32)
            .collect();
        (obs.iter().map(|&v| v as f32).collect(), achieved)
    }

    /// `observe_tool_target`'s values: the commanded tool target relative to the gripper.
    fn extend_tool_target(&self, obs: &mut Vec<f64>, grip: [f64; 3]) {
        if self.config.observe_tool_target {
            obs.extend(sub(self.state.tool_target, grip));
        }
    }

    fn gripper_command(&self, value: f32) -> f64 {
        if self.config.task.fingers_locked() {
            0.0
        } else {
            // As Fetch: the command is each finger's position target in metres, clipped to
            // the joint range (so >= 0.04 opens fully and <= 0 closes); the force cap of the
            // finger motors sets the grip force.
            (value as f64).clamp(0.0, self.world.arm.finger_upper[0])
        }
    }

    fn clamp_to_limits(&self, q: &mut [f64]) {
        for (v, l) in q.iter_mut().zip(&self.limits) {
            *v = v.clamp(l.lower, l.upper);
        }
    }

    /// Motor targets: the commanded posture plus the gravity feed-forward (`tau / stiffness`).
    /// Sets the motor targets of the next physics step; `false` (and nothing set) when a
    /// target is not finite, which only a diverging world produces.
    fn apply_motor_targets(&mut self) -> bool {
        let stiffness = self.config.gains.arm_stiffness;
        let gravity = self.world.gravity_torques();
        let targets: Vec<f64> = self
            .state
            .arm_command
            .iter()
            .zip(&gravity)
            .map(|(q, t)| q + t / stiffness)
            .collect();
        // The motors take f32 targets: one beyond f32 is as unusable as a NaN.
        if !targets
            .iter()
            .all(|t| t.is_finite() && t.abs() <= f32::MAX as f64)
        {
            return false;
        }
        self.world.set_arm_targets(&targets);
        let step = self.config.gains.finger_speed * self.config.physics.control_period
            / self.config.physics.substeps as f64;
        let gap = self.state.finger_command - self.state.finger_target;
        self.state.finger_target += gap.clamp(-step, step);
        let f = self.state.finger_target;
        if !f.is_finite() {
            return false;
        }
        self.world.set_finger_targets([f, f]);
        true
    }

    fn step_inner(&mut self, action: &[f32]) -> Step {
        if self.state.diverged {
            return self.diverged_step();
        }
        let action: Vec<f32> = action
            .iter()
            .map(|&a| {
                if a.is_finite() {
                    a.clamp(-1.0, 1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let control = &self.config.control;
        match self.config.action_mode {
            ActionMode::Cartesian => {
                let measured = self.gripper_position();
                let mut target = [0, 1, 2]
                    .map(|k| self.state.tool_target[k] + control.action_scale * action[k] as f64);
                target = clip_box(target, control.workspace_min, control.workspace_max);
                // Anti wind-up: the target never leads the measured tool by more than max_lead.
                let lead = sub(target, measured);
                let lead_norm = norm(lead);
                let max_lead = control.max_lead;
                if lead_norm > max_lead {
                    let s = max_lead / lead_norm;
                    target = [0, 1, 2].map(|k| measured[k] + lead[k] * s);
                }
                self.state.tool_target = target;
                let ik_target = IkTarget {
                    position: sub(target, self.base),
                    tool_down: true,
                    yaw: Some(control.tool_yaw),
                };
                // One warm-started QP step per control step, from the commanded posture (the
                // motors plus gravity feed-forward make the measured posture follow it).
                let constraints: &[IkConstraint] = if control.avoid_collisions {
                    self.collisions.constraints(
                        self.ik.chain(),
                        &self.state.arm_command,
                        control.collision_influence,
                    )
                } else {
                    &[]
                };
                if let Ok(dq) =
                    self.ik
                        .step_constrained(&self.state.arm_command, &ik_target, constraints)
                    && dq.iter().all(|v| v.is_finite())
                {
                    for (q, d) in self.state.arm_command.iter_mut().zip(&dq) {
                        *q += d;
                    }
                }
                let mut command = std::mem::take(&mut self.state.arm_command);
                self.clamp_to_limits(&mut command);
                self.state.arm_command = command;
                self.state.finger_command = self.gripper_command(action[3]);
            }
            ActionMode::Joint => {
                let dof = self.limits.len();
                let mut command = std::mem::take(&mut self.state.arm_command);
                for (q, a) in command.iter_mut().zip(&action[..dof]) {
                    *q += control.joint_action_scale * *a as f64;
                }
                self.clamp_to_limits(&mut command);
                self.state.arm_command = command;
                self.state.finger_command = self.gripper_command(action[dof]);
                self.state.tool_target = self.gripper_position();
            }
        }
        // A robot file can be legal in every value and still make the physics diverge (a
        // joint origin that buries the arm in the table, say). rapier does not check its
        // state, and a non-finite one fed into its next step makes it panic (its joint
        // motors clamp with bounds computed from the joint coordinate, and `f32::clamp`
        // panics on NaN bounds), so the state is checked after every substep, a panic inside
        // one rapier step (finite to NaN within it) is caught at the step boundary as a last
        // resort (`World::step`), and a diverged episode stops stepping: the step reports
        // `info.diverged` with the last finite observation.
        for _ in 0..self.config.physics.substeps {
            if !self.apply_motor_targets() {
                self.state.diverged = true;
                return self.diverged_step();
            }
            if !self.world.step() || !self.world.is_finite() {
                self.state.diverged = true;
                return self.diverged_step();
            }
        }
        self.state.steps += 1;
        let truncated = self.state.steps >= self.spec.max_episode_steps;
        if !self.world.is_valid(self.config.physics.max_object_speed) {
            self.state.diverged = true;
            return self.diverged_step();
        }
        let obs = self.observe();
        if obs.first_non_finite().is_some() {
            self.state.diverged = true;
            return self.diverged_step();
        }
        self.state.last_obs = (
            obs.observation.clone(),
            obs.achieved_goal.clone(),
            obs.desired_goal.clone(),
        );
        let reward = self.reward.reward(&obs.achieved_goal, &obs.desired_goal);
        let is_success = self
            .reward
            .is_success(&obs.achieved_goal, &obs.desired_goal);
        Step {
            obs,
            reward,
            terminated: false,
            truncated,
            info: Info {
                is_success,
                diverged: false,
            },
        }
    }

    fn diverged_step(&self) -> Step {
        let (observation, achieved_goal, desired_goal) = self.state.last_obs.clone();
        let reward = self.reward.reward(&achieved_goal, &desired_goal);
        let is_success = self.reward.is_success(&achieved_goal, &desired_goal);
        Step {
            obs: GoalObs {
                observation,
                achieved_goal,
                desired_goal,
            },
            reward,
            terminated: false,
            truncated: true,
            info: Info {
                is_success,
                diverged: true,
            },
        }
    }
}

impl Env for ArmEnv {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, seed: Option<u64>) -> GoalObs {
        if let Some(seed) = seed {
            self.state.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        self.world.physics =
            bincode::deserialize(&self.home_physics).expect("home physics snapshot decodes");
        self.state.steps = 0;
        self.state.diverged = false;
        self.state.tool_target = self.home_tool;
        self.state.arm_command = self.home_posture.clone();
        self.state.finger_command = if self.config.task.fingers_locked() {
            0.0
        } else {
            self.world.arm.finger_upper[0]
        };
        self.state.finger_target = self.state.finger_command;
        self.sample_objects_and_goal();
        if !self.apply_motor_targets() {
            self.state.diverged = true;
        }
        let obs = self.observe();
        self.state.last_obs = (
            obs.observation.clone(),
            obs.achieved_goal.clone(),
            obs.desired_goal.clone(),
        );
        obs
    }

    /// A wrong action length is a caller bug: it panics (use [`ArmEnv::try_step`] for an error).
    fn step(&mut self, action: &[f32]) -> Step {
        match self.try_step(action) {
            Ok(step) => step,
            Err(e) => panic!("{e}"),
        }
    }

    fn goal_reward(&self) -> Option<Box<dyn GoalReward>> {
        Some(Box::new(self.reward))
    }

    fn override_desired_goal(&mut self, goal: &[f32]) -> Option<GoalObs> {
        let goal: Vec<f64> = goal.iter().map(|g| *g as f64).collect();
        self.set_desired_goal(&goal).ok()?;
        Some(self.observe())
    }
}

fn clip_box(p: [f64; 3], min: [f64; 3], max: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|k| p[k].clamp(min[k], max[k]))
}

/// XYZ Euler angles (roll, pitch, yaw) of a quaternion (x, y, z, w), as Fetch's `mat2euler`.
pub(crate) fn euler_xyz(q: [f64; 4]) -> [f64; 3] {
    let [x, y, z, w] = q;
    let sinr = 2.0 * (w * x + y * z);
    let cosr = 1.0 - 2.0 * (x * x + y * y);
    let sinp = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0);
    let siny = 2.0 * (w * z + x * y);
    let cosy = 1.0 - 2.0 * (y * y + z * z);
    [sinr.atan2(cosr), sinp.asin(), siny.atan2(cosy)]
}

#[cfg(test)]
mod collision_frames {
    use parry3d::math::Vector;

    use crate::{ArmEnv, ArmEnvConfig};

    /// The shapes are placed from the chain's frames: these must be the frames of the physics
    /// bodies the shapes were taken from.
    #[test]
    fn chain_frames_are_the_bodies_frames() {
        let env = ArmEnv::new(ArmEnvConfig::default()).unwrap();
        let chain = env.ik.chain();
        let mut frames = Vec::new();
        chain.link_frames_into(&env.world.arm_positions(), &mut frames);
        let mut checked = 0;
        for (name, body) in &env.world.arm.link_bodies {
            let Some(link) = chain.link_index(name) else {
                continue;
            };
            let body = env.world.physics.bodies[*body].position();
            let frame = crate::avoid::to_parry(&frames[link]);
            let base = env.base;
            let t = body.translation;
            let expected = frame.translation;
            let moved = [
                t.x as f64 - base[0],
                t.y as f64 - base[1],
                t.z as f64 - base[2],
            ];
            for k in 0..3 {
                assert!(
                    (moved[k] - expected[k] as f64).abs() < 1e-4,
                    "{name}: body at {moved:?}, chain frame at {expected:?}"
                );
            }
            for axis in [Vector::X, Vector::Y, Vector::Z] {
                let gap = (body.rotation * axis - frame.rotation * axis).length();
                assert!(gap < 1e-4, "{name}: axis {axis:?} turned {gap} apart");
            }
            checked += 1;
        }
        assert!(checked >= 8, "only {checked} links checked");
    }
}
