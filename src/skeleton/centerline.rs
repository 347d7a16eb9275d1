//! The initial centerline (paper §4.2), after VMTK's idea: the path between
//! the tube's two extremities that stays as deep inside as possible.
//!
//! 1. Extremities: a double sweep of geodesic (edge-graph) distance; an
//!    extremity on a large boundary loop is an open end, represented by the
//!    loop's centroid.
//! 2. A coarse axis from geodesic level sets orients each vertex normal
//!    inward, whatever the file's winding.
//! 3. Medial points with inscribed-ball radius `R` by the shrinking-ball
//!    method (Ma, Bae, Choi 2012) on a k-d tree of the vertices.
//! 4. A minimal path through the medial balls with cost `length / R²`
//!    (Dijkstra), whose edges stay inside the union of two balls.

use crate::mesh::spatial::PointIndex;
use crate::mesh::topology::Adjacency;
use crate::skeleton::SkeletonError;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// A path through the balls: centres, radii, and the ball ids it visits.
type Route = (Vec<Point3<f64>>, Vec<f64>, Vec<usize>);

/// An end of the tube.
#[derive(Clone, Copy, Debug)]
pub struct TubeEnd {
    /// The end point: an open end's loop centroid, or the extremity vertex of a capped end.
    pub point: Point3<f64>,
    /// Whether the end is an open boundary loop.
    pub open: bool,
}

/// The initial centerline: a polyline from end to end with the inscribed radius along it.
#[derive(Clone, Debug)]
pub struct InitialCenterline {
    pub points: Vec<Point3<f64>>,
    /// Inscribed-ball radius at each point (ends copy their neighbour).
    pub radii: Vec<f64>,
    pub ends: [TubeEnd; 2],
    /// Median inscribed radius over the medial points on the path.
    pub typical_radius: f64,
}

#[derive(Copy, Clone, PartialEq)]
struct State {
    cost: f64,
    node: usize,
}
impl Eq for State {}
impl Ord for State {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then_with(|| other.node.cmp(&self.node))
    }
}
impl PartialOrd for State {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Dijkstra on a graph given by a neighbour function; returns (distance, predecessor).
fn dijkstra(
    n: usize,
    sources: &[usize],
    mut neighbours: impl FnMut(usize, &mut Vec<(usize, f64)>),
) -> (Vec<f64>, Vec<usize>) {
    let mut dist = vec![f64::INFINITY; n];
    let mut pred = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    for &s in sources {
        dist[s] = 0.0;
        heap.push(State { cost: 0.0, node: s });
    }
    let mut buf = Vec::new();
    while let Some(State { cost, node }) = heap.pop() {
        if cost > dist[node] {
            continue;
        }
        buf.clear();
        neighbours(node, &mut buf);
        for &(m, w) in &buf {
            let c = cost + w;
            if c < dist[m] {
                dist[m] = c;
                pred[m] = node;
                heap.push(State { cost: c, node: m });
            }
        }
    }
    (dist, pred)
}

/// Geodesic (edge-length) distances on the mesh from `sources`.
pub fn geodesic_distances(
    positions: &[Point3<f64>],
    adj: &Adjacency,
    sources: &[usize],
) -> Vec<f64> {
    dijkstra(positions.len(), sources, |v, out| {
        for &w in &adj.neighbors[adj.offsets[v]..adj.offsets[v + 1]] {
            out.push((w as usize, (positions[w as usize] - positions[v]).norm()));
        }
    })
    .0
}

/// Geodesic distance fields already computed, by source vertex: the end
/// search sweeps from both extremities, and the coarse axis and the surface
/// length between the ends sweep from the vertex nearest the first end —
/// for a closed end that is an extremity itself, so one sweep serves all
/// three. Each field is `#V` distances (8 bytes a vertex).
#[derive(Default)]
pub struct GeodesicFields {
    fields: Vec<(usize, Vec<f64>)>,
}

impl GeodesicFields {
    /// The distances from `source`, computed on first use.
    pub fn from_source(
        &mut self,
        positions: &[Point3<f64>],
        adj: &Adjacency,
        source: usize,
    ) -> &[f64] {
        let k = match self.fields.iter().position(|(s, _)| *s == source) {
            Some(k) => k,
            None => {
                let d = geodesic_distances(positions, adj, &[source]);
                self.fields.push((source, d));
                self.fields.len() - 1
            }
        };
        &self.fields[k].1
    }

