//! `cargo xtask inspect`: a summary of any demo or recording file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

/// Arguments of `cargo xtask inspect`.
#[derive(Args)]
pub struct InspectArgs {
    /// A demo or recorded-episode file (MCAP or `.npz`).
    file: PathBuf,
}

/// Runs `cargo xtask inspect`.
pub fn run(args: InspectArgs) -> Result<()> {
    crate::output::print(herd_demos::inspect_command(&args.file)?)
}
