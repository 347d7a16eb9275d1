//! Mesh topology: adjacency, connected components, boundary loops, and the
//! validation report (non-manifold edges, degenerate and duplicated faces).
//!
//! PLACEHOLDER signatures — implemented by the mesh-io work.

use super::TriMesh;

/// Vertex adjacency in compressed rows: the neighbours of vertex `v` are
/// `neighbors[offsets[v]..offsets[v + 1]]`, sorted, without duplicates.
#[derive(Clone, Debug)]
pub struct Adjacency {
    pub offsets: Vec<usize>,
    pub neighbors: Vec<u32>,
}

/// Connected components of the edge graph. `label[v]` is the component of
/// vertex `v`; components are numbered by size, largest first (label 0).
#[derive(Clone, Debug)]
pub struct Components {
    pub label: Vec<u32>,
    /// Number of vertices per component, `sizes[0]` the largest.
    pub sizes: Vec<usize>,
}

/// What the validator found, for reports and warnings.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MeshReport {
    pub vertices: usize,
    pub faces: usize,
    /// Vertices per connected component, largest first.
    pub component_sizes: Vec<usize>,
    pub boundary_loops: usize,
    pub non_manifold_edges: usize,
    pub degenerate_faces: usize,
    pub duplicate_faces: usize,
    /// Vertices referenced by no face.
    pub unreferenced_vertices: usize,
}

pub fn vertex_adjacency(_mesh: &TriMesh) -> Adjacency {
    unimplemented!()
}
pub fn connected_components(_mesh: &TriMesh) -> Components {
    unimplemented!()
}
/// Boundary loops as ordered vertex cycles (edges used by exactly one face).
pub fn boundary_loops(_mesh: &TriMesh) -> Vec<Vec<u32>> {
    unimplemented!()
}
pub fn analyze(_mesh: &TriMesh) -> MeshReport {
    unimplemented!()
}
