//! Self-intersection audit: which triangles of a mesh pass through other
//! triangles of the same mesh.
//!
//! Takes positions (f64, `#V`) and triangles (`u32` indices, `#F`) and gives
//! one flag per face. Used on the rest mesh and on every deformed frame: the
//! paper's guarantee is that a deformation obeying the relative curvature
//! condition adds no self-intersection, and
//! [`new_self_intersecting_faces`] counts what a frame added.
//!
//! Broad phase: parry3d-f64's [`Bvh`] over the face bounding boxes, queried
//! once per face, faces in parallel (rayon). Narrow phase: Möller's interval
//! test ("A fast triangle-triangle intersection test", 1997) in f64, with a
//! coplanar 2D fallback, and a tolerance `tol = 1e-6 × bounding-box
//! diagonal`: two triangles intersect only if each crosses the other's
//! plane by more than `tol` on both sides and their segments on the planes'
//! common line overlap by more than `tol`. So triangles that merely touch
//! (a vertex on a face, coplanar edge contact) do not count, and the result
//! does not change when the mesh is scaled.
//!
//! Conventions, kept simple on purpose:
//! - Only pairs of faces that share **no vertex** are tested. Faces sharing
//!   a vertex or an edge never count, even when they fold onto each other
//!   (such folds show up against the next ring of faces anyway).
//! - Degenerate faces (zero area within rounding) are never marked.
//! - The result is deterministic: it is a set of flags, independent of the
//!   number of threads.

use nalgebra::{Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
use rayon::prelude::*;

/// Tolerance relative to the bounding-box diagonal.
const REL_TOL: f64 = 1e-6;

/// For each face, whether it intersects a face with which it shares no
/// vertex (`#F` flags, in face order).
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
///     Point3::new(0.0, -1.0, -1.0), Point3::new(0.0, 1.0, -1.0), Point3::new(0.0, 0.0, 0.5),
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

/// All pairs `(f, g)`, `f < g`, of intersecting faces sharing no vertex, in
/// increasing order.
#[track_caller]
/// Every intersecting pair of faces that share no vertex, `(f, g)` with `f < g`, sorted.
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
    let tol = REL_TOL * diagonal(positions);
    if !(tol > 0.0 && tol.is_finite()) {
        return Vec::new();
    }
    // Degenerate if twice the area is below this (relative to the mesh size).
    let area_floor = 1e-14 * (tol / REL_TOL).powi(2);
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
    let aabbs: Vec<Aabb> = faces
        .iter()
        .map(|f| {
            let lo = f.p[0].inf(&f.p[1]).inf(&f.p[2]);
            let hi = f.p[0].sup(&f.p[1]).sup(&f.p[2]);
            Aabb::new(
                PVector::new(lo.x, lo.y, lo.z),
                PVector::new(hi.x, hi.y, hi.z),
            )
        })
        .collect();
    let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &aabbs);
    (0..triangles.len())
        .into_par_iter()
        .flat_map_iter(|f| {
            let tf = triangles[f];
            let face = faces[f];
            let mut hits: Vec<(u32, u32)> = Vec::new();
            if face.n == Vector3::zeros() {
                return hits;
            }
            for g in bvh.intersect_aabb(&aabbs[f]) {
                let gi = g as usize;
                if gi <= f || faces[gi].n == Vector3::zeros() {
                    continue;
                }
                let tg = triangles[gi];
                if tf.iter().any(|v| tg.contains(v)) {
                    continue;
                }
                if triangles_intersect(&face, &faces[gi], tol) {
                    hits.push((f as u32, g));
                }
            }
            hits.sort_unstable();
            hits
        })
        .collect()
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

/// Signed distances of `b`'s corners to the plane of `a`.
fn plane_distances(a: &Face, b: &Face) -> [f64; 3] {
    b.p.map(|q| a.n.dot(&(q - a.p[0])))
}

/// How a triangle sits against a plane, given its corner distances.
enum Side {
    /// Within `tol` of the plane everywhere.
    Coplanar,
    /// On one side, possibly touching: no crossing.
    Apart,
    /// Corners more than `tol` on both sides.
    Crossing,
}

