//! Self-intersection audit: which triangles of a mesh pass through other
//! triangles of the same mesh.
//!
//! Takes positions (f64, `#V`) and triangles (`u32` indices, `#F`) and gives
//! one flag per face. Used on the rest mesh and on every deformed frame: the
//! paper's guarantee is that a deformation obeying the relative curvature
//! condition adds no self-intersection, and
//! [`new_self_intersecting_faces`] counts what a frame added.
//!
//! Broad phase: a hierarchy of face boxes ([`super::face_bvh`]) shaped once
//! from the rest positions and refitted for each frame ([`Audit`] keeps it,
//! with the faces around each vertex, for a sequence's frames), walked
//! against itself in parallel (rayon), skipping the nodes that the frame
//! certifies as embedded patches ([`super::embedded`]: faces turned one
//! way whose boundary, seen along that way, is a simple loop — most of a
//! smoothly bent tube), which changes no result. Narrow phase, with margins so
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

use std::sync::atomic::{AtomicU8, Ordering};

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

use super::embedded::{normal_is_sure, PatchLoops, Patches};
pub use super::face_bvh::Threads;
use super::face_bvh::{Aabb, FaceBvh};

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

impl Face {
    /// Its corners at `positions`, with the normal of a face whose doubled
    /// area exceeds `area_floor` (else zero), and whether that normal's
    /// direction is sure ([`normal_is_sure`]).
    fn at(t: &[u32; 3], positions: &[Point3<f64>], area_floor: f64) -> (Face, bool) {
        let p = t.map(|i| positions[i as usize].coords);
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let n = e1.cross(&e2);
        let sure = normal_is_sure(&e1, &e2, &n);
        let len = n.norm();
        let n = if len > area_floor && len.is_finite() {
            n / len
        } else {
            Vector3::zeros()
        };
        (Face { p, n }, sure)
    }

    /// Its box; empty for a degenerate face (which is never marked).
    fn aabb(&self) -> Aabb {
        if self.n == Vector3::zeros() {
            Aabb::EMPTY
        } else {
            Aabb::of_triangle(&self.p)
        }
    }
}

