//! herd-record on its own: writes a demo file of a few synthetic episodes, reads it back
//! strictly, then reads a copy cut in half, which a strict read refuses and a salvage read
//! returns the intact episodes of:
//! `cargo run -p herd-record --example write_and_read -- out.mcap`.

use herd_core::Episode;
use herd_record::{DemoMeta, DemoWriter, Expect, ReadMode, read_demo_file};

/// Episode `k` of a toy 1-d task: the state walks toward a goal of 1.0 in `len` steps.
fn episode(k: usize, len: usize) -> Episode {
    let states: Vec<f32> = (0..=len).map(|t| t as f32 / len as f32).collect();
    Episode {
        observation_dim: 1,
        goal_dim: 1,
        action_dim: 1,
        observations: states.clone(),
        achieved_goals: states.clone(),
        desired_goals: vec![1.0; len],
        actions: vec![1.0 / len as f32 + k as f32 * 1e-3; len],
        rewards: states[1..]
            .iter()
            .map(|&s| if s >= 1.0 { 0.0 } else { -1.0 })
            .collect(),
        terminated: vec![false; len],
        is_success: states[1..].iter().map(|&s| s >= 1.0).collect(),
        truncated: true,
        is_demo: true,
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "write_and_read.mcap".into()),
    );
    if out.exists() {
        return Err(format!("{} exists; name another file", out.display()).into());
    }
    let mut meta = DemoMeta::new("walk", 1, 1, 1);
    meta.seed = Some(0);
    let mut writer = DemoWriter::create(&out, &meta)?;
    for k in 0..20 {
        writer.write_episode(&episode(k, 50), Some(k as u64), None)?;
    }
    let report = writer.finish()?;
    println!(
        "wrote {} episodes, {} steps, {} bytes to {}",
        report.episodes,
        report.steps,
        report.bytes,
        out.display()
    );

    let expect = Expect {
        task: Some("walk".into()),
        observation_dim: Some(1),
        ..Expect::default()
    };
    let file = read_demo_file(&out, &expect, ReadMode::Strict)?;
    assert!((0..20).all(|k| file.episodes[k] == episode(k, 50)));
    println!(
        "strict read: {} episodes, identical to those written",
        file.episodes.len()
    );

    let bytes = std::fs::read(&out)?;
    let cut = out.with_extension("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2])?;
    match read_demo_file(&cut, &expect, ReadMode::Strict) {
        Ok(_) => println!("strict read of the cut copy: unexpectedly intact"),
        Err(e) => println!("strict read of the cut copy: {e}"),
    }
    let salvaged = read_demo_file(&cut, &expect, ReadMode::Salvage)?;
    println!(
        "salvage read of the cut copy: {} intact episodes, {} skipped",
        salvaged.episodes.len(),
        salvaged.skipped.len()
    );
    std::fs::remove_file(&cut)?;
    Ok(())
}