fn side(d: &[f64; 3], tol: f64) -> Side {
    let lo = d[0].min(d[1]).min(d[2]);
    let hi = d[0].max(d[1]).max(d[2]);
    if lo >= -tol && hi <= tol {
        Side::Coplanar
    } else if lo >= -tol || hi <= tol {
        Side::Apart
    } else {
        Side::Crossing
    }
}

/// Whether two non-degenerate triangles overlap by more than `tol`.
fn triangles_intersect(a: &Face, b: &Face, tol: f64) -> bool {
    let db = plane_distances(a, b);
    let sb = side(&db, tol);
    if matches!(sb, Side::Apart) {
        return false;
    }
    let da = plane_distances(b, a);
    let sa = side(&da, tol);
    match (sa, sb) {
        (Side::Apart, _) => false,
        (Side::Crossing, Side::Crossing) => {
            let l = a.n.cross(&b.n);
            let len = l.norm();
            if len < 1e-12 {
                // Nearly parallel planes, yet both cross: thin slivers; treat as coplanar.
                return coplanar_overlap(a, b, tol);
            }
            let l = l / len;
            let (Some((a0, a1)), Some((b0, b1))) = (
                plane_interval(a, &da, &l, tol),
                plane_interval(b, &db, &l, tol),
            ) else {
                return false;
            };
            a1.min(b1) - a0.max(b0) > tol
        }
        _ => coplanar_overlap(a, b, tol),
    }
}

