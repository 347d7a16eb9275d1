//! Stage 5a: files written from positions — mesh files ([`write_surface`],
//! [`write_mesh`]: OBJ, PLY, STL, OFF, GLB, USD), glTF (skeleton debug, frames,
//! morph-target sequences), PC2 point caches, EXR/PNG images, atomic file
//! writes that replace only regular files, the render folder lock, and the
//! render report and a check as pages (`report.html`, `check.html`).

pub mod atomic;
pub mod check_html;
pub mod cleanup;
pub mod exr_lines;
pub mod gltf;
pub mod image;
pub mod lock;
pub mod mesh_files;
pub mod pc2;
pub mod report_html;
pub mod usd;

pub use mesh_files::{write_mesh, write_surface};

use std::path::PathBuf;

/// Errors while writing or reading an image file (EXR, PNG, GIF, contact
/// sheet). Each names the file. Mesh files report [`crate::mesh::MeshError`]
/// as their loaders do; the other writers report [`std::io::Error`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Writing or reading an image file failed; `detail` says how.
    #[error("{path}: {detail}")]
    File { path: PathBuf, detail: String },
}
