//! Subcommands. Each lives in its own module with its clap `Args` and a
//! `run` that returns the process exit status (0 success, 3 refused
//! target); errors become status 1 with one line on stderr.
pub mod check;
pub mod deform;
pub mod render;
pub mod render_mesh;
pub mod report;
pub mod skeleton;
pub mod unfold;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "tubemorph",
    version,
    about = "Deform tubular meshes along parametric curves without self-intersection",
    long_about = "Deform tubular meshes (generalized cylinders) along parametric center curves without self-intersection.\nWith no command, renders the built-in demo scene into out/demo/."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Extract the skeleton (centerline, cross sections, frames) and write it as a debug glTF.
    Skeleton(skeleton::SkeletonArgs),
    /// Deform a mesh onto a target curve; same vertices and faces out.
    Deform(deform::DeformArgs),
    /// Render a RON scene into a folder of frames.
    Render(render::RenderArgs),
    /// Compare two render folders frame by frame.
    Check(check::CheckArgs),
    /// Render one mesh to an EXR or PNG image.
    RenderMesh(render_mesh::RenderMeshArgs),
    /// Straighten a tube, slit it open and unroll it into a half-cylinder.
    Unfold(unfold::UnfoldArgs),
}

/// Exit status for a target that would fold the surface.
pub const EXIT_REFUSED: u8 = 3;

/// Parse, run, and turn the outcome into the contract's exit status.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Skeleton(a)) => skeleton::run(a),
        Some(Command::Deform(a)) => deform::run(a),
        Some(Command::Render(a)) => render::run(a),
        Some(Command::Check(a)) => check::run(a),
        Some(Command::RenderMesh(a)) => render_mesh::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Unfold(a)) => unfold::run(a),
        None => render::run_demo(),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("tubemorph: {e:#}");
            ExitCode::from(1)
        }
    }
}
