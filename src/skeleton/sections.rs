//! Cross sections (paper §4.1): cut the tube with a plane, assemble the cut
//! segments into closed loops, and keep the loop closest to the centerline
//! point. Cuts use a k-d tree over triangle centroids so each costs only the
//! triangles near the point.
//!
//! When a section is cut again with a slightly moved plane (re-centring,
//! Algorithm 1), [`SectionCutter::walk`] follows the surface instead: from a
//! mesh edge of the previous loop that the new plane still crosses, it walks
//! from face to face around the tube. That costs the loop's length, not the
//! triangles in a ball, and keeps the same part of the tube (a coil touching
//! its neighbour in space does not lend it its wall).

use crate::mesh::spatial::PointIndex;
use nalgebra::{Point3, Vector3};
use rustc_hash::{FxHashMap as HashMap, FxHashSet};

/// No face across an edge (a boundary, or a non-manifold edge).
const NO_FACE: u32 = u32::MAX;

/// Cuts one tube (a subset of a mesh's triangles) with planes.
pub struct SectionCutter<'a> {
    positions: &'a [Point3<f64>],
    triangles: Vec<[u32; 3]>,
    centroids: PointIndex,
    /// The faces on each undirected edge `(min, max)`, sorted by edge: one
    /// (boundary), two, or more (non-manifold, where walks stop).
    edge_faces: Vec<((u32, u32), EdgeFaces)>,
    /// Per face and edge `k` (`3f + k`): the face across it, or [`NO_FACE`].
    across: Vec<u32>,
    /// Vertex neighbours (CSR: `neighbours[offsets[v]..offsets[v + 1]]`),
    /// for walking from a seed toward a plane that has moved off it.
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
    /// Largest distance from a triangle's centroid to its corners.
    max_reach: f64,
    /// Cuts done, and those redone over every triangle (for diagnostics).
    pub cuts: std::sync::atomic::AtomicUsize,
    pub full_cuts: std::sync::atomic::AtomicUsize,
}

/// One closed loop of a plane cut.
#[derive(Clone, Debug)]
pub struct CutLoop {
    pub points: Vec<Point3<f64>>,
    /// The mesh edge each point lies on, as `[min, max]` vertex ids.
    pub edges: Vec<[u32; 2]>,
    /// Whether the loop, seen in its plane, winds around the cut's centre point.
    pub contains_center: bool,
    /// Smallest distance from the centre point to the loop's points.
    pub distance: f64,
    /// Area enclosed in the plane.
    pub area: f64,
}

/// The faces incident to one edge, for walks.
#[derive(Clone, Copy, Debug)]
enum EdgeFaces {
    One(u32),
    Two(u32, u32),
    Many,
}