/// The extent, along unit direction `l`, of the part of triangle `t` on the
/// other triangle's plane (`d`: `t`'s corner distances to that plane).
fn plane_interval(t: &Face, d: &[f64; 3], l: &Vector3<f64>, tol: f64) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut add = |p: Vector3<f64>| {
        let s = l.dot(&p);
        lo = lo.min(s);
        hi = hi.max(s);
    };
    for i in 0..3 {
        let j = (i + 1) % 3;
        if d[i].abs() <= tol {
            add(t.p[i]);
        }
        if (d[i] < 0.0 && d[j] > 0.0) || (d[i] > 0.0 && d[j] < 0.0) {
            let s = d[i] / (d[i] - d[j]);
            add(t.p[i] + (t.p[j] - t.p[i]) * s);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// Overlap of two (nearly) coplanar triangles, in the plane of `a` projected
/// along its dominant normal axis: an edge pair crossing properly, a corner
/// strictly inside the other triangle, or a centroid strictly inside (for
/// duplicated faces).
fn coplanar_overlap(a: &Face, b: &Face, tol: f64) -> bool {
    let n = a.n.abs();
    let (u, v) = if n.x >= n.y && n.x >= n.z {
        (1, 2)
    } else if n.y >= n.z {
        (0, 2)
    } else {
        (0, 1)
    };
    let proj = |f: &Face| f.p.map(|p| [p[u], p[v]]);
    let (pa, pb) = (proj(a), proj(b));
    let (Some(pa), Some(pb)) = (ccw(pa), ccw(pb)) else {
        return false;
    };
    for i in 0..3 {
        let (a0, a1) = (pa[i], pa[(i + 1) % 3]);
        for j in 0..3 {
            let (b0, b1) = (pb[j], pb[(j + 1) % 3]);
            if segments_cross(a0, a1, b0, b1, tol) {
                return true;
            }
        }
    }
    let centroid = |t: &[[f64; 2]; 3]| {
        [
            (t[0][0] + t[1][0] + t[2][0]) / 3.0,
            (t[0][1] + t[1][1] + t[2][1]) / 3.0,
        ]
    };
    pb.iter()
        .copied()
        .chain([centroid(&pb)])
        .any(|q| strictly_inside(&pa, q, tol))
        || pa
            .iter()
            .copied()
            .chain([centroid(&pa)])
            .any(|q| strictly_inside(&pb, q, tol))
}

/// Twice the signed area of (a, b, c).
fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Signed distance of `c` to the line through `a`, `b` (positive on the left).
fn line_distance(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    if len == 0.0 {
        0.0
    } else {
        orient(a, b, c) / len
    }
}

/// The triangle in counter-clockwise order, or `None` if it projects to
/// (nearly) nothing.
fn ccw(t: [[f64; 2]; 3]) -> Option<[[f64; 2]; 3]> {
    let area = orient(t[0], t[1], t[2]);
    if area.abs() <= f64::EPSILON * 16.0 * (t[0][0].abs() + t[0][1].abs() + 1.0).powi(2) {
        None
    } else if area > 0.0 {
        Some(t)
    } else {
        Some([t[0], t[2], t[1]])
    }
}

fn segments_cross(a0: [f64; 2], a1: [f64; 2], b0: [f64; 2], b1: [f64; 2], tol: f64) -> bool {
    let d0 = line_distance(a0, a1, b0);
    let d1 = line_distance(a0, a1, b1);
    let e0 = line_distance(b0, b1, a0);
    let e1 = line_distance(b0, b1, a1);
    ((d0 > tol && d1 < -tol) || (d0 < -tol && d1 > tol))
        && ((e0 > tol && e1 < -tol) || (e0 < -tol && e1 > tol))
}

fn strictly_inside(t: &[[f64; 2]; 3], q: [f64; 2], tol: f64) -> bool {
    (0..3).all(|i| line_distance(t[i], t[(i + 1) % 3], q) > tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn face(p: [[f64; 3]; 3]) -> Face {
        let p = p.map(|q| Vector3::new(q[0], q[1], q[2]));
        let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
        Face { p, n }
    }

    const TOL: f64 = 1e-9;

    #[test]
    fn crossing_triangles_intersect() {
        let a = face([[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 0.0, 1.0]]);
        let b = face([[0.0, -1.0, -1.0], [0.0, 1.0, -1.0], [0.0, 0.0, 0.5]]);
        assert!(triangles_intersect(&a, &b, TOL));
        assert!(triangles_intersect(&b, &a, TOL));
    }

    #[test]
    fn piercing_edge_intersects_but_touching_corner_does_not() {
        let a = face([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
        let through = face([[0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [3.0, 3.0, 0.0]]);
        assert!(triangles_intersect(&a, &through, TOL));
        let touching = face([[0.5, 0.5, 0.0], [0.5, 1.5, 1.0], [1.5, 0.5, 1.0]]);
        assert!(!triangles_intersect(&a, &touching, TOL));
        let above = face([[0.5, 0.5, 0.1], [0.5, 1.5, 1.0], [1.5, 0.5, 1.0]]);
        assert!(!triangles_intersect(&a, &above, TOL));
    }

    #[test]
    fn planes_cross_but_triangles_miss() {
        let a = face([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        let b = face([[5.0, 0.2, -1.0], [5.0, 0.2, 1.0], [6.0, 0.2, 0.0]]);
        assert!(!triangles_intersect(&a, &b, TOL));
    }

    #[test]
    fn coplanar_cases() {
        let a = face([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
        let overlapping = face([[0.5, 0.5, 0.0], [3.0, 0.5, 0.0], [0.5, 3.0, 0.0]]);
        assert!(triangles_intersect(&a, &overlapping, TOL));
        let same = a;
        assert!(triangles_intersect(&a, &same, TOL));
        let edge_to_edge = face([[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [2.0, 2.0, 0.0]]);
        assert!(!triangles_intersect(&a, &edge_to_edge, TOL));
        let apart = face([[3.0, 3.0, 0.0], [4.0, 3.0, 0.0], [3.0, 4.0, 0.0]]);
        assert!(!triangles_intersect(&a, &apart, TOL));
    }

    #[test]
    fn faces_sharing_a_vertex_never_count() {
        // Two triangles sharing vertex 0 and crossing each other.
        let p = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(2.0, 0.0, -1.0),
            Point3::new(2.0, 0.0, 1.0),
            Point3::new(2.0, -1.0, 0.0),
            Point3::new(2.0, 1.0, 0.0),
        ];
        assert_eq!(
            self_intersecting_faces(&p, &[[0, 1, 2], [0, 3, 4]]),
            vec![false, false]
        );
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
