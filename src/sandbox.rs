//! Reading the files an input names: the sandbox.
//!
//! Scenes, glTF files and targets name other files — a scene's
//! `File("tube.obj")`, `Polyline(file: …)` and `centerline`, a glTF's buffer
//! URIs. Such a *reference* resolves only inside the folder tree of the file
//! that makes it (the scene's folder and below, the glTF's folder and below;
//! the current folder for a `--target` given on the command line), or inside
//! a folder allowed explicitly ([`Sandbox::allow`], the command line's
//! `--allow-path DIR`). Absolute paths and `..` that leave those folders,
//! symbolic links that point out of them, and `file:` URIs are refused: a
//! scene from someone else cannot make tubemorph read (and copy into its
//! outputs) any other file on the disk. Files named on the command line
//! itself (the mesh, `--centerline`, the scene) may be anywhere.
//!
//! Every read ([`Sandbox::read`]) accepts only regular files — not devices,
//! FIFOs or sockets, which could stream forever or block — opens without
//! blocking, checks the size against a cap before allocating, and reads at
//! most that many bytes. The sandbox remembers every file it read
//! ([`Sandbox::files_read`]) so that commands can refuse to write an output
//! over one of their inputs.
//!
//! ```
//! use tubemorph::sandbox::Sandbox;
//! let dir = tempfile::tempdir().unwrap();
//! std::fs::create_dir(dir.path().join("meshes")).unwrap();
//! std::fs::write(dir.path().join("meshes/a.obj"), "v 0 0 0\n").unwrap();
//! let sandbox = Sandbox::new();
//! let ok = sandbox.resolve(dir.path(), "meshes/a.obj".as_ref()).unwrap();
//! assert_eq!(sandbox.read(&ok, 1 << 20).unwrap(), b"v 0 0 0\n");
//! let err = sandbox.resolve(&dir.path().join("meshes"), "../../../etc/passwd".as_ref());
//! assert!(err.unwrap_err().to_string().contains("outside"));
//! ```

use crate::limits::human_bytes;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// A file's identity: device and inode (the same file under any name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FileId {
    pub dev: u64,
    pub ino: u64,
}

impl FileId {
    /// The identity of what `path` names now (following links), if it exists.
    pub fn of(path: &Path) -> Option<FileId> {
        std::fs::metadata(path)
            .ok()
            .map(|m| FileId::from_metadata(&m))
    }

    #[cfg(unix)]
    fn from_metadata(m: &std::fs::Metadata) -> FileId {
        use std::os::unix::fs::MetadataExt;
        FileId {
            dev: m.dev(),
            ino: m.ino(),
        }
    }

    #[cfg(not(unix))]
    fn from_metadata(m: &std::fs::Metadata) -> FileId {
        // No inodes: fall back to size and modification time (best effort).
        FileId {
            dev: m.len(),
            ino: m
                .modified()
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_nanos() as u64),
        }
    }
}

/// Why a file could not be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// The file exists (or is named) but tubemorph will not read it: outside
    /// the allowed folders, not a regular file, too large, a bad URI.
    #[error("{}: {reason}", crate::util::text::printable(&path.display().to_string()))]
    Refused { path: PathBuf, reason: String },
    /// The operating system's error (not found, permission denied, …).
    #[error("{}: {error}", crate::util::text::printable(&path.display().to_string()))]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl ReadError {
    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ReadError::Refused { path, .. } | ReadError::Io { path, .. } => path,
        }
    }

    fn refused(path: &Path, reason: impl Into<String>) -> ReadError {
        ReadError::Refused {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }
}

/// Where references may lead, and the files read so far.
///
/// Cloning shares the record of files read.
#[derive(Clone, Debug, Default)]
pub struct Sandbox {
    /// Folders allowed beyond each referencing file's own, canonical.
    allowed: Vec<PathBuf>,
    read: Arc<Mutex<Vec<(FileId, PathBuf)>>>,
}

impl Sandbox {
    /// A sandbox that allows each referencing file's own folder tree only.
    pub fn new() -> Sandbox {
        Sandbox::default()
    }

    /// Also allow references into `dir` and below (`--allow-path DIR`).
    ///
    /// # Errors
    /// [`ReadError`] if `dir` does not exist or is not a folder.
    pub fn allow(&mut self, dir: &Path) -> Result<(), ReadError> {
        let canonical = dir.canonicalize().map_err(|error| ReadError::Io {
            path: dir.to_path_buf(),
            error,
        })?;
        if !canonical.is_dir() {
            return Err(ReadError::refused(
                dir,
                "an allowed path must be a folder, this is a file",
            ));
        }
        self.allowed.push(canonical);
        Ok(())
    }

