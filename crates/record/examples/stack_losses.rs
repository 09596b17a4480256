//! Where each block of a Stack-N episode is lost, from a demo or recording file of herd-sim's
//! `stack` task with any number of blocks: `cargo run --release -p herd-record --example
//! stack_losses -- <file.mcap>`.
//!
//! Reads herd-sim's Stack-N observation layout (docs/fetch-tasks.md): the gripper position
//! (values 0–2), the N block positions (block `i` at `3 + 3 i`), the N positions relative to
//! the gripper, then the two finger positions (at `3 + 6 N`; their sum is the opening). For
//! each block it counts the episodes in which the block beneath ends at its goal (for block 0:
//! all), those of them that lift the block (2 cm above its start height), and of all episodes
//! those in which the block reaches its goal (within 5 cm) at some step, is let go there (the
//! fingers opened wider than a block while it is at its goal) and ends there. Of the episodes
//! where the block reached its goal and does not end there it says how it left for the last
//! time: still in the hand (the gripper within 3 cm of it and closed on it: carried off, or
//! never let go), with the block beneath (that one off its goal within 3 steps: the tower
//! fell or was pushed), or alone after the hand let go: within 5 steps of the release (it fell
//! off), else with the hand within 7 cm (knocked off by the hand) or else the next block within
//! 7 cm (by the next block); and how many of those end on the table (within 1 cm of their start
//! height). For the blocks above the first it gives where the block sat on the block beneath
//! when the hand let go of it at its goal (median horizontal offset from its centre and height
//! above its top), for those that stayed and those that fell within 5 steps, and at that
//! release how far the block beneath and the block itself were from their goals
//! (horizontally).

mod common;
use common::{BLOCK, HOLD, LIFT, RELEASED, THRESHOLD, dist, file_from_args, median_cm};

const ON_TABLE: f32 = 0.01;
/// A block that leaves its goal this few steps after the hand let go of it fell off.
const SOON: usize = 5;
/// The hand or the next block this close to a block as it leaves its goal: knocked off.
const NEAR: f32 = 0.07;

#[derive(Default)]
struct Counts {
    below_at_end: usize,
    lifted: usize,
    reached: usize,
    let_go: usize,
    at_end: usize,
    lost_in_hand: usize,
    lost_with_below: usize,
    lost_alone: usize,
    /// Of `lost_alone`: within `SOON` steps of being let go; else with the hand within
    /// `NEAR`; else with the next block within `NEAR`.
    alone_soon: usize,
    alone_hand: usize,
    alone_next: usize,
    lost_on_table: usize,
    /// Where the block sat on the block beneath when the hand let go of it at its goal
    /// (horizontal offset, height above the top of the block beneath): it stayed to the end,
    /// it fell within `SOON` steps.
    offset_stayed: Vec<f32>,
    offset_fell: Vec<f32>,
    height_stayed: Vec<f32>,
    height_fell: Vec<f32>,
    /// At that release, the horizontal distance of the block beneath from its own goal and
    /// of this block from its goal: whether an off-centre release follows the goal or misses
    /// both.
    below_off_goal_stayed: Vec<f32>,
    below_off_goal_fell: Vec<f32>,
    off_goal_stayed: Vec<f32>,
    off_goal_fell: Vec<f32>,
}

