//! Stage 1: load and validate triangle meshes.
//!
//! A [`TriMesh`] is positions (f64, one per vertex, `#V`) and triangles
//! (`u32` vertex indices, `#F`). Loaders in [`io`] keep the file's vertex
//! order and faces; [`topology`] reports components, boundary loops and
//! non-manifold edges; [`operators`] builds the cotangent Laplacian and the
//! mixed Voronoi mass matrix used by the bending-energy solve.

pub mod attributes;
pub mod builtin;
pub mod embedded;
pub mod exported;
pub mod face_bvh;
pub mod intersect;
pub mod io;
pub(crate) mod io_attributes;
pub mod operators;
pub mod procedural;
pub mod spatial;
pub mod surface;
pub mod topology;
pub mod weld;

use nalgebra::{Point3, Vector3};
use std::path::PathBuf;

pub use io::{load_mesh, load_mesh_in, LoadedMesh};
pub use surface::Surface;
pub use topology::{analyze, analyze_welded, MeshReport};
pub use weld::Weld;

/// An indexed triangle mesh in f64: every triangle's indices name one of
/// its vertices.
///
/// Outside the crate a `TriMesh` comes from [`TriMesh::new`] (which checks
/// the indices and the positions) or from a loader ([`load_mesh`]); inside,
/// code that derives a mesh from a valid one or generates it uses
/// `TriMesh::from_valid` (the index check as a debug assertion). The
/// positions may change afterwards ([`TriMesh::positions_mut`]), their
/// count and the triangles may not.
///
/// ```
/// use nalgebra::Point3;
/// use tubemorph::mesh::{MeshError, TriMesh};
///
/// let p = vec![Point3::origin(), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
/// let mesh = TriMesh::new(p.clone(), vec![[0, 1, 2]]).unwrap();
/// assert_eq!(mesh.triangles(), &[[0, 1, 2]]);
/// let err = TriMesh::new(p, vec![[0, 1, 2], [0, 2, 3]]).unwrap_err();
/// assert!(matches!(err, MeshError::IndexOutOfRange { triangle: 1, index: 3, vertices: 3 }));
/// ```
///
/// The fields are not public, so a mesh cannot skip the check:
///
/// ```compile_fail
/// let mesh = tubemorph::mesh::TriMesh { positions: vec![], triangles: vec![[0, 1, 2]] };
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions, `#V`.
    pub(crate) positions: Vec<Point3<f64>>,
    /// Triangles as vertex indices, `#F`, counter-clockwise seen from outside when the file is consistently oriented.
    pub(crate) triangles: Vec<[u32; 3]>,
}

/// Errors while reading, writing or validating a mesh. Each names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The file could not be opened, read or written.
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The file extension names no format tubemorph reads or writes.
    #[error("{path}: unsupported mesh format (expected .obj, .ply, .stl, .off, .gltf or .glb)")]
    UnsupportedFormat { path: PathBuf },
    /// The file is not valid in its format; `detail` says where.
    #[error("{path}: {detail}")]
    Parse { path: PathBuf, detail: String },
    /// A vertex coordinate is NaN or infinite.
    #[error("{path}: vertex {vertex} has a non-finite coordinate")]
    NonFinite { path: PathBuf, vertex: usize },
    /// A face refers to a vertex that does not exist.
    #[error("{path}: face {face} refers to vertex {index}, but the mesh has {vertices} vertices")]
    BadIndex {
        path: PathBuf,
        face: usize,
        index: u64,
        vertices: usize,
    },
    /// The file holds no triangles.
    #[error("{path}: the mesh has no triangles")]
    Empty { path: PathBuf },
    /// The file extension names no format tubemorph writes.
    #[error(
        "{path}: cannot write this mesh format (expected .obj, .ply, .stl, .off, .glb or .usda)"
    )]
    UnsupportedWriteFormat { path: PathBuf },
    /// The file (or one it names) is not read: outside the sandbox, not a
    /// regular file, or over a size limit (see [`crate::sandbox`], [`crate::limits`]).
    #[error("{path}: {reason}")]
    Refused { path: PathBuf, reason: String },
    /// [`TriMesh::new`]: triangle `triangle` names vertex `index`, and
    /// there are only `vertices`.
    #[error("triangle {triangle} refers to vertex {index}, but the mesh has {vertices} vertices")]
    IndexOutOfRange {
        triangle: usize,
        index: u32,
        vertices: usize,
    },
    /// [`TriMesh::new`]: a coordinate of vertex `vertex` is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinitePosition { vertex: usize },
}

