//! Where Slide episodes miss, by how far the goal lies from the puck's start, from a demo or
//! recording file of herd-sim's `slide` task: `cargo run --release -p herd-record --example
//! slide_misses -- <file.mcap>`.
//!
//! Reads the object tasks' observation layout (docs/fetch-tasks.md: the puck's position at
//! values 3–5). Per band of the horizontal distance from the puck's start to the goal (under
//! 0.5 m, 0.5–0.7 m, 0.7 m and more) it counts the episodes and those that end with the puck
//! within 5 cm of the goal, and sorts the others by where the puck came to rest relative to
//! the line from its start to the goal: short of the goal (along the line, more than 5 cm
//! before it), beyond it (more than 5 cm past it) or beside it (within 5 cm along, off to the
//! side), with the median distance along the line by which the short and the long ones miss;
//! and how many never moved the puck (less than 2 cm from its start at the end).

mod common;
use common::{THRESHOLD, dist, file_from_args, median_cm};

const MOVED: f32 = 0.02;
const BANDS: [(f32, f32, &str); 3] = [
    (0.0, 0.5, "under 0.5 m"),
    (0.5, 0.7, "0.5-0.7 m"),
    (0.7, f32::INFINITY, "0.7 m and more"),
];

#[derive(Default)]
struct Band {
    episodes: usize,
    success: usize,
    short: Vec<f32>,
    long: Vec<f32>,
    beside: usize,
    unmoved: usize,
}

fn main() {
    let (path, file) = file_from_args("slide_misses <file.mcap>");
    let m = &file.meta;
    if m.task != "slide" || m.goal_dim != 3 || m.observation_dim < 6 {
        eprintln!(
            "{path}: expected a Slide file (task `slide`, goal_dim 3), found task `{}`, goal_dim {}",
            m.task, m.goal_dim
        );
        std::process::exit(1);
    }
    let mut bands: Vec<Band> = BANDS.iter().map(|_| Band::default()).collect();
    for episode in &file.episodes {
        let t_end = episode.len();
        let goal = episode.desired_goal(t_end - 1);
        let start = &episode.observation(0)[3..6];
        let end = &episode.observation(t_end)[3..6];
        let (gx, gy) = (goal[0] - start[0], goal[1] - start[1]);
        let reach = gx.hypot(gy);
        let Some(band) = BANDS
            .iter()
            .position(|(lo, hi, _)| (*lo..*hi).contains(&reach))
        else {
            continue;
        };
        let b = &mut bands[band];
        b.episodes += 1;
        if dist(end, goal) < THRESHOLD {
            b.success += 1;
            continue;
        }
        if dist(end, start) < MOVED {
            b.unmoved += 1;
        }
        // Along the start -> goal line, from the goal (negative: short of it).
        let along = ((end[0] - start[0]) * gx + (end[1] - start[1]) * gy) / reach - reach;
        if along < -THRESHOLD {
            b.short.push(-along);
        } else if along > THRESHOLD {
            b.long.push(along);
        } else {
            b.beside += 1;
        }
    }
    println!("{path}: {} episodes", file.episodes.len());
    for ((_, _, name), b) in BANDS.iter().zip(bands) {
        println!(
            "goal {name} from the puck: {} episodes, {} within 5 cm at the end; misses: short {} \
             (median {}), beyond {} (median {}), beside {}; puck never moved {}",
            b.episodes,
            b.success,
            b.short.len(),
            median_cm(b.short.clone()),
            b.long.len(),
            median_cm(b.long.clone()),
            b.beside,
            b.unmoved
        );
    }
}