impl<'a> SectionCutter<'a> {
    /// Index the triangles `triangles` of `positions` for cutting.
    pub fn new(positions: &'a [Point3<f64>], triangles: Vec<[u32; 3]>) -> SectionCutter<'a> {
        use rayon::prelude::*;
        // Every half-edge (face f, edge k: t[k] → t[k + 1], numbered 3f + k)
        // under its undirected edge's key, sorted: each edge's half-edges
        // are one run, in face order (no hashing; in parallel).
        let key = |a: u32, b: u32| (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
        let mut half_edges: Vec<(u64, u32)> = (0..3 * triangles.len())
            .into_par_iter()
            .map(|h| {
                let (t, k) = (triangles[h / 3], h % 3);
                (key(t[k], t[(k + 1) % 3]), h as u32)
            })
            .collect();
        half_edges.par_sort_unstable();
        // One pass over the runs: each edge's faces in face order (one, two
        // distinct, or more), and across each half-edge of a two-face edge
        // (t[k], t[k + 1]) the other face — NO_FACE at a boundary or a
        // non-manifold edge — so a walk steps from face to face without
        // looking its edges up.
        let mut edge_faces: Vec<((u32, u32), EdgeFaces)> =
            Vec::with_capacity(half_edges.len() / 2 + 1);
        let mut across = vec![NO_FACE; 3 * triangles.len()];
        let mut start = 0;
        while start < half_edges.len() {
            let k = half_edges[start].0;
            let end = start + half_edges[start..].iter().take_while(|h| h.0 == k).count();
            let run = &half_edges[start..end];
            let mut state = EdgeFaces::One(run[0].1 / 3);
            for &(_, h) in &run[1..] {
                let f = h / 3;
                state = match state {
                    EdgeFaces::One(g) if g != f => EdgeFaces::Two(g, f),
                    EdgeFaces::One(g) => EdgeFaces::One(g),
                    _ => EdgeFaces::Many,
                };
            }
            if let EdgeFaces::Two(g, h) = state {
                for &(_, half) in run {
                    across[half as usize] = if half / 3 == g { h } else { g };
                }
            }
            edge_faces.push((((k >> 32) as u32, k as u32), state));
            start = end;
        }
        drop(half_edges);
        let mut degree = vec![0u32; positions.len() + 1];
        for &((a, b), _) in &edge_faces {
            degree[a as usize] += 1;
            degree[b as usize] += 1;
        }
        let mut offsets = Vec::with_capacity(degree.len());
        let mut sum = 0u32;
        for d in &degree {
            offsets.push(sum);
            sum += d;
        }
        let mut fill = offsets.clone();
        let mut neighbours = vec![0u32; sum as usize];
        for &((a, b), _) in &edge_faces {
            neighbours[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
            neighbours[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }
        let centroids: Vec<Point3<f64>> = triangles
            .par_iter()
            .map(|t| {
                let p = t.map(|i| positions[i as usize]);
                Point3::from((p[0].coords + p[1].coords + p[2].coords) / 3.0)
            })
            .collect();
        let max_reach = triangles
            .par_iter()
            .zip(&centroids)
            .map(|(t, c)| {
                t.iter()
                    .map(|&i| (positions[i as usize] - c).norm())
                    .fold(0.0, f64::max)
            })
            .reduce(|| 0.0, f64::max);
        let centroids = PointIndex::new(&centroids);
        SectionCutter {
            positions,
            edge_faces,
            across,
            offsets,
            neighbours,
            centroids,
            triangles,
            max_reach,
            cuts: Default::default(),
            full_cuts: Default::default(),
        }
    }

    /// From vertex `v`, greedy steps to the neighbour nearest the plane
    /// (`side`: signed distance) until an edge crosses it: that edge, or
    /// `None` when the steps stop getting closer (a fold) or run too long.
    fn toward_plane(&self, mut v: u32, side: &impl Fn(u32) -> f64) -> Option<[u32; 2]> {
        let neighbours = |v: u32| {
            let (a, b) = (self.offsets[v as usize], self.offsets[v as usize + 1]);
            &self.neighbours[a as usize..b as usize]
        };
        let positive = side(v) >= 0.0;
        for _ in 0..4096 {
            let d = side(v).abs();
            let mut best = (d, v);
            for &u in neighbours(v) {
                let s = side(u);
                if (s >= 0.0) != positive {
                    return Some([v.min(u), v.max(u)]);
                }
                if s.abs() < best.0 {
                    best = (s.abs(), u);
                }
            }
            if best.1 == v {
                return None;
            }
            v = best.1;
        }
        None
    }

    /// The closed loop that the plane through `center` with unit `normal`
    /// cuts through the faces around one of the `seeds` (mesh edges, `[min,
    /// max]`, typically the previous loop of this section), found by walking
    /// over the surface from a seed edge the plane crosses. The first closed
    /// loop that winds around `center` wins; `None` when no seed edge is
    /// crossed, the walk reaches a boundary or a non-manifold edge, or no
    /// loop found winds around `center` (the caller then cuts afresh).
    pub fn walk(
        &self,
        center: &Point3<f64>,
        normal: &Vector3<f64>,
        seeds: &[[u32; 2]],
    ) -> Option<CutLoop> {
        let side = |v: u32| (self.positions[v as usize] - center).dot(normal);
        let crosses = |a: u32, b: u32| (side(a) >= 0.0) != (side(b) >= 0.0);
        let point_on = |a: u32, b: u32| {
            // Ordered by position, not by id: the same surface gives the
            // same points whatever its numbering.
            let (pa, pb) = (self.positions[a as usize], self.positions[b as usize]);
            let (i, j) = if (pa.x, pa.y, pa.z) <= (pb.x, pb.y, pb.z) {
                (a, b)
            } else {
                (b, a)
            };
            let (di, dj) = (side(i), side(j));
            let w = di / (di - dj);
            let (pi, pj) = (self.positions[i as usize], self.positions[j as usize]);
            pi + (pj - pi) * w
        };
        let limit = 4 * self.triangles.len().min(1 << 22) + 16;
        let mut tried: FxHashSet<(u32, u32)> = Default::default();
        // The plane may have moved off the old loop: from a few of its
        // vertices, step over the surface toward the plane until an edge
        // crosses it.
        let moved: Vec<[u32; 2]>;
        let seeds = if seeds.iter().any(|e| crosses(e[0], e[1])) {
            seeds
        } else {
            let step = (seeds.len() / 4).max(1);
            moved = seeds
                .iter()
                .step_by(step)
                .filter_map(|e| self.toward_plane(e[0], &side))
                .collect();
            &moved
        };
        for seed in seeds {
            let start = (seed[0].min(seed[1]), seed[0].max(seed[1]));
            if !crosses(start.0, start.1) || tried.contains(&start) {
                continue;
            }
            let first_face = match self
                .edge_faces
                .binary_search_by_key(&start, |e| e.0)
                .map(|i| self.edge_faces[i].1)
            {
                Ok(EdgeFaces::One(f) | EdgeFaces::Two(f, _)) => f,
                _ => continue,
            };
            let mut points = vec![point_on(start.0, start.1)];
            let mut edges = vec![[start.0, start.1]];
            let (mut face, mut entry) = (first_face, start);
            let mut closed = false;
            for _ in 0..limit {
                let t = self.triangles[face as usize];
                // The other edge of this face that the plane crosses.
                let exit = (0..3)
                    .map(|k| (k, (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
                    .find(|&(_, e)| e != entry && crosses(e.0, e.1));
                let Some((k, exit)) = exit else { break };
                if exit == start {
                    closed = true;
                    break;
                }
                points.push(point_on(exit.0, exit.1));
                edges.push([exit.0, exit.1]);
                let next = self.across[3 * face as usize + k];
                if next == NO_FACE {
                    break; // a boundary or a non-manifold edge
                }
                face = next;
                entry = exit;
            }
            // Remember the edges of a loop that is not the one, so that no
            // other seed on it walks it again.
            let edges = if closed && points.len() >= 3 {
                let l = describe_loop(points, edges, center, normal);
                if l.contains_center {
                    return Some(l);
                }
                l.edges
            } else {
                edges
            };
            tried.extend(edges.iter().map(|e| (e[0], e[1])));
        }
        None
    }

    /// The nearest hit of the ray `origin + t·dir` (unit `dir`, 0 < t ≤
    /// `max_t`) with the tube's faces, and the unit normal of the face hit
    /// (Möller–Trumbore over the faces near the segment).
    pub fn ray_hit(
        &self,
        origin: &Point3<f64>,
        dir: &Vector3<f64>,
        max_t: f64,
    ) -> Option<(Point3<f64>, Vector3<f64>)> {
        let mid = origin + dir * (0.5 * max_t);
        let mut best: Option<(f64, usize)> = None;
        for f in self.centroids.within(&mid, 0.5 * max_t + self.max_reach) {
            let corners = self.triangles[f].map(|i| self.positions[i as usize]);
            let Some(t) = crate::mesh::intersect::ray_triangle(origin, dir, corners) else {
                continue;
            };
            if t > 0.0 && t <= max_t && best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, f));
            }
        }
        let (t, f) = best?;
        let [a, b, c] = self.triangles[f].map(|i| self.positions[i as usize]);
        let n = (b - a).cross(&(c - a)).try_normalize(0.0).unwrap_or(*dir);
        Some((origin + dir * t, n))
    }

    /// The fraction of a loop's length that runs over faces nearly parallel
    /// to its plane (|n_face · normal| > 0.95): a plane that cuts a flat cap
    /// or the very tip of a dome, not the tube's wall.
    pub fn parallel_fraction(&self, l: &CutLoop, normal: &Vector3<f64>) -> f64 {
        let m = l.points.len();
        let (mut along, mut total) = (0.0, 0.0);
        for i in 0..m {
            let j = (i + 1) % m;
            let len = (l.points[j] - l.points[i]).norm();
            total += len;
            let (a, b) = (l.edges[i], l.edges[j]);
            // The face holding the segment has the vertices of both edges.
            let mut v = [a[0], a[1], b[0], b[1]];
            v.sort_unstable();
            let mut face = [v[0], 0, 0];
            let mut k = 1;
            for &x in &v[1..] {
                if x != face[k - 1] && k < 3 {
                    face[k] = x;
                    k += 1;
                }
            }
            if k < 3 {
                continue;
            }
            let [p, q, r] = face.map(|x| self.positions[x as usize]);
            let n = (q - p).cross(&(r - p));
            let nn = n.norm();
            if nn > 0.0 && (n.dot(normal) / nn).abs() > 0.95 {
                along += len;
            }
        }
        if total > 0.0 {
            along / total
        } else {
            0.0
        }
    }

    /// All closed loops where the plane through `center` with unit `normal`
    /// cuts the triangles within `radius` of `center` (`None`: every triangle).
    pub fn loops(
        &self,
        center: &Point3<f64>,
        normal: &Vector3<f64>,
        radius: Option<f64>,
    ) -> Vec<CutLoop> {
        self.loops_and_open_chains(center, normal, radius).0
    }

    /// As [`Self::loops`], and whether some cut segments did not close into loops.
    fn loops_and_open_chains(
        &self,
        center: &Point3<f64>,
        normal: &Vector3<f64>,
        radius: Option<f64>,
    ) -> (Vec<CutLoop>, bool) {
        use std::sync::atomic::Ordering::Relaxed;
        if radius.is_some() {
            self.cuts.fetch_add(1, Relaxed);
        } else {
            self.full_cuts.fetch_add(1, Relaxed);
        }
        // Signed distance per vertex, with 0 counted as positive (symbolic perturbation).
        let side = |v: u32| -> f64 { (self.positions[v as usize] - center).dot(normal) };
        let straddles = |f: &usize| {
            let t = self.triangles[*f];
            let a = side(t[0]) >= 0.0;
            a != (side(t[1]) >= 0.0) || a != (side(t[2]) >= 0.0)
        };
        // Only the faces the plane crosses, in index order (the ball around
        // the point holds a whole stretch of tube; most of it is off the plane).
        let candidates: Vec<usize> = match radius {
            Some(r) => {
                let mut c = self.centroids.within(center, r + self.max_reach);
                c.retain(straddles);
                c.sort_unstable();
                c
            }
            None => {
                // Over every triangle: each vertex's side once, then a pass over the faces.
                let above: Vec<bool> = (0..self.positions.len() as u32)
                    .map(|v| side(v) >= 0.0)
                    .collect();
                self.triangles
                    .iter()
                    .enumerate()
                    .filter(|(_, t)| {
                        let a = t.map(|v| above[v as usize]);
                        !(a[0] == a[1] && a[1] == a[2])
                    })
                    .map(|(f, _)| f)
                    .collect()
            }
        };
        let mut points: HashMap<(u32, u32), usize> = HashMap::default();
        let mut point_pos: Vec<Point3<f64>> = Vec::new();
        let mut point_edge: Vec<[u32; 2]> = Vec::new();
        let mut segments: Vec<[usize; 2]> = Vec::new();
        for &f in &candidates {
            let t = self.triangles[f];
            let d = t.map(side);
            let pos = d.map(|x| x >= 0.0);
            if pos[0] == pos[1] && pos[1] == pos[2] {
                continue;
            }
            let mut ends = [0usize; 2];
            let mut n = 0;
            for k in 0..3 {
                let (a, b) = (k, (k + 1) % 3);
                if pos[a] != pos[b] {
                    let key = (t[a].min(t[b]), t[a].max(t[b]));
                    let id = *points.entry(key).or_insert_with(|| {
                        let (i, j) = (t[a] as usize, t[b] as usize);
                        let (di, dj) = (d[a], d[b]);
                        let w = di / (di - dj);
                        point_pos
                            .push(self.positions[i] + (self.positions[j] - self.positions[i]) * w);
                        point_edge.push([key.0, key.1]);
                        point_pos.len() - 1
                    });
                    if n < 2 {
                        ends[n] = id;
                    }
                    n += 1;
                }
            }
            if n == 2 && ends[0] != ends[1] {
                segments.push(ends);
            }
        }
        let (loops, open) = assemble_loops(&point_pos, &segments);
        (
            loops
                .into_iter()
                .map(|ids| {
                    let edges = ids.iter().map(|&i| point_edge[i]).collect();
                    describe_loop(
                        ids.iter().map(|&i| point_pos[i]).collect(),
                        edges,
                        center,
                        normal,
                    )
                })
                .collect(),
            open,
        )
    }

    /// The loop around `center` without a previous loop to walk from: a
    /// walk from the face nearest the point, stepped onto the plane, and
    /// only when that finds no loop around the point, [`Self::section`]
    /// (the bounded cut scans every face within `reach`, which at a
    /// million vertices is most of the skeleton's time).
    pub fn seek(&self, center: &Point3<f64>, normal: &Vector3<f64>, reach: f64) -> Option<CutLoop> {
        let near = self
            .centroids
            .nearest(center)
            .map(|(f, _)| self.triangles[f])
            .map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]]);
        near.and_then(|seeds| self.walk(center, normal, &seeds))
            .or_else(|| self.section(center, normal, reach))
    }

    /// The cross section at `center`: the closed loop that winds around it
    /// (the smallest such), else the nearest loop if it passes within a
    /// quarter of `reach` (a centerline point just outside a noisy wall).
    /// `reach` bounds the search; when the chosen loop comes near that bound
    /// the cut is redone over all triangles.
    pub fn section(
        &self,
        center: &Point3<f64>,
        normal: &Vector3<f64>,
        reach: f64,
    ) -> Option<CutLoop> {
        let pick = |loops: Vec<CutLoop>| -> Option<CutLoop> {
            let mut containing: Vec<CutLoop> = loops
                .iter()
                .filter(|l| l.contains_center)
                .cloned()
                .collect();
            if !containing.is_empty() {
                containing.sort_by(|a, b| a.area.total_cmp(&b.area));
                return containing.into_iter().next();
            }
            loops
                .into_iter()
                .filter(|l| l.distance < 0.25 * reach)
                .min_by(|a, b| a.distance.total_cmp(&b.distance))
        };
        let (loops, open_chains) = self.loops_and_open_chains(center, normal, Some(reach));
        let near_bound = |l: &CutLoop| l.points.iter().any(|p| (p - center).norm() >= reach * 0.9);
        match pick(loops) {
            Some(l) if !near_bound(&l) && (l.contains_center || !open_chains) => Some(l),
            // The cut reached the search bound, or left open chains: redo it over every triangle.
            Some(_) => pick(self.loops(center, normal, None)),
            None if open_chains => pick(self.loops(center, normal, None)),
            None => None,
        }
    }
}

/// Chain segments (pairs of point ids) into closed loops; open chains are
/// dropped, and the flag says whether there were any.
fn assemble_loops(points: &[Point3<f64>], segments: &[[usize; 2]]) -> (Vec<Vec<usize>>, bool) {
    let mut open = false;
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); points.len()];
    for (s, seg) in segments.iter().enumerate() {
        incident[seg[0]].push(s);
        incident[seg[1]].push(s);
    }
    let mut used = vec![false; segments.len()];
    let mut loops = Vec::new();
    for start in 0..segments.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let first = segments[start][0];
        let mut chain = vec![first];
        let mut current = segments[start][1];
        let mut closed = false;
        loop {
            if current == first {
                closed = true;
                break;
            }
            chain.push(current);
            let next = incident[current].iter().copied().find(|&s| !used[s]);
            match next {
                Some(s) => {
                    used[s] = true;
                    let seg = segments[s];
                    current = if seg[0] == current { seg[1] } else { seg[0] };
                }
                None => break,
            }
        }
        if closed && chain.len() >= 3 {
            loops.push(chain);
        } else if !closed {
            open = true;
        }
    }
    (loops, open)
}