/// Every intersecting pair of faces, `(f, g)` with `f < g`, sorted (see the module doc for the rule).
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (a caller bug).
#[track_caller]
pub fn intersecting_pairs(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<(u32, u32)> {
    Audit::new(positions, triangles).pairs(positions, Threads::All)
}

/// The audit of one mesh's faces for many positions of its vertices (the
/// frames of a sequence): the face hierarchy, the corners that coincide and
/// the faces around each vertex are found once from the rest positions;
/// each call then refits the hierarchy to its positions. The result is the
/// same as [`intersecting_pairs`] on those positions, however far they are
/// from the rest (a frame whose corners coincide differently is welded
/// again for that frame).
///
/// Faces are kept in the hierarchy's leaf order (neighbours side by side
/// in memory); pairs come out in face numbers.
#[derive(Clone, Debug)]
pub struct Audit {
    bvh: FaceBvh,
    /// The triangles in leaf order.
    triangles: Vec<[u32; 3]>,
    /// The rest positions' same-position classes (`#V`).
    classes: Vec<u32>,
    /// The triangles through those classes, in leaf order (`None`: every class is one vertex).
    welded: Option<Vec<[u32; 3]>>,
    /// The faces (leaf places) around each class.
    stars: Stars,
    /// The boundary loops of the hierarchy's nodes (through the classes):
    /// the walk skips a node that a frame certifies as an embedded patch.
    loops: PatchLoops,
}

impl Audit {
    /// Prepares the audit of `triangles` (indices into positions of
    /// `rest.len()` vertices), shaped by the `rest` positions.
    ///
    /// # Panics
    /// If a triangle refers to a vertex outside `rest` (a caller bug).
    #[track_caller]
    pub fn new(rest: &[Point3<f64>], triangles: &[[u32; 3]]) -> Audit {
        if let Some((f, t)) = triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= rest.len()))
        {
            panic!(
                "triangle {f} {t:?} refers to a vertex outside the {} positions",
                rest.len()
            );
        }
        let centroids: Vec<Vector3<f64>> = triangles
            .par_iter()
            .map(|t| {
                t.iter()
                    .map(|&v| rest[v as usize].coords)
                    .sum::<Vector3<f64>>()
                    / 3.0
            })
            .collect();
        let bvh = FaceBvh::new(&centroids);
        let triangles: Vec<[u32; 3]> = bvh.order().iter().map(|&f| triangles[f as usize]).collect();
        let classes = same_position_classes(rest, Threads::All);
        let singletons = classes.iter().enumerate().all(|(v, &c)| c as usize == v);
        let welded = (!singletons).then(|| weld_triangles(&triangles, &classes));
        let through_classes = welded.as_deref().unwrap_or(&triangles);
        let (stars, loops) = rayon::join(
            || Stars::new(rest.len(), through_classes, Threads::All),
            || PatchLoops::new(&bvh, through_classes),
        );
        Audit {
            bvh,
            triangles,
            classes,
            welded,
            stars,
            loops,
        }
    }

    /// Every intersecting pair of faces at `positions`, `(f, g)` with
    /// `f < g`, sorted (the rule is in the module doc).
    ///
    /// # Panics
    /// If `positions` has another length than the rest positions (a caller bug).
    #[track_caller]
    pub fn pairs(&self, positions: &[Point3<f64>], threads: Threads) -> Vec<(u32, u32)> {
        self.with_narrow_phase(positions, threads, |narrow| {
            self.bvh.overlapping_pairs(
                |i| narrow.faces.boxes[i],
                |i, j| narrow.crosses(i, j),
                |node| narrow.patches.as_ref().is_some_and(|p| p.embedded(node)),
                threads,
            )
        })
    }

    /// For each face, whether it crosses another at `positions` (`#F` flags, in face order).
    ///
    /// # Panics
    /// If `positions` has another length than the rest positions (a caller bug).
    #[track_caller]
    pub fn faces(&self, positions: &[Point3<f64>], threads: Threads) -> Vec<bool> {
        let mut marked = vec![false; self.triangles.len()];
        for (f, g) in self.pairs(positions, threads) {
            marked[f as usize] = true;
            marked[g as usize] = true;
        }
        marked
    }

    /// The faces that cross at `positions` but not where `rest_flags` (from
    /// [`Audit::faces`] on the rest positions) says they already did, in
    /// increasing order.
    ///
    /// # Panics
    /// If `rest_flags` is not one flag per face or `positions` has another
    /// length than the rest positions (caller bugs).
    #[track_caller]
    pub fn new_faces(
        &self,
        rest_flags: &[bool],
        positions: &[Point3<f64>],
        threads: Threads,
    ) -> Vec<usize> {
        assert_eq!(
            rest_flags.len(),
            self.triangles.len(),
            "one rest flag per face"
        );
        let now = self.faces(positions, threads);
        (0..now.len())
            .filter(|&f| now[f] && !rest_flags[f])
            .collect()
    }

    /// Runs `broad` with the narrow phase at `positions` (an empty result
    /// for fewer than two faces or a mesh without extent).
    #[track_caller]
    fn with_narrow_phase(
        &self,
        positions: &[Point3<f64>],
        threads: Threads,
        broad: impl FnOnce(&NarrowPhase) -> Vec<(u32, u32)>,
    ) -> Vec<(u32, u32)> {
        assert_eq!(
            positions.len(),
            self.classes.len(),
            "one position per rest vertex"
        );
        if self.triangles.len() < 2 {
            return Vec::new();
        }
        let diag = diagonal(positions);
        if !(diag > 0.0 && diag.is_finite()) {
            return Vec::new();
        }
        // Degenerate if twice the area is below this (relative to the mesh size).
        let area_floor = 1e-26 * diag * diag;
        type PerFace = (Vec<Vector3<f64>>, (Vec<Aabb>, Vec<bool>));
        let (normals, (boxes, sure)): PerFace = self
            .triangles
            .par_iter()
            .with_min_len(threads.min_len())
            .map(|t| {
                let (f, sure) = Face::at(t, positions, area_floor);
                (f.n, (f.aabb(), sure))
            })
            .unzip();
        let faces = FrameFaces {
            positions,
            corners: &self.triangles,
            normals,
            boxes,
        };
        // Corners at the same position are the same corner (seam copies, the
        // two lips of a slit): faces meeting there share it.
        let classes = same_position_classes(positions, threads);
        let rewelded;
        let rest_classes = classes == self.classes;
        let (triangles, stars) = if rest_classes {
            (
                self.welded.as_deref().unwrap_or(&self.triangles),
                &self.stars,
            )
        } else {
            let welded = weld_triangles(&self.triangles, &classes);
            let stars = Stars::new(positions.len(), &welded, threads);
            rewelded = (welded, stars);
            (&rewelded.0[..], &rewelded.1)
        };
        let flat = FlatStars::new(stars, &faces);
        // The loops hold for the rest classes only.
        let patches = rest_classes.then(|| {
            Patches::new(
                &self.bvh,
                &self.loops,
                positions,
                &faces.normals,
                &sure,
                threads,
            )
        });
        broad(&NarrowPhase {
            faces: &faces,
            triangles,
            flat,
            patches,
        })
    }
}