    /// The distances from `source`: empty unless computed.
    pub fn get(&self, source: usize) -> &[f64] {
        self.fields
            .iter()
            .find(|(s, _)| *s == source)
            .map_or(&[], |(_, d)| d)
    }
}

fn farthest(dist: &[f64], members: &[usize]) -> Option<usize> {
    members
        .iter()
        .copied()
        .filter(|&v| dist[v].is_finite())
        .max_by(|&a, &b| dist[a].total_cmp(&dist[b]).then(b.cmp(&a)))
}

/// Find the two ends of the tube whose vertices are `members`.
///
/// The ends are the extremities of a geodesic double sweep (edge-graph
/// distance). An extremity on or next to a boundary loop — within a quarter
/// of the loop's perimeter along the surface — is an open end, represented
/// by that loop's centroid, provided the loop's perimeter is at least a
/// quarter of the largest loop's. Small holes elsewhere on the surface
/// (topological noise in scans) are not ends.
pub fn find_ends(
    positions: &[Point3<f64>],
    adj: &Adjacency,
    members: &[usize],
    loops: &[Vec<u32>],
    fields: &mut GeodesicFields,
) -> Result<[TubeEnd; 2], SkeletonError> {
    let perimeter = |l: &Vec<u32>| -> f64 {
        (0..l.len())
            .map(|i| (positions[l[(i + 1) % l.len()] as usize] - positions[l[i] as usize]).norm())
            .sum()
    };
    let largest = loops.iter().map(perimeter).fold(0.0, f64::max);
    let big: Vec<(&Vec<u32>, f64)> = loops
        .iter()
        .map(|l| (l, perimeter(l)))
        .filter(|(l, p)| l.len() >= 3 && *p >= 0.25 * largest && *p > 0.0)
        .collect();
    let centroid = |l: &Vec<u32>| -> Point3<f64> {
        let s = l
            .iter()
            .fold(Vector3::zeros(), |a, &v| a + positions[v as usize].coords);
        Point3::from(s / l.len() as f64)
    };
    let start = members
        .first()
        .copied()
        .ok_or_else(|| SkeletonError::NotATube("the mesh has no vertices".into()))?;
    let d0 = geodesic_distances(positions, adj, &[start]);
    let a = farthest(&d0, members).unwrap_or(start);
    drop(d0);
    let b = farthest(fields.from_source(positions, adj, a), members).unwrap_or(a);
    if a == b {
        return Err(SkeletonError::NotATube(
            "the surface has no two distinct extremities".into(),
        ));
    }
    fields.from_source(positions, adj, b);
    let (da, db) = (fields.get(a), fields.get(b));
    // The big loop at an extremity, if any (the nearest along the surface).
    let loop_at = |dist: &[f64]| -> Option<&Vec<u32>> {
        big.iter()
            .map(|(l, p)| {
                let d = l
                    .iter()
                    .map(|&v| dist[v as usize])
                    .fold(f64::INFINITY, f64::min);
                (*l, d, *p)
            })
            .filter(|(_, d, p)| *d <= 0.25 * p)
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(l, _, _)| l)
    };
    let end_at = |v: usize, dist: &[f64]| match loop_at(dist) {
        Some(l) => TubeEnd {
            point: centroid(l),
            open: true,
        },
        None => TubeEnd {
            point: positions[v],
            open: false,
        },
    };
    let (ea, eb) = (end_at(a, da), end_at(b, db));
    if std::env::var_os("TUBEMORPH_DEBUG").is_some() {
        eprintln!(
            "ends: {a} {:?} open {} and {b} {:?} open {}, geodesic {:.3}, {} big loops",
            ea.point,
            ea.open,
            eb.point,
            eb.open,
            da[b],
            big.len()
        );
    }
    if (ea.point - eb.point).norm() == 0.0 {
        return Err(SkeletonError::NotATube(
            "both extremities of the surface lie on one boundary loop: it is cut open along its length (a seam whose copies were not welded? raise the weld tolerance, --weld-tolerance)".into(),
        ));
    }
    // A stable order, independent of where the sweep started: the end at the smaller vertex index first.
    let key = |e: &TubeEnd, v: usize, dist: &[f64]| {
        if e.open {
            loop_at(dist)
                .and_then(|l| l.iter().copied().min())
                .unwrap_or(v as u32) as usize
        } else {
            v
        }
    };
    Ok(if key(&ea, a, da) <= key(&eb, b, db) {
        [ea, eb]
    } else {
        [eb, ea]
    })
}

