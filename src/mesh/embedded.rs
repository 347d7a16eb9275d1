//! Embedded patches: a certificate that no two faces of a node of the face
//! hierarchy cross, so the self-intersection audit's walk skips the pairs
//! within that node (most of a smoothly bent tube's pairs are neighbours
//! on the same patch of wall).
//!
//! A node qualifies when, from the rest mesh (once, [`PatchLoops::new`]),
//! the boundary of its faces — the edges not cancelled by the opposite edge
//! of another of its faces — is one closed loop; and, at a frame
//! ([`Patches::embedded`]), there is a direction `a` with every face's
//! normal within 84° of it and the loop, projected along `a`, a simple
//! polygon. Then each face projects with the same orientation, their
//! projected windings add up to the loop's (0 or 1 at every point), so the
//! projection is one-to-one on the patch: no two faces meet except where
//! they share corners, none crosses another, and no two sharing an edge
//! are folded back (their normals are within 169° of each other). The
//! argument needs no other topology (holes, handles and pinches all give a
//! boundary that is not one loop). Every test has a margin many orders of
//! magnitude above rounding, and a node that fails any test is simply
//! walked as before: the certificate only ever skips pairs the narrow phase
//! would reject, and a frame's pairs are the same with or without it.

use nalgebra::{Point3, Vector3};

use super::face_bvh::{FaceBvh, Threads};
use crate::curve::frames::any_perpendicular;

/// Fewest faces in a node worth certifying (below, the walk is as cheap).
const MIN_FACES: usize = 32;
/// Longest boundary loop kept (longer ones are walked: cost and memory),
/// and at most this many times the square root of the node's faces (a
/// square patch's loop is ~2.8 √faces, a 16:1 strip's ~6): a mesh of long
/// strips, whose every node's loop is as long as its faces, keeps no more
/// than a few corners a face in all.
const MAX_LOOP: usize = 1 << 14;
const MAX_LOOP_PER_ROOT_FACE: f64 = 8.0;
/// The polygon test gives up (the node is walked) past this many segment
/// pairs per edge: a loop whose edges all overlap along the sweep (a
/// crafted comb) costs no more than a tidy one.
const MAX_PAIRS_PER_EDGE: usize = 32;
/// Every face's unit normal has at least this component along the
/// direction `a` (cos 84.3°): two normals are then within 168.6° of each
/// other (dot ≥ −0.98), short of the audit's folded-back edge (dot −0.99).
const MIN_ALONG: f64 = 0.1;
/// A face whose corner angle's sine is below this has a normal whose
/// direction rounding may have changed: it is never certified.
const MIN_SINE_SQUARED: f64 = 1e-20;
/// Margins of the polygon tests, relative to the patch's projected size
/// (rounding is ~1e-16 of it).
const MARGIN: f64 = 1e-9;

/// For each node of a hierarchy, the boundary loop of its faces (welded
/// corners, in the direction of the faces' own edges), when it is one loop.
#[derive(Clone, Debug, Default)]
pub struct PatchLoops {
    /// Per node: start and length in `corners` (length 0: not a candidate).
    spans: Vec<(u32, u32)>,
    corners: Vec<u32>,
}

/// A node's boundary edges with their net counts (`+1` for `u → v` with
/// `u < v`, `−1` for `v → u`, more for repeated edges), sorted by `(u, v)`.
type Boundary = Vec<(u32, u32, i32)>;

impl PatchLoops {
    /// The loops of `bvh`'s nodes over `triangles` (in leaf order, corners
    /// welded so that a seam's copies are one corner).
    pub fn new(bvh: &FaceBvh, triangles: &[[u32; 3]]) -> PatchLoops {
        let mut found: Vec<(u32, Vec<u32>)> = Vec::new();
        if bvh.node_count() > 0 {
            found = boundaries(bvh, triangles, 0).found;
        }
        let mut spans = vec![(0, 0); bvh.node_count()];
        let mut corners = Vec::with_capacity(found.iter().map(|(_, l)| l.len()).sum());
        for (node, ring) in found {
            spans[node as usize] = (corners.len() as u32, ring.len() as u32);
            corners.extend(ring);
        }
        PatchLoops { spans, corners }
    }

