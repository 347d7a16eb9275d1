//! Welding: one surface from a mesh as exporters write it.
//!
//! Exporters split vertices wherever an attribute changes — every glTF
//! exporter at UV seams and material borders, scanners and CAD tools at
//! patch borders, STL at every corner — and dirty files repeat positions
//! and faces. Built on the file's own indices, such a mesh falls apart into
//! islands whose borders are "boundaries", sections that cross a seam never
//! close, and the pieces move apart. [`Weld::new`] merges input vertices by
//! position into the vertices of one surface, and drops the faces that then
//! repeat an index or an earlier face, so that topology (adjacency,
//! components, boundaries, geodesics, sections, regions) is built on the
//! surface, not on the file's vertex list.
//!
//! Takes a [`TriMesh`] (`#V_in` positions, `#F_in` triangles) and a
//! tolerance relative to the bounding-box diagonal; gives the welded mesh
//! (`#V_w ≤ #V_in` vertices, `#F_w ≤ #F_in` faces) and the maps both ways:
//!
//! - `welded_of[i]`: the welded vertex of input vertex `i`, `#V_in`;
//! - `representative[w]`: the input vertex whose position welded vertex `w`
//!   has — the lowest-numbered input vertex of its class, `#V_w`. Welded
//!   vertices are numbered in the order of their representatives, so a
//!   mesh with nothing to weld is its own weld, indices unchanged;
//! - `face_of[f]`: the welded face input face `f` became — itself, or the
//!   earlier face it duplicates — or `None` when it collapsed, `#F_in`.
//!
//! Which vertices merge: exactly equal positions always (−0 equals +0);
//! with a tolerance `τ > 0` also any two vertices within `τ × diagonal` of
//! each other, transitively (a chain of close vertices becomes one). The
//! default, [`DEFAULT_WELD_TOLERANCE`] = 1e-12, adds only floating-point
//! noise to exact equality. (Vertices are binned on a grid; each is compared
//! with at most 64 vertices of a cell, so welding stays linear even on a
//! crafted file that packs thousands of distinct positions within τ — they
//! still merge, through chains.)
//!
//! Which faces are dropped from the welded topology: a face with a repeated
//! welded index (*collapsed*: it has no area and no edges of its own), and a
//! face with the same three welded vertices as an earlier face, in either
//! orientation (*duplicate*). Dropped faces never cut the surface apart or
//! make an edge non-manifold; the input's faces are still all written out.
//! Faces of zero area with three distinct vertices stay: they connect the
//! surface, and the cotangent operators give them zero weight.
//!
//! Results go back to the input's order with [`Weld::expand`]: every copy of
//! a welded vertex gets exactly the same value.
//!
//! ```
//! use nalgebra::Point3;
//! use tubemorph::mesh::{weld::Weld, TriMesh};
//!
//! // Two triangles sharing an edge, exported as two islands (4 → 6 vertices),
//! // and the second triangle repeated upside down.
//! let p = |x: f64, y: f64| Point3::new(x, y, 0.0);
//! let mesh = TriMesh::new(
//!     vec![p(0., 0.), p(1., 0.), p(0., 1.), p(1., 0.), p(1., 1.), p(-0., 1.)],
//!     vec![[0, 1, 2], [3, 4, 5], [3, 5, 4]],
//! )
//! .unwrap();
//! let weld = Weld::new(&mesh, 1e-12);
//! assert_eq!(weld.welded_of, vec![0, 1, 2, 1, 3, 2]);
//! assert_eq!(weld.mesh.triangles(), &[[0, 1, 2], [1, 3, 2]]);
//! assert_eq!((weld.welded_vertices(), weld.duplicate_faces), (2, 1));
//! let moved = weld.expand(&[10.0, 11.0, 12.0, 13.0]);
//! assert_eq!(moved, vec![10.0, 11.0, 12.0, 11.0, 13.0, 12.0]);
//! ```

use super::TriMesh;
use crate::util::splitmix;
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;

/// The default weld tolerance, relative to the bounding-box diagonal: exact
/// equality plus floating-point noise.
pub const DEFAULT_WELD_TOLERANCE: f64 = 1e-12;

/// The largest weld tolerance accepted (relative to the diagonal). Beyond a
/// percent of the diagonal welding would collapse the tube itself.
pub const MAX_WELD_TOLERANCE: f64 = 1e-2;