/// Coarse axis: centroids of vertex bins along the geodesic distances `d` (from the vertex nearest an end).
fn coarse_axis(
    positions: &[Point3<f64>],
    members: &[usize],
    d: &[f64],
    bins: usize,
) -> Vec<Point3<f64>> {
    let dmax = members
        .iter()
        .map(|&v| d[v])
        .filter(|x| x.is_finite())
        .fold(0.0, f64::max);
    let mut sum = vec![Vector3::zeros(); bins];
    let mut count = vec![0usize; bins];
    for &v in members {
        if !d[v].is_finite() || dmax <= 0.0 {
            continue;
        }
        let b = ((d[v] / dmax) * bins as f64).min(bins as f64 - 1.0) as usize;
        sum[b] += positions[v].coords;
        count[b] += 1;
    }
    (0..bins)
        .filter(|&b| count[b] > 0)
        .map(|b| Point3::from(sum[b] / count[b] as f64))
        .collect()
}

/// Inward unit normals: the area-weighted normal, signed to point toward the nearest coarse axis point.
fn inward_normals(
    positions: &[Point3<f64>],
    normals: &[Vector3<f64>],
    members: &[usize],
    axis: &[Point3<f64>],
) -> Vec<Vector3<f64>> {
    let axis_index = PointIndex::new(axis);
    members
        .par_iter()
        .map(|&v| {
            let n = normals[v];
            match axis_index.nearest(&positions[v]) {
                Some((i, _)) if n.dot(&(axis[i] - positions[v])) < 0.0 => -n,
                _ => n,
            }
        })
        .collect()
}

/// Shrinking-ball medial point for surface point `p` with inward normal `n`:
/// the centre and radius of the largest empty ball touching `p`.
///
/// Every later ball touches `p` with the same normal and is smaller, so it
/// lies inside the current one: once the ball is near its fixed point (a
/// shrink kept more than 80 % of the radius) or already no larger than
/// about the tube's radius (at most 0.3 `r0`, where `r0` is four times the
/// distance to the coarse axis), the points within it, found by one range
/// query, answer all later nearest queries (the same answers, see
/// `nearest_among`), unless there are more than 4096 of them.
/// Such a ball's centre lies near the axis, where a whole ring of points is
/// almost equally far (exactly so on a tube of circular rings), and a query
/// of the whole surface visits all of them each time; a larger ball still
/// holds many points that a query prunes cheaply, so the tree answers
/// those.
pub fn shrink_ball(
    index: &PointIndex,
    positions: &[Point3<f64>],
    self_index: usize,
    p: &Point3<f64>,
    n: &Vector3<f64>,
    r0: f64,
) -> Option<(Point3<f64>, f64)> {
    shrink(index, positions, self_index, p, n, r0, true)
}

