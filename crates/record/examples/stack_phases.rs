//! Where Stack-2 episodes fail, phase by phase, from a demo or recording file of herd-sim's
//! `stack` task with 2 blocks: `cargo run --release -p herd-record --example stack_phases --
//! <file.mcap>`.
//!
//! Reads herd-sim's Stack-N observation layout (docs/fetch-tasks.md): the gripper position
//! (values 0–2), then the N block positions (block `i` at `3 + 3 i`), the N positions relative
//! to the gripper, then the two finger positions (at `3 + 6 N`). Block 0 is the bottom block
//! (its goal on the table), block 1 goes on top of it. Per episode it finds the first step at
//! which block 0 is within 5 cm of its goal, then, after that step: whether block 1 is ever
//! lifted (2 cm above its start height), and, before that lift, the gripper's closest
//! horizontal approach to block 1 while the gripper is low (less than 3 cm above block 1's
//! centre). It prints how many episodes reach each phase, when (as a fraction of the episode)
//! block 0 is placed and block 1 lifted, and the median approach offset. Of the episodes that
//! place block 0 but never lift block 1 it counts those that tried to grasp it (the fingers
//! commanded closed while the gripper is low and within 6 cm of it horizontally) with the
//! median closest offset of those attempts, and those that end with the fingers closed on
//! nothing (opening under 1 cm) and the gripper more than 5 cm above block 1's start height.
//! Of the episodes that lift block 1 after placing block 0 but do not end with it at its goal,
//! it says where block 1 ends: it reached its goal and left it again, it is still held (the
//! gripper within 3 cm of it, above its start height), it lies at its start height (dropped),
//! or elsewhere (on or against the tower, off its spot), with the median horizontal distance
//! from its goal, and how many of them end with block 0 off its goal; and for the episodes
//! that release block 1 at its goal (the fingers opened wider than a block after it first got
//! there), its horizontal offset from block 0's centre at that moment, its height above the
//! top of block 0 (block 1's centre minus block 0's minus one 5 cm block) and how far the
//! gripper moved horizontally over the step that ended with the release, and how far off block
//! 1's centre the gripper held it the step before (a block held off centre is let go off
//! centre when the hand, not the block, is put over the tower), for those where it stayed
//! and those where it left.
//! Files with the commanded tool target observed (`[env] observe_tool_target`, 3 more values
//! at the end) read the same.

mod common;
use common::{BLOCK, HOLD, LIFT, RELEASED, THRESHOLD, dist, file_from_args, median};

const LOW: f32 = 0.03;
const GRASP_NEAR: f32 = 0.06;
const EMPTY: f32 = 0.01;
const HIGH: f32 = 0.05;

/// The median of `v` in metres, or `-` for none.
fn metres(v: Vec<f32>) -> String {
    median(v).map_or("-".into(), |v| format!("{v:.3} m"))
}

