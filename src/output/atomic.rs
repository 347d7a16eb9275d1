//! Write a file completely or not at all: a temporary file in the same
//! folder, renamed over the destination once it is complete.
//!
//! Outputs never destroy what they replace by accident:
//!
//! - only a regular file is replaced: a symbolic link, a folder, a device,
//!   a FIFO or a socket at the destination is an error, and stays as it is;
//! - a replaced file keeps its permission bits (a new file gets 0666 less
//!   the umask);
//! - every temporary file is registered while it exists, so that
//!   `cleanup::remove_temporary_files` (called on SIGINT/SIGTERM by the
//!   binary, see `cleanup::install_signal_cleanup`) leaves no `.part` file
//!   behind.
//!
//! Checks that an output is not one of the command's inputs are the
//! caller's ([`check_outputs`]): only it knows its inputs.

use crate::sandbox::FileId;
use std::ffi::CString;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Prefix and suffix of every temporary file tubemorph writes.
pub const TEMP_PREFIX: &str = ".tubemorph-";
pub const TEMP_SUFFIX: &str = ".part";

/// Write `bytes` to `path` atomically (temporary file + rename).
///
/// # Errors
/// The I/O error, for the caller to wrap with the path; an error of kind
/// `InvalidInput` if `path` exists and is not a regular file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Stream into a temporary file beside `path` with `fill`, then rename.
///
/// # Errors
/// As [`write_atomic`].
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut tmp = TempFile::beside(path)?;
    {
        let mut w = std::io::BufWriter::new(tmp.as_file_mut());
        fill(&mut w)?;
        w.flush()?;
    }
    tmp.persist()
}

/// The permission bits of the regular file at `path`, `None` if nothing is
/// there.
///
/// # Errors
/// `InvalidInput` naming what is there when it is not a regular file.
pub fn check_destination(path: &Path) -> std::io::Result<Option<u32>> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e),
        Ok(meta) if meta.file_type().is_file() => Ok(Some(mode_of(&meta))),
        Ok(meta) => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "is {}; tubemorph replaces only regular files (remove it or choose another path)",
                crate::sandbox::file_kind(&meta)
            ),
        )),
    }
}

#[cfg(unix)]
fn mode_of(meta: &std::fs::Metadata) -> u32 {
    use std::os::unix::fs::PermissionsExt;
    meta.permissions().mode() & 0o7777
}

#[cfg(not(unix))]
fn mode_of(_: &std::fs::Metadata) -> u32 {
    0o644
}

/// A registered temporary file beside its destination:
/// `.tubemorph-<pid>-<n>.part`, created private (0600) and exclusively.
pub struct TempFile {
    file: Option<std::fs::File>,
    path: PathBuf,
    dest: PathBuf,
    /// Permission bits of the file it replaces.
    keep_mode: Option<u32>,
    id: u64,
}

/// Temporary files that exist now, by id, as C strings (so they can be
/// removed without allocating).
static TEMPORARIES: Mutex<Vec<(u64, CString)>> = Mutex::new(Vec::new());
static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

fn registry() -> std::sync::MutexGuard<'static, Vec<(u64, CString)>> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

fn c_path(path: &Path) -> Option<CString> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        CString::new(path.as_os_str().as_bytes()).ok()
    }
    #[cfg(not(unix))]
    {
        CString::new(path.to_string_lossy().as_bytes()).ok()
    }
}

fn create_private(path: &Path) -> std::io::Result<std::fs::File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true).write(true).create_new(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.mode(0o600);
    }
    o.open(path)
}