/// One frame's faces in leaf order: their corners (input vertex numbers)
/// at the frame's positions, their unit normals (zero when degenerate) and
/// boxes (`f32`, rounded outward; empty when degenerate): 48 bytes a face
/// instead of a copy of three corners besides.
struct FrameFaces<'a> {
    positions: &'a [Point3<f64>],
    corners: &'a [[u32; 3]],
    normals: Vec<Vector3<f64>>,
    boxes: Vec<Aabb>,
}

impl FrameFaces<'_> {
    /// The face at leaf place `i`.
    fn face(&self, i: usize) -> Face {
        Face {
            p: self.corners[i].map(|v| self.positions[v as usize].coords),
            n: self.normals[i],
        }
    }
}

/// One frame's faces, welded triangles and flat stars (all in leaf order):
/// the test of a pair of faces.
struct NarrowPhase<'a> {
    faces: &'a FrameFaces<'a>,
    triangles: &'a [[u32; 3]],
    /// For each class, whether its star is flat.
    flat: FlatStars<'a>,
    /// The frame's embedded-patch certificates (`None` when its corners
    /// coincide otherwise than at rest).
    patches: Option<Patches<'a>>,
}

impl NarrowPhase<'_> {
    /// Whether the faces at leaf places `i` and `j` cross (the rule is in the module doc).
    fn crosses(&self, i: usize, j: usize) -> bool {
        let (ti, tj) = (self.triangles[i], self.triangles[j]);
        let mut shared = 0;
        let mut in_flat_star = false;
        for v in ti {
            if tj.contains(&v) {
                shared += 1;
                in_flat_star = in_flat_star || self.flat.get(v);
            }
        }
        if in_flat_star {
            // Both faces lie in a flat star: they meet only along their shared corner or edge.
            return false;
        }
        let (a, b) = (self.faces.face(i), self.faces.face(j));
        match shared {
            0 | 1 => faces_cross(&a, &b),
            2 => a.n.dot(&b.n) < FOLDED_BACK,
            _ => false, // the same three vertices: a duplicated face
        }
    }
}

