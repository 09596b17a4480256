//! What the examples that read a demo or recording file share.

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