impl TempFile {
    /// Create `.tubemorph-<pid>-<n>.part` in `dest`'s folder, after checking
    /// that `dest` is absent or a regular file.
    ///
    /// The name is registered before the file is created, under the
    /// registry's lock: a signal or out-of-memory cleanup at any moment
    /// knows every temporary file there can be.
    ///
    /// # Errors
    /// As [`check_destination`], or the I/O error creating the file.
    pub fn beside(dest: &Path) -> std::io::Result<TempFile> {
        let keep_mode = check_destination(dest)?;
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let mut reg = registry();
        for _ in 0..64 {
            let id = NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let path = dir.join(format!(
                "{TEMP_PREFIX}{}-{id}{TEMP_SUFFIX}",
                std::process::id()
            ));
            let Some(c) = c_path(&path) else {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "the folder name contains a NUL byte",
                ));
            };
            reg.try_reserve(1)
                .map_err(|_| std::io::Error::from(std::io::ErrorKind::OutOfMemory))?;
            reg.push((id, c));
            match create_private(&path) {
                Ok(file) => {
                    return Ok(TempFile {
                        file: Some(file),
                        path,
                        dest: dest.to_path_buf(),
                        keep_mode,
                        id,
                    })
                }
                Err(e) => {
                    reg.pop();
                    // A leftover of a dead process with the same pid: next name.
                    if e.kind() != std::io::ErrorKind::AlreadyExists {
                        return Err(e);
                    }
                }
            }
        }
        Err(std::io::Error::other(
            "cannot find a free temporary file name",
        ))
    }

    /// The open file.
    pub fn as_file_mut(&mut self) -> &mut std::fs::File {
        self.file.as_mut().expect("live temporary file")
    }

    /// The open file.
    pub fn as_file(&self) -> &std::fs::File {
        self.file.as_ref().expect("live temporary file")
    }

    /// Give the file its final permissions and rename it over the
    /// destination (checked again: it must still be absent or regular).
    ///
    /// # Errors
    /// The I/O error; the temporary file is removed.
    pub fn persist(mut self) -> std::io::Result<()> {
        let file = self.file.take().expect("live temporary file");
        let result = check_destination(&self.dest)
            .and_then(|m| set_mode(&file, m.or(self.keep_mode)))
            .and_then(|()| {
                drop(file);
                std::fs::rename(&self.path, &self.dest)
            });
        if result.is_err() {
            let _ = std::fs::remove_file(&self.path);
        }
        unregister(self.id);
        result
    }
}

impl std::io::Write for TempFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.as_file_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.as_file_mut().flush()
    }
}

impl std::io::Seek for TempFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.as_file_mut().seek(pos)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.path);
            unregister(self.id);
        }
    }
}

fn unregister(id: u64) {
    registry().retain(|(i, _)| *i != id);
}

/// Remove every temporary file that exists now. With `wait`, take the
/// registry's lock and keep it, so that no new temporary file appears
/// before the process ends; without, only try it (must not block or
/// allocate). Returns how many were removed, `None` when the registry was
/// busy. [`super::cleanup::remove_temporary_files`] also removes the
/// render locks.
pub(crate) fn remove_registered(wait: bool) -> Option<usize> {
    let guard = if wait {
        Some(registry())
    } else {
        TEMPORARIES.try_lock().ok()
    };
    let guard = guard?;
    let mut removed = 0;
    for (_, path) in guard.iter() {
        #[cfg(unix)]
        let ok = unsafe { libc::unlink(path.as_ptr()) } == 0;
        #[cfg(not(unix))]
        let ok = std::fs::remove_file(path.to_string_lossy().as_ref()).is_ok();
        removed += usize::from(ok);
    }
    // Keep the lock: the process is about to end.
    std::mem::forget(guard);
    Some(removed)
}

/// The umask, without changing it: from /proc (Linux), else 022.
#[cfg(unix)]
fn current_umask() -> u32 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Umask:").map(|v| v.trim().to_string()))
        })
        .and_then(|v| u32::from_str_radix(&v, 8).ok())
        .unwrap_or(0o022)
}

/// Temporary files are created private (0600): give a finished file `mode`,
/// or 0666 less the umask for a new one.
fn set_mode(file: &std::fs::File, mode: Option<u32>) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = mode.unwrap_or_else(|| 0o666 & !current_umask());
        file.set_permissions(std::fs::Permissions::from_mode(mode))?;
    }
    #[cfg(not(unix))]
    let _ = (file, mode);
    Ok(())
}

