//! `cargo xtask plot` and `cargo xtask table`: groups of runs as a figure or a Markdown table.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

/// Arguments of `cargo xtask plot`.
#[derive(Args)]
pub struct PlotArgs {
    /// Groups: `runs/pick_place_demos runs/pick_place` or `demos=runs/a/s1,runs/a/s2`.
    #[arg(required = true)]
    groups: Vec<String>,
    /// Column to plot.
    #[arg(long, default_value = "test_success")]
    metric: String,
    /// Column on the x axis.
    #[arg(long, default_value = "epoch")]
    x: String,
    /// Output PNG; an existing file is replaced only with `--overwrite`.
    #[arg(long, default_value = "runs/overlay.png")]
    out: PathBuf,
    /// Replace `--out` if it exists (never a directory or a device node).
    #[arg(long)]
    overwrite: bool,
}

/// Arguments of `cargo xtask table`.
#[derive(Args)]
pub struct TableArgs {
    #[arg(required = true)]
    groups: Vec<String>,
    #[arg(long, default_value = "test_success")]
    metric: String,
    /// Epochs to quote, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "5,10,20")]
    epochs: Vec<usize>,
    /// Threshold for "first epoch reaching".
    #[arg(long)]
    reach: Option<f64>,
}

fn load_groups(specs: &[String]) -> Result<Vec<herd_runner::summary::RunGroup>> {
    specs
        .iter()
        .map(|g| Ok(herd_runner::summary::RunGroup::load(g)?))
        .collect()
}

/// Runs `cargo xtask plot`.
pub fn plot(args: PlotArgs) -> Result<()> {
    crate::output::check_target(&args.out, "--out", args.overwrite, &[])?;
    let parsed = load_groups(&args.groups)?
        .into_iter()
        .map(|g| (g.label, g.runs))
        .collect::<Vec<_>>();
    if let Some(parent) = args.out.parent() {
        std::fs::create_dir_all(parent)?;
    }
    herd_runner::plot::overlay_runs(&parsed, &args.metric, &args.x, &args.out, &args.metric)?;
    crate::output::print(format_args!("wrote {}", args.out.display()))?;
    Ok(())
}

/// Runs `cargo xtask table`.
pub fn table(args: TableArgs) -> Result<()> {
    let groups = load_groups(&args.groups)?;
    let table =
        herd_runner::summary::markdown_table(&groups, &args.metric, &args.epochs, args.reach)?;
    crate::output::print(table.trim_end_matches('\n'))?;
    Ok(())
}
