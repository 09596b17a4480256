//! What the examples that read a demo or recording file share.

// Each example uses a part of it.
#![allow(dead_code)]

use herd_record::{DemoFile, Expect, ReadMode, read_demo_file};

/// The arm tasks' success threshold: a point within this distance of its goal is there (m).
pub const THRESHOLD: f32 = 0.05;
/// A block this far above its start height is lifted (m).
pub const LIFT: f32 = 0.02;
/// The gripper within this distance of a block holds it (when closed) (m).
pub const HOLD: f32 = 0.03;
/// Finger opening (sum of both fingers) beyond a block's 5 cm width: released (m).
pub const RELEASED: f32 = 0.056;
/// A block's height: a block resting on another has its centre this far above the other's (m).
pub const BLOCK: f32 = 0.05;

/// The file named by the first command-line argument, read strictly; prints `usage` and exits
/// with 2 without one, prints the reader's error (it names the file) and exits with 1 when it
/// cannot be read. Returns the path as given and the file.
pub fn file_from_args(usage: &str) -> (String, DemoFile) {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: {usage}");
        std::process::exit(2);
    };
    match read_demo_file(path.as_ref(), &Expect::default(), ReadMode::Strict) {
        Ok(file) => (path, file),
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    }
}

/// Euclidean distance of two points.
pub fn dist(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        .sqrt()
}

/// The median of `v` (the upper one of an even count), `None` for none.
pub fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

/// The median of `v` (metres) in centimetres, or `-` for none.
pub fn median_cm(v: Vec<f32>) -> String {
    median(v).map_or("-".into(), |m| format!("{:.1} cm", 100.0 * m))
}