fn main() {
    let (path, file) = file_from_args("stack_phases <file.mcap>");
    let m = &file.meta;
    if m.task != "stack" || m.goal_dim != 6 || ![40, 43].contains(&m.observation_dim) {
        eprintln!(
            "{path}: expected a Stack-2 file (task `stack`, goal_dim 6, observation_dim 40 or 43), found task `{}`, goal_dim {}, observation_dim {}",
            m.task, m.goal_dim, m.observation_dim
        );
        std::process::exit(1);
    }
    let (mut first_placed, mut first_at_end, mut second_at_end, mut success) = (0, 0, 0, 0);
    let (mut lifted, mut lifted_not_placed, mut never_lifted) = (0, 0, 0);
    let (mut approach, mut approach_x, mut approach_y) = (Vec::new(), Vec::new(), Vec::new());
    let mut far_at_end = Vec::new();
    let (mut placed_at, mut lifted_at) = (Vec::new(), Vec::new());
    let (mut missed_grasps, mut no_grasp, mut empty_high) = (Vec::new(), 0, 0);
    // Lifted, not placed: reached the goal and left it, held, dropped, elsewhere.
    let (mut left_goal, mut held, mut dropped, mut elsewhere) = (0, 0, 0, 0);
    let (mut lost_off_goal, mut lost_block0) = (Vec::new(), 0);
    // Block 1's horizontal offset from block 0 when released at its goal: it stayed, it left.
    let (mut release_stayed, mut release_left) = (Vec::new(), Vec::new());
    // At the release: block 1's height above block 0's top, the gripper's horizontal move.
    let (mut height_stayed, mut height_left) = (Vec::new(), Vec::new());
    let (mut move_stayed, mut move_left) = (Vec::new(), Vec::new());
    // The step before that release: how far off block 1's centre the gripper held it.
    let (mut grip_stayed, mut grip_left) = (Vec::new(), Vec::new());
    for episode in &file.episodes {
        let t_end = episode.len();
        let goal = episode.desired_goal(t_end - 1);
        let start_z = episode.observation(0)[8];
        let end = episode.observation(t_end);
        let at_end = [
            dist(&end[3..6], &goal[0..3]) < THRESHOLD,
            dist(&end[6..9], &goal[3..6]) < THRESHOLD,
        ];
        first_at_end += at_end[0] as usize;
        second_at_end += at_end[1] as usize;
        success += (at_end[0] && at_end[1]) as usize;
        let Some(placed) = (0..=t_end).find(|&s| {
            let o = episode.observation(s);
            dist(&o[3..6], &goal[0..3]) < THRESHOLD
        }) else {
            continue;
        };
        first_placed += 1;
        placed_at.push(placed as f32 / t_end as f32);
        let mut lift = None;
        let mut closest: Option<(f32, f32, f32)> = None;
        for s in placed..=t_end {
            let o = episode.observation(s);
            let (grip, block) = (&o[0..3], &o[6..9]);
            if block[2] > start_z + LIFT {
                lift = Some(s);
                break;
            }
            if grip[2] < block[2] + LOW {
                let (dx, dy) = (grip[0] - block[0], grip[1] - block[1]);
                let h = dx.hypot(dy);
                if closest.is_none_or(|c| h < c.0) {
                    closest = Some((h, dx, dy));
                }
            }
        }
        if let Some((h, dx, dy)) = closest {
            approach.push(h);
            approach_x.push(dx);
            approach_y.push(dy);
        }
        match lift {
            Some(s) => {
                lifted_at.push(s as f32 / t_end as f32);
                lifted += 1;
                // The release of block 1 at its goal: the first step after it first reaches
                // the goal with the fingers open wider than a block.
                let first_at_goal = (s..=t_end)
                    .find(|&r| dist(&episode.observation(r)[6..9], &goal[3..6]) < THRESHOLD);
                let release = first_at_goal.and_then(|first| {
                    (first..=t_end).find(|&r| {
                        let o = episode.observation(r);
                        o[15] + o[16] > RELEASED
                    })
                });
                if let Some(r) = release {
                    let o = episode.observation(r);
                    let offset = (o[6] - o[3]).hypot(o[7] - o[4]);
                    let height = o[8] - o[5] - BLOCK;
                    let before = episode.observation(r.saturating_sub(1));
                    let moved = (o[0] - before[0]).hypot(o[1] - before[1]);
                    let grip = (before[0] - before[6]).hypot(before[1] - before[7]);
                    let (offsets, heights, moves, grips) = if at_end[1] {
                        (
                            &mut release_stayed,
                            &mut height_stayed,
                            &mut move_stayed,
                            &mut grip_stayed,
                        )
                    } else {
                        (
                            &mut release_left,
                            &mut height_left,
                            &mut move_left,
                            &mut grip_left,
                        )
                    };
                    offsets.push(offset);
                    heights.push(height);
                    moves.push(moved);
                    grips.push(grip);
                }
                if !at_end[1] {
                    lifted_not_placed += 1;
                    let b = &end[6..9];
                    if first_at_goal.is_some() {
                        left_goal += 1;
                    } else if dist(&end[0..3], b) < HOLD && b[2] > start_z + LIFT {
                        held += 1;
                    } else if b[2] < start_z + LIFT {
                        dropped += 1;
                    } else {
                        elsewhere += 1;
                    }
                    lost_off_goal.push((b[0] - goal[3]).hypot(b[1] - goal[4]));
                    lost_block0 += (!at_end[0]) as usize;
                }
            }
            None => {
                never_lifted += 1;
                far_at_end.push(dist(&end[0..3], &end[6..9]));
                let grasp = (placed..t_end)
                    .filter(|&s| episode.action(s)[3] < 0.0)
                    .map(|s| episode.observation(s))
                    .filter(|o| o[2] < o[8] + LOW)
                    .map(|o| (o[0] - o[6]).hypot(o[1] - o[7]))
                    .filter(|&h| h < GRASP_NEAR)
                    .min_by(f32::total_cmp);
                match grasp {
                    Some(h) => missed_grasps.push(h),
                    None => no_grasp += 1,
                }
                empty_high += (end[15] + end[16] < EMPTY && end[2] > start_z + HIGH) as usize;
            }
        }
    }
    let n = file.episodes.len();
    let frac = |k: usize| k as f64 / n.max(1) as f64;
    println!("{path}: {n} Stack-2 episodes");
    println!(
        "both blocks at their goals at the end: {success} ({:.2})",
        frac(success)
    );
    println!(
        "block 0 at its goal at some step: {first_placed} ({:.2}); at the end: {first_at_end} ({:.2})",
        frac(first_placed),
        frac(first_at_end)
    );
    println!(
        "after that, block 1 lifted: {lifted} ({:.2}), of them not at its goal at the end: {lifted_not_placed}",
        frac(lifted)
    );
    println!(
        "  of them: reached its goal and left it {left_goal}, still held {held}, dropped to its start height {dropped}, elsewhere {elsewhere}; horizontal distance from its goal, median {}; block 0 off its goal at the end {lost_block0}",
        metres(lost_off_goal)
    );
    println!(
        "  block 1 released at its goal, offset from block 0's centre (median): it stayed {} ({}), it left {} ({})",
        release_stayed.len(),
        metres(release_stayed.clone()),
        release_left.len(),
        metres(release_left.clone())
    );
    println!(
        "    at that release, block 1's height above block 0's top (median): stayed {}, left {}; the gripper's horizontal move over the step: stayed {}, left {}",
        metres(height_stayed),
        metres(height_left),
        metres(move_stayed),
        metres(move_left)
    );
    println!(
        "    the step before it, the gripper's horizontal offset from block 1's centre (median): stayed {}, left {}",
        metres(grip_stayed),
        metres(grip_left)
    );
    println!(
        "block 0 placed but block 1 never lifted: {never_lifted} ({:.2}); gripper to block 1 at the end, median {}",
        frac(never_lifted),
        metres(far_at_end)
    );
    println!(
        "  of them: tried to grasp block 1 {} (closest offset, median {}), never tried {no_grasp}; ended with the fingers closed on nothing, high: {empty_high}",
        missed_grasps.len(),
        metres(missed_grasps.clone())
    );
    println!(
        "block 1 at its goal at the end: {second_at_end} ({:.2})",
        frac(second_at_end)
    );
    if let (Some(p), Some(l)) = (median(placed_at), median(lifted_at)) {
        println!(
            "when, as a fraction of the episode: block 0 first at its goal, median {p:.2}; block 1 lifted after that, median {l:.2}"
        );
    }
    if let (Some(h), Some(x), Some(y)) = (median(approach), median(approach_x), median(approach_y))
    {
        println!(
            "closest low approach to block 1 before it is lifted: median {h:.3} m (x {x:+.3}, y {y:+.3})"
        );
    }
}
