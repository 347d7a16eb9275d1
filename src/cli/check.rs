//! `tubemorph check DIR --against GOLDEN`. PLACEHOLDER — scene work.
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    pub dir: std::path::PathBuf,
}

pub fn run(_args: &CheckArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("check: not yet implemented")
}
