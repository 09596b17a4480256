//! # herd-sim — the physics arm environment (work in progress)

pub mod bench;
mod config;
mod env;
mod error;
mod render;
mod reward;
mod robot;
mod scene;
mod snapshot;
mod task;
mod vec_env;
mod world;

pub use config::{ActionMode, ArmEnvConfig, ControlConfig, GainsConfig, ObjectsConfig, PhysicsConfig, RewardConfig, RobotConfig};
pub use env::ArmEnv;
pub use error::SimError;
pub use render::render_png;
pub use reward::GoalDistance;
pub use scene::{Scene, SceneShape, ShapeKind};
pub use snapshot::Snapshot;
pub use task::{Task, TaskParams};
pub use vec_env::VecEnv;
pub use world::{ObjectShape, ObjectState};
