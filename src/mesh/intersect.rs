//! Self-intersection audit: which triangles of a mesh pass through other
//! triangles of the same mesh.
//!
//! Takes positions (f64, `#V`) and triangles (`u32` indices, `#F`) and gives
//! one flag per face. Used on the rest mesh and on every deformed frame: the
//! paper's guarantee is that a deformation obeying the relative curvature
//! condition adds no self-intersection, and
//! [`new_self_intersecting_faces`] counts what a frame added.
//!
//! Broad phase: a uniform grid over the face bounding boxes (cells about
//! the size of a typical face; every face listed in each cell its box
//! overlaps, the lists sorted by cell, pairs of a cell tested once, in the
//! cell holding the lower corner of their boxes' overlap), cells in parallel
//! (rayon). It costs a sort of the faces, about linear in their number.
//! Narrow phase, with margins so
//! that touching, rounding and rigid motions never count:
//! - faces that share an edge intersect only when folded back onto each
//!   other (unit normals' dot below −0.99);
//! - any other pair intersects when an edge of one crosses the other's
//!   plane at an angle (sine above 1e-6) and hits its interior by more than
//!   1e-7 in barycentric terms. Faces sharing one vertex are tested too: an
//!   edge through the shared corner can only touch there, but the opposite
//!   edge can pierce the other face.
//!
//! Corners at exactly the same position count as one (a seam's copies, a
//! slit's two lips), so faces meeting there are neighbours, not crossings.
//! The margins are relative, so the result does not change when the mesh is
//! scaled or moved; coplanar overlaps (duplicated faces) are not crossings.
//! This is the count an independent audit makes (it agrees with MeshLab's
//! per-face test on real folds and, unlike it, stays at 0 on rotated copies
//! of clean marching-cubes meshes). Degenerate faces (zero area within
//! rounding) are never marked. The result is a set of flags, independent of
//! the number of threads.

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// For each face, whether it crosses another face of the mesh (`#F` flags,
/// in face order; the rule is in the module doc).
///
/// `positions`: `#V`; `triangles`: `#F`, indices into `positions`.
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (a caller bug).
///
/// ```
/// use nalgebra::Point3;
/// use tubemorph::mesh::intersect::self_intersecting_faces;
/// // Two triangles crossing like a plus sign, seen edge on.
/// let p = [
///     Point3::new(-1.0, 0.0, -1.0), Point3::new(1.0, 0.0, -1.0), Point3::new(0.0, 0.0, 1.0),
///     Point3::new(0.1, -1.0, -0.9), Point3::new(0.2, 1.0, -1.1), Point3::new(-0.1, 0.05, 0.5),
/// ];
/// assert_eq!(self_intersecting_faces(&p, &[[0, 1, 2], [3, 4, 5]]), vec![true, true]);
/// ```
#[track_caller]
pub fn self_intersecting_faces(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut marked = vec![false; triangles.len()];
    for (f, g) in intersecting_pairs(positions, triangles) {
        marked[f as usize] = true;
        marked[g as usize] = true;
    }
    marked
}