    /// Node `i`'s loop (empty when it is not a candidate).
    fn ring(&self, i: u32) -> &[u32] {
        let (start, len) = self.spans[i as usize];
        &self.corners[start as usize..(start + len) as usize]
    }
}

/// What [`boundaries`] gives for a subtree: the boundary of its root's
/// faces, whether any of them is degenerate (two equal corners), and the
/// loops found in the subtree (node, corners).
struct Subtree {
    boundary: Boundary,
    degenerate: bool,
    found: Vec<(u32, Vec<u32>)>,
}

/// The boundary of node `i`'s faces and the loops in its subtree,
/// bottom-up; subtrees of many faces on two threads.
fn boundaries(bvh: &FaceBvh, triangles: &[[u32; 3]], i: u32) -> Subtree {
    let faces = bvh.node_faces(i);
    let mut here = match bvh.node_children(i) {
        None => {
            let leaf = &triangles[faces.clone()];
            Subtree {
                boundary: boundary_of(leaf),
                degenerate: leaf
                    .iter()
                    .any(|t| t[0] == t[1] || t[1] == t[2] || t[2] == t[0]),
                found: Vec::new(),
            }
        }
        Some((l, r)) => {
            let (mut left, right) = if faces.len() >= 1 << 14 {
                rayon::join(
                    || boundaries(bvh, triangles, l),
                    || boundaries(bvh, triangles, r),
                )
            } else {
                (boundaries(bvh, triangles, l), boundaries(bvh, triangles, r))
            };
            left.found.extend(right.found);
            Subtree {
                boundary: merge(&left.boundary, &right.boundary),
                degenerate: left.degenerate || right.degenerate,
                found: left.found,
            }
        }
    };
    let longest = (MAX_LOOP_PER_ROOT_FACE * (faces.len() as f64).sqrt()) as usize + 32;
    if faces.len() >= MIN_FACES && here.boundary.len() <= MAX_LOOP.min(longest) && !here.degenerate
    {
        if let Some(ring) = one_loop(&here.boundary) {
            here.found.push((i, ring));
        }
    }
    here
}

/// The boundary of a few triangles: their edges, sorted, with opposite
/// ones cancelled.
fn boundary_of(triangles: &[[u32; 3]]) -> Boundary {
    let mut edges: Boundary = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        for k in 0..3 {
            let (u, v) = (t[k], t[(k + 1) % 3]);
            edges.push(if u < v { (u, v, 1) } else { (v, u, -1) });
        }
    }
    edges.sort_unstable_by_key(|e| (e.0, e.1));
    combine_in_place(&mut edges);
    edges
}

/// Sorted edges with equal `(u, v)` summed, zero sums dropped, in place.
fn combine_in_place(edges: &mut Boundary) {
    let mut kept = 0;
    for k in 0..edges.len() {
        let e = edges[k];
        if kept > 0 && (edges[kept - 1].0, edges[kept - 1].1) == (e.0, e.1) {
            edges[kept - 1].2 += e.2;
            if edges[kept - 1].2 == 0 {
                kept -= 1;
            }
        } else {
            edges[kept] = e;
            kept += 1;
        }
    }
    edges.truncate(kept);
}

