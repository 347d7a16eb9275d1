//! Subcommands. Each lives in its own module with its clap `Args` and `run`.
pub mod render_mesh;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "tubemorph",
    version,
    about = "Deform tubular meshes along parametric curves without self-intersection"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render one mesh to an EXR or PNG image.
    RenderMesh(render_mesh::RenderMeshArgs),
}

/// Parse, run, and turn the outcome into the contract's exit status.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::RenderMesh(a)) => render_mesh::run(a),
        None => Ok(()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tubemorph: {e:#}");
            ExitCode::from(1)
        }
    }
}
