//! Fixed vertices (paper §5.2.1): vertices within ε of a cross-section loop
//! that satisfy the relative curvature condition. Each gets an arc-length
//! parameter and its offset from the centerline there, so every frame maps
//! it rigidly with the section motions interpolated at that parameter.

use crate::deform::sweep::{section_hints, SweepLocator, NO_SECTION};
use crate::mesh::spatial::PointIndex;
use crate::mesh::topology::Adjacency;
use crate::skeleton::Skeleton;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// A vertex whose displacement the skeleton fixes.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct FixedVertex {
    /// The welded vertex; a rig's fixed vertices are in strictly increasing vertex order.
    pub vertex: u32,
    /// The centerline interval `[segment, segment + 1]` holding its parameter.
    pub segment: u32,
    /// Position in that interval, in [0, 1].
    pub weight: f64,
    /// Offset from the interpolated centre `c(s)`, in world coordinates.
    pub offset: Vector3<f64>,
}

/// Why tube vertices were left free, for reports.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct FixingStats {
    /// No sweep interval brackets the vertex near its section.
    pub not_located: usize,
    /// The vertex violates the RCC of its bracketing sections (`Sweep`).
    pub rejected_rcc: usize,
    /// Most of its neighbours lie far from it along the tube (`Sweep`).
    pub rejected_neighbours: usize,
}

/// Which vertices the skeleton fixes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Fixing {
    /// The paper's choice (§5.2.1): vertices within ε of a section loop.
    /// Everything between the bands is solved by the bending energy.
    Band,
    /// Every vertex whose sweep parameter is unambiguous — bracketed by the
    /// planes of its nearest sections, consistent with its mesh neighbours,
    /// and satisfying the RCC. The bending energy solves only the rest
    /// (handles, noise, caps, vertices the RCC rejects). The sweep keeps the
    /// order of the surface along the tube, so folds squeezed on the outer
    /// side of a straightened bend do not pass through each other.
    Sweep,
}