/// Number of faces [`self_intersecting_faces`] marks.
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (a caller bug).
#[track_caller]
pub fn count_self_intersecting_faces(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> usize {
    self_intersecting_faces(positions, triangles)
        .iter()
        .filter(|&&m| m)
        .count()
}

/// Number of faces that self-intersect in `deformed` but did not in `rest`
/// (same `triangles`, same vertex order). To audit many frames, compute the
/// rest flags once and use [`new_self_intersecting_faces_from`].
///
/// # Panics
/// If `rest` and `deformed` differ in length or a triangle refers to a
/// vertex outside them (caller bugs).
#[track_caller]
pub fn new_self_intersecting_faces(
    rest: &[Point3<f64>],
    deformed: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> usize {
    assert_eq!(
        rest.len(),
        deformed.len(),
        "rest and deformed vertex counts differ"
    );
    let before = self_intersecting_faces(rest, triangles);
    new_self_intersecting_faces_from(&before, deformed, triangles)
}

/// Like [`new_self_intersecting_faces`], with the rest mesh's flags
/// (from [`self_intersecting_faces`]) already computed.
///
/// # Panics
/// If `rest_flags.len() != triangles.len()` or a triangle refers to a vertex
/// outside `deformed` (caller bugs).
#[track_caller]
pub fn new_self_intersecting_faces_from(
    rest_flags: &[bool],
    deformed: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> usize {
    assert_eq!(rest_flags.len(), triangles.len(), "one rest flag per face");
    self_intersecting_faces(deformed, triangles)
        .iter()
        .zip(rest_flags)
        .filter(|(&now, &before)| now && !before)
        .count()
}

/// One face prepared for the narrow phase.
#[derive(Clone, Copy)]
struct Face {
    p: [Vector3<f64>; 3],
    /// Unit normal, or zero for a degenerate face.
    n: Vector3<f64>,
}

/// Every intersecting pair of faces, `(f, g)` with `f < g`, sorted (see the module doc for the rule).
#[track_caller]
pub fn intersecting_pairs(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    if let Some((f, t)) = triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&i| i as usize >= positions.len()))
    {
        panic!(
            "triangle {f} {t:?} refers to a vertex outside the {} positions",
            positions.len()
        );
    }
    if triangles.len() < 2 {
        return Vec::new();
    }
    let diag = diagonal(positions);
    if !(diag > 0.0 && diag.is_finite()) {
        return Vec::new();
    }
    // Degenerate if twice the area is below this (relative to the mesh size).
    let area_floor = 1e-26 * diag * diag;
    let faces: Vec<Face> = triangles
        .par_iter()
        .map(|t| {
            let p = t.map(|i| positions[i as usize].coords);
            let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let len = n.norm();
            let n = if len > area_floor && len.is_finite() {
                n / len
            } else {
                Vector3::zeros()
            };
            Face { p, n }
        })
        .collect();
    // Corners at the same position are the same corner (seam copies, the
    // two lips of a slit): faces meeting there share it.
    let same = same_position_classes(positions);
    let welded: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| t.map(|v| same[v as usize]))
        .collect();
    let triangles = &welded[..];
    let flat = flat_stars(positions.len(), triangles, &faces);
    let boxes: Vec<(Vector3<f64>, Vector3<f64>)> = faces
        .iter()
        .map(|f| {
            (
                f.p[0].inf(&f.p[1]).inf(&f.p[2]),
                f.p[0].sup(&f.p[1]).sup(&f.p[2]),
            )
        })
        .collect();
    // Cells twice the size of a typical face (the median of the boxes' largest side).
    let mut sizes: Vec<f64> = boxes.iter().map(|(lo, hi)| (hi - lo).max()).collect();
    let mid = sizes.len() / 2;
    sizes.select_nth_unstable_by(mid, f64::total_cmp);
    let cell = (2.0 * sizes[mid]).max(1e-9 * diag);
    let origin = boxes
        .iter()
        .fold(Vector3::repeat(f64::INFINITY), |a, (lo, _)| a.inf(lo));
    let coord = |x: f64, o: f64| ((x - o) / cell).floor() as i64;
    let key = |c: [i64; 3]| -> u64 {
        // 21 bits a coordinate (the grid is clamped to 2²¹ cells a side).
        let m = (1u64 << 21) - 1;
        ((c[0] as u64 & m) << 42) | ((c[1] as u64 & m) << 21) | (c[2] as u64 & m)
    };
    let cell_range = |(lo, hi): &(Vector3<f64>, Vector3<f64>)| -> ([i64; 3], [i64; 3]) {
        let a = [0, 1, 2].map(|k| coord(lo[k], origin[k]).clamp(0, (1 << 21) - 1));
        let b = [0, 1, 2].map(|k| coord(hi[k], origin[k]).clamp(0, (1 << 21) - 1));
        (a, b)
    };
    // Each face's cell range; faces whose box spans more than 4 cells a side
    // are few (slivers, caps) and are tested on their own below.
    let ranges: Vec<([i64; 3], [i64; 3])> = boxes.par_iter().map(cell_range).collect();
    let is_large = |f: usize| (0..3).any(|k| ranges[f].1[k] - ranges[f].0[k] >= 4);
    let large: Vec<u32> = (0..faces.len())
        .filter(|&f| faces[f].n != Vector3::zeros() && is_large(f))
        .map(|f| f as u32)
        .collect();
    let mut entries: Vec<(u64, u32)> = (0..faces.len())
        .into_par_iter()
        .filter(|&f| faces[f].n != Vector3::zeros() && !is_large(f))
        .flat_map_iter(|f| {
            let (a, z) = ranges[f];
            (a[0]..=z[0]).flat_map(move |x| {
                (a[1]..=z[1])
                    .flat_map(move |y| (a[2]..=z[2]).map(move |w| (key([x, y, w]), f as u32)))
            })
        })
        .collect();
    entries.par_sort_unstable();
    // Cell groups: start offsets of runs of equal keys.
    let mut starts: Vec<usize> = Vec::new();
    for i in 0..entries.len() {
        if i == 0 || entries[i].0 != entries[i - 1].0 {
            starts.push(i);
        }
    }
    starts.push(entries.len());
    let overlap = |f: usize, g: usize| -> bool {
        let (a, b) = (&boxes[f], &boxes[g]);
        (0..3).all(|k| a.0[k] <= b.1[k] && b.0[k] <= a.1[k])
    };
    let test = |f: usize, g: usize| -> bool {
        let (tf, tg) = (triangles[f], triangles[g]);
        let mut shared = 0;
        let mut in_flat_star = false;
        for v in tf {
            if tg.contains(&v) {
                shared += 1;
                in_flat_star |= flat[v as usize];
            }
        }
        if in_flat_star {
            // Both faces lie in a flat star: they meet only along their shared corner or edge.
            return false;
        }
        match shared {
            0 | 1 => faces_cross(&faces[f], &faces[g]),
            2 => faces[f].n.dot(&faces[g].n) < FOLDED_BACK,
            _ => false, // the same three vertices: a duplicated face
        }
    };
    let mut pairs: Vec<(u32, u32)> = (0..starts.len() - 1)
        .into_par_iter()
        .flat_map_iter(|c| {
            let group = &entries[starts[c]..starts[c + 1]];
            let here = group[0].0;
            let mut hits = Vec::new();
            for (i, &(_, f)) in group.iter().enumerate() {
                for &(_, g) in &group[i + 1..] {
                    let (f, g) = (f.min(g) as usize, f.max(g) as usize);
                    // Test the pair once: in the cell of its boxes' overlap's lower corner.
                    let (af, ag) = (ranges[f].0, ranges[g].0);
                    if key([af[0].max(ag[0]), af[1].max(ag[1]), af[2].max(ag[2])]) != here {
                        continue;
                    }
                    if !overlap(f, g) {
                        continue;
                    }
                    if test(f, g) {
                        hits.push((f as u32, g as u32));
                    }
                }
            }
            hits
        })
        .collect();
    // Large faces: against the faces listed in the cells they span (or every
    // face, if they span too many cells), and against each other.
    let listed_in = |k: u64| -> &[(u64, u32)] {
        let lo = entries.partition_point(|e| e.0 < k);
        let hi = entries.partition_point(|e| e.0 <= k);
        &entries[lo..hi]
    };
    let large_hits: Vec<(u32, u32)> = large
        .par_iter()
        .flat_map_iter(|&f| {
            let f = f as usize;
            let (a, z) = cell_range(&boxes[f]);
            let cells: i64 = (0..3).map(|k| z[k] - a[k] + 1).product();
            let faces = &faces;
            let hits = |near: &mut dyn Iterator<Item = usize>| -> Vec<(u32, u32)> {
                near.filter(|&g| g != f && faces[g].n != Vector3::zeros() && overlap(f, g))
                    .filter(|&g| test(f.min(g), f.max(g)))
                    .map(|g| (f.min(g) as u32, f.max(g) as u32))
                    .collect()
            };
            // A cell costs two binary searches (~40 steps), a face one box
            // test: a face spanning more cells than a fiftieth of the faces
            // (cap fans, long slivers) is tested against every face's box —
            // the same candidates, since a box overlapping its box shares a
            // cell with it or is large.
            if cells > (faces.len() as i64 / 50).max(64) {
                return hits(&mut (0..faces.len()));
            }
            let mut near: Vec<usize> = Vec::new();
            for x in a[0]..=z[0] {
                for y in a[1]..=z[1] {
                    for w in a[2]..=z[2] {
                        near.extend(listed_in(key([x, y, w])).iter().map(|e| e.1 as usize));
                    }
                }
            }
            near.extend(large.iter().map(|&g| g as usize));
            near.sort_unstable();
            near.dedup();
            hits(&mut near.into_iter())
        })
        .collect();
    pairs.extend(large_hits);
    pairs.par_sort_unstable();
    pairs.dedup();
    pairs
}