fn main() {
    let (path, file) = file_from_args("stack_losses <file.mcap>");
    let m = &file.meta;
    let n = m.goal_dim / 3;
    if m.task != "stack" || m.goal_dim % 3 != 0 || n == 0 || m.observation_dim < 10 + 15 * n {
        eprintln!(
            "{path}: expected a Stack-N file (task `stack`, goal_dim 3 N, observation_dim at least 10 + 15 N), found task `{}`, goal_dim {}, observation_dim {}",
            m.task, m.goal_dim, m.observation_dim
        );
        std::process::exit(1);
    }
    let fingers = 3 + 6 * n;
    let mut counts: Vec<Counts> = (0..n).map(|_| Counts::default()).collect();
    for episode in &file.episodes {
        let t_end = episode.len();
        let goal = episode.desired_goal(t_end - 1);
        let block = |s: usize, k: usize| &episode.observation(s)[3 + 3 * k..6 + 3 * k];
        let at_goal = |s: usize, k: usize| dist(block(s, k), &goal[3 * k..3 * k + 3]) < THRESHOLD;
        for (k, c) in counts.iter_mut().enumerate() {
            let start_z = block(0, k)[2];
            if k == 0 || at_goal(t_end, k - 1) {
                c.below_at_end += 1;
                c.lifted += (0..=t_end).any(|s| block(s, k)[2] > start_z + LIFT) as usize;
            }
            let Some(last) = (0..=t_end).rev().find(|&s| at_goal(s, k)) else {
                continue;
            };
            c.reached += 1;
            let opened = |s: usize| {
                let o = episode.observation(s);
                o[fingers] + o[fingers + 1] > RELEASED
            };
            let let_go = (0..=t_end).find(|&s| at_goal(s, k) && opened(s));
            c.let_go += let_go.is_some() as usize;
            // Where it sat on the block beneath when let go there.
            let flat = |a: &[f32], b: &[f32]| (a[0] - b[0]).hypot(a[1] - b[1]);
            let seat = let_go.filter(|_| k > 0).map(|s| {
                let (b, under) = (block(s, k), block(s, k - 1));
                (
                    flat(b, under),
                    b[2] - under[2] - BLOCK,
                    flat(under, &goal[3 * (k - 1)..3 * k]),
                    flat(b, &goal[3 * k..3 * k + 3]),
                )
            });
            if last == t_end {
                c.at_end += 1;
                if let Some((offset, height, below_off, off)) = seat {
                    c.offset_stayed.push(offset);
                    c.height_stayed.push(height);
                    c.below_off_goal_stayed.push(below_off);
                    c.off_goal_stayed.push(off);
                }
                continue;
            }
            let o = episode.observation(last + 1);
            let opening = o[fingers] + o[fingers + 1];
            if dist(&o[0..3], block(last + 1, k)) < HOLD && opening < RELEASED {
                c.lost_in_hand += 1;
            } else if k > 0 && (last + 1..=(last + 3).min(t_end)).any(|s| !at_goal(s, k - 1)) {
                c.lost_with_below += 1;
            } else {
                c.lost_alone += 1;
                let released = (0..=last).rev().find(|&s| {
                    let o = episode.observation(s);
                    o[fingers] + o[fingers + 1] > RELEASED
                        && dist(&o[0..3], block(s, k)) < 2.0 * HOLD
                });
                let here = block(last + 1, k);
                if released.is_some_and(|r| last + 1 - r <= SOON) {
                    c.alone_soon += 1;
                    if let Some((offset, height, below_off, off)) = seat {
                        c.offset_fell.push(offset);
                        c.height_fell.push(height);
                        c.below_off_goal_fell.push(below_off);
                        c.off_goal_fell.push(off);
                    }
                } else if dist(&o[0..3], here) < NEAR {
                    c.alone_hand += 1;
                } else if k + 1 < n && dist(block(last + 1, k + 1), here) < NEAR {
                    c.alone_next += 1;
                }
            }
            c.lost_on_table += (block(t_end, k)[2] < start_z + ON_TABLE) as usize;
        }
    }
    let total = file.episodes.len();
    println!("{path}: {total} episodes, {n} blocks");
    for (k, c) in counts.iter().enumerate() {
        println!(
            "block {k}: block beneath at its goal at the end in {}, of them lifted in {}; \
             reached its goal in {}, let go there in {}, at its goal at the end in {}; \
             lost after reaching it: in the hand {}, with the block beneath {}, alone {} \
             (within {SOON} steps of the release {}, the hand near {}, the next block near \
             {}; {} of the lost end on the table)",
            c.below_at_end,
            c.lifted,
            c.reached,
            c.let_go,
            c.at_end,
            c.lost_in_hand,
            c.lost_with_below,
            c.lost_alone,
            c.alone_soon,
            c.alone_hand,
            c.alone_next,
            c.lost_on_table
        );
        if k > 0 {
            println!(
                "block {k} let go at its goal, on the block beneath: offset {} and {} above its \
                 top where it stayed ({}), {} and {} where it fell within {SOON} steps ({})",
                median_cm(c.offset_stayed.clone()),
                median_cm(c.height_stayed.clone()),
                c.offset_stayed.len(),
                median_cm(c.offset_fell.clone()),
                median_cm(c.height_fell.clone()),
                c.offset_fell.len()
            );
            println!(
                "block {k} at that release, horizontally: the block beneath {} off its own goal \
                 and block {k} {} off its goal where it stayed, {} and {} where it fell",
                median_cm(c.below_off_goal_stayed.clone()),
                median_cm(c.off_goal_stayed.clone()),
                median_cm(c.below_off_goal_fell.clone()),
                median_cm(c.off_goal_fell.clone()),
            );
        }
    }
}
