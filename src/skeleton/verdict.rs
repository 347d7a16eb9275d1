//! The verdict on an extracted skeleton: a skeleton that failed must not
//! look like success.
//!
//! [`assess`] measures, on the mesh the skeleton was extracted from:
//!
//! - **empty sections**: planes that cut no closed loop (a surface torn at
//!   unwelded seams gives nothing but open chains);
//! - **sections that miss the surface**: loops that do not wind around
//!   their centerline point in the section plane (the centerline left the
//!   inside of the tube there);
//! - **a short cut**: the centerline much shorter than the shortest path
//!   over the surface between the vertices nearest its two ends (the medial
//!   path jumped across a gap the surface goes around).
//!
//! [`check`] first *recovers* what it can: a section that is empty or
//! misses is cut again with its plane moved along its normal by ±0.05,
//! ±0.1, ±0.2, ±0.35 and ±0.5 spacings (nearest first); the first loop that
//! winds around the moved centre is projected back onto the section's own
//! plane and kept. An empty section within [`END_ZONE`] radii of an end is
//! an open end whose plane grazes or crosses the rim (the end tangent is
//! not quite normal to it): it is moved inward only, up to half the typical
//! radius. A first or last section whose loop misses sits on a cap's tip
//! by design and is left alone.
//!
//! Then it fails — [`SkeletonError::NotATube`], one line naming what and
//! where (sections and arc lengths) — when
//!
//! - more than [`MAX_BAD_FRACTION`] of the sections are still empty or miss
//!   the surface away from the ends (farther than [`END_ZONE`] × the
//!   typical radius, or [`END_ZONE_FRACTION`] of the length if less, from
//!   either end of the centerline): the skeleton does not follow the tube
//!   (a torn surface, a centerline outside the tube);
//! - the centerline is shorter than [`SHORT_CUT`] × (surface path − π·r), r
//!   the typical radius: a surface path between the rims of a straight
//!   tube's open ends can run up to half way round each rim, and edge paths
//!   exceed true geodesics by up to about 15% on triangle meshes; a coil's
//!   surface path along its inner side is shorter than its centerline,
//!   never longer. Only for an extracted centerline: a centerline the user
//!   gave (`--centerline`) is judged by its sections alone, since a
//!   pleated wall (a bellows) runs several times its axis between the ends
//!   by nature, and the rule would refuse the very axis it asks for.
//!
//! Fewer bad sections pass, counted in the statistics (`empty_sections`,
//! `missing_sections`) for reports and warnings. Near the ends they are
//! expected today: an oblique open end leaves the last few planes without a
//! closed ring, and a capped end's first and last sections sit on the cap
//! (their planes touch the surface at the tip). Such sections fix no
//! vertices; the bending energy places their vertices.

use super::sections::SectionCutter;
use super::{rcc, Skeleton, SkeletonError};
use crate::mesh::topology::Adjacency;
use crate::mesh::TriMesh;
use nalgebra::Point3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The centerline fails when shorter than this fraction of the surface path
/// between its ends (less the allowance for open rims).
pub const SHORT_CUT: f64 = 0.6;

/// The skeleton fails when more than this fraction of its sections are
/// empty or miss the surface away from the ends.
pub const MAX_BAD_FRACTION: f64 = 0.25;

/// How far from each end (in typical radii of arc length, and at most
/// [`END_ZONE_FRACTION`] of the length) bad sections are tolerated whatever
/// their number.
pub const END_ZONE: f64 = 2.0;

/// The largest fraction of the centerline each end zone covers.
pub const END_ZONE_FRACTION: f64 = 0.15;

/// The length of each end zone of `skeleton`.
fn end_zone(skeleton: &Skeleton) -> f64 {
    (END_ZONE * skeleton.stats.typical_radius).min(END_ZONE_FRACTION * skeleton.length())
}

/// What [`assess`] measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Assessment {
    /// Sections whose plane cut no closed loop.
    pub empty: Vec<usize>,
    /// Sections whose loop does not wind around the centerline point.
    pub missing: Vec<usize>,
    /// Centerline length.
    pub length: f64,
    /// Shortest edge path over the surface between the vertices nearest the
    /// centerline's two ends (`None` when they are not connected).
    pub surface_path: Option<f64>,
    /// Whether the centerline is a short cut (see the module docs).
    pub short_cut: bool,
}

/// Measure `skeleton` against `mesh`, the mesh it was extracted from
/// (`adjacency`: its tube's vertex adjacency, as the extraction built it).
pub fn assess(mesh: &TriMesh, skeleton: &Skeleton, adjacency: &Adjacency) -> Assessment {
    let mut a = Assessment {
        length: skeleton.length(),
        ..Default::default()
    };
    for (i, s) in skeleton.sections.iter().enumerate() {
        if s.loop_points.len() < 3 {
            a.empty.push(i);
        } else if !winds_around(&s.loop_points, &s.center, &s.normal) {
            a.missing.push(i);
        }
    }
    let ends = [skeleton.centerline.first(), skeleton.centerline.last()];
    if let [Some(start), Some(end)] = ends {
        a.surface_path = surface_path(mesh, &skeleton.in_tube, adjacency, start, end);
        let r = skeleton.stats.typical_radius;
        if let Some(g) = a.surface_path {
            a.short_cut = a.length < SHORT_CUT * (g - std::f64::consts::PI * r);
        }
    }
    a
}