/// A rep is compared with at most this many members of each grid cell.
const DENSE_CELL: usize = 64;

/// Check a weld tolerance given by a user: a number from 0 to
/// [`MAX_WELD_TOLERANCE`]. Returns it, or a message naming the value.
///
/// # Errors
/// The message, for a negative, non-finite or too large value.
pub fn check_tolerance(tolerance: f64) -> Result<f64, String> {
    if tolerance.is_finite() && (0.0..=MAX_WELD_TOLERANCE).contains(&tolerance) {
        Ok(tolerance)
    } else {
        Err(format!(
            "the weld tolerance must be a number from 0 to {MAX_WELD_TOLERANCE:e} (relative to the \
             bounding-box diagonal), got {tolerance}"
        ))
    }
}

/// A mesh welded by position, with the maps between its vertices and the input's.
#[derive(Clone, Debug)]
pub struct Weld {
    /// The input mesh, as given.
    pub input: TriMesh,
    /// Welded vertex of each input vertex, `#V_in`.
    pub welded_of: Vec<u32>,
    /// For each welded vertex, the input vertex whose position it has (the
    /// lowest-numbered of its class), `#V_w`, increasing.
    pub representative: Vec<u32>,
    /// The welded surface: the representatives' positions (`#V_w`) and the
    /// input's faces on welded vertices, collapsed and duplicate faces left
    /// out (`#F_w`), in input order.
    pub mesh: TriMesh,
    /// The welded face each input face became (itself, or the earlier face it
    /// duplicates), `None` for a collapsed face, `#F_in`.
    pub face_of: Vec<Option<u32>>,
    /// Input faces with the same welded vertices as an earlier face (either orientation).
    pub duplicate_faces: usize,
    /// Input faces with a repeated welded index.
    pub collapsed_faces: usize,
    /// The tolerance, relative to the bounding-box diagonal.
    pub tolerance: f64,
    /// The tolerance as a distance (tolerance × diagonal).
    pub distance: f64,
}

impl Weld {
    /// Weld `mesh` by position, merging vertices within `tolerance` × its
    /// bounding-box diagonal (see the module docs).
    ///
    /// # Panics
    /// If `tolerance` fails [`check_tolerance`], or a triangle refers to a
    /// vertex outside `mesh.positions` (caller bugs: settings and loaders
    /// check both).
    #[track_caller]
    pub fn new(mesh: &TriMesh, tolerance: f64) -> Weld {
        if let Err(e) = check_tolerance(tolerance) {
            panic!("{e}");
        }
        let distance = tolerance * mesh.diagonal();
        let welded_of = classes(&mesh.positions, distance);
        let mut weld = Weld::from_classes(mesh.clone(), welded_of);
        weld.tolerance = tolerance;
        weld.distance = distance;
        weld
    }

    /// A weld with the given classes: `welded_of[i]` (`#V_in`) names the
    /// welded vertex of input vertex `i`; welded vertices must be numbered
    /// in the order of their first input vertex (0, then at most one more
    /// than any earlier number). Positions of the welded mesh are the
    /// first input vertex's of each class. The tolerance is reported as 0.
    ///
    /// # Panics
    /// If `welded_of` has the wrong length or numbering, or a triangle
    /// refers to a vertex outside `input.positions` (caller bugs).
    #[track_caller]
    pub fn from_classes(input: TriMesh, welded_of: Vec<u32>) -> Weld {
        assert_eq!(
            welded_of.len(),
            input.positions.len(),
            "one class per input vertex"
        );
        let mut representative: Vec<u32> = Vec::new();
        for (i, &w) in welded_of.iter().enumerate() {
            if w as usize == representative.len() {
                representative.push(i as u32);
            } else {
                assert!(
                    (w as usize) < representative.len(),
                    "welded vertices must be numbered in order of first appearance"
                );
            }
        }
        let n_in = input.positions.len();
        assert!(
            input
                .triangles
                .iter()
                .all(|t| t.iter().all(|&i| (i as usize) < n_in)),
            "a triangle refers to a vertex outside the {n_in} positions"
        );
        let (triangles, face_of, duplicate_faces, collapsed_faces) =
            clean_faces(&input.triangles, &welded_of);
        let positions = representative
            .iter()
            .map(|&i| input.positions[i as usize])
            .collect();
        Weld {
            welded_of,
            representative,
            mesh: TriMesh::from_valid(positions, triangles),
            face_of,
            duplicate_faces,
            collapsed_faces,
            input,
            tolerance: 0.0,
            distance: 0.0,
        }
    }

