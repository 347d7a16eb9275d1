//! Re-centring the initial centerline on its cross sections until it stops
//! moving (between paper §4.2 and §4.3).
//!
//! The medial path of §4.2 is noisy and, near capped ends, veers toward the
//! rim (the medial axis of a capped cylinder forks there). Each iteration
//! cuts the orthogonal plane at every point, takes the area centroid of the
//! loop around it, and moves the point by the *smoothed displacement*
//! toward it: `x ← x + G_σ ∗ (c(x) − x)`. Smoothing the displacement rather
//! than the points has no shrinkage bias (a Gaussian applied to a curved
//! centerline pulls it toward its centres of curvature, which on a long coil
//! shortens the straightened tube by a few percent), and the fixed point is
//! the curve that passes through its own section centroids. The kernel
//! spans a tube radius, so ring folds (haustra, corrugations), whose tilted
//! cuts bias single centroids back and forth, average out.
//!
//! Near each end the cuts are not trusted (a plane near a flat cap cuts the
//! cap; near a dome tip the loops vanish): the last stretch is the straight
//! continuation of the trusted centres, fitted over the next two radii and
//! carried to the cap surface (capped end) or to the plane of the rim (open
//! end).
//!
//! Takes a polyline from end to end; gives `n` uniformly spaced points.

use super::sections::loop_centroid;
use super::smoothing::CutContext;
use crate::curve::polyline;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// A ray from a point along a direction up to a distance: the first surface hit and its normal.
pub type RayCast<'a> =
    dyn Fn(&Point3<f64>, &Vector3<f64>, f64) -> Option<(Point3<f64>, Vector3<f64>)> + Sync + 'a;

/// How one end of the tube closes, for the end continuation.
#[derive(Clone, Debug)]
pub enum EndShape {
    /// A surface closes the tube: the centerline runs on to it.
    Capped,
    /// An open boundary loop: the centerline ends on the plane it spans
    /// (`point` on it, unit `normal`).
    Open {
        point: Point3<f64>,
        normal: Vector3<f64>,
    },
}

/// What the re-centring did.
#[derive(Clone, Debug, Default)]
pub struct RecentreStats {
    pub iterations: usize,
    /// Largest move of the last iteration, as a fraction of the typical radius.
    pub last_move: f64,
    /// When the iteration stopped on its residual rather than settling: the
    /// mean distance (fraction of the radius) from the kept curve to its
    /// section centroids; 0 when it settled.
    pub residual: f64,
}

/// Iterations at most, and the move (fraction of the radius) below which the centerline counts as converged.
const MAX_ITERATIONS: usize = 16;
const TOLERANCE: f64 = 2e-3;
/// Largest move of one point in one iteration, as a fraction of the radius.
const MAX_STEP: f64 = 0.2;
/// Iterations with full steps; later ones go half way.
const RELAX_AFTER: usize = 8;

/// One cut of the re-centring: the loop centroid and the loop's equivalent radius √(area/π).
#[derive(Clone, Copy)]
struct Cut {
    centroid: Point3<f64>,
    radius: f64,
    /// The loop runs over faces nearly parallel to the plane (a cap, not the wall).
    on_cap: bool,
    /// Distance from the centerline point to the centroid.
    offset: f64,
}