/// Moves of a section plane tried by [`recover`], in spacings.
const NUDGES: [f64; 10] = [0.05, -0.05, 0.1, -0.1, 0.2, -0.2, 0.35, -0.35, 0.5, -0.5];

/// Moves into the tube tried for an empty section near an end, in spacings
/// (those up to half the typical radius).
const END_NUDGES: [f64; 13] = [
    0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0,
];

/// Re-cut the sections of `skeleton` that are empty or miss the surface with
/// their planes moved along their normals (see the module docs); returns
/// how many were recovered. `mesh` is the mesh the skeleton was extracted from.
pub fn recover(mesh: &TriMesh, skeleton: &mut Skeleton) -> usize {
    let last = skeleton.sections.len().saturating_sub(1);
    let broken: Vec<usize> = skeleton
        .sections
        .iter()
        .enumerate()
        .filter(|&(i, s)| {
            let empty = s.loop_points.len() < 3;
            // A first or last loop that misses is a cap's tip: leave it.
            empty || (i != 0 && i != last && !winds_around(&s.loop_points, &s.center, &s.normal))
        })
        .map(|(i, _)| i)
        .collect();
    if broken.is_empty() {
        return 0;
    }
    let triangles: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .filter(|t| {
            skeleton
                .in_tube
                .get(t[0] as usize)
                .copied()
                .unwrap_or(false)
        })
        .copied()
        .collect();
    let cutter = SectionCutter::new(&mesh.positions, triangles);
    let extent: Vec<f64> = skeleton
        .sections
        .iter()
        .map(|s| {
            s.loop_points
                .iter()
                .map(|p| (p - s.center).norm())
                .fold(0.0, f64::max)
        })
        .collect();
    let n = skeleton.sections.len();
    let mut recovered = 0;
    for i in broken {
        let (lo, hi) = (i.saturating_sub(3), (i + 3).min(n - 1));
        let near = extent[lo..=hi].iter().copied().fold(0.0, f64::max);
        let reach = 2.0 * near.max(skeleton.stats.typical_radius);
        let s = &skeleton.sections[i];
        let (center, normal) = (s.center, s.normal);
        // An empty section near an end: its plane leaves through the end (an
        // open end whose rim is oblique to the end tangent); look inward only.
        let r = skeleton.stats.typical_radius;
        let zone = end_zone(skeleton);
        let inward = END_NUDGES
            .iter()
            .copied()
            .filter(|k| k * skeleton.spacing <= 0.5 * r || *k <= 0.2);
        let empty = s.loop_points.len() < 3;
        let nudges: Vec<f64> = if empty && i as f64 * skeleton.spacing <= zone {
            inward.collect()
        } else if empty && (last - i) as f64 * skeleton.spacing <= zone {
            inward.map(|k| -k).collect()
        } else {
            NUDGES.to_vec()
        };
        let found = nudges.iter().find_map(|&k| {
            let moved = center + normal * (k * skeleton.spacing);
            cutter
                .section(&moved, &normal, reach)
                .filter(|l| l.contains_center && l.points.len() >= 3)
                .map(|l| (l, k * skeleton.spacing))
        });
        if let Some((l, shift)) = found {
            let points: Vec<Point3<f64>> = l.points.iter().map(|p| p - normal * shift).collect();
            let s = &mut skeleton.sections[i];
            s.rcc = rcc::relative_curvature(
                &points,
                &center,
                skeleton.curvature[i],
                &skeleton.normals[i],
            );
            s.loop_points = points;
            s.loop_edges = l.edges;
            recovered += 1;
        }
    }
    skeleton.stats.empty_sections = skeleton
        .sections
        .iter()
        .filter(|s| s.loop_points.len() < 3)
        .count();
    recovered
}