    /// The weld of a mesh with nothing merged or dropped (the identity).
    pub fn identity(mesh: &TriMesh) -> Weld {
        let n = mesh.positions.len() as u32;
        Weld::from_classes(mesh.clone(), (0..n).collect())
    }

    /// Input vertices merged into others: `#V_in − #V_w`.
    pub fn welded_vertices(&self) -> usize {
        self.input.positions.len() - self.mesh.positions.len()
    }

    /// Input faces left out of the welded topology (duplicate or collapsed).
    pub fn dropped_faces(&self) -> usize {
        self.duplicate_faces + self.collapsed_faces
    }

    /// Whether welding changed nothing (same vertices, same faces).
    pub fn is_identity(&self) -> bool {
        self.welded_vertices() == 0 && self.dropped_faces() == 0
    }

    /// Per-welded-vertex values (`#V_w`) in the input's order (`#V_in`):
    /// every copy of a welded vertex gets the same value.
    ///
    /// # Panics
    /// If `welded.len() != #V_w`.
    #[track_caller]
    pub fn expand<T: Copy>(&self, welded: &[T]) -> Vec<T> {
        assert_eq!(
            welded.len(),
            self.representative.len(),
            "one value per welded vertex"
        );
        self.welded_of.iter().map(|&w| welded[w as usize]).collect()
    }

    /// [`Weld::expand`] taking the values by value: without merged vertices
    /// (the numbering is then the identity) they are returned as they are.
    ///
    /// # Panics
    /// If `welded.len() != #V_w`.
    #[track_caller]
    pub fn expand_owned<T: Copy>(&self, welded: Vec<T>) -> Vec<T> {
        if self.welded_vertices() == 0 {
            assert_eq!(
                welded.len(),
                self.representative.len(),
                "one value per welded vertex"
            );
            welded
        } else {
            self.expand(&welded)
        }
    }

    /// Per-input-vertex values (`#V_in`) on the welded vertices (`#V_w`):
    /// each welded vertex takes its representative's value.
    ///
    /// # Panics
    /// If `input.len() != #V_in`.
    #[track_caller]
    pub fn compress<T: Copy>(&self, input: &[T]) -> Vec<T> {
        assert_eq!(
            input.len(),
            self.welded_of.len(),
            "one value per input vertex"
        );
        self.representative
            .iter()
            .map(|&i| input[i as usize])
            .collect()
    }

    /// Unit vertex normals of `positions` (`#V_in`, copies of a welded
    /// vertex at the same place) in the input's order: area-weighted over
    /// the welded surface, so both sides of a seam get the same normal.
    /// Vertices of no welded face get zero.
    ///
    /// # Panics
    /// If `positions.len() != #V_in`.
    #[track_caller]
    pub fn normals(&self, positions: &[Point3<f64>]) -> Vec<Vector3<f64>> {
        let welded = self.compress(positions);
        self.expand(&super::vertex_normals(&welded, &self.mesh.triangles))
    }
}

