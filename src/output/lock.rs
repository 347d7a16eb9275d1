//! One render at a time per output folder.
//!
//! [`FolderLock::acquire`] takes an exclusive, non-blocking lock on
//! `DIR/.tubemorph.lock`: a second `tubemorph render` into the same folder
//! fails at once with one line instead of mixing two scenes' frames. The
//! lock file is removed when the lock is released (and by the SIGINT/SIGTERM
//! cleanup). Within one process the lock is re-entrant: the binary takes it
//! before writing the skeleton, and the sequence writer takes it again.

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The lock file's name inside the folder.
pub const LOCK_FILE: &str = ".tubemorph.lock";

/// Locks this process holds: canonical folder → (file, holders, C path).
static HELD: Mutex<Vec<Held>> = Mutex::new(Vec::new());

struct Held {
    dir: PathBuf,
    _file: std::fs::File,
    count: usize,
    path: CString,
    /// A shared lock (render-farm shards): the file stays when released,
    /// since other shards may hold it.
    shared: bool,
}

fn held() -> std::sync::MutexGuard<'static, Vec<Held>> {
    HELD.lock().unwrap_or_else(|e| e.into_inner())
}

/// An exclusive lock on an output folder, released on drop.
#[derive(Debug)]
pub struct FolderLock {
    dir: PathBuf,
}

impl FolderLock {
    /// Lock `dir` (created if missing) for this process.
    ///
    /// # Errors
    /// `WouldBlock` with a message when another process renders into `dir`;
    /// the I/O error otherwise.
    pub fn acquire(dir: &Path) -> std::io::Result<FolderLock> {
        Self::take(dir, false)
    }

    /// Lock `dir` shared, as one of several render-farm shards writing
    /// their frames into it at once: shards coexist, while a full render
    /// or `merge` (which take [`FolderLock::acquire`]) wait for them all.
    /// The lock file is left in place when released (other shards may hold
    /// it); the next exclusive holder removes it.
    ///
    /// # Errors
    /// As [`FolderLock::acquire`].
    pub fn acquire_shared(dir: &Path) -> std::io::Result<FolderLock> {
        Self::take(dir, true)
    }

    fn take(dir: &Path, shared: bool) -> std::io::Result<FolderLock> {
        std::fs::create_dir_all(dir)?;
        let canonical = dir.canonicalize()?;
        let mut held = held();
        if let Some(h) = held.iter_mut().find(|h| h.dir == canonical) {
            h.count += 1;
            return Ok(FolderLock { dir: canonical });
        }
        let path = canonical.join(LOCK_FILE);
        // The file may be unlinked by the holder between our open and our
        // lock; then it is not the lock any more, so try again.
        for _ in 0..16 {
            crate::output::atomic::check_destination(&path)?;
            let file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)?;
            let locked = if shared {
                file.try_lock_shared()
            } else {
                file.try_lock()
            };
            match locked {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) => {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::WouldBlock,
                        "another tubemorph render is writing into this folder (it holds \
                         .tubemorph.lock); wait for it to finish or choose another --out",
                    ))
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(e),
            }
            if same_file(&file, &path) {
                let c = c_path(&path);
                held.push(Held {
                    dir: canonical.clone(),
                    _file: file,
                    count: 1,
                    path: c,
                    shared,
                });
                return Ok(FolderLock { dir: canonical });
            }
        }
        Err(std::io::Error::other("the lock file keeps changing"))
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let mut held = held();
        if let Some(i) = held.iter().position(|h| h.dir == self.dir) {
            held[i].count -= 1;
            if held[i].count == 0 {
                let h = held.remove(i);
                // Unlink while still locked, then close.
                if !h.shared {
                    let _ = std::fs::remove_file(h.dir.join(LOCK_FILE));
                }
                drop(h);
            }
        }
    }
}

fn same_file(file: &std::fs::File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (file, path);
        true
    }
}

fn c_path(path: &Path) -> CString {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        CString::new(path.as_os_str().as_bytes()).unwrap_or_default()
    }
    #[cfg(not(unix))]
    {
        CString::new(path.to_string_lossy().as_bytes()).unwrap_or_default()
    }
}