fn diagonal(positions: &[Point3<f64>]) -> f64 {
    let Some(first) = positions.first() else {
        return 0.0;
    };
    let (lo, hi) = positions
        .iter()
        .fold((*first, *first), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    (hi - lo).norm()
}

/// For each vertex, the first vertex at exactly its position (−0 = +0).
fn same_position_classes(positions: &[Point3<f64>]) -> Vec<u32> {
    let key = |p: &Point3<f64>| p.coords.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
    let mut first: std::collections::HashMap<[u64; 3], u32> =
        std::collections::HashMap::with_capacity(positions.len());
    positions
        .iter()
        .enumerate()
        .map(|(v, p)| {
            let k = key(p);
            *first.entry([k[0], k[1], k[2]]).or_insert(v as u32)
        })
        .collect()
}

/// For each vertex, whether its star (the faces around it) is flat enough
/// that no two of its faces can cross: every face normal within 75° of the
/// star's mean normal (so no two are folded back), and the faces' corner
/// angles at the vertex, projected on the plane of that normal, winding
/// once around it with one orientation (the star is a simple fan over that
/// plane: its faces meet only at their shared corner and edges). Vertices
/// on a boundary or a non-manifold edge, and faces with zero area, make the
/// star not flat (their pairs are tested exactly).
fn flat_stars(n_vertices: usize, triangles: &[[u32; 3]], faces: &[Face]) -> Vec<bool> {
    let mut incident: Vec<u32> = vec![0; n_vertices + 1];
    for t in triangles {
        for &v in t {
            incident[v as usize + 1] += 1;
        }
    }
    for i in 0..n_vertices {
        incident[i + 1] += incident[i];
    }
    let mut fill = incident.clone();
    let mut star: Vec<u32> = vec![0; incident[n_vertices] as usize];
    for (f, t) in triangles.iter().enumerate() {
        for &v in t {
            star[fill[v as usize] as usize] = f as u32;
            fill[v as usize] += 1;
        }
    }
    (0..n_vertices)
        .into_par_iter()
        .map(|v| {
            let faces_here = &star[incident[v] as usize..incident[v + 1] as usize];
            if faces_here.len() < 3 {
                return false;
            }
            let mut mean = Vector3::zeros();
            for &f in faces_here {
                let n = faces[f as usize].n;
                if n == Vector3::zeros() {
                    return false;
                }
                mean += n;
            }
            let Some(mean) = mean.try_normalize(1e-12) else {
                return false;
            };
            let (u, w) = {
                let a = if mean.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                };
                let u = (a - mean * mean.dot(&a)).normalize();
                (u, mean.cross(&u))
            };
            // Each face's turn at v in the plane, from its edge to b to its edge to c.
            let mut total = 0.0;
            let mut ends = [0u32; 64];
            if faces_here.len() > 64 {
                return false;
            }
            for (slot, &f) in faces_here.iter().enumerate() {
                let face = faces[f as usize];
                if face.n.dot(&mean) < 0.26 {
                    return false;
                }
                let t = triangles[f as usize];
                let k = t.iter().position(|&x| x as usize == v).unwrap_or(0);
                let p = face.p[k];
                let (eb, ec) = (face.p[(k + 1) % 3] - p, face.p[(k + 2) % 3] - p);
                let (bx, by) = (eb.dot(&u), eb.dot(&w));
                let (cx, cy) = (ec.dot(&u), ec.dot(&w));
                let turn = (bx * cy - by * cx).atan2(bx * cx + by * cy);
                if turn <= 0.0 {
                    return false; // this face is flipped against the others in the plane
                }
                total += turn;
                ends[slot] = t[(k + 1) % 3];
            }
            // A closed manifold fan: each face's far edge (to c) is the next one's near edge (to b).
            let m = faces_here.len();
            let closed = faces_here.iter().all(|&f| {
                let t = triangles[f as usize];
                let k = t.iter().position(|&x| x as usize == v).unwrap_or(0);
                let c = t[(k + 2) % 3];
                ends[..m].iter().filter(|&&b| b == c).count() == 1
            }) && {
                let mut sorted = ends;
                sorted[..m].sort_unstable();
                sorted[..m].windows(2).all(|p| p[0] != p[1])
            };
            closed && (total - std::f64::consts::TAU).abs() < 1e-6
        })
        .collect()
}

