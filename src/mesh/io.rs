//! Mesh files in and out. PLACEHOLDER — implemented by the mesh-io work.

use super::{MeshError, TriMesh};
use std::path::{Path, PathBuf};

/// A mesh as read from a file, with what the loader had to do to it.
#[derive(Clone, Debug)]
pub struct LoadedMesh {
    pub mesh: TriMesh,
    pub path: PathBuf,
    /// For formats that store a vertex per corner (STL): `welded_from[k]` is
    /// the mesh vertex that file corner `k` became. `None` when the file's
    /// vertices are the mesh's vertices, in order.
    pub welded_from: Option<Vec<u32>>,
    /// Notes for the user (welded vertices, skipped non-triangle data, ...).
    pub notes: Vec<String>,
}

pub fn load_mesh(_path: &Path) -> Result<LoadedMesh, MeshError> {
    unimplemented!()
}

/// Write `positions` with `mesh`'s triangles; the format follows the extension
/// (.obj, .ply, .glb, .stl). Written to a temporary file and renamed.
pub fn write_mesh(
    _path: &Path,
    _mesh: &TriMesh,
    _positions: &[nalgebra::Point3<f64>],
) -> Result<(), MeshError> {
    unimplemented!()
}
