//! Mesh topology: adjacency, connected components, boundary loops, and the
//! validation report (non-manifold edges, degenerate and duplicated faces).
//!
//! Takes a [`TriMesh`] whose triangle indices are all `< #V` (what the
//! loaders in [`super::io`] guarantee) and gives plain data: compressed rows,
//! labels, vertex cycles and a serializable [`MeshReport`]. Everything is
//! deterministic and linear in the mesh size up to small per-vertex sorts
//! (counting sorts by vertex, no global sort), so it runs in milliseconds on
//! meshes of a few hundred thousand vertices.
//!
//! Conventions: an *edge* is an unordered vertex pair used by at least one
//! triangle; a triangle with a repeated index (`[a, a, b]`) is degenerate and
//! contributes no edges to the boundary / manifold analysis, but its vertices
//! still count as referenced and it still connects them.
//!
//! ```
//! use nalgebra::Point3;
//! use tubemorph::mesh::{topology, TriMesh};
//!
//! // Two triangles sharing an edge: one component, one boundary loop of 4 vertices.
//! let mesh = TriMesh::new(
//!     vec![
//!         Point3::new(0.0, 0.0, 0.0),
//!         Point3::new(1.0, 0.0, 0.0),
//!         Point3::new(1.0, 1.0, 0.0),
//!         Point3::new(0.0, 1.0, 0.0),
//!     ],
//!     vec![[0, 1, 2], [0, 2, 3]],
//! )
//! .unwrap();
//! let report = topology::analyze(&mesh);
//! assert_eq!(report.component_sizes, vec![4]);
//! assert_eq!(report.boundary_loops, 1);
//! assert_eq!(topology::boundary_loops(&mesh), vec![vec![0, 1, 2, 3]]);
//! ```

use super::TriMesh;

/// Vertex adjacency in compressed rows: the neighbours of vertex `v` are
/// `neighbors[offsets[v]..offsets[v + 1]]`, sorted, without duplicates.
#[derive(Clone, Debug)]
pub struct Adjacency {
    /// Row starts, `#V + 1`.
    pub offsets: Vec<usize>,
    /// Neighbour indices, sorted within each row.
    pub neighbors: Vec<u32>,
}

impl Adjacency {
    /// Neighbours of vertex `v`, sorted ascending.
    ///
    /// # Panics
    /// If `v ≥ #V`.
    #[track_caller]
    pub fn of(&self, v: usize) -> &[u32] {
        &self.neighbors[self.offsets[v]..self.offsets[v + 1]]
    }
}

/// Connected components of the edge graph. `label[v]` is the component of
/// vertex `v`; components are numbered by size, largest first (label 0).
#[derive(Clone, Debug)]
pub struct Components {
    /// Component of each vertex, `#V`.
    pub label: Vec<u32>,
    /// Number of vertices per component, `sizes[0]` the largest.
    pub sizes: Vec<usize>,
}

impl Components {
    /// Number of components (unreferenced vertices count as one each).
    pub fn count(&self) -> usize {
        self.sizes.len()
    }
}

/// What the validator found, for reports and warnings.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MeshReport {
    /// `#V`.
    pub vertices: usize,
    /// `#F` (triangles).
    pub faces: usize,
    /// Vertices per connected component, largest first.
    pub component_sizes: Vec<usize>,
    /// Closed boundary cycles plus open boundary chains, see [`boundary_loops`].
    pub boundary_loops: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Triangles with a repeated index or (almost) zero area.
    pub degenerate_faces: usize,
    /// Triangles with the same vertex set as an earlier one.
    pub duplicate_faces: usize,
    /// Vertices referenced by no face.
    pub unreferenced_vertices: usize,
    /// Input vertices merged into others by welding ([`analyze_welded`]; 0 from [`analyze`]).
    pub welded_vertices: usize,
    /// The weld tolerance, relative to the bounding-box diagonal (0 from [`analyze`]).
    pub weld_tolerance: f64,
}

