//! `tubemorph render SCENE.ron` and the built-in demo. PLACEHOLDER — scene work.
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    pub scene: std::path::PathBuf,
}

pub fn run(_args: &RenderArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("render: not yet implemented")
}

/// `tubemorph` with no arguments.
pub fn run_demo() -> anyhow::Result<ExitCode> {
    anyhow::bail!("demo: not yet implemented")
}