    /// The explicitly allowed folders (canonical).
    pub fn allowed(&self) -> &[PathBuf] {
        &self.allowed
    }

    /// Resolve `reference`, written in a file that lives in `base_dir` (or
    /// given on the command line, `base_dir` then being the current folder):
    /// relative to `base_dir`, and only if the file it names — symbolic
    /// links followed — lies in `base_dir`'s tree or an allowed folder.
    /// Returns the canonical path.
    ///
    /// # Errors
    /// [`ReadError::Io`] if the file does not exist, [`ReadError::Refused`]
    /// if it lies outside.
    pub fn resolve(&self, base_dir: &Path, reference: &Path) -> Result<PathBuf, ReadError> {
        let base_dir = if base_dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            base_dir
        };
        let joined = base_dir.join(reference);
        if reference.as_os_str().is_empty() {
            return Err(ReadError::refused(&joined, "empty file name"));
        }
        let canonical = joined.canonicalize().map_err(|error| ReadError::Io {
            path: joined.clone(),
            error,
        })?;
        let base = base_dir.canonicalize().map_err(|error| ReadError::Io {
            path: base_dir.to_path_buf(),
            error,
        })?;
        if canonical.starts_with(&base) || self.allowed.iter().any(|a| canonical.starts_with(a)) {
            return Ok(canonical);
        }
        let how = if reference.is_absolute() {
            "an absolute path"
        } else if reference
            .components()
            .any(|c| c == std::path::Component::ParentDir)
        {
            "a path that climbs out with `..`"
        } else {
            "a symbolic link"
        };
        Err(ReadError::refused(
            &joined,
            format!(
                "refused: {how} to a file outside {} (files may only name files in their own \
                 folder and below; pass --allow-path DIR to allow another folder)",
                crate::util::text::printable(&base.display().to_string())
            ),
        ))
    }

    /// Read a whole regular file of at most `max` bytes.
    ///
    /// Devices, FIFOs, sockets and folders are refused without reading (a
    /// FIFO is opened without blocking, so a FIFO with no writer cannot
    /// hang), and so is a file larger than `max`; the memory is reserved
    /// once, fallibly, and no more than the size found is read.
    ///
    /// # Errors
    /// [`ReadError`] naming `path`.
    pub fn read(&self, path: &Path, max: u64) -> Result<Vec<u8>, ReadError> {
        let io = |error| ReadError::Io {
            path: path.to_path_buf(),
            error,
        };
        check_regular(path, &std::fs::metadata(path).map_err(io)?, max)?;
        let mut file = open_nonblocking(path).map_err(io)?;
        let meta = file.metadata().map_err(io)?;
        let len = check_regular(path, &meta, max)?;
        let mut bytes = Vec::new();
        bytes.try_reserve_exact(len as usize).map_err(|_| {
            ReadError::refused(
                path,
                format!("not enough memory to read {}", human_bytes(len.into())),
            )
        })?;
        (&mut file)
            .take(len + 1)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > len {
            return Err(ReadError::refused(
                path,
                "the file grew while it was read (is something still writing it?)",
            ));
        }
        self.read
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((FileId::from_metadata(&meta), path.to_path_buf()));
        Ok(bytes)
    }

    /// Open a regular file for reading in pieces (e.g. a PC2 cache a frame at
    /// a time), with the same checks as [`Sandbox::read`] except the size cap.
    /// Returns the file and its size.
    ///
    /// # Errors
    /// [`ReadError`] naming `path`.
    pub fn open(&self, path: &Path) -> Result<(std::fs::File, u64), ReadError> {
        let io = |error| ReadError::Io {
            path: path.to_path_buf(),
            error,
        };
        check_regular(path, &std::fs::metadata(path).map_err(io)?, u64::MAX)?;
        let file = open_nonblocking(path).map_err(io)?;
        let meta = file.metadata().map_err(io)?;
        let len = check_regular(path, &meta, u64::MAX)?;
        self.read
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((FileId::from_metadata(&meta), path.to_path_buf()));
        Ok((file, len))
    }

    /// [`Sandbox::read`] as UTF-8 text.
    ///
    /// # Errors
    /// As [`Sandbox::read`], and [`ReadError::Refused`] for invalid UTF-8.
    pub fn read_text(&self, path: &Path, max: u64) -> Result<String, ReadError> {
        let bytes = self.read(path, max)?;
        String::from_utf8(bytes).map_err(|e| {
            ReadError::refused(
                path,
                format!(
                    "not UTF-8 text (invalid byte at offset {})",
                    e.utf8_error().valid_up_to()
                ),
            )
        })
    }

    /// Read the data a glTF `uri` names, for the glTF file `gltf_file`: a
    /// base64 `data:` URI, or a relative reference (percent-decoded)
    /// resolved with [`Sandbox::resolve`] against the glTF's folder. `file:`
    /// and other schemes are refused. At most `max` bytes.
    ///
    /// # Errors
    /// [`ReadError`] naming the glTF file and the URI (a short excerpt).
    pub fn read_gltf_uri(
        &self,
        gltf_file: &Path,
        uri: &str,
        max: u64,
    ) -> Result<Vec<u8>, ReadError> {
        let shown = crate::util::text::excerpt(uri, 48);
        let refuse = |reason: String| ReadError::refused(gltf_file, reason);
        if let Some(rest) = uri.strip_prefix("data:") {
            let Some((header, payload)) = rest.split_once(',') else {
                return Err(refuse(format!("data URI `{shown}` has no `,`")));
            };
            if !header.ends_with(";base64") {
                return Err(refuse(format!(
                    "data URI `{shown}` is not base64 (only base64 data URIs are supported)"
                )));
            }
            if (payload.len() as u64 / 4) * 3 > max {
                return Err(refuse(format!(
                    "data URI of {} is larger than the limit of {}",
                    human_bytes(payload.len() as u128),
                    human_bytes(max.into())
                )));
            }
            use base64::Engine as _;
            return base64::engine::general_purpose::STANDARD
                .decode(payload.trim_end())
                .map_err(|e| refuse(format!("data URI is not valid base64: {e}")));
        }
        if let Some(scheme) = uri_scheme(uri) {
            let why = if scheme.eq_ignore_ascii_case("file") {
                "file: URIs are refused (name the file relative to the glTF file)".to_string()
            } else {
                format!(
                    "URI scheme `{}` is not supported (only relative paths and data: URIs)",
                    crate::util::text::excerpt(scheme, 16)
                )
            };
            return Err(refuse(format!("URI `{shown}`: {why}")));
        }
        let decoded = percent_decode(uri)
            .map_err(|why| refuse(format!("URI `{shown}` is not a valid URI: {why}")))?;
        let reference =
            path_from_bytes(&decoded).map_err(|why| refuse(format!("URI `{shown}`: {why}")))?;
        let base = gltf_file.parent().unwrap_or(Path::new(""));
        let path = self.resolve(base, &reference).map_err(|e| match e {
            ReadError::Refused { reason, .. } => refuse(format!("URI `{shown}`: {reason}")),
            ReadError::Io { path, error } => refuse(format!(
                "URI `{shown}`: {}: {error}",
                crate::util::text::printable(&path.display().to_string())
            )),
        })?;
        self.read(&path, max)
    }

    /// Identities of every file read through this sandbox (or a clone).
    pub fn files_read(&self) -> Vec<(FileId, PathBuf)> {
        self.read.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }
}