impl From<crate::sandbox::ReadError> for MeshError {
    fn from(e: crate::sandbox::ReadError) -> MeshError {
        match e {
            crate::sandbox::ReadError::Io { path, error } => MeshError::Io { path, error },
            crate::sandbox::ReadError::Refused { path, reason } => {
                MeshError::Refused { path, reason }
            }
        }
    }
}

impl TriMesh {
    /// A mesh of `positions` and `triangles`, checked: every coordinate
    /// finite, every index below `positions.len()`. Triangles with a
    /// repeated index are kept (the loaders keep them too; see
    /// [`analyze`](topology::analyze)), and so is a mesh without triangles.
    ///
    /// # Errors
    /// [`MeshError::NonFinitePosition`] for the first vertex with a NaN or
    /// infinite coordinate, then [`MeshError::IndexOutOfRange`] for the
    /// first triangle with an index past the vertices.
    pub fn new(
        positions: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<TriMesh, MeshError> {
        if let Some(vertex) = positions
            .iter()
            .position(|p| !p.coords.iter().all(|c| c.is_finite()))
        {
            return Err(MeshError::NonFinitePosition { vertex });
        }
        check_indices(&triangles, positions.len())?;
        Ok(TriMesh {
            positions,
            triangles,
        })
    }

    /// A mesh whose indices are valid by construction (derived from a
    /// valid mesh, or generated); checked in debug builds only. Positions
    /// are not checked: deformed positions may be non-finite, and the
    /// frame's safety verdict reports that.
    pub(crate) fn from_valid(positions: Vec<Point3<f64>>, triangles: Vec<[u32; 3]>) -> TriMesh {
        debug_assert_eq!(check_indices(&triangles, positions.len()).ok(), Some(()));
        TriMesh {
            positions,
            triangles,
        }
    }

    /// Vertex positions, `#V`.
    pub fn positions(&self) -> &[Point3<f64>] {
        &self.positions
    }

    /// The positions to change in place (their number is fixed).
    pub fn positions_mut(&mut self) -> &mut [Point3<f64>] {
        &mut self.positions
    }

    /// Triangles as vertex indices, `#F`.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The positions and triangles, to take apart or rebuild with [`TriMesh::new`].
    pub fn into_parts(self) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        (self.positions, self.triangles)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Axis-aligned bounding box `(min, max)`; `None` for an empty mesh.
    pub fn bounding_box(&self) -> Option<(Point3<f64>, Point3<f64>)> {
        let first = *self.positions.first()?;
        Some(
            self.positions
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
        )
    }

    /// Length of the bounding box diagonal (0 for an empty mesh).
    pub fn diagonal(&self) -> f64 {
        self.bounding_box().map_or(0.0, |(lo, hi)| (hi - lo).norm())
    }

    /// Corner positions of triangle `f`.
    pub fn triangle_points(&self, f: usize) -> [Point3<f64>; 3] {
        let [a, b, c] = self.triangles[f];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Area-weighted vertex normals (unit, or zero for isolated vertices), `#V`.
    pub fn vertex_normals(&self) -> Vec<Vector3<f64>> {
        vertex_normals(&self.positions, &self.triangles)
    }

    /// Mean edge length over all triangle edges (0 for an empty mesh).
    pub fn mean_edge_length(&self) -> f64 {
        if self.triangles.is_empty() {
            return 0.0;
        }
        let total: f64 = (0..self.triangles.len())
            .map(|f| {
                let [a, b, c] = self.triangle_points(f);
                (b - a).norm() + (c - b).norm() + (a - c).norm()
            })
            .sum();
        total / (3.0 * self.triangles.len() as f64)
    }
}

/// The first triangle with an index at or past `vertices`.
fn check_indices(triangles: &[[u32; 3]], vertices: usize) -> Result<(), MeshError> {
    for (triangle, t) in triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i as usize >= vertices) {
            return Err(MeshError::IndexOutOfRange {
                triangle,
                index,
                vertices,
            });
        }
    }
    Ok(())
}

/// Area-weighted unit vertex normals for any positions sharing `triangles`.
pub fn vertex_normals(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<Vector3<f64>> {
    let mut normals = vec![Vector3::zeros(); positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(&(c - a));
        for &i in t {
            normals[i as usize] += n;
        }
    }
    for n in &mut normals {
        let len = n.norm();
        if len > 0.0 {
            *n /= len;
        }
    }
    normals
}