/// The union of two sorted boundaries (opposite edges cancel).
fn merge(a: &Boundary, b: &Boundary) -> Boundary {
    let (mut i, mut j) = (0, 0);
    let mut out: Boundary = Vec::with_capacity(a.len() + b.len());
    while i < a.len() && j < b.len() {
        let (x, y) = (a[i], b[j]);
        match (x.0, x.1).cmp(&(y.0, y.1)) {
            std::cmp::Ordering::Less => {
                out.push(x);
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                out.push(y);
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                if x.2 + y.2 != 0 {
                    out.push((x.0, x.1, x.2 + y.2));
                }
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

/// The boundary as one closed loop of corners (each edge once, each corner
/// leaving and entering once, all edges reached from the first), or `None`.
fn one_loop(boundary: &Boundary) -> Option<Vec<u32>> {
    if boundary.len() < 3 {
        return None;
    }
    let mut next: Vec<(u32, u32)> = Vec::with_capacity(boundary.len());
    for &(u, v, count) in boundary {
        match count {
            1 => next.push((u, v)),
            -1 => next.push((v, u)),
            _ => return None,
        }
    }
    next.sort_unstable();
    if next.windows(2).any(|w| w[0].0 == w[1].0) {
        return None; // a corner left twice: a pinch or two loops
    }
    let step = |from: u32| {
        next.binary_search_by_key(&from, |e| e.0)
            .ok()
            .map(|k| next[k].1)
    };
    let start = next[0].0;
    let mut ring = Vec::with_capacity(next.len());
    let mut at = start;
    loop {
        ring.push(at);
        at = step(at)?;
        if at == start {
            break;
        }
        if ring.len() >= next.len() {
            return None;
        }
    }
    (ring.len() == next.len()).then_some(ring)
}

/// One frame's certificates: the sums of the nodes' face normals and what
/// is needed to test a node's loop.
pub struct Patches<'a> {
    bvh: &'a FaceBvh,
    loops: &'a PatchLoops,
    positions: &'a [Point3<f64>],
    /// The faces' unit normals in leaf order (zero when degenerate) and
    /// whether each normal's direction is sure (see [`normal_is_sure`]).
    normals: &'a [Vector3<f64>],
    sure: &'a [bool],
    /// Per node, the sum of its faces' normals.
    sums: Vec<Vector3<f64>>,
}

/// Whether a face with edges `e1`, `e2` from its first corner (and their
/// cross product `n`) has a normal whose direction rounding cannot have
/// turned (the sine of its corner angle is above 1e-10): the certificate
/// takes no other face.
pub fn normal_is_sure(e1: &Vector3<f64>, e2: &Vector3<f64>, n: &Vector3<f64>) -> bool {
    n.norm_squared() >= MIN_SINE_SQUARED * e1.norm_squared() * e2.norm_squared()
}

impl<'a> Patches<'a> {
    /// The frame at `positions` (whose same-position classes are the rest
    /// ones the loops were welded by); `normals` and `sure` per face in
    /// leaf order.
    pub fn new(
        bvh: &'a FaceBvh,
        loops: &'a PatchLoops,
        positions: &'a [Point3<f64>],
        normals: &'a [Vector3<f64>],
        sure: &'a [bool],
        threads: Threads,
    ) -> Patches<'a> {
        let sums = bvh.from_leaves_up(
            |faces| normals[faces].iter().sum(),
            |l, r| l + r,
            threads.min_len().max(1 << 12),
        );
        Patches {
            bvh,
            loops,
            positions,
            normals,
            sure,
            sums,
        }
    }

    /// Whether node `i`'s faces are certified to form an embedded patch at
    /// this frame (no two of them cross; see the module doc).
    pub fn embedded(&self, i: u32) -> bool {
        let ring = self.loops.ring(i);
        if ring.is_empty() {
            return false;
        }
        let faces = self.bvh.node_faces(i);
        // Normals within 84° of their mean a add up to at least 0.1 a each.
        let sum = self.sums[i as usize];
        let length = sum.norm();
        if length.is_nan() || length < MIN_ALONG * faces.len() as f64 {
            return false;
        }
        let a = sum / length;
        let facing = faces
            .into_iter()
            .all(|f| self.sure[f] && self.normals[f].dot(&a) >= MIN_ALONG);
        if !facing {
            return false;
        }
        // The loop seen along a (about its first corner).
        let u = any_perpendicular(&a);
        let w = a.cross(&u);
        let at = |v: u32| self.positions[v as usize].coords;
        let origin = at(ring[0]);
        let points: Vec<[f64; 2]> = ring
            .iter()
            .map(|&v| {
                let d = at(v) - origin;
                [d.dot(&u), d.dot(&w)]
            })
            .collect();
        is_simple_polygon(&points)
    }
}

/// Whether the closed polygon through `points` (in order, at least 3) is
/// simple with a margin: consecutive edges do not double back and edges
/// that are not consecutive are apart. `false` when unsure.
fn is_simple_polygon(points: &[[f64; 2]]) -> bool {
    let m = points.len();
    if m < 3 || points.iter().flatten().any(|c| !c.is_finite()) {
        return false;
    }
    let size = points.iter().flatten().fold(0.0f64, |s, c| s.max(c.abs()));
    if size == 0.0 {
        return false;
    }
    let eps = MARGIN * size;
    let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
    let cross = |a: [f64; 2], b: [f64; 2]| a[0] * b[1] - a[1] * b[0];
    let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
    let len = |a: [f64; 2]| (a[0] * a[0] + a[1] * a[1]).sqrt();
    // At each corner the two edges leave in different directions.
    for k in 0..m {
        let v = points[(k + 1) % m];
        let (a, b) = (sub(points[k], v), sub(points[(k + 2) % m], v));
        let scale = eps * (len(a) + len(b));
        if !(cross(a, b).abs() > scale || dot(a, b) < -scale) {
            return false;
        }
        if len(a) <= eps {
            return false;
        }
    }
    if m == 3 {
        return true;
    }
    // Non-consecutive edges, swept along the wider axis.
    let axis = {
        let (lo, hi) = points.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p[0]), lo[1].min(p[1])],
                    [hi[0].max(p[0]), hi[1].max(p[1])],
                )
            },
        );
        usize::from(hi[1] - lo[1] > hi[0] - lo[0])
    };
    let mut spans: Vec<(f64, f64, usize)> = (0..m)
        .map(|k| {
            let (a, b) = (points[k][axis], points[(k + 1) % m][axis]);
            (a.min(b), a.max(b), k)
        })
        .collect();
    spans.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
    let mut budget = MAX_PAIRS_PER_EDGE * m + 1024;
    for (s, &(_, hi, i)) in spans.iter().enumerate() {
        for &(lo_j, _, j) in &spans[s + 1..] {
            if lo_j > hi + eps {
                break;
            }
            if budget == 0 {
                return false; // unsure within the budget
            }
            budget -= 1;
            let consecutive = (i + 1) % m == j || (j + 1) % m == i;
            if consecutive {
                continue;
            }
            let (a, b) = (points[i], points[(i + 1) % m]);
            let (c, d) = (points[j], points[(j + 1) % m]);
            if !segments_apart(a, b, c, d, eps) {
                return false;
            }
        }
    }
    true
}