/// [`shrink_ball`], with the range query near the fixed point or
/// (`range_query` false) every step asking the tree.
fn shrink(
    index: &PointIndex,
    positions: &[Point3<f64>],
    self_index: usize,
    p: &Point3<f64>,
    n: &Vector3<f64>,
    r0: f64,
    range_query: bool,
) -> Option<(Point3<f64>, f64)> {
    let mut r = r0;
    let mut accepted: Option<(Point3<f64>, f64)> = None;
    let mut inside: Option<Vec<usize>> = None;
    let mut range_queried = false;
    for _ in 0..40 {
        let c = p + n * r;
        let (q_i, dist) = match &inside {
            None => index.nearest(&c)?,
            Some(candidates) => nearest_among(index, positions, candidates, &c)?,
        };
        if q_i == self_index || dist >= r * (1.0 - 1e-9) {
            return Some((c, r));
        }
        let q = positions[q_i];
        let d = q - p;
        let denom = 2.0 * n.dot(&d);
        if denom <= 0.0 {
            return accepted;
        }
        let r_new = d.norm_squared() / denom;
        if r_new.is_nan() || r_new >= r || !r_new.is_finite() {
            return Some((c, r));
        }
        // Denoising: a contact point right beside p (separation angle < ~20°) means noise, not the far wall.
        let c_new = p + n * r_new;
        let cos_sep = (p - c_new).normalize().dot(&(q - c_new).normalize());
        if cos_sep > 0.94 {
            return accepted;
        }
        let range_query_pays = r_new > NEAR_FIXED_POINT * r || r_new <= RING_SIZED * r0;
        r = r_new;
        accepted = Some((c_new, r_new));
        // Later centres move toward p by |n| a unit of radius (so the later
        // balls stay inside this one scaled by |n| when n is not quite
        // unit); the margins are far above their rounding.
        let reach = r_new * n.norm().max(1.0) * (1.0 + 1e-6) + 1e-9 * c_new.coords.amax();
        if let Some(candidates) = &mut inside {
            // The next balls lie inside this smaller one too.
            let reach2 = reach * reach;
            candidates.retain(|&i| (positions[i] - c_new).norm_squared() <= reach2);
        } else if range_query && !range_queried && range_query_pays {
            let found = index.within(&c_new, reach);
            // A ball still full of points (a bumpy wall) stays with the
            // tree, whose queries prune them better than scans would.
            inside = (found.len() <= MAX_CANDIDATES).then_some(found);
            range_queried = true;
        }
    }
    accepted
}

/// A shrink that keeps more than this fraction of the radius: the ball is
/// near its fixed point, where the queries' centres lie near the axis.
const NEAR_FIXED_POINT: f64 = 0.8;

/// A ball of at most this fraction of the starting radius (four times the
/// distance to the coarse axis) is about the tube's size: its centre is near
/// the axis.
const RING_SIZED: f64 = 0.3;

/// Most points a ball's range query may hand the later steps.
const MAX_CANDIDATES: usize = 4096;

/// [`PointIndex::nearest`] to `c` when the nearest point lies among
/// `candidates` (or no candidate is nearer than the points outside them):
/// the candidate at the least squared distance, computed as the tree
/// computes it; on an exact tie the tree itself decides, as it would.
fn nearest_among(
    index: &PointIndex,
    positions: &[Point3<f64>],
    candidates: &[usize],
    c: &Point3<f64>,
) -> Option<(usize, f64)> {
    let mut best = (usize::MAX, f64::INFINITY);
    let mut tie = false;
    for &i in candidates {
        let x = &positions[i];
        let (dx, dy, dz) = (c.x - x.x, c.y - x.y, c.z - x.z);
        let d = dx * dx + dy * dy + dz * dz;
        if d < best.1 {
            best = (i, d);
            tie = false;
        } else if d == best.1 {
            tie = true;
        }
    }
    if tie || best.0 == usize::MAX {
        return index.nearest(c);
    }
    Some((best.0, best.1.max(0.0).sqrt()))
}

