//! Shared fixtures and oracles of the fuzz targets.
//!
//! Every target checks, beyond "no panic, no hang, no runaway allocation"
//! (libFuzzer's own `-rss_limit_mb` / `-timeout`):
//!
//! - every file the sandbox read lies inside the fixture's `inside/` folder
//!   (a `secret.bin` and a symbolic link to it wait outside / inside);
//! - error messages are one line without control characters;
//! - a mesh that loads has in-range triangles and stays within the limits.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tubemorph::sandbox::Sandbox;

/// The folder tree the fuzzed files live in.
pub struct Fixture {
    pub inside: PathBuf,
    inside_canonical: PathBuf,
}

/// Bytes of the file outside the sandbox; they must never show up.
pub const SECRET: &[u8] = b"TUBEMORPH-FUZZ-SECRET-0123456789";

/// `root/inside/{a.bin, sub/b.bin, link.bin -> ../secret.bin, pipe.bin (FIFO)}`
/// and `root/secret.bin`, created once per process.
pub fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("tubemorph-fuzz-{}", std::process::id()));
        let inside = root.join("inside");
        std::fs::create_dir_all(inside.join("sub")).unwrap();
        // A triangle as 3 × f32 xyz, then u16 indices, then padding.
        let mut a = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            a.extend_from_slice(&v.to_le_bytes());
        }
        for i in [0u16, 1, 2, 0] {
            a.extend_from_slice(&i.to_le_bytes());
        }
        a.resize(256, 0);
        std::fs::write(inside.join("a.bin"), &a).unwrap();
        std::fs::write(inside.join("sub/b.bin"), &a[..64]).unwrap();
        let mut secret = Vec::new();
        for _ in 0..64 {
            secret.extend_from_slice(SECRET);
        }
        std::fs::write(root.join("secret.bin"), &secret).unwrap();
        let link = inside.join("link.bin");
        if !link.exists() {
            std::os::unix::fs::symlink(root.join("secret.bin"), &link).unwrap();
        }
        let pipe = std::ffi::CString::new(inside.join("pipe.bin").to_str().unwrap()).unwrap();
        unsafe {
            libc_mkfifo(pipe.as_ptr());
        }
        let inside_canonical = inside.canonicalize().unwrap();
        Fixture {
            inside,
            inside_canonical,
        }
    })
}

unsafe fn libc_mkfifo(path: *const std::ffi::c_char) {
    extern "C" {
        fn mkfifo(path: *const std::ffi::c_char, mode: u32) -> i32;
    }
    unsafe {
        mkfifo(path, 0o600);
    }
}

impl Fixture {
    /// A path for the fuzzed file itself (it is not read from disk).
    pub fn file(&self, name: &str) -> PathBuf {
        self.inside.join(name)
    }

    /// Panic if `sandbox` read anything outside `inside/`.
    pub fn check_reads(&self, sandbox: &Sandbox) {
        for (_, path) in sandbox.files_read() {
            let c = path.canonicalize().unwrap_or(path.clone());
            assert!(
                c.starts_with(&self.inside_canonical),
                "read outside the sandbox: {}",
                path.display()
            );
        }
    }
}

/// Panic unless `msg` is one line of printable text.
pub fn check_message(msg: &str) {
    assert!(
        !msg.chars().any(|c| c.is_control()),
        "message with control characters: {msg:?}"
    );
}

/// Parse `data` as the mesh file `name` inside the fixture and check the oracles.
pub fn fuzz_mesh(name: &str, data: &[u8]) {
    let f = fixture();
    let sandbox = Sandbox::new();
    let path = f.file(name);
    let result = tubemorph::mesh::io::load_mesh_bytes(&path, data, &sandbox);
    f.check_reads(&sandbox);
    match result {
        Ok(m) => {
            let n = m.mesh.positions().len();
            assert!(n <= tubemorph::limits::MAX_VERTICES);
            assert!(m.mesh.triangles().len() <= tubemorph::limits::MAX_TRIANGLES);
            assert!(m.mesh.triangles().iter().flatten().all(|&i| (i as usize) < n));
            assert!(m
                .mesh
                .positions()
                .iter()
                .all(|p| p.coords.iter().all(|c| c.is_finite())));
            for note in &m.notes {
                check_message(note);
            }
            if let Some(w) = &m.welded_from {
                assert!(w.iter().all(|&i| (i as usize) < n));
            }
        }
        Err(e) => check_message(&e.to_string()),
    }
}

/// The fixture's `inside/` folder.
pub fn inside() -> &'static Path {
    &fixture().inside
}