/// Welded faces of `triangles` under `welded_of`: the kept faces in input
/// order, each input face's welded face, and the numbers of duplicate and
/// collapsed faces. Duplicates are found with a counting sort on each face's
/// smallest welded vertex and small sorts per vertex (no hashing).
fn clean_faces(
    triangles: &[[u32; 3]],
    welded_of: &[u32],
) -> (Vec<[u32; 3]>, Vec<Option<u32>>, usize, usize) {
    let welded: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| t.map(|i| welded_of[i as usize]))
        .collect();
    let n = welded_of
        .iter()
        .copied()
        .max()
        .map_or(0, |m| m as usize + 1);
    let proper = |w: &[u32; 3]| w[0] != w[1] && w[1] != w[2] && w[0] != w[2];
    let sorted = |w: &[u32; 3]| {
        let mut k = *w;
        k.sort_unstable();
        k
    };
    // Bucket the proper faces by their smallest vertex.
    let mut offsets = vec![0usize; n + 1];
    for w in welded.iter().filter(|w| proper(w)) {
        offsets[sorted(w)[0] as usize + 1] += 1;
    }
    for v in 0..n {
        offsets[v + 1] += offsets[v];
    }
    let mut cursor = offsets.clone();
    let mut entries = vec![(0u64, 0u32); offsets[n]];
    for (f, w) in welded.iter().enumerate() {
        if proper(w) {
            let k = sorted(w);
            entries[cursor[k[0] as usize]] = (((k[1] as u64) << 32) | k[2] as u64, f as u32);
            cursor[k[0] as usize] += 1;
        }
    }
    // The first face with each face's vertices.
    let mut first: Vec<u32> = (0..triangles.len() as u32).collect();
    for v in 0..n {
        let row = &mut entries[offsets[v]..offsets[v + 1]];
        if row.len() > 1 {
            row.sort_unstable();
            for i in 1..row.len() {
                if row[i].0 == row[i - 1].0 {
                    first[row[i].1 as usize] = first[row[i - 1].1 as usize];
                }
            }
        }
    }
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    let mut kept_index = vec![u32::MAX; triangles.len()];
    let mut face_of = Vec::with_capacity(triangles.len());
    let (mut duplicates, mut collapsed) = (0, 0);
    for (f, w) in welded.iter().enumerate() {
        if !proper(w) {
            collapsed += 1;
            face_of.push(None);
        } else if first[f] as usize == f {
            kept_index[f] = kept.len() as u32;
            face_of.push(Some(kept.len() as u32));
            kept.push(*w);
        } else {
            duplicates += 1;
            face_of.push(Some(kept_index[first[f] as usize]));
        }
    }
    (kept, face_of, duplicates, collapsed)
}

/// The bit pattern of a coordinate with −0 and +0 made equal.
fn key_bits(p: &Point3<f64>) -> [u64; 3] {
    [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits())
}

/// Class of each position (numbered by first appearance): exact equality,
/// and with `distance > 0` also closeness, transitively.
fn classes(positions: &[Point3<f64>], distance: f64) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..positions.len() as u32).collect();
    let exact_rep: Vec<u32> = if distance > 0.0 && positions.len() > 1 {
        // The grid finds exact copies too (distance 0).
        merge_close(positions, distance, &mut parent);
        (0..positions.len() as u32).collect()
    } else {
        // Exact only: the first index of each position.
        let mut index_of: HashMap<[u64; 3], u32, BitsHasher> =
            HashMap::with_capacity_and_hasher(positions.len(), BitsHasher::default());
        positions
            .iter()
            .enumerate()
            .map(|(i, p)| *index_of.entry(key_bits(p)).or_insert(i as u32))
            .collect()
    };
    // Renumber by first appearance.
    let mut id = vec![u32::MAX; positions.len()];
    let mut next = 0u32;
    (0..positions.len())
        .map(|i| {
            let root = find(&mut parent, exact_rep[i]) as usize;
            if id[root] == u32::MAX {
                id[root] = next;
                next += 1;
            }
            id[root]
        })
        .collect()
}