/// The triangles with each corner replaced by its class.
fn weld_triangles(triangles: &[[u32; 3]], classes: &[u32]) -> Vec<[u32; 3]> {
    triangles
        .iter()
        .map(|t| t.map(|v| classes[v as usize]))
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

/// For each vertex, the first vertex at exactly its position (−0 = +0):
/// the positions' bits hashed and sorted (in parallel), equal hashes
/// compared exactly.
fn same_position_classes(positions: &[Point3<f64>], threads: Threads) -> Vec<u32> {
    let bits = |p: &Point3<f64>| p.coords.map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
    let mut keyed: Vec<(u64, u32)> = positions
        .par_iter()
        .with_min_len(threads.min_len())
        .enumerate()
        .map(|(v, p)| {
            let b = bits(p);
            let h = crate::util::splitmix::mix(
                b[0] ^ crate::util::splitmix::mix(b[1] ^ crate::util::splitmix::mix(b[2])),
            );
            (h, v as u32)
        })
        .collect();
    // The keys are distinct (vertex numbers): both sorts give one order.
    match threads {
        Threads::All => keyed.par_sort_unstable(),
        Threads::One => keyed.sort_unstable(),
    }
    let mut classes: Vec<u32> = (0..positions.len() as u32).collect();
    let mut run = 0;
    while run < keyed.len() {
        let end = run
            + keyed[run..]
                .iter()
                .take_while(|k| k.0 == keyed[run].0)
                .count();
        // A run of equal hashes: sorted by position bits then vertex, each
        // group of equal bits takes its first vertex as class.
        if end - run > 1 {
            let mut group: Vec<([u64; 3], u32)> = keyed[run..end]
                .iter()
                .map(|k| {
                    let b = bits(&positions[k.1 as usize]);
                    ([b[0], b[1], b[2]], k.1)
                })
                .collect();
            group.sort_unstable();
            for i in 1..group.len() {
                if group[i].0 == group[i - 1].0 {
                    classes[group[i].1 as usize] = classes[group[i - 1].1 as usize];
                }
            }
        }
        run = end;
    }
    classes
}

/// The faces around each vertex (compressed rows: vertex `v`'s faces are
/// `star[incident[v]..incident[v + 1]]`, with `v`'s corner in each), and
/// whether they form one closed manifold fan: from the triangles alone.
#[derive(Clone, Debug)]
struct Stars {
    incident: Vec<u32>,
    star: Vec<u32>,
    /// For each entry of `star`, that face's two other corners in turn
    /// (`b`, `c`: the face is `v, b, c` counter-clockwise).
    ring: Vec<[u32; 2]>,
    /// For each vertex, whether its faces (3 to 64 of them) form a closed
    /// manifold fan: each face's far edge (to c) is exactly one other face's
    /// near edge (to b), and no two share a near edge.
    closed: Vec<bool>,
}

/// Most faces around a vertex whose star can be flat.
const MAX_FAN: usize = 64;

impl Stars {
    fn new(n_vertices: usize, triangles: &[[u32; 3]], threads: Threads) -> Stars {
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
        let ring: Vec<[u32; 2]> = (0..n_vertices)
            .into_par_iter()
            .with_min_len(threads.min_len())
            .flat_map_iter(|v| {
                let faces = &star[incident[v] as usize..incident[v + 1] as usize];
                faces.iter().map(move |&f| {
                    let t = triangles[f as usize];
                    let k = t.iter().position(|&x| x as usize == v).unwrap_or(0);
                    [t[(k + 1) % 3], t[(k + 2) % 3]]
                })
            })
            .collect();
        let closed = (0..n_vertices)
            .into_par_iter()
            .with_min_len(threads.min_len())
            .map(|v| {
                let range = incident[v] as usize..incident[v + 1] as usize;
                let m = range.len();
                if !(3..=MAX_FAN).contains(&m) {
                    return false;
                }
                let mut ends = [0u32; MAX_FAN];
                let mut fars = [0u32; MAX_FAN];
                for (slot, e) in range.enumerate() {
                    [ends[slot], fars[slot]] = ring[e];
                }
                fars[..m]
                    .iter()
                    .all(|&c| ends[..m].iter().filter(|&&b| b == c).count() == 1)
                    && {
                        ends[..m].sort_unstable();
                        ends[..m].windows(2).all(|p| p[0] != p[1])
                    }
            })
            .collect();
        Stars {
            incident,
            star,
            ring,
            closed,
        }
    }

    /// For each vertex, whether its star (the faces around it) is flat enough
    /// that no two of its faces can cross: every face normal within 75° of the
    /// star's mean normal (so no two are folded back), and the faces' corner
    /// angles at the vertex, projected on the plane of that normal, winding
    /// once around it with one orientation (the star is a simple fan over that
    /// plane: its faces meet only at their shared corner and edges). Vertices
    /// on a boundary or a non-manifold edge, and faces with zero area, make the
    /// star not flat (their pairs are tested exactly). `faces` in the order of
    /// the triangles the stars were made from.
    fn is_flat(&self, v: usize, faces: &FrameFaces) -> bool {
        let (incident, star) = (&self.incident, &self.star);
        if !self.closed[v] {
            return false;
        }
        let range = incident[v] as usize..incident[v + 1] as usize;
        // The faces' normals, kept for the second pass (a closed star has at most MAX_FAN).
        let mut normals = [Vector3::zeros(); MAX_FAN];
        let mut mean = Vector3::zeros();
        for (slot, &f) in star[range.clone()].iter().enumerate() {
            let n = faces.normals[f as usize];
            if n == Vector3::zeros() {
                return false;
            }
            normals[slot] = n;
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
        // The star's corners are (classes of) vertices at these positions.
        let at = |x: u32| faces.positions[x as usize].coords;
        let p = at(v as u32);
        let mut total = 0.0;
        for (slot, e) in range.enumerate() {
            if normals[slot].dot(&mean) < 0.26 {
                return false;
            }
            let [b, c] = self.ring[e];
            let (eb, ec) = (at(b) - p, at(c) - p);
            let (bx, by) = (eb.dot(&u), eb.dot(&w));
            let (cx, cy) = (ec.dot(&u), ec.dot(&w));
            let Some(turn) = positive_turn(bx * cx + by * cy, bx * cy - by * cx) else {
                return false; // this face is flipped against the others in the plane
            };
            total += turn;
        }
        // The turns of a closed fan add up to 2πk exactly (each
        // face's far edge is the next one's near edge); the fan is
        // simple when k = 1, and the turns' approximation error
        // (below 0.002 each, at most 64 of them) cannot reach π.
        total < 3.0 * std::f64::consts::PI
    }
}

/// Whether each class's star is flat ([`Stars::is_flat`]), found when first
/// asked: most never are at a smooth frame, whose pairs lie in embedded
/// patches. Threads asking at once compute the same answer.
struct FlatStars<'a> {
    stars: &'a Stars,
    faces: &'a FrameFaces<'a>,
    /// Per class: 0 not yet known, 1 flat, 2 not flat.
    known: Vec<AtomicU8>,
}

impl<'a> FlatStars<'a> {
    fn new(stars: &'a Stars, faces: &'a FrameFaces<'a>) -> FlatStars<'a> {
        let known = (0..stars.closed.len()).map(|_| AtomicU8::new(0)).collect();
        FlatStars {
            stars,
            faces,
            known,
        }
    }

    fn get(&self, v: u32) -> bool {
        match self.known[v as usize].load(Ordering::Relaxed) {
            1 => true,
            2 => false,
            _ => {
                let flat = self.stars.is_flat(v as usize, self.faces);
                self.known[v as usize].store(if flat { 1 } else { 2 }, Ordering::Relaxed);
                flat
            }
        }
    }
}

/// The counter-clockwise turn `atan2(y, x)` from the direction (1, 0) to
/// `(x, y)` when it is positive (in (0, π]), within 0.002 rad; `None` when
/// `atan2` would give 0 or less (the signs of zeros as `atan2` takes them).
fn positive_turn(x: f64, y: f64) -> Option<f64> {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    if y < 0.0 || (y == 0.0 && (y.is_sign_negative() || !x.is_sign_negative())) {
        return None;
    }
    if y == 0.0 {
        return Some(PI); // +0 over a negative x (or −0)
    }
    let ax = x.abs();
    let (z, steep) = if y > ax {
        (ax / y, true)
    } else {
        (y / ax, false)
    };
    // atan on [0, 1] (error below 0.0015 rad).
    let a = FRAC_PI_4 * z - z * (z - 1.0) * (0.2447 + 0.0663 * z);
    let a = if steep { FRAC_PI_2 - a } else { a };
    Some(if x < 0.0 { PI - a } else { a })
}

/// Normals of faces sharing an edge whose dot is below this are folded back onto each other.
const FOLDED_BACK: f64 = -0.99;
/// An edge crossing a plane must meet it at an angle whose sine exceeds this.
const MIN_SINE: f64 = 1e-6;
/// A crossing point must lie inside the face by more than this, in barycentric terms.
const MIN_BARYCENTRIC: f64 = 1e-7;

/// Whether an edge of either face crosses the other's interior.
fn faces_cross(a: &Face, b: &Face) -> bool {
    edges_cross(b, a) || edges_cross(a, b)
}

/// Whether an edge of `e` crosses the interior of `f` ([`edge_hits`] for
/// each edge, with `e`'s corners' heights over `f`'s plane computed once:
/// when no two of them have strictly opposite signs no edge can cross).
fn edges_cross(e: &Face, f: &Face) -> bool {
    let d = e.p.map(|p| f.n.dot(&(p - f.p[0])));
    let below = d.iter().any(|&x| x < 0.0);
    let above = d.iter().any(|&x| x > 0.0);
    if !(below && above) {
        return false;
    }
    (0..3).any(|i| {
        let j = (i + 1) % 3;
        edge_hits(&e.p[i], &e.p[j], d[i], d[j], f)
    })
}

/// Whether the segment `p → q`, at heights `dp` and `dq` over the plane of
/// `f` (`f.n · (x − f.p[0])`), crosses that plane at an angle and meets `f`
/// strictly inside (every barycentric coordinate above the margin).
fn edge_hits(p: &Vector3<f64>, q: &Vector3<f64>, dp: f64, dq: f64, f: &Face) -> bool {
    if !((dp < 0.0 && dq > 0.0) || (dp > 0.0 && dq < 0.0)) {
        return false;
    }
    let e = q - p;
    let len = e.norm();
    if len == 0.0 {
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
    fn positive_turn_follows_atan2() {
        let mut rng = crate::util::splitmix::SplitMix64::new(3);
        let mut cases: Vec<(f64, f64)> = (0..100_000)
            .map(|_| {
                let s = 10f64.powf(rng.uniform() * 12.0 - 6.0);
                (
                    s * (2.0 * rng.uniform() - 1.0),
                    s * (2.0 * rng.uniform() - 1.0),
                )
            })
            .collect();
        for x in [0.0, -0.0, 1.0, -1.0] {
            for y in [0.0, -0.0, 1.0, -1.0] {
                cases.push((x, y));
            }
        }
        for (x, y) in cases {
            let exact = y.atan2(x);
            match positive_turn(x, y) {
                None => assert!(exact <= 0.0, "{x} {y}: {exact}"),
                Some(a) => assert!(
                    exact > 0.0 && (a - exact).abs() < 0.002,
                    "{x} {y}: {a} vs {exact}"
                ),
            }
        }
    }

    /// The hierarchy's pairs equal a test of every pair of faces (the same
    /// narrow phase), on a tube crushed into itself and on its noisy copies.
    #[test]
    fn audit_finds_the_pairs_a_quadratic_loop_finds() {
        let tube = crate::mesh::procedural::s_bend_bumpy(1.0, 4.0, 16, 40, true).mesh;
        let audit = Audit::new(&tube.positions, &tube.triangles);
        let mut rng = crate::util::splitmix::SplitMix64::new(11);
        for amount in [0.0, 0.05, 0.3, 1.0] {
            // Squash the tube flat and shake it: walls pass through each other.
            let moved: Vec<Point3<f64>> = tube
                .positions
                .iter()
                .map(|p| {
                    let noise = Vector3::new(rng.uniform(), rng.uniform(), rng.uniform())
                        - Vector3::repeat(0.5);
                    Point3::new(p.x, p.y * (1.0 - 0.9 * amount), p.z) + noise * 0.2 * amount
                })
                .collect();
            let found = audit.pairs(&moved, Threads::All);
            assert_eq!(audit.pairs(&moved, Threads::One), found, "one thread");
            let direct = audit.with_narrow_phase(&moved, Threads::All, |narrow| {
                // Every pair of faces whose boxes overlap, by a quadratic loop.
                let n = narrow.faces.normals.len();
                let order = audit.bvh.order();
                let mut out = Vec::new();
                for i in 0..n {
                    for j in i + 1..n {
                        if narrow.faces.boxes[i].overlaps(&narrow.faces.boxes[j])
                            && narrow.crosses(i, j)
                        {
                            let (f, g) = (order[i], order[j]);
                            out.push((f.min(g), f.max(g)));
                        }
                    }
                }
                out.sort_unstable();
                out
            });
            assert_eq!(found, direct, "amount {amount}");
            if amount == 1.0 {
                assert!(
                    !found.is_empty(),
                    "amount {amount}: the squashed tube crosses itself"
                );
            } else if amount == 0.0 {
                assert!(found.is_empty());
            }
        }
    }

    /// The walk without the embedded-patch certificates (the reference they
    /// must not change).
    fn uncertified_pairs(audit: &Audit, positions: &[Point3<f64>]) -> Vec<(u32, u32)> {
        audit.with_narrow_phase(positions, Threads::All, |narrow| {
            audit.bvh.overlapping_pairs(
                |i| narrow.faces.boxes[i],
                |i, j| narrow.crosses(i, j),
                |_| false,
                Threads::All,
            )
        })
    }

    /// A strip of `turns` turns about the z axis, rising and falling so
    /// that after one turn it comes back below, then above, itself: every
    /// normal within 8° of +z, one boundary loop, and (past one turn) the
    /// second layer passing through the first.
    fn winding_ramp(turns: f64) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        let (along, across) = (240usize, 6usize);
        let end = turns * std::f64::consts::TAU;
        let mut p = Vec::new();
        for i in 0..=along {
            let t = end * i as f64 / along as f64;
            let h = 0.01 * (t - std::f64::consts::TAU).powi(2);
            for j in 0..=across {
                let r = 1.0 + j as f64 / across as f64;
                p.push(Point3::new(r * t.cos(), r * t.sin(), h));
            }
        }
        let at = |i: usize, j: usize| (i * (across + 1) + j) as u32;
        let mut t = Vec::new();
        for i in 0..along {
            for j in 0..across {
                t.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
                t.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
            }
        }
        (p, t)
    }

    /// The certificates skip no crossing: the audit finds exactly the pairs
    /// the uncertified walk finds, on a tube bent smoothly (most of its
    /// pairs certified away), the same tube with a wall pushed through the
    /// other and with a local crumple, and a ramp that winds through itself
    /// with every normal facing up (its boundary, seen from above, crosses
    /// itself).
    #[test]
    fn certified_patches_skip_no_crossing() {
        let tube = crate::mesh::procedural::s_bend_bumpy(1.0, 4.0, 48, 160, true).mesh;
        let audit = Audit::new(&tube.positions, &tube.triangles);
        let bend = |p: &Point3<f64>, k: f64| {
            let (s, c) = (k * p.x).sin_cos();
            Point3::new(s * (p.z + 1.0 / k), p.y, c * (p.z + 1.0 / k) - 1.0 / k)
        };
        let mut rng = crate::util::splitmix::SplitMix64::new(5);
        let mut cases: Vec<(&str, Vec<Point3<f64>>, bool)> = Vec::new();
        for k in [0.05, 0.2] {
            let bent: Vec<Point3<f64>> = tube.positions.iter().map(|p| bend(p, k)).collect();
            cases.push(("bent", bent.clone(), false));
            // One vertex pushed through the tube's axis and out the far wall.
            let mut dented = bent.clone();
            let v = tube.positions.len() / 2;
            let rest = &tube.positions;
            // The far wall: the farthest vertex within a diameter and a bit.
            let far = (0..rest.len())
                .filter(|&u| (rest[u] - rest[v]).norm() < 2.2)
                .max_by(|&a, &b| {
                    (rest[a] - rest[v])
                        .norm()
                        .total_cmp(&(rest[b] - rest[v]).norm())
                })
                .unwrap();
            let through = (dented[far] - dented[v]) * 1.2;
            dented[v] += through;
            cases.push(("dented", dented, true));
            // A patch of the wall crumpled: vertices near one point jittered by an edge length.
            let mut crumpled = bent.clone();
            let p0 = crumpled[tube.positions.len() / 3];
            for q in crumpled.iter_mut() {
                if (*q - p0).norm() < 0.4 {
                    *q += Vector3::new(rng.uniform(), rng.uniform(), rng.uniform())
                        .map(|x| x - 0.5)
                        * 0.15;
                }
            }
            cases.push(("crumpled", crumpled, true));
        }
        for (name, positions, crossing) in &cases {
            let found = audit.pairs(positions, Threads::All);
            assert_eq!(found, uncertified_pairs(&audit, positions), "{name}");
            assert_eq!(
                audit.pairs(positions, Threads::One),
                found,
                "{name}, one thread"
            );
            assert_eq!(
                !found.is_empty(),
                *crossing,
                "{name}: {} pairs",
                found.len()
            );
        }
        // Random bends and twists with a random patch of the wall shaken,
        // from a barely visible to a tearing amount.
        let small = crate::mesh::procedural::s_bend_bumpy(1.0, 4.0, 24, 64, true).mesh;
        let audit_small = Audit::new(&small.positions, &small.triangles);
        let mut crossings = 0;
        for case in 0..40 {
            let k = 0.02 + 0.4 * rng.uniform();
            let twist = 2.0 * rng.uniform() - 1.0;
            let p0 = small.positions[(rng.uniform() * small.positions.len() as f64) as usize];
            let (reach, amount) = (0.2 + rng.uniform(), 0.3 * rng.uniform().powi(2));
            let moved: Vec<Point3<f64>> = small
                .positions
                .iter()
                .map(|p| {
                    let (s, c) = (twist * p.x).sin_cos();
                    let mut q = bend(&Point3::new(p.x, c * p.y - s * p.z, s * p.y + c * p.z), k);
                    if (p - p0).norm() < reach {
                        q += Vector3::new(rng.uniform(), rng.uniform(), rng.uniform())
                            .map(|x| x - 0.5)
                            * amount;
                    }
                    q
                })
                .collect();
            let found = audit_small.pairs(&moved, Threads::One);
            assert_eq!(
                found,
                uncertified_pairs(&audit_small, &moved),
                "case {case}"
            );
            crossings += usize::from(!found.is_empty());
        }
        assert!(
            crossings > 5 && crossings < 35,
            "{crossings} of 40 cases cross"
        );
        for (turns, crossing) in [(0.9, false), (1.8, true)] {
            let (p, t) = winding_ramp(turns);
            let audit = Audit::new(&p, &t);
            let found = audit.pairs(&p, Threads::All);
            assert_eq!(found, uncertified_pairs(&audit, &p), "{turns} turns");
            assert_eq!(!found.is_empty(), crossing, "{turns} turns");
        }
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
