//! The `tubemorph` command line: parse arguments, run one command, map errors to exit codes.
mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
