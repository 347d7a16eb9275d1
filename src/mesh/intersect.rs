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
//! once per face, faces in parallel (rayon). Narrow phase, with margins so
//! that touching, rounding and rigid motions never count:
//! - faces that share an edge intersect only when folded back onto each
//!   other (unit normals' dot below −0.99);
//! - any other pair intersects when an edge of one crosses the other's
//!   plane at an angle (sine above 1e-6) and hits its interior by more than
//!   1e-7 in barycentric terms. Faces sharing one vertex are tested too: an
//!   edge through the shared corner can only touch there, but the opposite
//!   edge can pierce the other face.
//!
//! The margins are relative, so the result does not change when the mesh is
//! scaled or moved; coplanar overlaps (duplicated faces) are not crossings.
//! This is the count an independent audit makes (it agrees with MeshLab's
//! per-face test on real folds and, unlike it, stays at 0 on rotated copies
//! of clean marching-cubes meshes). Degenerate faces (zero area within
//! rounding) are never marked. The result is a set of flags, independent of
//! the number of threads.

use nalgebra::{Point3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Vector as PVector;
use parry3d_f64::partitioning::{Bvh, BvhBuildStrategy};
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
                let shared = tf.iter().filter(|v| tg.contains(v)).count();
                let hit = match shared {
                    0 | 1 => faces_cross(&face, &faces[gi]),
                    2 => face.n.dot(&faces[gi].n) < FOLDED_BACK,
                    _ => false, // the same three vertices: a duplicated face
                };
                if hit {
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
