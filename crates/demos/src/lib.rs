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
//!   push toward the goal correcting sideways drift, back off; Slide — the same approach
//!   (at 1.5 times the gain, to leave time for the push), touch the puck gently, then push
//!   it closed loop on its measured speed: the hand runs faster than the puck by a fraction
//!   of its speed deficit (the speed that brings it to the goal by the episode's end minus
//!   its speed; a quarter while it would stop more than 0.2 m short, an eighth closer), so
//!   each contact tops the speed up a little, and brakes once the puck's stopping point
//!   (from its speed and the friction deceleration `a`) is within one step's travel of the
//!   goal, or at the edge of the tool box;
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
//! * [`demonstrator_revision`] — the script's revision per task, recorded in demo files as
//!   `generator.revision` and raised with every change of what the script does
//!   (`tests/revision.rs` pins each task's demos; docs/demo-format.md logs the revisions).
//! * [`gen_demos_command`] / [`gen_demos_with_config`] → [`GenDemosSummary`] (with an
//!   indicatif progress bar) and [`inspect_command`], called by `cargo xtask`.
//!
//! It depends on herd-core, herd-sim and herd-record, and must not depend on the learner, the
//! buffers or the runner. Demo files are bit-for-bit deterministic for a seed; only the
//! command functions read the clock (`wall_s` of the summary, never written to a file).
//!
//! Measured (release, `cargo run --release -p herd-demos --example measure -- 1000 2`, seed 0,
//! 1,000 episodes per task): Reach 100 %, Push 96.4 %, PickAndPlace 100 %, Stack-2 100 %,
//! Slide 65.9 % on the one controller every task now shares (docs/arm.md; 84.8 % when Slide's
//! joints ran three times faster); 100 PickAndPlace demos with scenes
//! generate and write in about 3 s on 2 threads (`--example gen_demos -- pick_place 100
//! <file>`).
//!
//! Limitations: Cartesian action mode only (no joint-mode demonstrator); the script knows the
//! table height, object size and finger footprint from the environment config, not from the
//! observation. Stack is measured for 2 and 3 blocks (Stack-3: 91 of 100 episodes of seed 0, 285
//! of 300 of seed 1; `HERD_MEASURE_BLOCKS=3 cargo run --release -p herd-demos --example measure
//! -- 300 1 stack`): its failures are the arm's links pressing on the tower while the hand
//! reaches down for a block near it, or nudging the finished tower as it rises. Slide's far goals are the hard part: of
//! the 1,000 episodes, goals under 0.5 m from the puck succeed 96.3 %, 0.5–0.7 m 72.3 %,
//! farther ones 45.8 % (failures: 69 short of the goal, 72 beyond it, 11 beside it; these
//! figures are from the faster Slide joints). What was measured on herd-sim's Slide with the
//! faster joints (its hand followed the 1.25 m/s action contract out to x = 0.73 m): once the hand brakes, the puck's stopping point predicted from its observed velocity is
//! right to 0.5–1.6 cm (standard deviation; it slides 0–2 cm further, more at higher speed) and
//! its direction no longer changes; but every contact faster than the puck throws it ahead — a
//! hit from rest at about 1.37 times the commanded hand speed with 15 % spread in speed and 8°
//! in direction, a step commanded 0.04 / 0.08 / 0.12 m/s faster than the puck adds on average
//! 0.06 / 0.13 / 0.22 m/s (spread 0.06–0.09) — so the push tops up in small steps and a far
//! puck can reach the tool box's edge (or the episode's end) still short, while a late top-up
//! can overshoot. Tried on Slide and measured no better (300 episodes unless said): the
//! previous script, tuned for the slow hand (one hit from rest for goals from 0.7 m, a push
//! whose hand speed was the needed speed over 1.65), 72.3 % over 1,000 — the push, in steady
//! contact, kept the puck at the hand's speed and ran into the edge short; that push with the
//! divisor 1.0–1.25: 31–60 %; one hit from rest for goals from 0.6 or 0.7 m with a refitted
//! linear response (1.5–1.7 m/s per action unit, aim 0.9–1): 10–21 % of the 0.6–0.8 m goals
//! against 37–63 % for the push, so the hit is gone; one deficit fraction for every shortfall
//! (1/4: 71 %, 1/6 and 1/8: 78 %, 1/12 and 1/20: 37–76 %, short); adding a gap-closing speed
//! (2–10 (m/s)/m times the gap to the puck): 45–72 %; a schedule reaching the needed speed
//! within the hand's room to the tool box's edge: 58–76 %; letting go by a fraction of the
//! distance instead of one step's travel: 75–78 % (stopping point within 90–100 % of the
//! distance); an approach gain of 2 (83.8 % over 1,000, with one diverged episode) or 3 (77 %).
//!
//! ## Quick start
//!
//! ```
//! use herd_demos::{DemoOptions, generate};
//! use herd_sim::{ArmEnvConfig, Task};
//!
//! let config = ArmEnvConfig::for_task(Task::PickPlace);
//! let options = DemoOptions { record_scene: false, ..DemoOptions::default() };
//! // 4 episodes, seed 0, on 2 threads, no progress callback.
//! let demos = generate(&config, 4, 0, &options, 2, None)?;
//! assert_eq!(demos.episodes.len(), 4);
//! assert_eq!(demos.report.success_rate, 1.0);
//! let first = &demos.episodes[0];
//! assert!(first.is_demo && first.success());
//! assert_eq!(first.observation_dim, 25);
//!
//! // The same seed gives the same demos, whatever the thread count.
//! let again = generate(&config, 4, 0, &options, 1, None)?;
//! assert_eq!(again.episodes, demos.episodes);
//! # Ok::<(), herd_demos::DemoError>(())
//! ```

#![warn(missing_docs)]

// The README's examples are doctests too.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

mod command;
mod demonstrator;
mod error;
mod file;
mod generate;
mod observation;
mod options;
mod params;
mod revision;
mod scene;
mod script;

pub use command::{
    GenDemosSummary, gen_demos_command, gen_demos_with_config, inspect_command, parse_task,
};
pub use demonstrator::{PoorKind, ScriptedDemonstrator};
pub use error::DemoError;
pub use file::{arm_meta, demo_meta, write_demo_file, write_generated};
pub use generate::{
    GenerateReport, Generated, episode_seed, executed_episodes, generate, generate_with,
};
pub use options::DemoOptions;
pub use params::ScriptParams;
pub use revision::{demonstrator_revision, recorded_revision};
pub use scene::scene_frame;