/// Normals of faces sharing an edge whose dot is below this are folded back onto each other.
const FOLDED_BACK: f64 = -0.99;
/// An edge crossing a plane must meet it at an angle whose sine exceeds this.
const MIN_SINE: f64 = 1e-6;
/// A crossing point must lie inside the face by more than this, in barycentric terms.
const MIN_BARYCENTRIC: f64 = 1e-7;

/// Whether an edge of either face crosses the other's interior.
fn faces_cross(a: &Face, b: &Face) -> bool {
    (0..3).any(|i| edge_hits(&b.p[i], &b.p[(i + 1) % 3], a))
        || (0..3).any(|i| edge_hits(&a.p[i], &a.p[(i + 1) % 3], b))
}

/// Whether the segment `p → q` crosses the plane of `f` at an angle and
/// meets `f` strictly inside (every barycentric coordinate above the margin).
fn edge_hits(p: &Vector3<f64>, q: &Vector3<f64>, f: &Face) -> bool {
    let e = q - p;
    let len = e.norm();
    if len == 0.0 {
        return false;
    }
    let dp = f.n.dot(&(p - f.p[0]));
    let dq = f.n.dot(&(q - f.p[0]));
    if !((dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0)) {
        return false;
    }
    if (f.n.dot(&e) / len).abs() <= MIN_SINE {
        return false;
    }
    let x = p + e * (dp / (dp - dq));
    // Barycentric coordinates of x in f (x lies on f's plane).
    let (a, b, c) = (f.p[0], f.p[1], f.p[2]);
    let area2 = (b - a).cross(&(c - a)).dot(&f.n);
    if area2 == 0.0 {
        return false;
    }
    let wa = (b - x).cross(&(c - x)).dot(&f.n) / area2;
    let wb = (c - x).cross(&(a - x)).dot(&f.n) / area2;
    let wc = 1.0 - wa - wb;
    wa > MIN_BARYCENTRIC && wb > MIN_BARYCENTRIC && wc > MIN_BARYCENTRIC
}

