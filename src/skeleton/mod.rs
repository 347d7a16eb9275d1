//! Stage 2: the skeleton of a tube — a uniformly sampled centerline, one
//! planar cross section per centerline point, and rotation minimizing
//! frames (paper §4 and §5.1).
//!
//! [`extract_skeleton`] takes a [`TriMesh`] and gives a [`Skeleton`]:
//! initial centerline ([`centerline`]), uniform resampling, cross sections
//! ([`sections`]), Algorithm 1 against the relative curvature condition
//! ([`rcc`], [`smoothing`]) and double-reflection frames.
//!
//! ```
//! use tubemorph::mesh::procedural;
//! use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};
//! let tube = procedural::straight_tube(1.0, 20.0, 32, 120, false);
//! let skeleton = extract_skeleton(&tube, &SkeletonSettings { sections: Some(50), ..Default::default() }).unwrap();
//! assert_eq!(skeleton.sections.len(), 50);
//! ```

pub mod centerline;
pub mod rcc;
pub mod recentre;
pub mod sections;
pub mod smoothing;
pub mod verdict;
mod welded;

pub use welded::{extract_skeleton, weld_settings};

use crate::curve::frames::{any_perpendicular, rotation_minimizing_frames, Frame};
use crate::curve::polyline;
use crate::mesh::{topology, TriMesh};
use crate::util::timing::ms;
use nalgebra::{Point3, Vector3};
use std::time::Instant;

/// Errors while extracting a skeleton.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SkeletonError {
    /// The surface does not look like a tube; the message says why.
    #[error("not a tube: {0}")]
    NotATube(String),
    /// A user setting is unusable (e.g. fewer than 3 sections, ends off the mesh).
    #[error("{0}")]
    Input(String),
}

/// One planar cross section: the closed loop where the section plane cuts the mesh.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CrossSection {
    /// The centerline point the section belongs to.
    pub center: Point3<f64>,
    /// Unit normal of the section plane (the tangent, or an interpolated direction).
    pub normal: Vector3<f64>,
    /// The closed loop, in order (the last point connects to the first). Empty if the plane cuts no loop.
    pub loop_points: Vec<Point3<f64>>,
    /// The mesh edge each loop point lies on (`[min, max]` vertex ids), `#loop_points`.
    pub loop_edges: Vec<[u32; 2]>,
    /// True when Algorithm 1 replaced the orthogonal plane by an interpolated one.
    pub interpolated: bool,
    /// Relative curvature `max κ·r·cos θ` over the loop on the modified centerline (RCC holds when < 1).
    pub rcc: f64,
}

/// Smoothing iterations of Algorithm 1 before planes are interpolated. The
/// paper uses 20; on the real colons more smoothing leaves fewer tilted spans
/// to sweep through and fewer self-intersections after straightening
/// (README, "Where tubemorph departs from the paper").
pub const DEFAULT_SMOOTHING_ITERATIONS: usize = 60;

/// Settings of the extraction. `Default` is the automatic behaviour.
#[derive(Clone, Debug, Default)]
pub struct SkeletonSettings {
    /// Number of centerline points / sections; default from length and mean radius, clamped to 200..=1000.
    pub sections: Option<usize>,
    /// The two end points (snapped to the tube), instead of the automatic extremities.
    pub ends: Option<[Point3<f64>; 2]>,
    /// A whole initial centerline, instead of extracting one.
    pub centerline: Option<Vec<Point3<f64>>>,
    /// Maximum smoothing iterations of Algorithm 1 (default [`DEFAULT_SMOOTHING_ITERATIONS`]).
    pub max_iterations: Option<usize>,
    /// Vertices closer than this fraction of the bounding-box diagonal are
    /// welded into one (default [`crate::mesh::weld::DEFAULT_WELD_TOLERANCE`]:
    /// exact equality plus rounding noise); see [`crate::mesh::weld`].
    pub weld_tolerance: Option<f64>,
}

/// Up to this many faces the section cutter is indexed beside the initial
/// centerline (~35 ms sooner at 200k faces); above, after it.
const CUTTER_BESIDE_CENTERLINE_FACES: usize = 600_000;