/// The size of a regular file, or why it is refused.
fn check_regular(path: &Path, meta: &std::fs::Metadata, max: u64) -> Result<u64, ReadError> {
    let kind = file_kind(meta);
    if kind != "regular file" {
        return Err(ReadError::refused(
            path,
            format!("is {kind}; tubemorph reads only regular files"),
        ));
    }
    let len = meta.len();
    if len > max {
        return Err(ReadError::refused(
            path,
            format!(
                "is {}, larger than the limit of {} for this kind of file",
                human_bytes(len.into()),
                human_bytes(max.into())
            ),
        ));
    }
    Ok(len)
}

/// What kind of file `meta` describes, with its article ("a FIFO").
pub fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    if t.is_file() {
        return "regular file";
    }
    if t.is_dir() {
        return "a folder";
    }
    if t.is_symlink() {
        return "a symbolic link";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a named pipe (FIFO)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a regular file"
}

#[cfg(unix)]
fn open_nonblocking(path: &Path) -> std::io::Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
}

#[cfg(not(unix))]
fn open_nonblocking(path: &Path) -> std::io::Result<std::fs::File> {
    std::fs::File::open(path)
}

/// The scheme of an absolute URI (`http` in `http://…`), if it has one.
fn uri_scheme(uri: &str) -> Option<&str> {
    let (scheme, _) = uri.split_once(':')?;
    let mut chars = scheme.chars();
    let first = chars.next()?;
    (first.is_ascii_alphabetic()
        && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.')))
    .then_some(scheme)
}

/// Decode `%XX` escapes; a `%` not followed by two hex digits is an error.
fn percent_decode(s: &str) -> Result<Vec<u8>, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = |k: usize| {
                b.get(k)
                    .and_then(|&c| (c as char).to_digit(16))
                    .map(|d| d as u8)
            };
            match (hex(i + 1), hex(i + 2)) {
                (Some(h), Some(l)) => out.push(h * 16 + l),
                _ => return Err(format!("`%` at byte {i} is not followed by two hex digits")),
            }
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    Ok(out)
}