/// Vertex adjacency of the triangle edges, as compressed sorted rows.
///
/// `mesh`: `#V` positions, `#F` triangles. Returns rows for all `#V` vertices
/// (empty for unreferenced ones). A vertex is never its own neighbour, even
/// in a triangle with a repeated index.
///
/// # Panics
/// If a triangle index is `≥ #V`.
pub fn vertex_adjacency(mesh: &TriMesh) -> Adjacency {
    let n = mesh.positions.len();
    // Each triangle edge (a, b), a ≠ b, adds b to row a and a to row b.
    let mut offsets = vec![0usize; n + 1];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                offsets[a as usize + 1] += 1;
                offsets[b as usize + 1] += 1;
            }
        }
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut cursor = offsets.clone();
    let mut raw = vec![0u32; offsets[n]];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                raw[cursor[a as usize]] = b;
                cursor[a as usize] += 1;
                raw[cursor[b as usize]] = a;
                cursor[b as usize] += 1;
            }
        }
    }
    // Sort and deduplicate each row, compacting in place.
    let mut neighbors = raw;
    let mut write = 0usize;
    let mut new_offsets = vec![0usize; n + 1];
    for v in 0..n {
        let (start, end) = (offsets[v], offsets[v + 1]);
        neighbors[start..end].sort_unstable();
        let row_start = write;
        for i in start..end {
            let x = neighbors[i];
            if write == row_start || neighbors[write - 1] != x {
                neighbors[write] = x;
                write += 1;
            }
        }
        new_offsets[v + 1] = write;
    }
    neighbors.truncate(write);
    neighbors.shrink_to_fit();
    Adjacency {
        offsets: new_offsets,
        neighbors,
    }
}

/// Connected components of the triangle edge graph.
///
/// `mesh`: `#V` positions, `#F` triangles. Returns `label` (`#V`) and `sizes`
/// (`#C`). Labels are renumbered so that 0 is the largest component; equal
/// sizes are ordered by their smallest vertex index, so the result depends
/// only on the mesh. A vertex used by no triangle is a component of its own.
///
/// # Panics
/// If a triangle index is `≥ #V`.
pub fn connected_components(mesh: &TriMesh) -> Components {
    let n = mesh.positions.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut size = vec![1u32; n];
    for t in &mesh.triangles {
        union(&mut parent, &mut size, t[0], t[1]);
        union(&mut parent, &mut size, t[1], t[2]);
    }
    // Components in order of their smallest vertex.
    let mut root_id = vec![u32::MAX; n];
    let mut sizes: Vec<usize> = Vec::new();
    let mut first_vertex: Vec<u32> = Vec::new();
    let mut label: Vec<u32> = (0..n as u32)
        .map(|v| {
            let r = find(&mut parent, v) as usize;
            if root_id[r] == u32::MAX {
                root_id[r] = sizes.len() as u32;
                sizes.push(0);
                first_vertex.push(v);
            }
            let c = root_id[r];
            sizes[c as usize] += 1;
            c
        })
        .collect();
    // Renumber: largest first, ties by smallest vertex (= first-seen order).
    let mut order: Vec<u32> = (0..sizes.len() as u32).collect();
    order.sort_by(|&a, &b| {
        sizes[b as usize]
            .cmp(&sizes[a as usize])
            .then(first_vertex[a as usize].cmp(&first_vertex[b as usize]))
    });
    let mut new_label = vec![0u32; sizes.len()];
    for (new, &old) in order.iter().enumerate() {
        new_label[old as usize] = new as u32;
    }
    for l in &mut label {
        *l = new_label[*l as usize];
    }
    let sizes = order.iter().map(|&c| sizes[c as usize]).collect();
    Components { label, sizes }
}

fn find(parent: &mut [u32], mut v: u32) -> u32 {
    // Path halving.
    while parent[v as usize] != v {
        let p = parent[v as usize];
        parent[v as usize] = parent[p as usize];
        v = parent[v as usize];
    }
    v
}

fn union(parent: &mut [u32], size: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return;
    }
    let (big, small) = if size[ra as usize] >= size[rb as usize] {
        (ra, rb)
    } else {
        (rb, ra)
    };
    parent[small as usize] = big;
    size[big as usize] += size[small as usize];
}

/// One undirected edge and how many triangles use it.
#[derive(Clone, Copy, Debug)]
struct EdgeUse {
    lo: u32,
    hi: u32,
    /// Number of triangles using the edge.
    faces: u32,
    /// The first (lowest-index) triangle using the edge.
    first_face: u32,
}