/// Counts and timings of the extraction, for reports.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct SkeletonStats {
    pub violating_sections_before: usize,
    pub violating_sections_after: usize,
    pub smoothing_iterations: usize,
    pub interpolated_sections: usize,
    /// Neighbouring sections whose loops intersect inside the tube (checked geometrically).
    pub intersecting_neighbour_pairs: usize,
    /// Pairs of sections up to [`smoothing::CROSSING_WINDOW`] apart whose
    /// loops intersect inside the tube (exact disc–disc test), after
    /// Algorithm 1 and interpolation: where the tube cannot be swept by
    /// non-crossing planes (a sac much wider than its neighbours).
    pub crossing_section_pairs: usize,
    /// Arc-length ranges `[start, end]` of the centerline spanned by those pairs, merged.
    pub crossing_ranges: Vec<(f64, f64)>,
    /// Those pairs `(i, j)`, `i < j`, sorted.
    #[serde(skip)]
    pub crossing_pairs: Vec<(usize, usize)>,
    /// Sections whose plane cut no loop around the centerline.
    pub empty_sections: usize,
    /// Sections whose loop does not wind around the centerline point (a
    /// capped end's first and last excepted).
    pub missing_sections: usize,
    /// Sections re-cut by [`verdict::recover`].
    pub recovered_sections: usize,
    /// Vertices in the tube (largest component) and in other components.
    pub tube_vertices: usize,
    pub other_component_vertices: usize,
    /// Typical (median) inscribed radius.
    pub typical_radius: f64,
    pub open_ends: usize,
    /// Re-centring iterations, and the last one's largest move (fraction of the typical radius).
    pub recentre_iterations: usize,
    pub recentre_last_move: f64,
    /// Milliseconds per stage, in order.
    pub timings_ms: Vec<(String, f64)>,
}

/// The skeleton of a tube: a uniformly sampled centerline with one cross section and one RMF per point.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Skeleton {
    /// The modified centerline, uniformly spaced, `#N`.
    pub centerline: Vec<Point3<f64>>,
    /// The initial centerline before Algorithm 1, resampled to `#N`.
    pub initial_centerline: Vec<Point3<f64>>,
    /// Unit tangents of `centerline`, `#N`.
    pub tangents: Vec<Vector3<f64>>,
    /// Curvature κ of `centerline` at each point, `#N`.
    pub curvature: Vec<f64>,
    /// Unit Frenet normals (zero where κ = 0), `#N`.
    pub normals: Vec<Vector3<f64>>,
    /// Rotation minimizing frames on `centerline`, `#N`.
    pub frames: Vec<Frame>,
    /// Cross sections, `#N`, in centerline order.
    pub sections: Vec<CrossSection>,
    /// Arc length between neighbouring centerline points.
    pub spacing: f64,
    /// Which vertices belong to the tube (the largest connected component), `#V`.
    pub in_tube: Vec<bool>,
    pub stats: SkeletonStats,
}

impl Skeleton {
    /// Total centerline length.
    pub fn length(&self) -> f64 {
        self.spacing * (self.centerline.len() - 1) as f64
    }
}

