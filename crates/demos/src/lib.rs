//! # herd-demos — the scripted demonstrator and demo generation
//!
//! This crate owns the scripted expert of herd's arm tasks and `gen-demos`: running it over
//! seeded episodes of herd-sim and writing the result as an MCAP demo file through
//! herd-record (`docs/demo-format.md`).
//!
//! * [`ScriptedDemonstrator`] — a [`herd_core::Policy`] for every task that works from the
//!   observation alone (plus the static [`ScriptParams`]: table height, object size, gains),
//!   producing 4-d Cartesian actions `(dx, dy, dz, gripper)` with a proportional gain of 6 on
//!   the position error and phases with hysteresis:
//!   Reach — go to the goal; Push — rise, go behind the block on the goal → block line, lower,
//!   push toward the goal correcting sideways drift, back off; Slide — the same approach,
//!   then push the puck with rising speed until its speed `v` satisfies `v² / 2a ≥` the
//!   distance left (`a` the friction deceleration), brake and let it slide; goals 0.7 m or
//!   more away instead get one hit from rest at the commanded speed a fitted response
//!   model says throws the puck there (`ScriptParams::slide_hit_distance`);
//!   PickAndPlace — above the block, descend, close, lift, carry (compensating the block's
//!   offset in the hand), hold at the goal, regrasp if it slips; Stack-N — the same per block
//!   in turn, set down on the tower, release, retreat upward, next block; a later block
//!   sitting on the tower spot is first moved to a free spot, and a knocked-off block is
//!   redone.
//! * [`DemoOptions`] — imperfect demos on purpose: action noise, waypoint jitter, a fraction
//!   of poor episodes ([`PoorKind`]: random actions for a stretch, early release), keep only
//!   successes, record the scene channel.
//! * [`generate`] → [`Generated`] (episodes, seeds, scene frames, [`GenerateReport`] with the
//!   success rate) on an explicit rayon pool, episode `i` seeded with [`episode_seed`], so the
//!   output does not depend on the thread count; [`write_demo_file`] (metadata via
//!   [`demo_meta`]); [`scene_frame`] converts herd-sim's `Scene` to herd-record's
//!   `SceneFrame`.
//! * [`gen_demos_command`] / [`gen_demos_with_config`] → [`GenDemosSummary`] (with an
//!   indicatif progress bar) and [`inspect_command`], called by `cargo xtask`.
//!
//! It depends on herd-core, herd-sim and herd-record, and must not depend on the learner, the
//! buffers or the runner. Demo files are bit-for-bit deterministic for a seed; only the
//! command functions read the clock (`wall_s` of the summary, never written to a file).
//!
//! Measured (release, `cargo run --release -p herd-demos --example measure -- 1000 2`, seed 0,
//! 1,000 episodes per task): Reach 100 %, Push 96.4 %, PickAndPlace 100 %, Stack-2 100 %,
//! Slide 72.7 %; 100 PickAndPlace demos with scenes generate and write in about 3 s on 2
//! threads (`--example gen_demos -- pick_place 100 <file>`).
//!
//! Limitations: Cartesian action mode only (no joint-mode demonstrator); the script knows the
//! table height, object size and finger footprint from the environment config, not from the
//! observation. Slide is below the 80 % bar (of the 1,000 episodes, goals under 0.5 m
//! from the puck succeed 94.8 %, 0.5–0.7 m 43 %, farther ones 18 %), for reasons measured on
//! herd-sim: (1) the hand is slow far out — with full actions it moves about 0.75 m/s near x =
//! 0.3 m, 0.6 at 0.55, 0.4 at 0.7 and 0.25 at 0.77 (the observed, instantaneous gripper
//! velocity reads one half to three quarters of the hand's mean speed over the step; the puck's
//! observed velocity is exact) — so only a hit near the start can throw the puck fast enough
//! for far goals, and such a hit tops out near 1.2 m/s (`v² / 2a` ≈ 0.7 m); (2) every new
//! contact throws the puck ahead of the hand: a hit from rest leaves it at about 1.6–1.8 times
//! the commanded hand speed with about 8 % spread in speed and 3.6° in direction (too much for
//! a single hit to land mid-range goals: tried, about a third land), and a second contact with
//! a moving puck adds 0.1–0.6 m/s almost regardless of the approach speed (about 20 % spread),
//! so chasing a short puck to top it up overshoots more often than it helps (tried, worse at
//! every distance); even a steady push jitters the puck's speed by ±20 %. Most failures stop
//! short of the goal. Stack is measured for 2 blocks only.

mod command;
mod demonstrator;
mod error;
mod file;
mod generate;
mod observation;
mod options;
mod params;
mod scene;
mod script;

pub use command::{
    GenDemosSummary, gen_demos_command, gen_demos_with_config, inspect_command, parse_task,
};
pub use demonstrator::{PoorKind, ScriptedDemonstrator};
pub use error::DemoError;
pub use file::{demo_meta, write_demo_file};
pub use generate::{GenerateReport, Generated, episode_seed, generate, generate_with};
pub use options::DemoOptions;
pub use params::ScriptParams;
pub use scene::scene_frame;