/// A path from decoded URI bytes (no NUL; UTF-8 except on Unix).
fn path_from_bytes(bytes: &[u8]) -> Result<PathBuf, String> {
    if bytes.contains(&0) {
        return Err("the decoded path contains a NUL byte".into());
    }
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        Ok(PathBuf::from(std::ffi::OsStr::from_bytes(bytes)))
    }
    #[cfg(not(unix))]
    {
        std::str::from_utf8(bytes)
            .map(PathBuf::from)
            .map_err(|_| "the decoded path is not UTF-8".to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_decoding_is_strict() {
        assert_eq!(percent_decode("a%20b.bin").unwrap(), b"a b.bin");
        assert_eq!(percent_decode("%FF%FE.bin").unwrap(), b"\xff\xfe.bin");
        assert!(percent_decode("a%2").is_err());
        assert!(percent_decode("a%zz").is_err());
        assert_eq!(percent_decode("%2e%2e/x").unwrap(), b"../x");
    }

    #[test]
    fn schemes() {
        assert_eq!(uri_scheme("file:///etc/passwd"), Some("file"));
        assert_eq!(uri_scheme("HTTP://x"), Some("HTTP"));
        assert_eq!(uri_scheme("a.bin"), None);
        assert_eq!(uri_scheme("dir/a:b.bin"), None);
    }

    #[test]
    fn references_stay_in_their_tree() {
        let dir = tempfile::tempdir().unwrap();
        let inner = dir.path().join("scene");
        std::fs::create_dir_all(inner.join("sub")).unwrap();
        std::fs::write(inner.join("sub/a.bin"), b"abc").unwrap();
        std::fs::write(dir.path().join("secret.bin"), b"secret").unwrap();
        let s = Sandbox::new();
        assert!(s.resolve(&inner, "sub/a.bin".as_ref()).is_ok());
        assert!(s.resolve(&inner, "sub/../sub/a.bin".as_ref()).is_ok());
        for bad in ["../secret.bin", "sub/../../secret.bin"] {
            let e = s.resolve(&inner, bad.as_ref()).unwrap_err().to_string();
            assert!(e.contains("outside") && e.contains("--allow-path"), "{e}");
        }
        let abs = dir.path().join("secret.bin");
        assert!(s.resolve(&inner, &abs).is_err());
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(&abs, inner.join("link.bin")).unwrap();
            let e = s
                .resolve(&inner, "link.bin".as_ref())
                .unwrap_err()
                .to_string();
            assert!(e.contains("symbolic link"), "{e}");
        }
        let mut wide = Sandbox::new();
        wide.allow(dir.path()).unwrap();
        assert!(wide.resolve(&inner, "../secret.bin".as_ref()).is_ok());
        assert!(wide.resolve(&inner, &abs).is_ok());
    }

    #[test]
    fn gltf_uris() {
        let dir = tempfile::tempdir().unwrap();
        let gltf = dir.path().join("m.gltf");
        std::fs::write(dir.path().join("a b.bin"), b"xyz").unwrap();
        let s = Sandbox::new();
        assert_eq!(s.read_gltf_uri(&gltf, "a%20b.bin", 100).unwrap(), b"xyz");
        assert_eq!(
            s.read_gltf_uri(&gltf, "data:application/octet-stream;base64,eHl6", 100)
                .unwrap(),
            b"xyz"
        );
        for bad in [
            "file:///etc/passwd",
            "http://example.com/a.bin",
            "%FF%FE.bin",
            "%2e%2e/%2e%2e/etc/passwd",
            "/etc/passwd",
            "a%2",
            "data:text/plain,abc",
        ] {
            let e = s.read_gltf_uri(&gltf, bad, 100).unwrap_err().to_string();
            assert!(e.contains("m.gltf"), "{bad}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
        assert!(s.read_gltf_uri(&gltf, "a%20b.bin", 2).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn only_regular_files_are_read() {
        let s = Sandbox::new();
        let e = s.read(Path::new("/dev/zero"), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("character device"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe.obj");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = s.read(&fifo, 1 << 20).unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
        let e = s.read(dir.path(), 1 << 20).unwrap_err();
        assert!(e.to_string().contains("folder"), "{e}");
        std::fs::write(dir.path().join("big"), vec![0u8; 100]).unwrap();
        let e = s.read(&dir.path().join("big"), 99).unwrap_err().to_string();
        assert!(e.contains("larger than the limit"), "{e}");
        assert_eq!(s.read(&dir.path().join("big"), 100).unwrap().len(), 100);
        assert_eq!(s.files_read().len(), 1);
    }
}