/// The skeleton of the tube in `mesh` used as it is, without welding:
/// [`extract_skeleton`] welds first, and calls this on the welded mesh.
/// Vertex ids in the result (`in_tube`, `loop_edges`) are `mesh`'s.
///
/// # Errors
/// As [`extract_skeleton`].
pub fn extract_skeleton_of_welded(
    mesh: &TriMesh,
    settings: &SkeletonSettings,
) -> Result<Skeleton, SkeletonError> {
    let t_all = Instant::now();
    let mut stats = SkeletonStats::default();
    if let Some(n) = settings.sections {
        if n < 3 {
            return Err(SkeletonError::Input(format!(
                "the section count must be at least 3, got {n}"
            )));
        }
        crate::limits::check_sections(n).map_err(|e| SkeletonError::Input(e.to_string()))?;
    }
    if let Some(n) = settings.max_iterations {
        crate::limits::check_iterations(n).map_err(|e| SkeletonError::Input(e.to_string()))?;
    }
    crate::limits::check_mesh_size(
        "the mesh",
        mesh.positions.len() as u64,
        mesh.triangles.len() as u64,
    )
    .map_err(|e| SkeletonError::Input(e.to_string()))?;
    // The tube: the largest component.
    let t = Instant::now();
    let components = topology::connected_components(mesh);
    let in_tube: Vec<bool> = components.label.iter().map(|&l| l == 0).collect();
    let members: Vec<usize> = (0..mesh.positions.len()).filter(|&v| in_tube[v]).collect();
    // Work in coordinates centred on the bounding box: scanner meshes sit far
    // from the origin, and grid-based steps must not depend on where.
    let origin = mesh
        .bounding_box()
        .map_or(Vector3::zeros(), |(lo, hi)| (lo.coords + hi.coords) * 0.5);
    let tube = TriMesh::from_valid(
        mesh.positions.iter().map(|p| p - origin).collect(),
        mesh.triangles
            .iter()
            .filter(|t| in_tube[t[0] as usize])
            .copied()
            .collect(),
    );
    stats.tube_vertices = members.len();
    stats.other_component_vertices = mesh.positions.len() - members.len();
    if tube.triangles.len() < 8 {
        return Err(SkeletonError::NotATube(format!(
            "the largest component has only {} triangles",
            tube.triangles.len()
        )));
    }
    // Independent passes over the triangles, one on each core.
    let (adjacency, loops) = rayon::join(
        || topology::vertex_adjacency(&tube),
        || topology::boundary_loops(&tube),
    );
    stats.timings_ms.push(("topology".into(), ms(t)));

    // Initial centerline.
    let t = Instant::now();
    let given_centerline: Option<Vec<Point3<f64>>> = settings
        .centerline
        .as_ref()
        .map(|c| c.iter().map(|p| p - origin).collect());
    let given_ends: Option<[Point3<f64>; 2]> = settings.ends.map(|[a, b]| [a - origin, b - origin]);
    // The section cutter does not depend on the centerline: indexed on one
    // core while the other searches for the ends (whose sweeps are serial),
    // unless the mesh is so large that its index's transient buffers (~80
    // bytes a face) beside the centerline's would raise the peak memory
    // (+60–90 MB at 1M vertices): then after it, as the two steps' buffers
    // are freed in turn.
    let find_initial = || -> Result<centerline::InitialCenterline, SkeletonError> {
        Ok(match (&given_centerline, &given_ends) {
            (Some(points), _) => {
                if points.len() < 2 || polyline::length(points) <= 0.0 {
                    return Err(SkeletonError::Input(
                        "the centerline file needs at least two distinct points".into(),
                    ));
                }
                let typical = estimate_radius(&tube, points);
                centerline::InitialCenterline {
                    points: points.clone(),
                    radii: vec![typical; points.len()],
                    ends: [
                        centerline::TubeEnd {
                            point: points[0],
                            open: false,
                        },
                        centerline::TubeEnd {
                            point: *points.last().unwrap(),
                            open: false,
                        },
                    ],
                    typical_radius: typical,
                }
            }
            (None, ends) => {
                // The balls' surface and the normals do not depend on the ends:
                // built on the other thread while the end search sweeps on one.
                let ((ends, mut fields), surface) = rayon::join(
                    || {
                        let mut fields = centerline::GeodesicFields::default();
                        let ends = match ends {
                            Some(given) => {
                                snapped_ends(&tube, &members, &loops, *given, mesh.diagonal())
                            }
                            None => centerline::find_ends(
                                &tube.positions,
                                &adjacency,
                                &members,
                                &loops,
                                &mut fields,
                            ),
                        };
                        (ends, fields)
                    },
                    || {
                        centerline::BallSurface::new(
                            &tube.positions,
                            &members,
                            tube.vertex_normals(),
                        )
                    },
                );
                let ends = ends?;
                centerline::initial_centerline(
                    &tube.positions,
                    &tube.triangles,
                    &adjacency,
                    &members,
                    ends,
                    &mut fields,
                    &surface,
                )?
            }
        })
    };
    let index_cutter = || sections::SectionCutter::new(&tube.positions, tube.triangles.clone());
    let (initial, cutter) = if tube.triangles.len() <= CUTTER_BESIDE_CENTERLINE_FACES {
        rayon::join(find_initial, index_cutter)
    } else {
        let initial = find_initial()?;
        (Ok(initial), index_cutter())
    };
    let initial = initial?;
    stats.open_ends = initial.ends.iter().filter(|e| e.open).count();
    stats.typical_radius = initial.typical_radius;
    stats.timings_ms.push(("initial_centerline".into(), ms(t)));

    // Smooth the medial path lightly and resample uniformly.
    let t = Instant::now();
    let r = initial.typical_radius;
    let length0 = polyline::length(&initial.points);
    if std::env::var_os("TUBEMORPH_DEBUG").is_some() {
        eprintln!(
            "initial centerline: {} points, length {length0:.3}, typical radius {:.3}",
            initial.points.len(),
            initial.typical_radius
        );
        if std::env::var_os("TUBEMORPH_DEBUG_PATH").is_some() {
            for (p, r) in initial.points.iter().zip(&initial.radii) {
                eprintln!("  {:.2} {:.2} {:.2} r {:.2}", p.x, p.y, p.z, r);
            }
        }
    }
    if length0 <= 0.0 {
        return Err(SkeletonError::NotATube(
            "the centerline has zero length".into(),
        ));
    }
    let fine_n = ((length0 / (0.5 * r)).ceil() as usize).clamp(16, 20_000);
    let mut fine = polyline::resample_uniform(&initial.points, fine_n);
    if settings.centerline.is_none() {
        let mask = vec![true; fine.len()];
        for _ in 0..3 {
            fine = smooth_points(&fine, &mask, 1.5);
        }
    }
    let length = polyline::length(&fine);
    let n = settings
        .sections
        .unwrap_or_else(|| ((2.0 * length / r).round() as usize).clamp(200, 1000));
    let mut ctl = polyline::resample_uniform(&fine, n);
    let arc_fine = polyline::arc_lengths(&initial.points);
    let reach: Vec<f64> = (0..n)
        .map(|i| {
            let s = length0 * i as f64 / (n - 1) as f64;
            let j = arc_fine
                .partition_point(|&a| a < s)
                .min(initial.radii.len() - 1);
            2.5 * initial.radii[j].max(r)
        })
        .collect();
    let mut ctx = smoothing::CutContext {
        cutter: &cutter,
        reach,
    };
    // Re-centre on the section centroids until the centerline stops moving.
    if settings.centerline.is_none() {
        let mut secs = Vec::new();
        smoothing::cut_sections(&ctl, &ctx, &mut secs, None);
        ctx.reach = tighter_reach(&secs, &ctx.reach, 0.5 * r);
        let shapes = [0, 1].map(|k| end_shape(&initial.ends[k], &tube, &loops));
        let ray = |o: &Point3<f64>, d: &Vector3<f64>, max_t: f64| cutter.ray_hit(o, d, max_t);
        let (recentred, rs) = recentre::converge(&ctl, n, r, &shapes, &ctx, &ray);
        ctl = recentred;
        stats.recentre_iterations = rs.iterations;
        stats.recentre_last_move = rs.last_move;
    }
    let initial_centerline = ctl.clone();
    stats.timings_ms.push(("resample_recentre".into(), ms(t)));

    // Algorithm 1.
    let t = Instant::now();
    let (ctl, sections, m) = smoothing::modify_centerline(
        ctl,
        &ctx,
        r,
        settings
            .max_iterations
            .unwrap_or(DEFAULT_SMOOTHING_ITERATIONS),
    );
    stats.violating_sections_before = m.violating_before;
    stats.violating_sections_after = m.violating_after;
    stats.smoothing_iterations = m.iterations;
    stats.interpolated_sections = m.interpolated;
    stats.intersecting_neighbour_pairs = m.intersecting_pairs;
    stats.crossing_section_pairs = m.crossing_pairs.len();
    let h_sections = polyline::length(&ctl) / (n - 1) as f64;
    stats.crossing_ranges = section_ranges(m.crossing_pairs.clone(), h_sections, n);
    stats.crossing_pairs = m.crossing_pairs;
    stats.empty_sections = sections.iter().filter(|s| s.loop_points.len() < 3).count();
    stats.timings_ms.push(("sections_and_rcc".into(), ms(t)));
    if std::env::var_os("TUBEMORPH_DEBUG").is_some() {
        use std::sync::atomic::Ordering::Relaxed;
        eprintln!(
            "cuts: {} bounded, {} over all triangles",
            cutter.cuts.load(Relaxed),
            cutter.full_cuts.load(Relaxed)
        );
    }

    // Frames.
    let t = Instant::now();
    let tangents = polyline::tangents(&ctl);
    let (curvature, normals) = polyline::curvature(&ctl);
    let frames = rotation_minimizing_frames(&ctl, &tangents, any_perpendicular(&tangents[0]));
    stats.timings_ms.push(("frames".into(), ms(t)));
    stats.timings_ms.push(("total".into(), ms(t_all)));
    let spacing = polyline::length(&ctl) / (n - 1) as f64;
    let ctl: Vec<Point3<f64>> = ctl.iter().map(|p| p + origin).collect();
    let initial_centerline = initial_centerline.iter().map(|p| p + origin).collect();
    let mut sections = sections;
    for s in &mut sections {
        s.center += origin;
        for p in &mut s.loop_points {
            *p += origin;
        }
    }
    let mut skeleton = Skeleton {
        centerline: ctl,
        initial_centerline,
        tangents,
        curvature,
        normals,
        frames,
        sections,
        spacing,
        in_tube,
        stats,
    };
    verdict::check(
        mesh,
        &mut skeleton,
        &adjacency,
        settings.centerline.is_some(),
    )?;
    Ok(skeleton)
}