/// Union the positions that lie within `distance` of each other. They are
/// binned on a grid of cells much larger than `distance` (a millionth of
/// their bounding box, at least 4 × `distance`): each member of a cell is
/// compared with the cell's first [`DENSE_CELL`] members, and a position
/// within `distance` of a cell face with the first [`DENSE_CELL`] members of
/// the neighbouring cells, so welding stays linear.
fn merge_close(positions: &[Point3<f64>], distance: f64, parent: &mut [u32]) {
    let (lo, hi) = positions.iter().fold(
        (
            Point3::from(Vector3::repeat(f64::INFINITY)),
            Point3::from(Vector3::repeat(f64::NEG_INFINITY)),
        ),
        |(a, b), p| (a.inf(p), b.sup(p)),
    );
    let h = (4.0 * distance).max(1e-6 * (hi - lo).norm());
    let cell_of = |p: &Point3<f64>| -> ([i64; 3], [f64; 3]) {
        let q = (p - lo) / h;
        let f = [q.x.floor(), q.y.floor(), q.z.floor()];
        // `as` saturates; non-finite input (never from a loader) lands in cell 0.
        (
            [f[0] as i64, f[1] as i64, f[2] as i64],
            [q.x - f[0], q.y - f[1], q.z - f[2]],
        )
    };
    // Each cell's members as a linked list: the cell's head (and count), and
    // the next member of each position (no allocation per cell).
    let mut cells: HashMap<[i64; 3], (u32, u32), BitsHasher> =
        HashMap::with_capacity_and_hasher(positions.len(), BitsHasher::default());
    let mut next = vec![u32::MAX; positions.len()];
    for (r, p) in positions.iter().enumerate().rev() {
        let e = cells.entry(cell_of(p).0).or_insert((u32::MAX, 0));
        next[r] = e.0;
        *e = (r as u32, e.1 + 1);
    }
    let all_members = |head: u32| {
        std::iter::successors((head != u32::MAX).then_some(head), |&m| {
            let n = next[m as usize];
            (n != u32::MAX).then_some(n)
        })
    };
    let members = |head: u32| all_members(head).take(DENSE_CELL);
    let close = |a: u32, b: u32| (positions[a as usize] - positions[b as usize]).norm() <= distance;
    // Within cells: every member against the cell's first members.
    for &(head, count) in cells.values() {
        if count > 1 {
            for (k, a) in all_members(head).enumerate().skip(1) {
                for b in members(head).take(k) {
                    if close(a, b) {
                        union(parent, a, b);
                    }
                }
            }
        }
    }
    // Across cell faces, for positions near one.
    let near = distance / h;
    for (r, p) in positions.iter().enumerate() {
        let (cell, frac) = cell_of(p);
        let range = |k: usize| -> (i64, i64) {
            (
                if frac[k] <= near { -1 } else { 0 },
                if 1.0 - frac[k] <= near { 1 } else { 0 },
            )
        };
        let (rx, ry, rz) = (range(0), range(1), range(2));
        if rx == (0, 0) && ry == (0, 0) && rz == (0, 0) {
            continue;
        }
        for dx in rx.0..=rx.1 {
            for dy in ry.0..=ry.1 {
                for dz in rz.0..=rz.1 {
                    if (dx, dy, dz) == (0, 0, 0) {
                        continue;
                    }
                    let key = [cell[0] + dx, cell[1] + dy, cell[2] + dz];
                    if let Some(&(head, _)) = cells.get(&key) {
                        for q in members(head) {
                            if close(r as u32, q) {
                                union(parent, r as u32, q);
                            }
                        }
                    }
                }
            }
        }
    }
}

fn find(parent: &mut [u32], mut v: u32) -> u32 {
    while parent[v as usize] != v {
        let p = parent[v as usize];
        parent[v as usize] = parent[p as usize];
        v = parent[v as usize];
    }
    v
}

/// Union by smaller index, so a class's root is its first vertex.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (keep, join) = (ra.min(rb), ra.max(rb));
        parent[join as usize] = keep;
    }
}

/// A fast hasher for coordinate bit patterns and index triples (SipHash, the
/// default, dominates welding). Mixes with the 64-bit finalizer of
/// SplitMix64, so clustered coordinates still spread over the table.
#[derive(Clone, Copy, Default)]
pub(crate) struct BitsHasher(u64);

impl std::hash::BuildHasher for BitsHasher {
    type Hasher = BitsHasher;
    fn build_hasher(&self) -> BitsHasher {
        BitsHasher(splitmix::GAMMA)
    }
}