/// Give a finished new file the usual 0666 less the umask.
///
/// # Errors
/// The I/O error.
pub fn publish_permissions(file: &std::fs::File) -> std::io::Result<()> {
    set_mode(file, None)
}

/// What an output path is: the file there now, or the file it would be.
fn output_key(path: &Path) -> (Option<FileId>, PathBuf) {
    let id = FileId::of(path);
    let name = path.file_name().map(PathBuf::from).unwrap_or_default();
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let dir = parent
        .canonicalize()
        .unwrap_or_else(|_| parent.to_path_buf());
    (id, dir.join(name))
}

/// Refuse outputs that would overwrite an input or each other: every path
/// in `outputs` (labelled, e.g. `("--report", path)`) must differ from
/// every input in `inputs` (files read, by identity) and from every other
/// output (by canonical folder + name, and by identity when it exists);
/// and must be absent or a regular file.
///
/// # Errors
/// One line naming the two that collide.
pub fn check_outputs(
    inputs: &[(FileId, PathBuf)],
    outputs: &[(&str, &Path)],
) -> Result<(), String> {
    let shown = |p: &Path| crate::util::text::printable(&p.display().to_string());
    let mut seen: Vec<(&str, &Path, Option<FileId>, PathBuf)> = Vec::new();
    for &(label, path) in outputs {
        check_destination(path).map_err(|e| format!("{label} {}: {e}", shown(path)))?;
        let (id, key) = output_key(path);
        if let Some(id) = id {
            if let Some((_, input)) = inputs.iter().find(|(i, _)| *i == id) {
                return Err(format!(
                    "{label} {} is the input {}; refusing to overwrite an input",
                    shown(path),
                    shown(input)
                ));
            }
        }
        if let Some((other, other_path, ..)) = seen
            .iter()
            .find(|(_, _, oid, okey)| *okey == key || (id.is_some() && *oid == id))
        {
            return Err(format!(
                "{label} {} and {other} {} are the same file; give each output its own path",
                shown(path),
                shown(other_path)
            ));
        }
        seen.push((label, path, id, key));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_only_regular_files_and_keeps_their_mode() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"one").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
            write_atomic(&p, b"two").unwrap();
            let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600);
            let link = dir.path().join("link.txt");
            std::os::unix::fs::symlink(&p, &link).unwrap();
            let e = write_atomic(&link, b"three").unwrap_err().to_string();
            assert!(e.contains("symbolic link"), "{e}");
            assert!(std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink());
            let e = write_atomic(Path::new("/dev/null"), b"x")
                .unwrap_err()
                .to_string();
            assert!(e.contains("character device"), "{e}");
        }
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let e = write_atomic(dir.path(), b"x").unwrap_err().to_string();
        assert!(e.contains("folder"), "{e}");
        // Nothing left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert!(names
            .iter()
            .all(|n| !n.to_string_lossy().ends_with(".part")));
    }

    #[test]
    fn outputs_may_not_be_inputs_or_each_other() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.obj");
        std::fs::write(&input, b"v 0 0 0").unwrap();
        let inputs = vec![(FileId::of(&input).unwrap(), input.clone())];
        let out = dir.path().join("out.obj");
        assert!(check_outputs(&inputs, &[("--out", &out)]).is_ok());
        let e = check_outputs(&inputs, &[("--out", &input)]).unwrap_err();
        assert!(e.contains("input"), "{e}");
        let other = dir.path().join("sub/../out.obj");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let e = check_outputs(&inputs, &[("--out", &out), ("--report", &other)]).unwrap_err();
        assert!(e.contains("same file"), "{e}");
        #[cfg(unix)]
        {
            let hard = dir.path().join("hard.obj");
            std::fs::hard_link(&input, &hard).unwrap();
            assert!(check_outputs(&inputs, &[("--out", &hard)]).is_err());
        }
    }
}