/// Merge index ranges `[i − ½, j + ½]` (in sections, spacing `h`, `n` sections) into arc-length ranges.
pub fn section_ranges(mut spans: Vec<(usize, usize)>, h: f64, n: usize) -> Vec<(f64, f64)> {
    spans.sort_unstable();
    let end = h * n.saturating_sub(1) as f64;
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (i, j) in spans {
        let (a, b) = (
            ((i as f64) - 0.5).max(0.0) * h,
            ((j as f64 + 0.5) * h).min(end),
        );
        match out.last_mut() {
            Some(last) if a <= last.1 + 1e-12 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// How a tube end closes: an open end is the plane of its boundary loop
/// (the loop whose centroid the end point is), otherwise a cap.
fn end_shape(end: &centerline::TubeEnd, tube: &TriMesh, loops: &[Vec<u32>]) -> recentre::EndShape {
    if !end.open {
        return recentre::EndShape::Capped;
    }
    let best = loops
        .iter()
        .filter(|l| l.len() >= 3)
        .map(|l| {
            let c = l.iter().fold(Vector3::zeros(), |a, &v| {
                a + tube.positions[v as usize].coords
            }) / l.len() as f64;
            (Point3::from(c), l)
        })
        .min_by(|a, b| {
            (a.0 - end.point)
                .norm()
                .total_cmp(&(b.0 - end.point).norm())
        });
    let Some((c, l)) = best else {
        return recentre::EndShape::Capped;
    };
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for &v in l {
        let d = tube.positions[v as usize] - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let k = (0..3)
        .min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap_or(0);
    let normal: Vector3<f64> = eig.eigenvectors.column(k).into();
    recentre::EndShape::Open {
        point: end.point,
        normal: if normal.norm() > 0.0 {
            normal.normalize()
        } else {
            Vector3::x()
        },
    }
}

/// Search radii fitted to the loops found: 1.3 × the largest loop extent
/// within three sections (cuts that reach the bound are redone in full).
fn tighter_reach(sections: &[CrossSection], old: &[f64], floor: f64) -> Vec<f64> {
    let extent: Vec<f64> = sections
        .iter()
        .map(|s| {
            s.loop_points
                .iter()
                .map(|p| (p - s.center).norm())
                .fold(0.0, f64::max)
        })
        .collect();
    let n = sections.len();
    (0..n)
        .map(|i| {
            let lo = i.saturating_sub(3);
            let hi = (i + 3).min(n - 1);
            let e = extent[lo..=hi].iter().copied().fold(0.0, f64::max);
            if e > 0.0 {
                (1.3 * e).max(floor)
            } else {
                old[i]
            }
        })
        .collect()
}

/// Gaussian smoothing of a polyline at masked points; endpoints fixed.
fn smooth_points(points: &[Point3<f64>], mask: &[bool], sigma: f64) -> Vec<Point3<f64>> {
    let coords: Vec<Vector3<f64>> = points.iter().map(|p| p.coords).collect();
    let half = (3.0 * sigma).ceil() as usize;
    let w: Vec<f64> = (0..=half)
        .map(|d| (-(d as f64).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect();
    let n = points.len();
    (0..n)
        .map(|i| {
            if !mask[i] || i == 0 || i + 1 == n {
                return points[i];
            }
            // Symmetric window that fits inside the curve, so the ends are not pulled inward.
            let h = half.min(i).min(n - 1 - i);
            let mut acc = coords[i] * w[0];
            let mut total = w[0];
            for d in 1..=h {
                acc += (coords[i - d] + coords[i + d]) * w[d];
                total += 2.0 * w[d];
            }
            Point3::from(acc / total)
        })
        .collect()
}

/// Median distance from the given centerline to the tube's vertices (nearest centerline point): a radius estimate.
fn estimate_radius(tube: &TriMesh, centerline: &[Point3<f64>]) -> f64 {
    let dense = polyline::resample_uniform(centerline, 512);
    let index = crate::mesh::spatial::PointIndex::new(&dense);
    let mut d: Vec<f64> = tube
        .triangles
        .iter()
        .step_by(7)
        .filter_map(|t| index.nearest(&tube.positions[t[0] as usize]).map(|x| x.1))
        .collect();
    d.sort_by(f64::total_cmp);
    d.get(d.len() / 2).copied().unwrap_or(1.0).max(1e-12)
}

/// `--ends`: each given point snapped onto the tube; both on the same
/// place is an input error (`diagonal` the mesh's, for the tolerance).
fn snapped_ends(
    tube: &TriMesh,
    members: &[usize],
    loops: &[Vec<u32>],
    [a, b]: [Point3<f64>; 2],
    diagonal: f64,
) -> Result<[centerline::TubeEnd; 2], SkeletonError> {
    let ends = [
        snap_end(tube, members, loops, &a)?,
        snap_end(tube, members, loops, &b)?,
    ];
    if (ends[0].point - ends[1].point).norm() <= 1e-9 * diagonal.max(1e-300) {
        return Err(SkeletonError::Input(
            "--ends: both points snap to the same place on the tube; give one point near each end"
                .into(),
        ));
    }
    Ok(ends)
}

/// A user-given end: on an open boundary loop (its centroid within the loop's size) or at the nearest vertex.
fn snap_end(
    tube: &TriMesh,
    members: &[usize],
    loops: &[Vec<u32>],
    p: &Point3<f64>,
) -> Result<centerline::TubeEnd, SkeletonError> {
    if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        return Err(SkeletonError::Input(
            "a tube end has a non-finite coordinate".into(),
        ));
    }
    for l in loops {
        let c = l.iter().fold(Vector3::zeros(), |a, &v| {
            a + tube.positions[v as usize].coords
        }) / l.len() as f64;
        let c = Point3::from(c);
        let size = l
            .iter()
            .map(|&v| (tube.positions[v as usize] - c).norm())
            .fold(0.0, f64::max);
        if (p - c).norm() < size && l.len() >= 3 {
            return Ok(centerline::TubeEnd {
                point: c,
                open: true,
            });
        }
    }
    let nearest = members
        .iter()
        .copied()
        .min_by(|&a, &b| {
            (tube.positions[a] - p)
                .norm()
                .total_cmp(&(tube.positions[b] - p).norm())
        })
        .ok_or_else(|| SkeletonError::Input("the tube has no vertices".into()))?;
    Ok(centerline::TubeEnd {
        point: tube.positions[nearest],
        open: false,
    })
}