fn describe_loop(
    mut points: Vec<Point3<f64>>,
    mut edges: Vec<[u32; 2]>,
    center: &Point3<f64>,
    normal: &Vector3<f64>,
) -> CutLoop {
    let u = crate::curve::frames::any_perpendicular(normal);
    let v = normal.cross(&u);
    // One form per loop, however it was found (walked from any seed, in
    // either direction, or assembled from a cut): starting at its smallest
    // point (by coordinates), counter-clockwise about the normal. Later sums then see the
    // same points in the same order.
    if let Some(k) = (0..points.len()).min_by(|&i, &j| {
        let (p, q) = (points[i], points[j]);
        (p.x, p.y, p.z)
            .partial_cmp(&(q.x, q.y, q.z))
            .unwrap_or(std::cmp::Ordering::Equal)
    }) {
        points.rotate_left(k);
        edges.rotate_left(k);
    }
    let turn: f64 = (0..points.len())
        .map(|i| {
            let (a, b) = (points[i] - center, points[(i + 1) % points.len()] - center);
            a.cross(&b).dot(normal)
        })
        .sum();
    if turn < 0.0 && points.len() > 1 {
        points[1..].reverse();
        edges[1..].reverse();
    }
    let uv: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            let d = p - center;
            (d.dot(&u), d.dot(&v))
        })
        .collect();
    let n = uv.len();
    let mut area2 = 0.0;
    let mut winding = 0i32;
    for i in 0..n {
        let (x0, y0) = uv[i];
        let (x1, y1) = uv[(i + 1) % n];
        area2 += x0 * y1 - x1 * y0;
        // Crossing-number test of the origin against edge (i, i+1).
        if (y0 > 0.0) != (y1 > 0.0) {
            let x = x0 + (x1 - x0) * (0.0 - y0) / (y1 - y0);
            if x > 0.0 {
                winding += 1;
            }
        }
    }
    let distance = points
        .iter()
        .map(|p| (p - center).norm())
        .fold(f64::INFINITY, f64::min);
    CutLoop {
        points,
        edges,
        contains_center: winding % 2 == 1,
        distance,
        area: 0.5 * area2.abs(),
    }
}