/// Unlink every lock file this process holds (signal / out-of-memory
/// cleanup: does not block, does not allocate). The locks themselves go
/// when the process ends.
pub fn remove_lock_files() {
    let Ok(held) = HELD.try_lock() else { return };
    for h in held.iter().filter(|h| !h.shared) {
        #[cfg(unix)]
        unsafe {
            libc::unlink(h.path.as_ptr());
        }
        #[cfg(not(unix))]
        let _ = std::fs::remove_file(h.dir.join(LOCK_FILE));
    }
    std::mem::forget(held);
}

/// Whether the temporary file `name` (`.tubemorph-<pid>-<n>.part`) may
/// belong to a process that still runs (then it is not stale).
fn owner_alive(name: &str) -> bool {
    let rest = &name[crate::output::atomic::TEMP_PREFIX.len()..];
    let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<i32>().ok()) else {
        return false;
    };
    #[cfg(unix)]
    {
        if pid <= 0 {
            return false;
        }
        // Signal 0 probes: 0 = it exists; EPERM = it exists, someone else's.
        let r = unsafe { libc::kill(pid, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        false
    }
}

/// Remove `.tubemorph-*.part` files left in `dirs` by a tubemorph that was
/// killed (call with the folder locked); files of processes that still run
/// are left alone. Returns how many were removed.
pub fn remove_stale_temporaries(dirs: &[PathBuf]) -> usize {
    let mut removed = 0;
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            let is_temp = name.starts_with(crate::output::atomic::TEMP_PREFIX)
                && name.ends_with(crate::output::atomic::TEMP_SUFFIX);
            if is_temp
                && !owner_alive(&name)
                && e.file_type().is_ok_and(|t| t.is_file())
                && std::fs::remove_file(e.path()).is_ok()
            {
                removed += 1;
            }
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reentrant_in_process_and_removed_when_released() {
        let dir = tempfile::tempdir().unwrap();
        let a = FolderLock::acquire(dir.path()).unwrap();
        let b = FolderLock::acquire(dir.path()).unwrap();
        assert!(dir.path().join(LOCK_FILE).exists());
        drop(a);
        assert!(dir.path().join(LOCK_FILE).exists());
        drop(b);
        assert!(!dir.path().join(LOCK_FILE).exists());
    }

    #[test]
    fn shards_share_the_folder_and_keep_a_full_render_out() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(LOCK_FILE);
        let a = FolderLock::acquire_shared(dir.path()).unwrap();
        // Another process's shard: another open file description, shared.
        let other = std::fs::File::open(&path).unwrap();
        other.try_lock_shared().unwrap();
        // A full render (exclusive) from another process cannot.
        let third = std::fs::File::open(&path).unwrap();
        assert!(matches!(
            third.try_lock(),
            Err(std::fs::TryLockError::WouldBlock)
        ));
        drop(a);
        assert!(path.exists(), "a shard leaves the lock file to the others");
        drop(other);
        third.try_lock().unwrap();
    }

    #[test]
    fn another_open_file_description_cannot_lock() {
        let dir = tempfile::tempdir().unwrap();
        let _lock = FolderLock::acquire(dir.path()).unwrap();
        let f = std::fs::File::open(dir.path().join(LOCK_FILE)).unwrap();
        assert!(f.try_lock().is_err());
    }

    #[test]
    fn stale_part_files_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join(".tubemorph-abc.part"), b"x").unwrap();
        std::fs::write(dir.path().join("keep.part"), b"x").unwrap();
        // A live process's temporary file (ours) stays; a dead one's goes.
        let live = format!(".tubemorph-{}-1.part", std::process::id());
        std::fs::write(dir.path().join(&live), b"x").unwrap();
        std::fs::write(dir.path().join(".tubemorph-2147483646-1.part"), b"x").unwrap();
        assert_eq!(remove_stale_temporaries(&[dir.path().to_path_buf()]), 2);
        assert!(dir.path().join("keep.part").exists());
        assert!(dir.path().join(&live).exists());
    }
}