/// Re-centre `points` (a polyline from end to end) into `n` uniform points
/// through their own section centroids. `radius` is the typical tube radius;
/// `ends` say how each end closes; `ray` casts a ray to the surface
/// (`origin`, unit `dir`, `max_t`) for capped ends.
///
/// The first iteration smooths the centroids themselves (removing the
/// medial path's noise); later ones move by the smoothed displacement only,
/// which removes that first smoothing's shrinkage (a slow, curvature-scale
/// error that the Gaussian passes) without bringing noise back.
pub fn converge(
    points: &[Point3<f64>],
    n: usize,
    radius: f64,
    ends: &[EndShape; 2],
    ctx: &CutContext,
    ray: &RayCast<'_>,
) -> (Vec<Point3<f64>>, RecentreStats) {
    let mut pts = polyline::resample_uniform(points, n);
    let mut stats = RecentreStats::default();
    // The iterate closest to its own centroids, kept in case the iteration does not settle.
    let mut best: (f64, Vec<Point3<f64>>) = (f64::INFINITY, pts.clone());
    let mut stale = 0;
    // Each section's loop edges from the last iteration, to walk from.
    let mut previous: Vec<Vec<[u32; 2]>> = vec![Vec::new(); n];
    for iteration in 0..MAX_ITERATIONS {
        let length = polyline::length(&pts);
        let h = length / (n - 1) as f64;
        if h <= 0.0 {
            break;
        }
        // Cut planes follow the tangent of a lightly smoothed copy (noise in
        // the centres must not tilt the planes).
        let sigma_t = (0.25 * radius / h).max(1.0);
        let tangents = polyline::tangents(&gaussian(&pts, sigma_t));
        let debug = std::env::var_os("TUBEMORPH_DEBUG").is_some();
        let (no_loop, outside) = (
            std::sync::atomic::AtomicUsize::new(0),
            std::sync::atomic::AtomicUsize::new(0),
        );
        let found: Vec<(Option<Cut>, Vec<[u32; 2]>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                // Walk from this section's previous loop; cut afresh when that fails.
                let l = Some(&previous[i])
                    .filter(|e| !e.is_empty())
                    .and_then(|e| ctx.cutter.walk(&pts[i], &tangents[i], e))
                    .or_else(|| ctx.cutter.seek(&pts[i], &tangents[i], ctx.reach[i]));
                let Some(l) = l else {
                    if debug {
                        no_loop.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                    return (None, Vec::new());
                };
                if !l.contains_center || l.points.len() < 3 {
                    if debug {
                        outside.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                    return (None, Vec::new());
                }
                let c = loop_centroid(&l.points, &tangents[i]);
                let rho = (l.area / std::f64::consts::PI).sqrt();
                // A centroid within ¾ of the loop's own radius (the medial
                // radii can be far off on scans, so they are no measure here).
                let cut = ((c - pts[i]).norm() < 0.75 * rho).then_some(Cut {
                    centroid: c,
                    radius: rho,
                    on_cap: ctx.cutter.parallel_fraction(&l, &tangents[i]) > 0.02,
                    offset: (c - pts[i]).norm(),
                });
                (cut, l.edges)
            })
            .collect();
        let (cuts, edges): (Vec<Option<Cut>>, Vec<Vec<[u32; 2]>>) = found.into_iter().unzip();
        previous = edges;
        let cuts = consistent_cuts(cuts, h, radius);
        let trusted = trusted_range(&cuts, h, radius);
        // Too few sound cuts to say where the centre is: keep the curve as it is.
        let sound = (trusted.0..=trusted.1)
            .filter(|&i| cuts[i].is_some())
            .count();
        if 2 * sound < n {
            stats.residual = f64::NAN;
            return if best.0.is_finite() {
                (best.1, stats)
            } else {
                (pts, stats)
            };
        }
        // How far the curve is from its own centroids (trusted cuts), before this iteration's move.
        let (sum, count) = (trusted.0..=trusted.1)
            .filter_map(|i| cuts[i].map(|c| c.offset))
            .fold((0.0, 0usize), |(s, k), d| (s + d, k + 1));
        let residual = sum / count.max(1) as f64 / radius;
        if residual < 0.98 * best.0 {
            stale = 0;
        } else {
            stale += 1;
        }
        if residual < best.0 {
            best = (residual, pts.clone());
        }
        // On real scans the residual reaches a floor (the centroids of a
        // folded wall are not a smooth curve): stop when it no longer drops.
        if stale >= 2 {
            stats.residual = best.0;
            return (best.1, stats);
        }
        // The centroids, smoothed by a Whittaker smoother over the trusted
        // range: the curve x minimising Σ |x_i − c_i|² + λ Σ |Δ³x_i|², with
        // λ = (σ/h)⁶, σ half a radius. Its response 1/(1 + λk⁶) passes the
        // tube's bends (no shrinkage to speak of) and removes noise and the
        // back-and-forth bias of ring folds, up to the ends.
        let (a, b) = trusted;
        let known: Vec<Option<Point3<f64>>> =
            (a..=b).map(|i| cuts[i].map(|c| c.centroid)).collect();
        let lambda = (0.5 * radius / h).powi(6);
        let fitted = whittaker(&known, lambda);
        let mut largest = 0.0f64;
        let mut worst = 0;
        let mut next = pts.clone();
        for (k, q) in fitted.iter().enumerate() {
            let i = a + k;
            let Some(q) = q else { continue };
            let d = q - pts[i];
            // Small steps: a wrong cut must not throw the curve far; after a
            // few iterations, relax (a curve that keeps moving is oscillating).
            let d = if iteration >= RELAX_AFTER { d * 0.5 } else { d };
            let step = d.norm();
            let d = if step > MAX_STEP * radius {
                d * (MAX_STEP * radius / step)
            } else {
                d
            };
            next[i] = pts[i] + d;
            if step > largest {
                largest = step;
                worst = i;
            }
        }
        let next = continue_ends(&next, trusted, radius, ends, ray);
        let before = pts.clone();
        pts = polyline::resample_uniform(&next, n);
        // The move: how far the new curve lies from the old one (sliding
        // along it, as resampling does, is no move).
        // Only the trusted part counts: the end stretches follow it.
        let moved = (trusted.0..=trusted.1)
            .map(|i| {
                let lo = i.saturating_sub(2);
                let hi = (i + 2).min(n - 1);
                (lo..hi)
                    .map(|j| {
                        crate::curve::polyline::point_segment_distance(
                            &pts[i],
                            &before[j],
                            &before[j + 1],
                        )
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        stats.iterations += 1;
        stats.last_move = moved / radius;
        if let Some(dir) = std::env::var_os("TUBEMORPH_DUMP") {
            let path =
                std::path::Path::new(&dir).join(format!("recentre_{:02}.txt", stats.iterations));
            let text: String = before
                .iter()
                .zip(&cuts)
                .map(|(p, c)| {
                    let (c, r) = c
                        .map_or((Point3::new(f64::NAN, f64::NAN, f64::NAN), f64::NAN), |c| {
                            (c.centroid, c.radius)
                        });
                    format!("{} {} {} {} {} {} {}\n", p.x, p.y, p.z, c.x, c.y, c.z, r)
                })
                .collect();
            let _ = std::fs::write(path, text);
        }
        if std::env::var_os("TUBEMORPH_DEBUG").is_some() {
            let valid = cuts.iter().filter(|d| d.is_some()).count();
            let capped: Vec<usize> = (0..n)
                .filter(|&i| cuts[i].is_some_and(|c| c.on_cap))
                .collect();
            eprintln!(
                "on cap: {capped:?}; no loop {:?}, not around the point {:?}",
                no_loop, outside
            );
            eprintln!(
                "recentre {}: moved {:.2e} r at {worst}, residual {residual:.2e} r, valid cuts {valid}/{n}, trusted {:?}",
                stats.iterations, stats.last_move, trusted
            );
        }
        if stats.last_move < TOLERANCE {
            return (pts, stats);
        }
    }
    // Not settled: the iterate that was closest to its own centroids.
    stats.residual = best.0;
    (best.1, stats)
}

/// Drop cuts that disagree with the sections around them: a loop much
/// larger than the median of its neighbours within two radii (the plane ran
/// into another part of the tube and the loops merged), or whose centroid
/// lies more than half that median radius from the point.
fn consistent_cuts(cuts: Vec<Option<Cut>>, h: f64, radius: f64) -> Vec<Option<Cut>> {
    let n = cuts.len();
    let w = ((2.0 * radius / h).ceil() as usize).max(2);
    (0..n)
        .map(|i| {
            let c = cuts[i]?;
            let mut near: Vec<f64> = cuts[i.saturating_sub(w)..(i + w + 1).min(n)]
                .iter()
                .flatten()
                .map(|c| c.radius)
                .collect();
            near.sort_by(f64::total_cmp);
            let median = near[near.len() / 2];
            (c.radius <= 1.6 * median && c.offset <= 0.5 * median).then_some(c)
        })
        .collect()
}

/// Indices `(first, last)` of the points whose cuts are trusted: from each
/// end inward, the first point from which on the cuts are valid, run over
/// the wall and are about as large as the sections behind them: planes near
/// a flat cap cross its faces or, tilted, cut off a small piece of the tube;
/// loops shrink in a dome; near an open rim they stop closing. At least
/// three points stay trusted.
fn trusted_range(cuts: &[Option<Cut>], h: f64, radius: f64) -> (usize, usize) {
    let n = cuts.len();
    let k = ((0.25 * radius / h).ceil() as usize).max(1);
    let fallback = || {
        let m = n / 2;
        (m.saturating_sub(1).max(1), (m + 1).min(n - 2))
    };
    if n < 8 * k + 5 {
        return fallback();
    }
    // A cut at `m` is sound when it is valid, runs over the wall (not over
    // a cap's faces), and is not much smaller than the sections a quarter to
    // one of its radii further in (a plane tilted into a cap, or a dome's tip).
    let sound_at = |m: usize, toward_middle: bool| -> bool {
        let Some(c) = cuts[m] else { return false };
        if c.on_cap {
            return false;
        }
        // Sections a quarter to one of this loop's own radii further in: a
        // tail that tapers smoothly keeps the ratio near 1 at any thickness.
        let near = ((0.25 * c.radius / h).ceil() as usize).max(1);
        let far = ((c.radius / h).ceil() as usize).max(near + 1);
        let mut inner: Vec<f64> = (near..=far)
            .filter_map(|d| {
                let j = if toward_middle {
                    m + d
                } else {
                    m.checked_sub(d)?
                };
                cuts.get(j).copied().flatten().map(|c| c.radius)
            })
            .collect();
        if inner.is_empty() {
            return true;
        }
        inner.sort_by(f64::total_cmp);
        c.radius >= 0.85 * inner[inner.len() / 2]
    };
    // From `i`, a quarter radius toward the middle is sound.
    let sound = |i: usize, toward_middle: bool| -> bool {
        (0..=k).all(|d| sound_at(if toward_middle { i + d } else { i - d }, toward_middle))
    };
    let first = (1..n / 2).find(|&i| sound(i, true));
    let last = (n / 2..n - 1).rev().find(|&i| sound(i, false));
    match (first, last) {
        (Some(a), Some(b)) if b >= a + 2 => (a, b),
        _ => fallback(),
    }
}

/// Replace the untrusted end stretches by the continuation of the trusted
/// centres — a least-squares quadratic in arc length over the two radii next
/// to them, followed from the last trusted centre — ending on the cap
/// surface or the rim's plane.
fn continue_ends(
    pts: &[Point3<f64>],
    trusted: (usize, usize),
    radius: f64,
    ends: &[EndShape; 2],
    ray: &RayCast<'_>,
) -> Vec<Point3<f64>> {
    let n = pts.len();
    let middle: Vec<Point3<f64>> = pts[trusted.0..=trusted.1].to_vec();
    let mut stretches: [Vec<Point3<f64>>; 2] = [Vec::new(), Vec::new()];
    for side in 0..2 {
        // Trusted points from the end inward.
        let inward: Vec<Point3<f64>> = if side == 0 {
            middle.clone()
        } else {
            middle.iter().rev().copied().collect()
        };
        let arc = polyline::arc_lengths(&inward);
        let span = arc
            .partition_point(|&a| a <= 0.75 * radius)
            .clamp(3, inward.len());
        let (dir, _) = end_jet(&inward[..span], &arc[..span]);
        // The bend of the last trusted centres goes on (a tube bent up to a
        // flat cap); a dome's trusted centres run straight, so it does not bend.
        let step = (inward[1] - inward[0]).norm();
        let bend = if inward.len() >= 3 && step > 0.0 {
            let b = (inward[0].coords - inward[1].coords * 2.0 + inward[2].coords) / (step * step);
            b - dir * dir.dot(&b)
        } else {
            Vector3::zeros()
        };
        let anchor = inward[0];
        let old_end = if side == 0 { pts[0] } else { pts[n - 1] };
        // Distance to go along the end direction, and whether the ray left
        // through the side wall rather than a cap.
        let mut side_wall = false;
        let reach = match &ends[side] {
            // The nearest hit along the ray is the cap (or the wall where the
            // end bends): look as far as the old end and a few radii beyond.
            EndShape::Capped => {
                let far = 4.0 * radius + 1.5 * (old_end - anchor).norm();
                match ray(&anchor, &dir, far) {
                    Some((hit, normal)) => {
                        side_wall = normal.dot(&dir).abs() < 0.5;
                        (hit - anchor).norm()
                    }
                    None => dir.dot(&(old_end - anchor)).clamp(0.0, far),
                }
            }
            EndShape::Open { point, normal } => {
                let denom = dir.dot(normal);
                let t = if denom.abs() > 0.2 {
                    (point - anchor).dot(normal) / denom
                } else {
                    -1.0
                };
                if t > 0.0 && t < 4.0 * radius {
                    t
                } else {
                    (point - anchor).norm()
                }
            }
        };
        // Straight on from the last trusted centre: a dome continues the end
        // straight, and on a bent tube with a flat cap the sagitta over the
        // short untrusted stretch is small. But where the straight ray leaves
        // through the side wall early (a thin tail that keeps bending), follow
        // the bend of the last trusted centres instead, as far as it stays inside.
        let straight: Vec<Point3<f64>> = {
            let steps = ((reach / (0.1 * radius)).ceil() as usize).clamp(1, 64);
            (1..=steps)
                .map(|k| anchor + dir * (reach * k as f64 / steps as f64))
                .collect()
        };
        let mut stretch = straight;
        if side_wall && bend.norm() > 0.0 {
            let step_len = (0.05 * radius).min(step.max(1e-12));
            let limit = 4.0 * radius + 1.5 * (old_end - anchor).norm();
            let mut bent = Vec::new();
            let mut p = anchor;
            let mut t = 0.0;
            while t < limit && bent.len() < 4096 {
                let q = anchor + dir * (t + step_len) + bend * (0.5 * (t + step_len).powi(2));
                let d = q - p;
                let len = d.norm();
                if len == 0.0 {
                    break;
                }
                if let Some((hit, _)) = ray(&p, &(d / len), len) {
                    bent.push(hit);
                    break;
                }
                bent.push(q);
                p = q;
                t += step_len;
            }
            if polyline::length(&[&[anchor][..], &bent[..]].concat()) > 1.2 * reach {
                stretch = bent;
            }
        }
        if let (EndShape::Open { point, .. }, None) = (&ends[side], stretch.last()) {
            stretch.push(*point);
        }
        stretches[side] = stretch;
    }
    let [start, finish] = stretches;
    let mut out: Vec<Point3<f64>> = start.into_iter().rev().collect();
    out.extend_from_slice(&middle);
    out.extend(finish);
    out
}

/// Unit direction pointing out of the end at `points[0]`, and the second
/// derivative there (both per unit arc length, the second orthogonal to the
/// first), from a least-squares quadratic through `points` against `arc`.
fn end_jet(points: &[Point3<f64>], arc: &[f64]) -> (Vector3<f64>, Vector3<f64>) {
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Matrix3::<f64>::zeros();
    let scale = arc.last().copied().unwrap_or(1.0).max(1e-300);
    for (p, &s) in points.iter().zip(arc) {
        let x = s / scale;
        let row = Vector3::new(1.0, x, x * x);
        ata += row * row.transpose();
        atb += row * (p - points[0]).transpose();
    }
    let Some(coeffs) = ata.try_inverse().map(|inv| inv * atb) else {
        let d = points[0] - points[1];
        return (
            d.try_normalize(0.0).unwrap_or(Vector3::x()),
            Vector3::zeros(),
        );
    };
    let first: Vector3<f64> = Vector3::new(coeffs[(1, 0)], coeffs[(1, 1)], coeffs[(1, 2)]) / scale;
    let second: Vector3<f64> =
        Vector3::new(coeffs[(2, 0)], coeffs[(2, 1)], coeffs[(2, 2)]) * (2.0 / (scale * scale));
    let Some(t) = (-first).try_normalize(1e-300) else {
        return (Vector3::x(), Vector3::zeros());
    };
    // Per unit arc length: divide by |first| (speed) and keep the normal part of the bend.
    let speed2 = first.norm_squared();
    let bend = second / speed2;
    let bend = bend - t * t.dot(&bend);
    (t, bend)
}

/// Gaussian smoothing of a polyline (σ in samples, window truncated at 3σ and renormalised; ends kept).
pub fn gaussian(points: &[Point3<f64>], sigma: f64) -> Vec<Point3<f64>> {
    let n = points.len();
    let half = (3.0 * sigma).ceil() as usize;
    let w: Vec<f64> = (0..=half)
        .map(|d| (-(d as f64).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect();
    (0..n)
        .map(|i| {
            if i == 0 || i + 1 == n {
                return points[i];
            }
            // Symmetric window inside the curve, so ends are not pulled inward.
            let h = half.min(i).min(n - 1 - i);
            let mut acc = points[i].coords * w[0];
            let mut total = w[0];
            for d in 1..=h {
                acc += (points[i - d].coords + points[i + d].coords) * w[d];
                total += 2.0 * w[d];
            }
            Point3::from(acc / total)
        })
        .collect()
}

/// The Whittaker smoother of points known at some samples (`None`: weight
/// 0): `x = argmin Σ_known |x_i − c_i|² + λ Σ |Δ³x_i|²`, solved as the
/// banded system `(W + λ DᵀD) x = W c` by banded Cholesky (O(n)). Third
/// differences: the smoother keeps bends up to the ends (its natural
/// boundary continues the curve quadratically, where a second-difference
/// penalty would straighten the last σ or so). `known` is returned as is
/// when fewer than three samples are known.
pub fn whittaker(known: &[Option<Point3<f64>>], lambda: f64) -> Vec<Option<Point3<f64>>> {
    const STENCIL: [f64; 4] = [-1.0, 3.0, -3.0, 1.0];
    const W: usize = STENCIL.len() - 1; // bandwidth
    let n = known.len();
    if known.iter().flatten().count() < W || n <= W {
        return known.to_vec();
    }
    // Band storage: band[k][i] = A[i][i + k].
    let mut band = vec![vec![0.0; n]; W + 1];
    let origin = known
        .iter()
        .flatten()
        .next()
        .copied()
        .unwrap_or_else(Point3::origin);
    let mut rhs = vec![Vector3::zeros(); n];
    for (i, c) in known.iter().enumerate() {
        if let Some(c) = c {
            band[0][i] += 1.0;
            rhs[i] = c - origin;
        }
    }
    for j in 0..n - W {
        for p in 0..=W {
            for q in p..=W {
                band[q - p][j + p] += lambda * STENCIL[p] * STENCIL[q];
            }
        }
    }
    // Banded LDLᵀ: l[k][i] = L[i + k][i].
    let mut d = vec![0.0; n];
    let mut l = vec![vec![0.0; n]; W + 1];
    for i in 0..n {
        let mut di = band[0][i];
        for k in 1..=W.min(i) {
            di -= l[k][i - k] * l[k][i - k] * d[i - k];
        }
        if di.abs() < 1e-300 || !di.is_finite() {
            return known.to_vec();
        }
        d[i] = di;
        for k in 1..=W {
            if i + k >= n {
                break;
            }
            // L[i+k][i] = (A[i+k][i] − Σ_m L[i+k][m] L[i][m] d[m]) / d[i], m < i within the band.
            let mut v = band[k][i];
            for m in (i + k).saturating_sub(W)..i {
                v -= l[i + k - m][m] * l[i - m][m] * d[m];
            }
            l[k][i] = v / di;
        }
    }
    let mut y = rhs;
    for i in 0..n {
        for k in 1..=W.min(i) {
            let prev = y[i - k];
            y[i] -= prev * l[k][i - k];
        }
    }
    for i in 0..n {
        y[i] /= d[i];
    }
    for i in (0..n).rev() {
        for k in 1..=W {
            if i + k >= n {
                break;
            }
            let next = y[i + k];
            y[i] -= next * l[k][i];
        }
    }
    y.into_iter().map(|v| Some(origin + v)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whittaker_keeps_quadratics_and_fills_gaps() {
        let known: Vec<Option<Point3<f64>>> = (0..50)
            .map(|i| {
                let x = i as f64;
                (i % 7 != 3).then(|| Point3::new(x, 2.0 * x - 1.0, 0.01 * x * x))
            })
            .collect();
        let out = whittaker(&known, 1e4);
        for (i, p) in out.iter().enumerate() {
            let x = i as f64;
            let p = p.unwrap();
            assert!(
                (p - Point3::new(x, 2.0 * x - 1.0, 0.01 * x * x)).norm() < 1e-6,
                "{i} {p}"
            );
        }
    }

    #[test]
    fn whittaker_hardly_shrinks_a_circle_up_to_its_ends_but_removes_wiggles() {
        // A circle of radius 10 sampled every 0.1, with a wiggle of period 0.4.
        let n = 400;
        let known: Vec<Option<Point3<f64>>> = (0..n)
            .map(|i| {
                let a = i as f64 * 0.01;
                let wiggle = 0.05 * (i as f64 * std::f64::consts::TAU / 4.0).sin();
                let r = 10.0 + wiggle;
                Some(Point3::new(r * a.cos(), r * a.sin(), 0.0))
            })
            .collect();
        let lambda = (0.5f64 / 0.1).powi(6);
        let out = whittaker(&known, lambda);
        // The bend is kept to the ends; the wiggle (2·0.05 peak to peak) is
        // removed inside and mostly removed at the ends, where the smoother
        // has neighbours on one side only.
        for (i, p) in out.iter().enumerate() {
            let r = p.unwrap().coords.norm();
            let tol = if (25..n - 25).contains(&i) {
                2e-3
            } else {
                1e-2
            };
            assert!((r - 10.0).abs() < tol, "radius {r} at {i}");
        }
    }
}