/// Merge medial balls whose centres share a grid cell of a third of the
/// median radius (many surface points give the same ball), so neighbours in
/// the graph lie along the tube rather than on top of each other.
fn cluster_balls(balls: &[(Point3<f64>, f64)]) -> (Vec<Point3<f64>>, Vec<f64>, f64) {
    let mut r: Vec<f64> = balls.iter().map(|b| b.1).collect();
    r.sort_by(f64::total_cmp);
    let cell = (r[r.len() / 2] / 3.0).max(1e-300);
    type Cell = (Vector3<f64>, f64, usize);
    let mut cells: std::collections::HashMap<(i64, i64, i64), Cell> =
        std::collections::HashMap::new();
    let mut order = Vec::new();
    for (c, radius) in balls {
        let key = (
            (c.x / cell).floor() as i64,
            (c.y / cell).floor() as i64,
            (c.z / cell).floor() as i64,
        );
        let e = cells.entry(key).or_insert_with(|| {
            order.push(key);
            (Vector3::zeros(), 0.0, 0)
        });
        e.0 += c.coords;
        e.1 += radius;
        e.2 += 1;
    }
    let (centres, radii) = order
        .iter()
        .map(|k| {
            let (sum, rs, n) = cells[k];
            (Point3::from(sum / n as f64), rs / n as f64)
        })
        .unzip();
    (centres, radii, cell)
}

/// Cost factor of a graph edge that leaves the union of its two balls.
const BRIDGE_PENALTY: f64 = 1000.0;

/// Dijkstra from end 0 to end 1 over the medial balls (nodes `0..m`, ends
/// `m`, `m + 1`), edges to the `k` nearest balls with cost `length / R̄²`,
/// times [`BRIDGE_PENALTY`] when the edge is longer than the larger radius
/// (it may leave the inside).
fn medial_path(
    index: &PointIndex,
    centres: &[Point3<f64>],
    radii: &[f64],
    ends: &[TubeEnd; 2],
    k: usize,
    slack: f64,
) -> (Vec<f64>, Vec<usize>) {
    let m = centres.len();
    let neighbours: Vec<Vec<(usize, f64)>> = (0..m)
        .into_par_iter()
        .map(|i| {
            index
                .nearest_n(&centres[i], k)
                .into_iter()
                .filter(|&(j, _)| j != i)
                .map(|(j, d)| {
                    let rr = 0.5 * (radii[i] + radii[j]);
                    // `slack`: balls thinner than the clustering grid also reach
                    // the clusters a cell or so away (a tail tapering to a point).
                    let big = radii[i].max(radii[j]);
                    let inside = d <= big + if big < 2.0 * slack { 1.5 * slack } else { 0.0 };
                    (j, d / (rr * rr) * if inside { 1.0 } else { BRIDGE_PENALTY })
                })
                .collect()
        })
        .collect();
    let end_links: Vec<Vec<(usize, f64)>> = ends
        .iter()
        .map(|e| {
            index
                .nearest_n(&e.point, k)
                .into_iter()
                // Like the other edges: a link that leaves the ball costs a
                // bridge (else a thin tail's tip links to a fat coil nearby).
                .map(|(j, d)| {
                    let allowance = if radii[j] < 2.0 * slack {
                        1.5 * slack
                    } else {
                        0.0
                    };
                    let penalty = if d <= radii[j] + allowance {
                        1.0
                    } else {
                        BRIDGE_PENALTY
                    };
                    (j, d / (radii[j] * radii[j]) * penalty)
                })
                .collect()
        })
        .collect();
    dijkstra(m + 2, &[m], |v, out| {
        if v < m {
            out.extend_from_slice(&neighbours[v]);
            for (e, links) in end_links.iter().enumerate() {
                if let Some(&(_, w)) = links.iter().find(|(j, _)| *j == v) {
                    out.push((m + e, w));
                }
            }
        } else {
            out.extend_from_slice(&end_links[v - m]);
        }
    })
}

/// The surface the medial balls shrink against: at most
/// [`BallSurface::MAX_POINTS`] of the tube's vertices (every `thin`-th
/// member, a deterministic stride), their k-d tree, and the mesh's vertex
/// normals. Independent of the ends, so it is built while they are
/// searched for.
pub struct BallSurface {
    vertices: Vec<usize>,
    positions: Vec<Point3<f64>>,
    index: PointIndex,
    normals: Vec<Vector3<f64>>,
}

impl BallSurface {
    /// A ball's centre lies near the axis, where a whole ring of points is
    /// almost equally far, so a nearest query costs about the ring's size;
    /// on a dense mesh a thinned surface gives the same balls to a fraction
    /// of the wall's spacing (the centerline is re-centred on the full
    /// surface afterwards).
    pub const MAX_POINTS: usize = 250_000;

