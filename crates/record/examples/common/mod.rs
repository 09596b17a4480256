//! What the examples that read a demo or recording file share.

// Each example uses a part of it.
#![allow(dead_code)]

use herd_record::{DemoFile, Expect, ReadMode, read_demo_file};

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