/// All edges of the triangles without a repeated index, ordered by
/// `(lo, hi)`. Built with a counting sort on `lo` and small per-row sorts.
fn edge_uses(mesh: &TriMesh) -> Vec<EdgeUse> {
    edge_uses_of(mesh.positions.len(), &mesh.triangles)
}

/// [`edge_uses`] of `triangles` over `n` vertices.
fn edge_uses_of(n: usize, triangles: &[[u32; 3]]) -> Vec<EdgeUse> {
    let proper = |t: &[u32; 3]| t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
    let mut offsets = vec![0usize; n + 1];
    for t in triangles.iter().filter(|t| proper(t)) {
        for k in 0..3 {
            let lo = t[k].min(t[(k + 1) % 3]);
            offsets[lo as usize + 1] += 1;
        }
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut cursor = offsets.clone();
    // Entries (hi << 32 | face), bucketed by lo.
    let mut entries = vec![0u64; offsets[n]];
    for (f, t) in triangles.iter().enumerate() {
        if !proper(t) {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let (lo, hi) = (a.min(b), a.max(b));
            entries[cursor[lo as usize]] = ((hi as u64) << 32) | f as u64;
            cursor[lo as usize] += 1;
        }
    }
    let mut edges = Vec::with_capacity(entries.len() / 2 + 1);
    for lo in 0..n {
        let row = &mut entries[offsets[lo]..offsets[lo + 1]];
        row.sort_unstable();
        let mut i = 0;
        while i < row.len() {
            let hi = (row[i] >> 32) as u32;
            let mut j = i + 1;
            while j < row.len() && (row[j] >> 32) as u32 == hi {
                j += 1;
            }
            edges.push(EdgeUse {
                lo: lo as u32,
                hi,
                faces: (j - i) as u32,
                first_face: row[i] as u32,
            });
            i = j;
        }
    }
    edges
}

/// Boundary edges (used by exactly one triangle), directed as in that
/// triangle, in `(min, max)` vertex order.
fn directed_boundary(mesh: &TriMesh, edges: &[EdgeUse]) -> Vec<[u32; 2]> {
    edges
        .iter()
        .filter(|e| e.faces == 1)
        .map(|e| {
            let t = mesh.triangles[e.first_face as usize];
            let forward = (0..3).any(|k| t[k] == e.lo && t[(k + 1) % 3] == e.hi);
            if forward {
                [e.lo, e.hi]
            } else {
                [e.hi, e.lo]
            }
        })
        .collect()
}

/// Boundary edges: edges used by exactly one triangle, `[from, to]` in that
/// triangle's orientation, ordered by (smaller, larger) vertex index.
///
/// Triangles with a repeated index are left out.
///
/// # Panics
/// If a triangle index is `≥ #V`.
pub fn boundary_edges(mesh: &TriMesh) -> Vec<[u32; 2]> {
    directed_boundary(mesh, &edge_uses(mesh))
}

/// Which vertices lie on a boundary edge (an edge used by exactly one
/// triangle), `#V = vertex_count` flags, for any positions sharing
/// `triangles`: the boundary the renderer's curvature colours fill in and
/// the one unfolding finds open ends by. Triangles with a repeated index are
/// left out, as in [`boundary_edges`].
///
/// # Panics
/// If a triangle index is `≥ vertex_count`.
pub fn boundary_vertices(vertex_count: usize, triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut boundary = vec![false; vertex_count];
    for e in edge_uses_of(vertex_count, triangles) {
        if e.faces == 1 {
            boundary[e.lo as usize] = true;
            boundary[e.hi as usize] = true;
        }
    }
    boundary
}

/// Non-manifold edges: edges used by more than two triangles, as
/// `[smaller, larger]` vertex index pairs in ascending order.
///
/// # Panics
/// If a triangle index is `≥ #V`.
pub fn non_manifold_edges(mesh: &TriMesh) -> Vec<[u32; 2]> {
    edge_uses(mesh)
        .iter()
        .filter(|e| e.faces > 2)
        .map(|e| [e.lo, e.hi])
        .collect()
}

/// Boundary loops as ordered vertex cycles (edges used by exactly one face).
///
/// `mesh`: `#V` positions, `#F` triangles. Each loop lists its vertices in
/// the orientation of the adjacent triangles where that is consistent (for a
/// counter-clockwise mesh, the surface is on the left); the closing edge from
/// the last vertex back to the first is implied. Loops start at their
/// smallest directed boundary edge and are ordered by it.
///
/// A vertex touched by several boundary loops (a pinch) is visited once per
/// loop; which continuation is taken there is the first unused boundary edge
/// leaving it, then the first entering it, by vertex index. On non-manifold
/// input a chain that cannot be closed is returned as the open path it
/// forms (extended both ways as far as unused boundary edges go; its first
/// and last vertex then differ and are not joined by an edge). Every
/// boundary edge is walked exactly once, so this always ends.
///
/// # Panics
/// If a triangle index is `≥ #V`.
pub fn boundary_loops(mesh: &TriMesh) -> Vec<Vec<u32>> {
    loops_from_boundary(mesh.positions.len(), &boundary_edges(mesh))
}

fn loops_from_boundary(n: usize, boundary: &[[u32; 2]]) -> Vec<Vec<u32>> {
    if boundary.is_empty() {
        return Vec::new();
    }
    // Incidence in compressed rows: for vertex v, the boundary edges touching
    // it, outgoing ones first (each group in edge order).
    let mut offsets = vec![0usize; n + 1];
    for e in boundary {
        offsets[e[0] as usize + 1] += 1;
        offsets[e[1] as usize + 1] += 1;
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut cursor = offsets.clone();
    let mut incident = vec![0u32; offsets[n]];
    // Two passes so that outgoing edges precede incoming ones in each row.
    for (i, e) in boundary.iter().enumerate() {
        incident[cursor[e[0] as usize]] = i as u32;
        cursor[e[0] as usize] += 1;
    }
    for (i, e) in boundary.iter().enumerate() {
        incident[cursor[e[1] as usize]] = i as u32;
        cursor[e[1] as usize] += 1;
    }
    // Start edges in order of their directed (from, to) pair.
    let mut starts: Vec<u32> = (0..boundary.len() as u32).collect();
    starts.sort_unstable_by_key(|&i| boundary[i as usize]);

    let mut used = vec![false; boundary.len()];
    // Per-vertex scan start: entries before it are all used.
    let mut skip = offsets.clone();
    // The first unused boundary edge at `v`, preferring edges leaving `v`
    // (`forward`) or entering it; marks it used and returns its other end.
    let mut take = |v: u32, forward: bool, used: &mut [bool]| -> Option<u32> {
        let v = v as usize;
        while skip[v] < offsets[v + 1] && used[incident[skip[v]] as usize] {
            skip[v] += 1;
        }
        let row = &incident[skip[v]..offsets[v + 1]];
        let starts_at_v = |e: u32| boundary[e as usize][0] as usize == v;
        let e = row
            .iter()
            .copied()
            .find(|&e| !used[e as usize] && starts_at_v(e) == forward)
            .or_else(|| row.iter().copied().find(|&e| !used[e as usize]))?;
        used[e as usize] = true;
        let [a, b] = boundary[e as usize];
        Some(if a as usize == v { b } else { a })
    };
    let mut loops = Vec::new();
    for &s in &starts {
        if used[s as usize] {
            continue;
        }
        used[s as usize] = true;
        let [start, mut current] = boundary[s as usize];
        let mut cycle = vec![start];
        let mut closed = true;
        while current != start {
            cycle.push(current);
            match take(current, true, &mut used) {
                Some(next) => current = next,
                None => {
                    closed = false;
                    break;
                }
            }
        }
        if !closed {
            // An open chain (it ends at a non-manifold vertex): extend it
            // backwards from its start so that it is maximal.
            let mut before = Vec::new();
            let mut current = start;
            while let Some(prev) = take(current, false, &mut used) {
                before.push(prev);
                current = prev;
            }
            before.reverse();
            before.extend_from_slice(&cycle);
            cycle = before;
        }
        loops.push(cycle);
    }
    loops
}

/// Validate `mesh`: components, boundary loops, non-manifold, degenerate and
/// duplicate faces, unreferenced vertices.
///
/// - `non_manifold_edges`: edges used by more than two triangles.
/// - `degenerate_faces`: a repeated index, or area < 1e-12 × diag², with diag
///   the bounding-box diagonal.
/// - `duplicate_faces`: triangles with the same vertex set as an earlier one.
/// - `component_sizes` counts each unreferenced vertex as its own component;
///   they are also counted in `unreferenced_vertices`.
///
/// # Panics
/// If a triangle index is `≥ #V`.
pub fn analyze(mesh: &TriMesh) -> MeshReport {
    let n = mesh.positions.len();
    let components = connected_components(mesh);
    let edges = edge_uses(mesh);
    let non_manifold_edges = edges.iter().filter(|e| e.faces > 2).count();
    let boundary = directed_boundary(mesh, &edges);
    let boundary_loops = loops_from_boundary(n, &boundary).len();

    let diag = mesh.diagonal();
    let area_eps = 1e-12 * diag * diag;
    let mut referenced = vec![false; n];
    let mut degenerate_faces = 0;
    for (f, t) in mesh.triangles.iter().enumerate() {
        for &v in t {
            referenced[v as usize] = true;
        }
        let repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
        if repeated {
            degenerate_faces += 1;
            continue;
        }
        let [a, b, c] = mesh.triangle_points(f);
        let area = 0.5 * (b - a).cross(&(c - a)).norm();
        // NaN areas (from NaN positions) count as degenerate too.
        if area.is_nan() || area < area_eps || area == 0.0 {
            degenerate_faces += 1;
        }
    }
    let unreferenced_vertices = referenced.iter().filter(|&&r| !r).count();

    MeshReport {
        vertices: n,
        faces: mesh.triangles.len(),
        component_sizes: components.sizes,
        boundary_loops,
        non_manifold_edges,
        degenerate_faces,
        duplicate_faces: duplicate_faces(mesh),
        unreferenced_vertices,
        welded_vertices: 0,
        weld_tolerance: 0.0,
    }
}

/// Validate a welded input (see [`crate::mesh::weld`]): the topology of its
/// welded surface, counted in input vertices and faces.
///
/// - `vertices`, `faces`: the input's;
/// - `component_sizes`, `boundary_loops`, `non_manifold_edges`: of the
///   welded surface, component sizes counting every input copy;
/// - `degenerate_faces`: input faces that collapsed in the weld plus welded
///   faces of (almost) zero area; `duplicate_faces`: input faces with the
///   vertices of an earlier one once welded;
/// - `unreferenced_vertices`: input vertices whose welded vertex is on no welded face;
/// - `welded_vertices` and `weld_tolerance` from the weld.
pub fn analyze_welded(weld: &crate::mesh::weld::Weld) -> MeshReport {
    let welded = analyze(&weld.mesh);
    let components = connected_components(&weld.mesh);
    let mut sizes = vec![0usize; components.sizes.len()];
    for &w in &weld.welded_of {
        sizes[components.label[w as usize] as usize] += 1;
    }
    let mut used = vec![false; weld.mesh.positions.len()];
    for t in &weld.mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    MeshReport {
        vertices: weld.input.positions.len(),
        faces: weld.input.triangles.len(),
        component_sizes: sizes,
        boundary_loops: welded.boundary_loops,
        non_manifold_edges: welded.non_manifold_edges,
        degenerate_faces: welded.degenerate_faces + weld.collapsed_faces,
        duplicate_faces: weld.duplicate_faces,
        unreferenced_vertices: weld
            .welded_of
            .iter()
            .filter(|&&w| !used[w as usize])
            .count(),
        welded_vertices: weld.welded_vertices(),
        weld_tolerance: weld.tolerance,
    }
}

/// Number of triangles whose sorted vertex triple equals an earlier one's.
fn duplicate_faces(mesh: &TriMesh) -> usize {
    let n = mesh.positions.len();
    let sorted = |t: &[u32; 3]| {
        let mut s = *t;
        s.sort_unstable();
        s
    };
    let mut offsets = vec![0usize; n + 1];
    for t in &mesh.triangles {
        offsets[sorted(t)[0] as usize + 1] += 1;
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut cursor = offsets.clone();
    let mut entries = vec![0u64; mesh.triangles.len()];
    for t in &mesh.triangles {
        let s = sorted(t);
        entries[cursor[s[0] as usize]] = ((s[1] as u64) << 32) | s[2] as u64;
        cursor[s[0] as usize] += 1;
    }
    let mut duplicates = 0;
    for v in 0..n {
        let row = &mut entries[offsets[v]..offsets[v + 1]];
        row.sort_unstable();
        duplicates += row.windows(2).filter(|w| w[0] == w[1]).count();
    }
    duplicates
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    /// An open cylinder: `rings` rings of `around` vertices along z, ring-major.
    fn open_cylinder(around: u32, rings: u32) -> TriMesh {
        let mut positions = Vec::new();
        for r in 0..rings {
            for k in 0..around {
                let a = std::f64::consts::TAU * k as f64 / around as f64;
                positions.push(Point3::new(a.cos(), a.sin(), r as f64));
            }
        }
        let mut triangles = Vec::new();
        for r in 0..rings - 1 {
            for k in 0..around {
                let i = r * around + k;
                let j = r * around + (k + 1) % around;
                triangles.push([i, j, j + around]);
                triangles.push([i, j + around, i + around]);
            }
        }
        TriMesh::from_valid(positions, triangles)
    }

    /// The open cylinder with both ends closed by a centre vertex fan.
    fn capped_cylinder(around: u32, rings: u32) -> TriMesh {
        let mut m = open_cylinder(around, rings);
        let bottom = m.positions.len() as u32;
        m.positions.push(Point3::new(0.0, 0.0, 0.0));
        let top = bottom + 1;
        m.positions.push(Point3::new(0.0, 0.0, (rings - 1) as f64));
        let last = (rings - 1) * around;
        for k in 0..around {
            let k1 = (k + 1) % around;
            m.triangles.push([bottom, k1, k]);
            m.triangles.push([top, last + k, last + k1]);
        }
        m
    }

    fn cube(offset: f64) -> TriMesh {
        let mut positions = Vec::new();
        for i in 0..8 {
            positions.push(Point3::new(
                offset + (i & 1) as f64,
                ((i >> 1) & 1) as f64,
                ((i >> 2) & 1) as f64,
            ));
        }
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh::from_valid(positions, triangles)
    }

    fn concat(a: &TriMesh, b: &TriMesh) -> TriMesh {
        let mut m = a.clone();
        let off = a.positions.len() as u32;
        m.positions.extend_from_slice(&b.positions);
        m.triangles
            .extend(b.triangles.iter().map(|t| t.map(|i| i + off)));
        m
    }

    #[test]
    fn open_cylinder_has_two_loops_one_component() {
        let m = open_cylinder(12, 5);
        let loops = boundary_loops(&m);
        assert_eq!(loops.len(), 2);
        assert!(loops.iter().all(|l| l.len() == 12));
        // Outward-oriented: walking the bottom ring with k, the wall is on the left.
        assert_eq!(&loops[0][..3], &[0, 1, 2]);
        assert_eq!(loops[1][0], 48);
        let r = analyze(&m);
        assert_eq!(r.component_sizes, vec![60]);
        assert_eq!(r.boundary_loops, 2);
        assert_eq!(r.non_manifold_edges, 0);
        assert_eq!(r.degenerate_faces, 0);
        assert_eq!(r.duplicate_faces, 0);
        assert_eq!(r.unreferenced_vertices, 0);
    }

    #[test]
    fn capped_cylinder_is_closed() {
        let m = capped_cylinder(10, 4);
        assert!(boundary_loops(&m).is_empty());
        let r = analyze(&m);
        assert_eq!(r.boundary_loops, 0);
        assert_eq!(r.component_sizes, vec![42]);
        assert_eq!(r.non_manifold_edges, 0);
    }

    #[test]
    fn two_cubes_two_components_and_an_isolated_vertex() {
        let mut m = concat(&cube(0.0), &cube(5.0));
        // A third, smaller part first in vertex order, and one stray vertex.
        m.positions.push(Point3::new(9.0, 9.0, 9.0));
        let c = connected_components(&m);
        assert_eq!(c.sizes, vec![8, 8, 1]);
        assert!(c.label[..8].iter().all(|&l| l == 0));
        assert!(c.label[8..16].iter().all(|&l| l == 1));
        assert_eq!(c.label[16], 2);
        let r = analyze(&m);
        assert_eq!(r.unreferenced_vertices, 1);
        assert_eq!(r.boundary_loops, 0);
        assert_eq!(r.component_sizes.len(), 3);
    }

    #[test]
    fn larger_component_gets_label_zero() {
        let m = concat(&cube(0.0), &open_cylinder(6, 3));
        let c = connected_components(&m);
        assert_eq!(c.sizes, vec![18, 8]);
        assert_eq!(c.label[0], 1);
        assert_eq!(c.label[8], 0);
    }

    #[test]
    fn non_manifold_fan_is_counted() {
        // Three triangles on the edge (0, 1), plus a fourth on (0, 1) again.
        let positions = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.5, 1.0, 0.0),
            Point3::new(0.5, -1.0, 0.0),
            Point3::new(0.5, 0.0, 1.0),
        ];
        let m = TriMesh::from_valid(positions, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]);
        assert_eq!(non_manifold_edges(&m), vec![[0, 1]]);
        let r = analyze(&m);
        assert_eq!(r.non_manifold_edges, 1);
        // Every boundary edge is walked once and the walk ends.
        let loops = boundary_loops(&m);
        let walked: usize = loops.iter().map(|l| l.len()).sum();
        assert!(walked <= 6 + loops.len());
        assert_eq!(boundary_edges(&m).len(), 6);
    }

    #[test]
    fn pinched_boundary_terminates_deterministically() {
        // Two triangles touching at vertex 0 only (a bow tie).
        let positions = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(-1.0, 0.0, 0.0),
            Point3::new(-1.0, -1.0, 0.0),
        ];
        let m = TriMesh::from_valid(positions, vec![[0, 1, 2], [0, 3, 4]]);
        let a = boundary_loops(&m);
        let b = boundary_loops(&m);
        assert_eq!(a, b);
        let total: usize = a.iter().map(|l| l.len()).sum();
        assert_eq!(total, 6);
        assert_eq!(analyze(&m).component_sizes, vec![5]);
    }

    #[test]
    fn degenerate_and_duplicate_faces() {
        let mut m = cube(0.0);
        m.triangles.push([0, 0, 1]); // repeated index
        m.triangles.push([2, 3, 0]); // same set as [0, 2, 3]
        m.positions.push(Point3::new(2.0, 0.0, 0.0));
        m.positions.push(Point3::new(3.0, 0.0, 0.0));
        m.triangles.push([1, 8, 9]); // collinear: zero area
        let r = analyze(&m);
        assert_eq!(r.degenerate_faces, 2);
        assert_eq!(r.duplicate_faces, 1);
        // The duplicate makes the edges of [0, 2, 3] used three times.
        assert!(r.non_manifold_edges >= 1);
    }

    #[test]
    fn adjacency_is_sorted_and_unique() {
        let m = capped_cylinder(8, 3);
        let adj = vertex_adjacency(&m);
        assert_eq!(adj.offsets.len(), m.positions.len() + 1);
        for v in 0..m.positions.len() {
            let row = adj.of(v);
            assert!(row.windows(2).all(|w| w[0] < w[1]));
            assert!(!row.contains(&(v as u32)));
            for &u in row {
                assert!(adj.of(u as usize).contains(&(v as u32)));
            }
        }
        // The bottom centre touches the whole first ring.
        assert_eq!(adj.of(24), &[0, 1, 2, 3, 4, 5, 6, 7]);
    }

    #[test]
    fn large_mesh_is_fast() {
        let m = open_cylinder(316, 316); // ≈ 100k vertices, 200k triangles
        let t = std::time::Instant::now();
        let r = analyze(&m);
        let _ = vertex_adjacency(&m);
        let dt = t.elapsed();
        assert_eq!(r.boundary_loops, 2);
        assert_eq!(r.component_sizes, vec![316 * 316]);
        eprintln!("analyze + adjacency at 100k vertices: {dt:?}");
        if !cfg!(debug_assertions) {
            assert!(dt.as_millis() < 500, "too slow: {dt:?}");
        }
    }
}