/// Whether segments `ab` and `cd` are separated by more than `eps` (times
/// the axis length) along one of their normals or `ab`'s direction (the
/// axes that separate any two disjoint segments, collinear ones included).
fn segments_apart(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2], eps: f64) -> bool {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let cd = [d[0] - c[0], d[1] - c[1]];
    [[-ab[1], ab[0]], [-cd[1], cd[0]], ab].iter().any(|axis| {
        let length = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
        if length == 0.0 {
            return false;
        }
        let along = |p: [f64; 2]| p[0] * axis[0] + p[1] * axis[1];
        let (x0, x1) = (along(a), along(b));
        let (y0, y1) = (along(c), along(d));
        let gap = eps * length;
        x0.max(x1) + gap < y0.min(y1) || y0.max(y1) + gap < x0.min(x1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simple_and_crossing_polygons() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(is_simple_polygon(&square));
        let bow_tie = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(!is_simple_polygon(&bow_tie));
        // Straight runs of collinear edges are simple.
        let long: Vec<[f64; 2]> = (0..10)
            .map(|k| [k as f64, 0.0])
            .chain((0..10).rev().map(|k| [k as f64, 1.0]))
            .collect();
        assert!(is_simple_polygon(&long));
        // An edge doubling back on the one before.
        let spike = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(!is_simple_polygon(&spike));
        // A corner touching another edge.
        let touch = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 0.0], [0.0, 2.0]];
        assert!(!is_simple_polygon(&touch));
        // A serpentine closed by a straight wall: simple, and every one of
        // its long runs overlaps every other along the sweep. A few runs
        // pass; hundreds are past the pair budget (walked instead).
        let serpentine = |runs: usize| {
            let w = 10.0 * runs as f64;
            let mut p = vec![[0.0, 0.0]];
            for k in 0..runs {
                // Runs at y = k, turning at x = w and x = 0.5 in turn.
                let x = if k % 2 == 0 { w } else { 0.5 };
                p.push([x, k as f64]);
                p.push([x, k as f64 + 1.0]);
            }
            p.push([0.0, runs as f64]);
            p
        };
        assert!(is_simple_polygon(&serpentine(12)));
        assert!(!is_simple_polygon(&serpentine(400)));
        // A loop going round twice.
        let twice: Vec<[f64; 2]> = (0..16)
            .map(|k| {
                let t = k as f64 * std::f64::consts::PI / 4.0;
                let r = 1.0 + 0.01 * k as f64;
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        assert!(!is_simple_polygon(&twice));
    }

    #[test]
    fn one_loop_takes_a_disk_not_an_annulus() {
        // A fan of 6 triangles around corner 0: one loop 1..6.
        let fan: Vec<[u32; 3]> = (1..=6).map(|k| [0, k, k % 6 + 1]).collect();
        assert_eq!(one_loop(&boundary_of(&fan)), Some(vec![1, 2, 3, 4, 5, 6]));
        // The fan without corner 0: an annulus strip of a ring (two loops).
        let ring: Vec<[u32; 3]> = (0..6)
            .flat_map(|k| {
                let (a, b) = (k, (k + 1) % 6);
                [[a, b, 6 + b], [a, 6 + b, 6 + a]]
            })
            .collect();
        assert_eq!(one_loop(&boundary_of(&ring)), None);
        // Two fans sharing corner 1 only (a pinch).
        let mut pinch = fan.clone();
        pinch.extend(
            (1..=6)
                .map(|k| [10, 10 + k, 10 + k % 6 + 1])
                .map(|t| t.map(|v| if v == 11 { 1 } else { v })),
        );
        assert_eq!(one_loop(&boundary_of(&pinch)), None);
    }

    /// On a smoothly bent tube the certificates cover nearly every face
    /// (the nodes a walk from the root certifies, where it stops): the
    /// audit's walk is left with the seams between patches.
    #[test]
    fn a_bent_tube_is_mostly_embedded_patches() {
        let tube = crate::mesh::procedural::s_bend_bumpy(1.0, 12.0, 64, 200, true).mesh;
        let corner = |v: u32| tube.positions[v as usize].coords;
        let centroids: Vec<Vector3<f64>> = tube
            .triangles
            .iter()
            .map(|t| t.iter().map(|&v| corner(v)).sum::<Vector3<f64>>() / 3.0)
            .collect();
        let bvh = FaceBvh::new(&centroids);
        let triangles: Vec<[u32; 3]> = bvh
            .order()
            .iter()
            .map(|&f| tube.triangles[f as usize])
            .collect();
        let loops = PatchLoops::new(&bvh, &triangles);
        let normals: Vec<Vector3<f64>> = triangles
            .iter()
            .map(|t| {
                (corner(t[1]) - corner(t[0]))
                    .cross(&(corner(t[2]) - corner(t[0])))
                    .normalize()
            })
            .collect();
        let sure = vec![true; normals.len()];
        let patches = Patches::new(&bvh, &loops, &tube.positions, &normals, &sure, Threads::All);
        let (mut covered, mut stack) = (0, vec![0u32]);
        while let Some(i) = stack.pop() {
            if patches.embedded(i) {
                covered += bvh.node_faces(i).len();
            } else if let Some((l, r)) = bvh.node_children(i) {
                stack.extend([l, r]);
            }
        }
        let share = covered as f64 / triangles.len() as f64;
        assert!(
            share > 0.85,
            "{:.1} % of the faces in embedded patches",
            100.0 * share
        );
    }
}