    /// The thinned surface of the tube whose vertices are `members`;
    /// `normals` are the mesh's vertex normals (`#V`).
    pub fn new(
        positions: &[Point3<f64>],
        members: &[usize],
        normals: Vec<Vector3<f64>>,
    ) -> BallSurface {
        let thin = members.len().div_ceil(Self::MAX_POINTS).max(1);
        let vertices: Vec<usize> = members.iter().step_by(thin).copied().collect();
        let positions: Vec<Point3<f64>> = vertices.iter().map(|&v| positions[v]).collect();
        let index = PointIndex::new(&positions);
        BallSurface {
            vertices,
            positions,
            index,
            normals,
        }
    }
}

/// Extract the initial centerline of the tube whose vertices are `members`
/// (the largest component), between `ends`; the balls shrink against
/// `surface` ([`BallSurface::new`] of the same tube).
pub fn initial_centerline(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    adj: &Adjacency,
    members: &[usize],
    ends: [TubeEnd; 2],
    fields: &mut GeodesicFields,
    surface: &BallSurface,
) -> Result<InitialCenterline, SkeletonError> {
    let nearest_member = |p: &Point3<f64>| {
        members
            .iter()
            .copied()
            .min_by(|&a, &b| {
                (positions[a] - p)
                    .norm()
                    .total_cmp(&(positions[b] - p).norm())
            })
            .unwrap_or(0)
    };
    // One sweep from the vertex nearest the first end: the coarse axis's
    // bins and the surface length between the ends.
    let (first, last) = (
        nearest_member(&ends[0].point),
        nearest_member(&ends[1].point),
    );
    let from_first = fields.from_source(positions, adj, first);
    let along_surface = from_first[last];
    let axis = coarse_axis(positions, members, from_first, 64);
    let inward = inward_normals(positions, &surface.normals, &surface.vertices, &axis);
    let axis_index = PointIndex::new(&axis);
    let (member_positions, index) = (&surface.positions, &surface.index);
    // Sample at most 12k of the surface points for medial balls.
    let stride = member_positions.len().div_ceil(12_000).max(1);
    let samples: Vec<usize> = (0..member_positions.len()).step_by(stride).collect();
    let diag = {
        let (lo, hi) = member_positions
            .iter()
            .fold((member_positions[0], member_positions[0]), |(lo, hi), p| {
                (lo.inf(p), hi.sup(p))
            });
        (hi - lo).norm()
    };
    let balls: Vec<(Point3<f64>, f64)> = samples
        .par_iter()
        .filter_map(|&k| {
            let p = member_positions[k];
            let n = inward[k];
            if n.norm() < 0.5 {
                return None;
            }
            let r0 = axis_index
                .nearest(&p)
                .map_or(diag, |(_, d)| (4.0 * d).max(1e-9 * diag))
                .min(diag);
            shrink_ball(index, member_positions, k, &p, &n, r0)
        })
        .filter(|(_, r)| *r > 1e-9 * diag && r.is_finite())
        .collect();
    if balls.len() < 4 {
        return Err(SkeletonError::NotATube(format!(
            "only {} inscribed balls found; the surface does not enclose a tube",
            balls.len()
        )));
    }
    // Edges inside the balls cost length/R²; edges that leave them (needed
    // where thin parts or sparse sampling disconnect the graph) cost a
    // thousand times more, so the path takes them only as bridges.
    let route = |thin: bool| -> Option<Route> {
        let (centres, radii, cell) = cluster_balls(&balls);
        let slack = if thin { cell } else { 0.0 };
        let ball_index = PointIndex::new(&centres);
        let m = centres.len();
        let (mut dist, mut pred) = medial_path(&ball_index, &centres, &radii, &ends, 16, slack);
        if !dist[m + 1].is_finite() {
            (dist, pred) = medial_path(&ball_index, &centres, &radii, &ends, 64, slack);
        }
        if std::env::var_os("TUBEMORPH_DEBUG").is_some() {
            let reached = dist.iter().filter(|d| d.is_finite()).count();
            let mut rs = radii.clone();
            rs.sort_by(f64::total_cmp);
            eprintln!(
                "medial: {} balls, {} clusters, reached {reached}, radius quartiles {:.3} {:.3} {:.3}",
                balls.len(),
                m,
                rs[m / 4],
                rs[m / 2],
                rs[3 * m / 4],
            );
        }
        if !dist[m + 1].is_finite() {
            return None;
        }
        let mut path = vec![m + 1];
        while let Some(&last) = path.last() {
            if last == m {
                break;
            }
            path.push(pred[last]);
        }
        path.reverse();
        Some((centres, radii, path))
    };
    let length_of = |c: &[Point3<f64>], path: &[usize]| -> f64 {
        let m = c.len();
        let at = |v: usize| if v >= m { ends[v - m].point } else { c[v] };
        path.windows(2).map(|w| (at(w[1]) - at(w[0])).norm()).sum()
    };
    let mut found = route(false);
    // A path much shorter than the surface between the ends cut across (a
    // thin tail whose sparse balls did not connect): let balls thinner than
    // the clustering grid link to the clusters a cell or so away, and keep
    // the longer path.
    let short = |f: &Option<Route>| {
        f.as_ref()
            .is_none_or(|(c, _, p)| length_of(c, p) < 0.7 * along_surface)
    };
    if short(&found) {
        let retry = route(true);
        let len = |f: &Option<Route>| f.as_ref().map_or(0.0, |(c, _, p)| length_of(c, p));
        if len(&retry) > len(&found) {
            found = retry;
        }
    }
    let Some((centres, radii, mut path)) = found else {
        return Err(SkeletonError::NotATube(
            "no path through the inside of the surface joins its two ends".into(),
        ));
    };
    let m = centres.len();
    let inner: Vec<f64> = path.iter().filter(|&&v| v < m).map(|&v| radii[v]).collect();
    let mut sorted = inner.clone();
    sorted.sort_by(f64::total_cmp);
    let typical = sorted.get(sorted.len() / 2).copied().unwrap_or(diag * 0.05);
    // Capped ends: drop the surface extremity and the shallow balls next to
    // it, then extend the path along its end direction to the cap surface.
    let mut ends = ends;
    for side in 0..2 {
        if ends[side].open {
            continue;
        }
        if side == 1 {
            path.reverse();
        }
        path.remove(0);
        // Only the balls right at the cap (within a typical radius of the
        // extremity): a tail that tapers to a point is thin all along, and
        // is kept.
        let tip = ends[side].point;
        while path.len() > 3
            && path[0] < m
            && radii[path[0]] < 0.5 * typical
            && (centres[path[0]] - tip).norm() < typical
        {
            path.remove(0);
        }
        let first = if path[0] < m {
            centres[path[0]]
        } else {
            ends[path[0] - m].point
        };
        // Direction: from the path point about one radius in, to the first point.
        let mut back = first;
        for &v in path.iter().skip(1) {
            let q = if v < m { centres[v] } else { ends[v - m].point };
            back = q;
            if (q - first).norm() >= typical {
                break;
            }
        }
        let dir = first - back;
        let hit = if dir.norm() > 0.0 {
            ray_hit(
                positions,
                triangles,
                &first,
                &dir.normalize(),
                6.0 * typical,
            )
        } else {
            None
        };
        ends[side].point = hit.unwrap_or(ends[side].point);
        path.insert(0, m + side);
        if side == 1 {
            path.reverse();
        }
    }
    let points: Vec<Point3<f64>> = path
        .iter()
        .map(|&v| {
            if v >= m {
                ends[v - m].point
            } else {
                centres[v]
            }
        })
        .collect();
    let mut path_radii: Vec<f64> = path
        .iter()
        .map(|&v| if v >= m { f64::NAN } else { radii[v] })
        .collect();
    let len = path_radii.len();
    if len >= 2 {
        path_radii[0] = path_radii[1];
        path_radii[len - 1] = path_radii[len - 2];
    }
    for r in &mut path_radii {
        if !r.is_finite() {
            *r = typical;
        }
    }
    Ok(InitialCenterline {
        points,
        radii: path_radii,
        ends,
        typical_radius: typical,
    })
}