/// Area centroid of a planar closed loop (falls back to the vertex mean for a degenerate loop).
pub fn loop_centroid(points: &[Point3<f64>], normal: &Vector3<f64>) -> Point3<f64> {
    let n = points.len();
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n.max(1) as f64;
    let origin = Point3::from(mean);
    let mut area = 0.0;
    let mut acc = Vector3::zeros();
    for i in 0..n {
        let a = points[i] - origin;
        let b = points[(i + 1) % n] - origin;
        let w = a.cross(&b).dot(normal);
        area += w;
        acc += (a + b) * w;
    }
    if area.abs() < 1e-300 {
        origin
    } else {
        origin + acc / (3.0 * area)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn cylinder_section_is_a_circle_around_the_axis() {
        let mesh = procedural::straight_tube(1.0, 10.0, 48, 60, true);
        let cutter = SectionCutter::new(&mesh.positions, mesh.triangles.clone());
        let c = Point3::new(3.3, 0.0, 0.0);
        let loop_pts = cutter
            .section(&c, &Vector3::x(), 3.0)
            .expect("a section")
            .points;
        assert!(loop_pts.len() >= 48);
        for p in &loop_pts {
            assert!((p.x - 3.3).abs() < 1e-12);
            let r = (p.y * p.y + p.z * p.z).sqrt();
            assert!(r <= 1.0 + 1e-12 && r > 0.99);
        }
        let centroid = loop_centroid(&loop_pts, &Vector3::x());
        assert!((centroid - c).norm() < 1e-9);
    }

    #[test]
    fn a_walk_from_the_previous_loop_finds_the_same_loop_as_a_fresh_cut() {
        let tube = procedural::arc_tube(0.5, 2.0, std::f64::consts::PI, 32, 200, false);
        let cutter = SectionCutter::new(&tube.mesh.positions, tube.mesh.triangles.clone());
        let c = tube.axis[60];
        let t = (tube.axis[61] - tube.axis[59]).normalize();
        let fresh = cutter.section(&c, &t, 2.0).unwrap();
        // The plane moved a little: the old loop's edges still seed the walk.
        let c2 = c + t * 0.004;
        let t2 = (t + Vector3::new(0.0, 0.0, 0.01)).normalize();
        let walked = cutter.walk(&c2, &t2, &fresh.edges).expect("walk");
        let again = cutter.section(&c2, &t2, 2.0).unwrap();
        assert_eq!(walked.points.len(), again.points.len());
        assert!((walked.area - again.area).abs() < 1e-9 * again.area);
        // No seed crossed by the plane: no walk.
        let far = tube.axis[120];
        assert!(cutter.walk(&far, &t, &fresh.edges).is_none());
    }

    #[test]
    fn picks_the_loop_around_the_point_when_the_plane_cuts_twice() {
        // A U-shaped tube: a plane through one leg also cuts the other leg.
        let tube = procedural::arc_tube(0.5, 2.0, std::f64::consts::PI, 32, 200, false);
        let cutter = SectionCutter::new(&tube.mesh.positions, tube.mesh.triangles.clone());
        let c = tube.axis[10];
        let t = (tube.axis[11] - tube.axis[9]).normalize();
        let all = cutter.loops(&c, &t, None);
        assert!(!all.is_empty());
        let chosen = cutter.section(&c, &t, 2.0).unwrap().points;
        for p in &chosen {
            assert!((p - c).norm() < 0.51);
        }
    }
}
