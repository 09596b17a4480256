//! # herd-sim — the physics arm environment
//!
//! This crate owns the robot world the demonstrator and the learner live in: a URDF arm with a
//! parallel two-finger gripper simulated in rapier3d (multibody, real contacts and friction,
//! nothing attached to the hand), its Cartesian controller, and the Fetch manipulation tasks
//! (Plappert et al. 2018; the contract is in the repository's `docs/fetch-tasks.md`) plus
//! block stacking (Nair et al. 2018).
//!
//! * [`ArmEnv`] — one environment, built from an [`ArmEnvConfig`] (serde, unknown keys
//!   rejected, every field documented with its default); implements [`herd_core::Env`]
//!   (`reset(seed)`, `step(action)`, batched [`herd_core::GoalReward`] via [`GoalDistance`]).
//!   [`ArmEnv::snapshot`] / [`ArmEnv::restore`] capture the full state ([`Snapshot`]: bincode
//!   of the rapier world plus goal, step count, controller commands and generator), so that
//!   restore-then-step is bit-identical; this is also how resets to demo states are done.
//!   State queries for the scripted demonstrator: [`ArmEnv::gripper_position`],
//!   [`ArmEnv::finger_opening`], [`ArmEnv::object_positions`], [`ArmEnv::desired_goal`],
//!   [`ArmEnv::max_episode_steps`], [`ArmEnv::joint_state`].
//! * [`Task`] — `reach`, `push`, `slide`, `pick_place`, `stack` (snake_case, [`std::str::FromStr`]).
//! * `VecEnv` (feature `parallel`) — the workspace's one parallel stepper: environments of
//!   any kind (`ArmEnv` by default) stepped on rayon threads, a pool of its own or the
//!   caller's, results independent of the thread count; the Python vector env, the runner's
//!   rollouts and the benchmark step through it.
//! * [`Scene`] — plain serde data of every shape (links, fingers, table, objects, goal
//!   markers) for recordings; `render_png` (feature `render`) draws front and top
//!   orthographic views.
//! * `bench` (feature `bench`) — environment steps per second per task, for `cargo xtask bench`.
//!
//! ## Quick start
//!
//! ```
//! use herd_core::Env;
//! use herd_sim::{ArmEnv, ArmEnvConfig, Task};
//!
//! let mut env = ArmEnv::new(ArmEnvConfig::for_task(Task::PickPlace))?;
//! let obs = env.reset(Some(0));
//! assert_eq!(obs.observation.len(), 25); // Fetch's layout for one object
//! assert_eq!(obs.desired_goal.len(), 3);
//!
//! // Open the fingers and move the hand toward the block for a few steps.
//! let start = env.gripper_position();
//! let block = env.object_positions()[0];
//! for _ in 0..5 {
//!     let hand = env.gripper_position();
//!     let toward = |k: usize| ((block[k] - hand[k]) / 0.05).clamp(-1.0, 1.0) as f32;
//!     let step = env.step(&[toward(0), toward(1), 0.0, 1.0]);
//!     assert_eq!(step.reward, -1.0); // sparse: the block is not at its goal
//! }
//! let moved = (0..2).map(|k| (env.gripper_position()[k] - start[k]).abs()).sum::<f64>();
//! assert!(moved > 0.01, "the hand moved {moved} m in the plane");
//!
//! // The full state can be saved and restored bit for bit.
//! let snapshot = env.snapshot();
//! let a = env.step(&[0.5, 0.0, 0.0, 1.0]);
//! env.restore(&snapshot)?;
//! assert_eq!(env.step(&[0.5, 0.0, 0.0, 1.0]), a);
//! # Ok::<(), herd_sim::SimError>(())
//! ```
//!
//! ## World, frames and units
//! Z up, metres, kilograms, seconds; gravity (0, 0, -9.81). The floor is z = 0. The table is
//! a fixed box with its top at z = 0.4, centred at x = 0.55 (0.7 m × 0.9 m; Slide uses a
//! 1.4 m long table centred at x = 0.9). The arm base (`panda_link0`) is fixed at
//! (0, 0, 0.4), level with the table top and 0.2 m behind its near edge, so that the
//! pointing-down workspace over the table (x 0.35–0.65, y ±0.15, up to 0.45 m above the top)
//! lies well inside the Panda's reach. Each episode starts with the tool centre point at
//! (0.5, 0, 0.43 + gripper_extra_height) (Slide: x = 0.4, z clipped to 0.412), pointing down
//! with the fingers closing along world y. Blocks are 5 cm cubes of 0.1 kg (friction 1.0 on a
//! table of 0.5, finger pads 1.0); Slide's puck is a 5 cm × 4 cm cylinder of 0.1 kg with
//! friction 0.1 on a table of 0.1. The tool target is clipped to x 0.25–0.8, y ±0.35,
//! z 0.412–0.9 (the fingertips clear the table by 3 mm at the bottom).
//!
//! ## Stepping, and why it is stable
//! One control step is 0.04 s (25 Hz, as Fetch) = 2 physics steps of dt = 20 ms, each solved
//! with 5 TGS sub-steps (4 ms) of 4 projected Gauss–Seidel sweeps. The joint motors and
//! contacts are implicit soft constraints, so stiff position gains (1e4 N m/rad) stay stable at
//! this step; 5 sub-steps keep a block resting on another still (with 3 it jitters by
//! millimetres); the 4 sweeps are what makes the seven coupled arm motors converge (with one
//! sweep the base joint rings for a second after each move, at any gain). Contacts are made
//! stiffer than rapier's defaults (120 Hz instead of 30 Hz, damping ratio 10; 240 Hz against
//! fixed bodies), the length unit is 0.1 m (0.5 mm slop), friction also acts in the bias pass (else
//! a squeezed block creeps out of the grasp), depenetration may reach 3 m/s, and soft CCD
//! (3 cm) creates contacts ahead of a hand moving 2.5 cm per physics step. Measured (tests):
//! a resting block drifts 0.004 mm in 10 s; a grasped block lifted 10 cm slips < 1 mm in 5 s;
//! 10,000 random-action steps per task neither diverge nor tunnel (`HERD_LONG=1`).
//!
//! ## Control
//! Cartesian mode: the commanded tool target moves by `action[0..3] × 0.05 m`, is clipped to
//! the workspace box and to 5 cm ahead of the measured tool (anti wind-up); one warm-started
//! QP step of `herd-kinematics` per control step moves the commanded posture toward it with
//! the tool pointing down at a fixed yaw, each joint by at most its URDF velocity limit times
//! the control period. Every task has this one controller, with the same settings. Under
//! the Panda's own limits the hand is slower than Fetch's mocap in parts of every task's
//! workspace (0.63–1.19 m/s where the action contract asks 1.25 m/s; the `hand_speed`
//! example measures it, `docs/arm.md` records it); `control.joint_speed_scale = 3` lifts the
//! slowest to 1.0 m/s with an arm faster than a Panda; the motors track the commanded posture with a
//! gravity feed-forward (`target + tau_gravity / stiffness`, from rapier's link Jacobians).
//! The gripper command is, as in Fetch, each finger's position target in metres clipped to
//! the joint range (0.04 m or more opens fully; zero or less closes, with a 20 N force cap
//! per finger); the finger motor targets follow the command at 0.25 m/s at most (4 cm in 4
//! steps: a target that jumped in one step slammed the pads into the block and could shoot
//! it away at several m/s); the second finger is coupled to the first, as the
//! Panda's `<mimic>` says (the coupling is applied to any robot's two finger joints). Reach, Push and Slide keep the fingers closed. Joint mode: joint target
//! increments of `action[i] × 0.05 rad`, then the gripper command.
//!
//! Must not depend on the learner, the buffers, the demonstrator or the runner; it reads only
//! the robot URDF it is configured with.
//!
//! ## Self-collision
//! The arm's links collide with each other (`physics.self_collision`, default on), except a
//! link and its parent, which overlap at their joint by design (rapier filters the pair
//! because every joint has its contacts disabled; the hand's parent is link 7, the empty
//! flange frame being folded away by the URDF loader), and the two fingers, whose pads touch
//! when closed (they share a collision group that filters itself out). Folded in joint mode
//! with the shoulder back and the elbow closed, the hand stops on the upper arm, overlapping
//! it by 0.4 mm at most, where without self-collision the fingers sink 78 mm into it
//! (`tests/self_collision.rs`, measured with parry3d on the scene's shapes). Contacts are
//! soft: the motors' 100 N m can press a 15 g finger up to about 1 cm into the base.
//!
//! ## Collision-aware IK
//! The Cartesian controller keeps the links off the table and off each other in its QP
//! (`control.avoid_collisions`, default on): every control step the links' collision shapes
//! are placed at the commanded posture, each pair of non-neighbouring links (and each moving
//! link and the table) closer than `control.collision_influence` (5 cm) is measured with
//! parry3d, and becomes a velocity-damper row that keeps it `control.collision_margin` (1 cm)
//! apart (`docs/arm.md`). Inside the tasks' workspace no row binds, so the tasks step to the
//! same bits with and without them (`tests/collision_ik.rs`); driven into the table or the
//! base from a wider workspace, the hand stops at the margin where without the rows the
//! commanded posture goes 32–39 mm in. [`ArmEnv::collision_clearance`] reports the closest
//! pair. The fingers are not watched (they must touch the table and the blocks).
//!
//! ## Limitations
//! URDF joint efforts are not used: every arm motor has one torque cap (100 N m).
//! A hand pressing a block onto the table can push it in transiently by up to ~2 cm (never
//! through it: the 10,000-step random runs check that centres stay above the top). Physics
//! is single precision (rapier `f32`). Observed velocities of a resting object held in a
//! grasp include rapier's small bias velocities (mm/s). Slide's goals mostly lie out of the
//! arm's reach, as in Fetch (only the puck gets there). The hand does not follow the
//! commanded 0.05 m per step everywhere: the Panda's joint velocity limits cap it
//! (`docs/arm.md`; Fetch's mocap follows exactly); the README's arm results were measured with
//! these limits, Slide's with the three times faster joints its controller had before the
//! controller was made one for every task. [`herd_core::Env::step`]
//! panics on an action of the wrong length (use [`ArmEnv::try_step`] for an error).

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

mod avoid;
#[cfg(feature = "bench")]
pub mod bench;
mod config;
mod env;
mod error;
#[cfg(feature = "render")]
mod render;
mod reward;
mod robot;
mod scene;
mod snapshot;
mod task;
#[cfg(feature = "parallel")]
mod vec_env;
mod world;

pub use avoid::Clearance;
pub use config::{
    ActionMode, ArmEnvConfig, ControlConfig, GainsConfig, ObjectsConfig, PANDA_URDF,
    PANDA_URDF_LABEL, PhysicsConfig, RewardConfig, RobotConfig, TOOL_TARGET_DIM, UrdfSource,
};
pub use env::ArmEnv;
pub use error::SimError;
pub use herd_kinematics::vec3;
#[cfg(feature = "render")]
pub use render::render_png;
pub use reward::GoalDistance;
pub use scene::{Scene, SceneShape, ShapeKind};
pub use snapshot::Snapshot;
pub use task::{Task, TaskParams};
#[cfg(feature = "parallel")]
pub use vec_env::VecEnv;
pub use world::{ObjectShape, ObjectState};