/// Where the ray `origin + t·dir` meets the triangle `[a, b, c]`
/// (Möller–Trumbore): `t`, which may be ≤ 0; `None` when it misses or runs
/// parallel to the triangle.
pub fn ray_triangle(
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    [a, b, c]: [Point3<f64>; 3],
) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = dir.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = dir.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(e2.dot(&q) * inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face(p: [[f64; 3]; 3]) -> Face {
        let p = p.map(|q| Vector3::new(q[0], q[1], q[2]));
        let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
        Face { p, n }
    }

    #[test]
    fn crossing_triangles_intersect() {
        let a = face([[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 0.0, 1.0]]);
        let b = face([[0.1, -1.0, -0.9], [0.2, 1.0, -1.1], [-0.1, 0.05, 0.5]]);
        assert!(faces_cross(&a, &b));
        assert!(faces_cross(&b, &a));
    }

    #[test]
    fn piercing_edge_intersects_but_touching_corner_does_not() {
        let a = face([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
        let through = face([[0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [3.0, 3.0, 0.0]]);
        assert!(faces_cross(&a, &through));
        let touching = face([[0.5, 0.5, 0.0], [0.5, 1.5, 1.0], [1.5, 0.5, 1.0]]);
        assert!(!faces_cross(&a, &touching));
        let above = face([[0.5, 0.5, 0.1], [0.5, 1.5, 1.0], [1.5, 0.5, 1.0]]);
        assert!(!faces_cross(&a, &above));
    }

    #[test]
    fn planes_cross_but_triangles_miss() {
        let a = face([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        let b = face([[5.0, 0.2, -1.0], [5.0, 0.2, 1.0], [6.0, 0.2, 0.0]]);
        assert!(!faces_cross(&a, &b));
    }

    #[test]
    fn coplanar_faces_do_not_cross() {
        let a = face([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
        let overlapping = face([[0.5, 0.5, 0.0], [3.0, 0.5, 0.0], [0.5, 3.0, 0.0]]);
        assert!(!faces_cross(&a, &overlapping));
    }

    #[test]
    fn faces_sharing_a_vertex_count_when_one_pierces_the_other() {
        // Two triangles sharing vertex 0; the second's far edge passes through the first.
        let p = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(2.0, 0.0, -1.0),
            Point3::new(2.0, 0.0, 1.0),
            Point3::new(1.5, -1.0, 0.0),
            Point3::new(1.5, 1.0, 0.0),
        ];
        assert_eq!(
            self_intersecting_faces(&p, &[[0, 1, 2], [0, 3, 4]]),
            vec![true, true]
        );
        // Sharing a vertex and only touching there: no crossing.
        let q = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(2.0, 0.0, -1.0),
            Point3::new(2.0, 0.0, 1.0),
            Point3::new(-1.0, -1.0, 0.5),
            Point3::new(-1.0, 1.0, 0.5),
        ];
        assert_eq!(
            self_intersecting_faces(&q, &[[0, 1, 2], [0, 3, 4]]),
            vec![false, false]
        );
    }

    #[test]
    fn faces_sharing_an_edge_count_only_when_folded_back() {
        let p = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.5, 1.0, 0.0),
            Point3::new(0.5, -1.0, 0.0),
            Point3::new(0.5, 1.0, 0.001),
        ];
        // A flat hinge and a sharp (but not folded) crease do not count.
        assert_eq!(
            self_intersecting_faces(&p, &[[0, 1, 2], [1, 0, 3]]),
            vec![false, false]
        );
        // Folded back: the second face lies on top of the first, facing the other way.
        assert_eq!(
            self_intersecting_faces(&p, &[[0, 1, 2], [1, 0, 4]]),
            vec![true, true]
        );
    }

    #[test]
    fn rigid_motion_and_scale_do_not_change_the_count() {
        let tube = crate::mesh::procedural::s_bend_bumpy(1.0, 4.0, 24, 80, true).mesh;
        let base = count_self_intersecting_faces(&tube.positions, &tube.triangles);
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        for scale in [1e-6, 1.0, 1e6] {
            let moved: Vec<Point3<f64>> = tube
                .positions
                .iter()
                .map(|p| {
                    Point3::from((rot * p.coords) * scale) + Vector3::new(1e3, -7.0, 2.5) * scale
                })
                .collect();
            assert_eq!(count_self_intersecting_faces(&moved, &tube.triangles), base);
        }
        assert_eq!(base, 0);
    }

    #[test]
    fn degenerate_and_tiny_inputs() {
        assert!(self_intersecting_faces(&[], &[]).is_empty());
        let p = [Point3::origin(); 3];
        assert_eq!(
            self_intersecting_faces(&p, &[[0, 1, 2], [0, 1, 2]]),
            vec![false, false]
        );
    }
}
