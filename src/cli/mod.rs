//! Subcommands. Each lives in its own module with its clap `Args` and a
//! `run` that returns the process exit status (0 success, 3 refused
//! target); errors become status 1 with one line on stderr.
pub mod check;
pub mod deform;
pub mod merge;
pub mod render;
pub mod render_mesh;
pub mod report;
pub mod rig;
pub mod skeleton;
pub mod unfold;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use tubemorph::sandbox::Sandbox;
use tubemorph::util::text::printable;

#[derive(Parser, Debug)]
#[command(
    name = "tubemorph",
    version,
    about = "Deform tubular meshes along parametric curves without self-intersection",
    long_about = "Deform tubular meshes (generalized cylinders) along parametric center curves without self-intersection.\nWith no command, renders the built-in demo scene into out/demo/."
)]
pub struct Cli {
    /// Files that inputs name (a scene's meshes and curves, glTF buffers,
    /// `Polyline(file: …)` targets) must lie in the naming file's own folder
    /// tree; this allows DIR and below too (repeatable).
    #[arg(long, global = true, value_name = "DIR")]
    pub allow_path: Vec<PathBuf>,
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Extract the skeleton (centerline, cross sections, frames) and write it as a debug glTF.
    Skeleton(skeleton::SkeletonArgs),
    /// Deform a mesh onto a target curve; same vertices and faces out.
    Deform(deform::DeformArgs),
    /// Render a RON scene into a folder of frames (or one shard of them).
    Render(render::RenderArgs),
    /// Build a scene's rig once and write it as a rig cache (render --rig-cache).
    Rig(rig::RigArgs),
    /// Write a sharded render's single-file outputs once every shard is done.
    Merge(merge::MergeArgs),
    /// Compare two render folders frame by frame.
    Check(check::CheckArgs),
    /// Render one mesh to an EXR or PNG image.
    RenderMesh(render_mesh::RenderMeshArgs),
    /// Straighten a tube, slit it open and unroll it into a half-cylinder.
    Unfold(unfold::UnfoldArgs),
}

/// Exit status for a target that would fold the surface.
pub const EXIT_REFUSED: u8 = 3;

/// Print one line on stderr, `tubemorph: ` and `text` with control
/// characters escaped.
pub fn say(text: &str) {
    eprintln!("tubemorph: {}", printable(text));
}

/// Notes and warnings about the input, held back until the command has got
/// past everything that can refuse its input: a failure is one line.
static NOTES: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// Queue a note (printed by [`flush_notes`], dropped if the command fails).
pub fn note(text: &str) {
    NOTES
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(text.to_owned());
}

/// Print the queued notes.
pub fn flush_notes() {
    let notes = std::mem::take(&mut *NOTES.lock().unwrap_or_else(|e| e.into_inner()));
    for n in notes {
        say(&n);
    }
}

/// A clap error as the contract wants it: `--help` and `--version` print
/// and exit 0; anything else is one line and exit 1.
fn clap_exit(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    let text = e.render().to_string();
    // The message is the first paragraph (clap puts the missing arguments
    // on lines of their own), without the usage and tips after it.
    let first: Vec<&str> = text
        .lines()
        .map(str::trim)
        .skip_while(|l| l.is_empty())
        .take_while(|l| !l.is_empty())
        .collect();
    let first = first.join(" ");
    let first = first.strip_prefix("error: ").unwrap_or(&first);
    say(&format!("{first} (tubemorph --help for the usage)"));
    ExitCode::from(1)
}

/// Parse, run, and turn the outcome into the contract's exit status.
pub fn main() -> ExitCode {
    // A bug must still end in one line and exit 1, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info
            .location()
            .map_or_else(String::new, |l| format!(" at {}:{}", l.file(), l.line()));
        say(&format!(
            "internal error{at}: {} (a bug in tubemorph: please report it with the input)",
            tubemorph::util::text::excerpt(&msg, 200)
        ));
    }));
    if let Err(e) = tubemorph::output::cleanup::install_signal_cleanup() {
        say(&format!("warning: cannot clean up on signals: {e}"));
    }
    let matches = match Cli::command()
        .color(clap::ColorChoice::Never)
        .try_get_matches()
    {
        Ok(m) => m,
        Err(e) => return clap_exit(e),
    };
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => return clap_exit(e),
    };
    let run = || -> anyhow::Result<ExitCode> {
        let mut sandbox = Sandbox::new();
        for dir in &cli.allow_path {
            sandbox.allow(dir)?;
        }
        let sandbox = &sandbox;
        match &cli.command {
            Some(Command::Skeleton(a)) => skeleton::run(a, sandbox),
            Some(Command::Deform(a)) => deform::run(a, sandbox),
            Some(Command::Render(a)) => render::run(a, sandbox),
            Some(Command::Rig(a)) => rig::run(a, sandbox),
            Some(Command::Merge(a)) => merge::run(a, sandbox),
            Some(Command::Check(a)) => check::run(a, sandbox),
            Some(Command::RenderMesh(a)) => {
                render_mesh::run(a, sandbox).map(|()| ExitCode::SUCCESS)
            }
            Some(Command::Unfold(a)) => unfold::run(a, sandbox),
            None => render::run_demo(),
        }
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
        Ok(Ok(code)) => {
            flush_notes();
            code
        }
        Ok(Err(e)) => {
            say(&format!("{e:#}"));
            ExitCode::from(1)
        }
        Err(_) => {
            tubemorph::output::cleanup::remove_temporary_files(false);
            ExitCode::from(1)
        }
    }
}
