//! What the binary does when it is interrupted or runs out of memory:
//! remove this process's temporary files ([`super::atomic`]) and the
//! render locks it holds ([`super::lock`]), then end.

use std::io::Write;

/// Remove every temporary file that exists now, then the render locks this
/// process holds. With `wait`, take the temporary files' registry and keep
/// it, so that no new temporary file appears before the process ends
/// (signal handler thread); without, only try it (out-of-memory path, which
/// must not block or allocate; nothing is removed when the registry is
/// busy). Returns how many temporary files were removed.
pub fn remove_temporary_files(wait: bool) -> usize {
    let Some(removed) = super::atomic::remove_registered(wait) else {
        return 0;
    };
    super::lock::remove_lock_files();
    removed
}

/// On SIGINT, SIGTERM or SIGHUP: remove the temporary files (and render
/// locks), say so on stderr, then die of the signal as the default handler
/// would. For the binary; call once.
///
/// # Errors
/// The I/O error registering the handlers.
pub fn install_signal_cleanup() -> std::io::Result<()> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP])?;
    std::thread::Builder::new()
        .name("tubemorph-signals".into())
        .spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let n = remove_temporary_files(true);
                let name = match sig {
                    SIGINT => "SIGINT",
                    SIGTERM => "SIGTERM",
                    _ => "SIGHUP",
                };
                let _ = writeln!(
                    std::io::stderr(),
                    "tubemorph: interrupted by {name}; removed {n} temporary files"
                );
                let _ = signal_hook::low_level::emulate_default_handler(sig);
                std::process::exit(128 + sig);
            }
        })?;
    Ok(())
}