/// The nearest intersection of the ray `origin + t·dir` (0 < t ≤ `max_t`) with the triangles (Möller–Trumbore).
pub fn ray_hit(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    origin: &Point3<f64>,
    dir: &Vector3<f64>,
    max_t: f64,
) -> Option<Point3<f64>> {
    let mut best = max_t;
    let mut found = false;
    for t in triangles {
        let corners = t.map(|i| positions[i as usize]);
        let Some(dist) = crate::mesh::intersect::ray_triangle(origin, dir, corners) else {
            continue;
        };
        if dist > 0.0 && dist < best {
            best = dist;
            found = true;
        }
    }
    found.then(|| origin + dir * best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;
    use crate::util::splitmix::SplitMix64;

    /// The balls of every step shrinking against `points`, with the range
    /// query and without, bit for bit; how many of them span a tube of
    /// radius ~1.
    fn compare_balls(points: &[Point3<f64>], inward: &[Vector3<f64>], what: &str) -> usize {
        let index = PointIndex::new(points);
        let bits =
            |b: Option<(Point3<f64>, f64)>| b.map(|(c, r)| [c.x, c.y, c.z, r].map(f64::to_bits));
        let mut wall_to_wall = 0;
        for (k, p) in points.iter().enumerate().step_by(5) {
            for r0 in [0.3, 1.05, 1.2, 1.5, 2.0, 4.0, 40.0] {
                let want = shrink(&index, points, k, p, &inward[k], r0, false);
                let got = shrink_ball(&index, points, k, p, &inward[k], r0);
                assert_eq!(bits(got), bits(want), "{what}, vertex {k}, r0 {r0}");
                wall_to_wall += usize::from(got.is_some_and(|(_, r)| (r - 1.0).abs() < 0.15));
            }
        }
        wall_to_wall
    }

    /// The balls are bit for bit the tree-only loop's: on a tube of exactly
    /// circular rings (whole rings of equally far points, exact ties), on
    /// noisy copies of it and on a bumpy S-bend, from several start radii.
    #[test]
    fn range_query_balls_are_the_tree_balls() {
        let straight = procedural::straight_tube(1.0, 6.0, 48, 60, true);
        let normals = straight.vertex_normals();
        let mut rng = SplitMix64::new(5);
        for noise in [0.0, 1e-3, 3e-2] {
            let points: Vec<Point3<f64>> = straight
                .positions
                .iter()
                .map(|p| p + Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()) * noise)
                .collect();
            // Inward: toward the axis (the x axis).
            let inward: Vec<Vector3<f64>> = points
                .iter()
                .zip(&normals)
                .map(|(p, n)| {
                    if n.dot(&(Point3::new(p.x, 0.0, 0.0) - p)) >= 0.0 {
                        *n
                    } else {
                        -n
                    }
                })
                .collect();
            let spanning = compare_balls(&points, &inward, &format!("straight, noise {noise}"));
            assert!(
                spanning > 1000,
                "noise {noise}: {spanning} balls of radius ~1"
            );
        }
        let bumpy = procedural::s_bend_bumpy(1.0, 12.0, 40, 150, true);
        let normals = bumpy.mesh.vertex_normals();
        let axis = PointIndex::new(&bumpy.axis);
        let points = bumpy.mesh.positions.clone();
        let inward: Vec<Vector3<f64>> = points
            .iter()
            .zip(&normals)
            .map(|(p, n)| {
                let c = bumpy.axis[axis.nearest(p).map_or(0, |x| x.0)];
                if n.dot(&(c - p)) >= 0.0 {
                    *n
                } else {
                    -n
                }
            })
            .collect();
        let spanning = compare_balls(&points, &inward, "bumpy S-bend");
        assert!(spanning > 1000, "bumpy: {spanning} balls of radius ~1");
    }
}