/// Recover what [`recover`] can, then fail a skeleton that [`assess`] still
/// finds broken (see the module docs), naming what and where. Records
/// `empty_sections`, `missing_sections` and `recovered_sections` in the
/// skeleton's statistics, and its time as the `verdict` stage (in `total`).
/// `given_centerline`: the centerline is the user's, not extracted (no
/// short-cut rule).
///
/// # Errors
/// [`SkeletonError::NotATube`], one line.
pub fn check(
    mesh: &TriMesh,
    skeleton: &mut Skeleton,
    adjacency: &Adjacency,
    given_centerline: bool,
) -> Result<(), SkeletonError> {
    let t = std::time::Instant::now();
    skeleton.stats.recovered_sections = recover(mesh, skeleton);
    let mut a = assess(mesh, skeleton, adjacency);
    let ms = crate::util::timing::ms(t);
    let timings = &mut skeleton.stats.timings_ms;
    if let Some(total) = timings.iter_mut().find(|(k, _)| k == "total") {
        total.1 += ms;
    }
    let at = timings.len().saturating_sub(1);
    timings.insert(at, ("verdict".into(), ms));
    let n = skeleton.sections.len();
    let last = n.saturating_sub(1);
    // A capped end's first and last sections touch the cap at its tip.
    let capped = skeleton.stats.open_ends < 2;
    a.missing.retain(|&i| !(capped && (i == 0 || i == last)));
    skeleton.stats.empty_sections = a.empty.len();
    skeleton.stats.missing_sections = a.missing.len();
    let spacing = skeleton.spacing;
    let zone = end_zone(skeleton);
    let interior = |i: &usize| i.min(&(last - i)).to_owned() as f64 * spacing > zone;
    let mut bad: Vec<usize> = a
        .empty
        .iter()
        .chain(&a.missing)
        .copied()
        .filter(interior)
        .collect();
    bad.sort_unstable();
    let where_ = |list: &[usize]| -> String {
        let (first, end) = (list[0], list[list.len() - 1]);
        format!(
            "sections {first}..={end} of {n}, arc length {:.4}..{:.4} of {:.4}",
            first as f64 * spacing,
            end as f64 * spacing,
            skeleton.length()
        )
    };
    if bad.len() as f64 > MAX_BAD_FRACTION * n as f64 {
        let empty = a.empty.iter().filter(|i| interior(i)).count();
        let what = if empty * 2 >= bad.len() {
            "cut no closed loop of the surface (is the surface torn? if the file repeats \
             vertices at seams that are not exactly equal, raise --weld-tolerance)"
        } else {
            "miss the surface around the centerline: the centerline leaves the tube \
             (give --ends or --centerline)"
        };
        return Err(SkeletonError::NotATube(format!(
            "{} of {n} cross sections away from the ends {what}: {}",
            bad.len(),
            where_(&bad)
        )));
    }
    if a.short_cut && !given_centerline {
        return Err(SkeletonError::NotATube(format!(
            "the centerline (length {:.4}) is far shorter than the surface between its ends \
             ({:.4}): it cuts across instead of following the tube (give --ends or --centerline)",
            a.length,
            a.surface_path.unwrap_or(f64::NAN)
        )));
    }
    Ok(())
}

/// Whether the closed `loop_points` wind around `center` in the plane with `normal`.
fn winds_around(
    loop_points: &[Point3<f64>],
    center: &Point3<f64>,
    normal: &nalgebra::Vector3<f64>,
) -> bool {
    let u = crate::curve::frames::any_perpendicular(normal);
    let v = normal.cross(&u);
    let uv: Vec<(f64, f64)> = loop_points
        .iter()
        .map(|p| {
            let d = p - center;
            (d.dot(&u), d.dot(&v))
        })
        .collect();
    let mut crossings = 0;
    for i in 0..uv.len() {
        let (x0, y0) = uv[i];
        let (x1, y1) = uv[(i + 1) % uv.len()];
        if (y0 > 0.0) != (y1 > 0.0) && x0 + (x1 - x0) * (-y0) / (y1 - y0) > 0.0 {
            crossings += 1;
        }
    }
    crossings % 2 == 1
}

/// Shortest edge path over the tube's vertices between the vertices nearest
/// `a` and `b` (`adjacency`: the tube's; from a tube vertex it reaches what
/// the whole mesh's would, in the same order).
fn surface_path(
    mesh: &TriMesh,
    in_tube: &[bool],
    adjacency: &Adjacency,
    a: &Point3<f64>,
    b: &Point3<f64>,
) -> Option<f64> {
    let nearest = |p: &Point3<f64>| {
        (0..mesh.positions.len())
            .filter(|&v| in_tube.get(v).copied().unwrap_or(false))
            .min_by(|&x, &y| {
                (mesh.positions[x] - p)
                    .norm_squared()
                    .total_cmp(&(mesh.positions[y] - p).norm_squared())
            })
    };
    let (from, to) = (nearest(a)?, nearest(b)?);
    let mut dist = vec![f64::INFINITY; mesh.positions.len()];
    let mut heap = BinaryHeap::new();
    dist[from] = 0.0;
    heap.push(Reverse((Ordered(0.0), from)));
    while let Some(Reverse((Ordered(d), v))) = heap.pop() {
        if v == to {
            return Some(d);
        }
        if d > dist[v] {
            continue;
        }
        for &w in adjacency.of(v) {
            let w = w as usize;
            let nd = d + (mesh.positions[w] - mesh.positions[v]).norm();
            if nd < dist[w] {
                dist[w] = nd;
                heap.push(Reverse((Ordered(nd), w)));
            }
        }
    }
    None
}

/// A total order on path lengths for the heap.
#[derive(Clone, Copy, PartialEq)]
struct Ordered(f64);

impl Eq for Ordered {}

impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