impl std::hash::Hasher for BitsHasher {
    fn finish(&self) -> u64 {
        splitmix::mix(self.0)
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(4);
        for c in &mut chunks {
            self.write_u32(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        }
        for &b in chunks.remainder() {
            self.write_u32(b as u32);
        }
    }
    fn write_u32(&mut self, x: u32) {
        self.0 = (self.0.rotate_left(23) ^ x as u64).wrapping_mul(splitmix::GAMMA);
    }
    fn write_u64(&mut self, x: u64) {
        self.write_u32(x as u32);
        self.write_u32((x >> 32) as u32);
    }
    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn exact_weld_keeps_first_appearance_order_and_signed_zero_is_one() {
        let mesh = TriMesh::from_valid(
            vec![p(0., 0., 0.), p(1., 0., 0.), p(-0., 0., -0.), p(0., 1., 0.)],
            vec![[0, 1, 3], [2, 1, 3]],
        );
        let w = Weld::new(&mesh, 0.0);
        assert_eq!(w.welded_of, vec![0, 1, 0, 2]);
        assert_eq!(w.representative, vec![0, 1, 3]);
        assert_eq!(w.mesh.triangles, vec![[0, 1, 2]]);
        assert_eq!(w.face_of, vec![Some(0), Some(0)]);
        assert_eq!((w.duplicate_faces, w.collapsed_faces), (1, 0));
    }

    #[test]
    fn nothing_to_weld_is_the_identity() {
        let mesh = crate::mesh::procedural::straight_tube(1.0, 4.0, 12, 10, true);
        let w = Weld::new(&mesh, DEFAULT_WELD_TOLERANCE);
        assert!(w.is_identity());
        assert_eq!(w.mesh, mesh);
        assert_eq!(
            w.welded_of,
            (0..mesh.positions.len() as u32).collect::<Vec<_>>()
        );
    }

    #[test]
    fn tolerance_merges_close_vertices_transitively_and_only_those() {
        let d = 1e-3; // diagonal of the box below is about 10
        let mesh = TriMesh::from_valid(
            vec![
                p(0., 0., 0.),
                p(10., 0., 0.),
                p(0., 0., 0.) + Vector3::repeat(0.4e-3 * d),
                p(0., 0., 0.) + Vector3::repeat(0.8e-3 * d), // close to 2, not to 0
                p(0., 1., 0.),
                p(0., 1.0 + 3e-3 * d, 0.), // too far from 4 at τ = 1e-3 relative
            ],
            vec![[0, 1, 4], [2, 1, 5], [3, 4, 1]],
        );
        let diag = mesh.diagonal();
        // Merge within 1e-6 (absolute): 0–2 and 2–3 are 6.9e-7 apart, 0–3 and 4–5 more.
        let w = Weld::new(&mesh, 1e-6 / diag);
        assert_eq!(w.welded_of, vec![0, 1, 0, 0, 2, 3]);
        assert_eq!(w.mesh.triangles, vec![[0, 1, 2], [0, 1, 3]]);
        assert_eq!(w.duplicate_faces, 1, "[3, 4, 1] repeats [0, 1, 4] reversed");
        // Exact only: nothing merges.
        assert!(Weld::new(&mesh, 0.0).welded_vertices() == 0);
    }

    #[test]
    fn collapsed_faces_are_dropped_and_counted() {
        let mesh = TriMesh::from_valid(
            vec![p(0., 0., 0.), p(1., 0., 0.), p(1., 0., 0.), p(0., 1., 0.)],
            vec![[0, 1, 2], [0, 1, 3], [0, 3, 3]],
        );
        let w = Weld::new(&mesh, 0.0);
        assert_eq!(w.face_of, vec![None, Some(0), None]);
        assert_eq!(w.collapsed_faces, 2);
        assert_eq!(w.dropped_faces(), 2);
    }

    #[test]
    fn dense_clusters_stay_linear_and_merge() {
        // 5000 distinct positions within a few tolerances of one point.
        let mut positions: Vec<Point3<f64>> = (0..5000)
            .map(|i| p(1.0 + i as f64 * 1e-16, 1.0, 1.0))
            .collect();
        positions.push(p(0., 0., 0.));
        positions.push(p(2., 2., 2.));
        let mesh = TriMesh::from_valid(positions, vec![[0, 5000, 5001]]);
        let w = Weld::new(&mesh, 1e-12);
        assert_eq!(w.mesh.positions.len(), 3);
    }

    #[test]
    fn normals_are_shared_across_a_seam() {
        // A folded strip whose middle column is split: normals of the copies
        // average both sides.
        let mesh = TriMesh::from_valid(
            vec![
                p(0., 0., 0.),
                p(1., 0., 1.),
                p(0., 1., 0.),
                p(1., 1., 1.),
                p(1., 0., 1.),
                p(1., 1., 1.),
                p(2., 0., 0.),
                p(2., 1., 0.),
            ],
            vec![[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5]],
        );
        let w = Weld::new(&mesh, 0.0);
        let n = w.normals(&mesh.positions);
        assert_eq!(n[1], n[4]);
        assert_eq!(n[3], n[5]);
        // One face on the left of the seam vertex, two on the right.
        assert!((n[1] - Vector3::new(1.0, 0.0, 3.0).normalize()).norm() < 1e-12);
        // Without the weld, the copies would keep each side's normal.
        let split = crate::mesh::vertex_normals(&mesh.positions, &mesh.triangles);
        assert!((split[1] - split[4]).norm() > 1.0);
    }

    #[test]
    fn bad_tolerances_are_refused() {
        for t in [-1e-9, f64::NAN, f64::INFINITY, 0.5] {
            assert!(check_tolerance(t).unwrap_err().contains("weld tolerance"));
        }
        assert_eq!(check_tolerance(0.0), Ok(0.0));
    }
}