/// Choose the fixed vertices among `candidates` (the tube's vertices, in
/// increasing order; the fixed vertices keep that order, which the frame's
/// in-place sweep relies on).
///
/// With [`Fixing::Band`], `epsilon` is the distance to a loop below which a
/// vertex is fixed. Sections whose plane was interpolated count as sound
/// (Algorithm 1 verified them against their neighbours); others require the
/// vertex to satisfy κ·(x − c)·n < 1. The parameter comes from the pencil of
/// planes around the vertex ([`SweepLocator`]).
pub fn select_fixed(
    skeleton: &Skeleton,
    positions: &[Point3<f64>],
    adjacency: &Adjacency,
    candidates: &[usize],
    epsilon: f64,
    fixing: Fixing,
) -> (Vec<FixedVertex>, FixingStats) {
    debug_assert!(candidates.windows(2).all(|w| w[0] < w[1]));
    let mut loop_points = Vec::new();
    let mut owner: Vec<(u32, u32)> = Vec::new();
    for (i, s) in skeleton.sections.iter().enumerate() {
        if s.loop_points.len() < 3 || (!s.interpolated && s.rcc >= 1.0) {
            continue;
        }
        for (k, p) in s.loop_points.iter().enumerate() {
            loop_points.push(*p);
            owner.push((i as u32, k as u32));
        }
    }
    // The loop points in space: every vertex's nearest loop for `Band`; for
    // `Sweep` only the rare vertex no loop reaches along the surface needs
    // it. It is built before the parallel pass that uses it, or between two
    // passes when the first finds such a vertex — never lazily inside the
    // pass (the tree's construction runs on rayon too, and a worker waiting
    // on its own lazy initialization would deadlock).
    let locator = SweepLocator::new(skeleton);
    let usable: Vec<bool> = skeleton
        .sections
        .iter()
        .map(|s| s.loop_points.len() >= 3 && (s.interpolated || s.rcc < 1.0))
        .collect();
    let hints = section_hints(skeleton, positions, adjacency, &usable);
    let n = skeleton.centerline.len();
    let satisfies = |sec: usize, x: &Point3<f64>| {
        let s = &skeleton.sections[sec];
        s.interpolated
            || crate::skeleton::rcc::point_satisfies(
                &(x - s.center),
                skeleton.curvature[sec],
                &skeleton.normals[sec],
            )
    };
    let needs_index = matches!(fixing, Fixing::Band) || hints.contains(&NO_SECTION);
    let mut index = needs_index.then(|| PointIndex::new(&loop_points));
    // (distance to the nearest loop of a section near the hint, that section,
    // located interval), or `NeedsIndex` where the pass needs the loop points in space.
    struct NeedsIndex;
    type Located = Option<(f64, usize, usize, f64)>;
    let locate = |v: usize, index: Option<&PointIndex>| -> Result<Located, NeedsIndex> {
        let x = positions[v];
        // The section along the surface; failing that (a surface that no
        // loop crosses, such as an inner wall), the nearest loop in space.
        let spatial = || -> Result<Option<usize>, NeedsIndex> {
            let index = index.ok_or(NeedsIndex)?;
            Ok(index.nearest(&x).map(|(q, _)| owner[q].0 as usize))
        };
        let hint = match hints[v] {
            NO_SECTION => match spatial()? {
                Some(h) => h,
                None => return Ok(None),
            },
            h => h as usize,
        };
        let mut best: Option<(f64, usize)> = None;
        // The distance to the nearest loop decides only `Band`.
        let near = match fixing {
            Fixing::Band => index.ok_or(NeedsIndex)?.nearest_n(&x, 8),
            Fixing::Sweep => Vec::new(),
        };
        for (q, _) in near {
            let (sec, k) = owner[q];
            if (sec as usize).abs_diff(hint) > 3 {
                continue;
            }
            let pts = &skeleton.sections[sec as usize].loop_points;
            let m = pts.len();
            let k = k as usize;
            for (a, b) in [(pts[(k + m - 1) % m], pts[k]), (pts[k], pts[(k + 1) % m])] {
                let d = crate::curve::polyline::point_segment_distance(&x, &a, &b);
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, sec as usize));
                }
            }
        }
        let (d, sec) = best.unwrap_or((f64::INFINITY, hint));
        let (segment, weight) = match locator.locate(&x, hint) {
            Some(found) => found,
            None => match spatial()?.and_then(|h| locator.locate(&x, h)) {
                Some(found) => found,
                None => return Ok(None),
            },
        };
        Ok(Some((d, sec, segment, weight)))
    };
    let mut first: Vec<Result<Located, NeedsIndex>> = candidates
        .par_iter()
        .map(|&v| locate(v, index.as_ref()))
        .collect();
    if first.iter().any(|l| l.is_err()) {
        let built = index.insert(PointIndex::new(&loop_points));
        let built = &*built;
        first = first
            .into_par_iter()
            .zip(candidates.par_iter())
            .map(|(l, &v)| l.or_else(|_| locate(v, Some(built))))
            .collect();
    }
    let located: Vec<Located> = first.into_iter().map(|l| l.unwrap_or(None)).collect();
    let not_located = located.iter().filter(|l| l.is_none()).count();
    let (rejected_rcc, rejected_neighbours) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let mut where_of = vec![u32::MAX; positions.len()];
    for (k, &v) in candidates.iter().enumerate() {
        if let Some((_, _, seg, _)) = located[k] {
            where_of[v] = seg as u32;
        }
    }
    let fixed: Vec<FixedVertex> = candidates
        .par_iter()
        .zip(located.par_iter())
        .filter_map(|(&v, loc)| {
            let (d, sec, segment, weight) = (*loc)?;
            let x = positions[v];
            match fixing {
                Fixing::Band => {
                    if d > epsilon || !satisfies(sec, &x) {
                        return None;
                    }
                }
                Fixing::Sweep => {
                    let j = (segment + 1).min(n - 1);
                    if !satisfies(segment, &x) || !satisfies(j, &x) {
                        rejected_rcc.fetch_add(1, Relaxed);
                        return None;
                    }
                    // Consistent with the mesh: most located neighbours lie within three
                    // sections plus their own distance along the tube.
                    let nb = &adjacency.neighbors[adjacency.offsets[v]..adjacency.offsets[v + 1]];
                    let (mut agree, mut total) = (0, 0);
                    for &w in nb {
                        let sw = where_of[w as usize];
                        if sw != u32::MAX {
                            total += 1;
                            let allowed =
                                3.0 + 1.5 * (positions[w as usize] - x).norm() / skeleton.spacing;
                            if ((sw as usize).abs_diff(segment) as f64) <= allowed {
                                agree += 1;
                            }
                        }
                    }
                    if total > 0 && 2 * agree < total {
                        rejected_neighbours.fetch_add(1, Relaxed);
                        return None;
                    }
                }
            }
            let j = (segment + 1).min(n - 1);
            let c = skeleton.centerline[segment]
                + (skeleton.centerline[j] - skeleton.centerline[segment]) * weight;
            Some(FixedVertex {
                vertex: v as u32,
                segment: segment as u32,
                weight,
                offset: x - c,
            })
        })
        .collect();
    let stats = FixingStats {
        not_located,
        rejected_rcc: rejected_rcc.into_inner(),
        rejected_neighbours: rejected_neighbours.into_inner(),
    };
    (fixed, stats)
}
