//! Algorithm 1 of the paper (§4.3): modify the centerline until every cross
//! section satisfies the relative curvature condition.
//!
//! Stage 1, up to `max_iterations` times while some section violates:
//! Gaussian smoothing of the centerline around the violating sections, then
//! a push of each violating point along −n (away from its centre of
//! curvature), itself smoothed. The paper's push is `−κ n`, which has units
//! of 1/length; ours is a fraction of the section's inner extent along n,
//! so the method does not depend on the mesh's units. Smoothing is limited to
//! a window of 3σ around violations so healthy parts keep their medial
//! position (the paper smooths the whole curve each iteration).
//!
//! Stage 2: sections that still violate get the plane interpolated between
//! the nearest satisfying neighbours (slerp of tangents, eq. in Algorithm 1
//! lines 21–37) and are re-cut. A geometric check of neighbouring loops
//! then widens the interpolated spans until no two neighbours intersect.

use super::rcc::{loops_intersect, relative_curvature};
use super::sections::SectionCutter;
use super::CrossSection;
use crate::curve::polyline;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// What Algorithm 1 did.
#[derive(Clone, Debug, Default)]
pub struct ModificationStats {
    pub violating_before: usize,
    pub violating_after: usize,
    pub iterations: usize,
    pub interpolated: usize,
    /// Neighbouring sections whose loops intersect inside the tube.
    pub intersecting_pairs: usize,
    /// Every pair of sections up to [`CROSSING_WINDOW`] apart whose loops intersect inside the tube.
    pub crossing_pairs: Vec<(usize, usize)>,
}

/// How far apart (in sections) two sections are checked for crossing.
pub const CROSSING_WINDOW: usize = 8;

/// Everything the cut needs besides the plane.
pub struct CutContext<'a> {
    pub cutter: &'a SectionCutter<'a>,
    /// Search radius for the cut at each centerline index.
    pub reach: Vec<f64>,
}

impl CutContext<'_> {
    /// The loop of section `i` for this plane: walked from `seeds` (the
    /// section's previous loop edges) when that works, else cut afresh.
    fn cut(
        &self,
        i: usize,
        center: &Point3<f64>,
        normal: &Vector3<f64>,
        seeds: &[[u32; 2]],
    ) -> (Vec<Point3<f64>>, Vec<[u32; 2]>) {
        Some(seeds)
            .filter(|s| !s.is_empty())
            .and_then(|s| self.cutter.walk(center, normal, s))
            .or_else(|| self.cutter.seek(center, normal, self.reach[i]))
            .map(|l| (l.points, l.edges))
            .unwrap_or_default()
    }
}

/// Orthogonal sections of `ctl` at the indices in `which` (all when `None`), with their relative curvature.
pub fn cut_sections(
    ctl: &[Point3<f64>],
    ctx: &CutContext,
    sections: &mut Vec<CrossSection>,
    which: Option<&[usize]>,
) {
    let t = polyline::tangents(ctl);
    let (k, n) = polyline::curvature(ctl);
    if sections.len() != ctl.len() {
        *sections = ctl
            .iter()
            .zip(&t)
            .map(|(c, ti)| CrossSection {
                center: *c,
                normal: *ti,
                loop_points: Vec::new(),
                loop_edges: Vec::new(),
                interpolated: false,
                rcc: 0.0,
            })
            .collect();
    }
    let all: Vec<usize>;
    let idx: &[usize] = match which {
        Some(w) => w,
        None => {
            all = (0..ctl.len()).collect();
            &all
        }
    };
    let fresh: Vec<(usize, CrossSection)> = idx
        .par_iter()
        .map(|&i| {
            let (loop_points, loop_edges) = ctx.cut(i, &ctl[i], &t[i], &sections[i].loop_edges);
            let rcc = relative_curvature(&loop_points, &ctl[i], k[i], &n[i]);
            (
                i,
                CrossSection {
                    center: ctl[i],
                    normal: t[i],
                    loop_points,
                    loop_edges,
                    interpolated: false,
                    rcc,
                },
            )
        })
        .collect();
    for (i, s) in fresh {
        sections[i] = s;
    }
}

/// Outward push per iteration, as a fraction of the inner extent (see the module doc).
const PUSH: f64 = 0.02;

fn violating(sections: &[CrossSection]) -> Vec<usize> {
    (0..sections.len())
        .filter(|&i| sections[i].rcc >= 1.0)
        .collect()
}

/// Gaussian kernel weights for `sigma` samples, truncated at 3σ.
fn kernel(sigma: f64) -> Vec<f64> {
    let half = (3.0 * sigma).ceil() as usize;
    (0..=half)
        .map(|d| (-(d as f64).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect()
}

/// Smooth `values` with a truncated, renormalised Gaussian, blended in by
/// `blend[i] ∈ [0, 1]` so the smoothed part joins the rest without a kink
/// (endpoints never move).
fn smooth_masked<T>(values: &[T], blend: &[f64], sigma: f64) -> Vec<T>
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f64, Output = T>,
{
    let w = kernel(sigma);
    let n = values.len();
    (0..n)
        .map(|i| {
            if blend[i] <= 0.0 || i == 0 || i + 1 == n {
                return values[i];
            }
            let mut acc = values[i] * w[0];
            let mut total = w[0];
            for (d, &wd) in w.iter().enumerate().skip(1) {
                if i >= d {
                    acc = acc + values[i - d] * wd;
                    total += wd;
                }
                if i + d < n {
                    acc = acc + values[i + d] * wd;
                    total += wd;
                }
            }
            let smoothed = acc * (1.0 / total);
            values[i] * (1.0 - blend[i]) + smoothed * blend[i]
        })
        .collect()
}

/// Blend weights: 1 on violating samples, falling off as a Gaussian of
/// width `falloff` samples with the distance to the nearest one (0 past 3σ).
fn taper(bad: &[bool], falloff: f64) -> Vec<f64> {
    let n = bad.len();
    let mut dist = vec![f64::INFINITY; n];
    let mut last = f64::NEG_INFINITY;
    for i in 0..n {
        if bad[i] {
            last = i as f64;
        }
        dist[i] = i as f64 - last;
    }
    let mut next = f64::INFINITY;
    for i in (0..n).rev() {
        if bad[i] {
            next = i as f64;
        }
        dist[i] = dist[i].min(next - i as f64);
    }
    dist.iter()
        .map(|&d| {
            if d > 3.0 * falloff {
                0.0
            } else {
                (-(d * d) / (2.0 * falloff * falloff)).exp()
            }
        })
        .collect()
}

fn dilate(mask: &[bool], by: usize) -> Vec<bool> {
    let n = mask.len();
    let mut out = vec![false; n];
    for i in (0..n).filter(|&i| mask[i]) {
        for o in out
            .iter_mut()
            .take((i + by + 1).min(n))
            .skip(i.saturating_sub(by))
        {
            *o = true;
        }
    }
    out
}

/// Run Algorithm 1 on the uniformly sampled `ctl`. Returns the modified
/// centerline (still uniformly sampled), its sections and what was done.
pub fn modify_centerline(
    mut ctl: Vec<Point3<f64>>,
    ctx: &CutContext,
    typical_radius: f64,
    max_iterations: usize,
) -> (Vec<Point3<f64>>, Vec<CrossSection>, ModificationStats) {
    let n = ctl.len();
    let mut stats = ModificationStats::default();
    let mut sections = Vec::new();
    cut_sections(&ctl, ctx, &mut sections, None);
    stats.violating_before = violating(&sections).len();
    let h = polyline::length(&ctl) / (n - 1).max(1) as f64;
    let sigma = (0.25 * typical_radius / h).max(1.0);
    // Stage 1: local smoothing and outward push.
    while stats.iterations < max_iterations {
        let bad = violating(&sections);
        if std::env::var_os("TUBEMORPH_DEBUG").is_some() {
            eprintln!(
                "iteration {}: violating {:?}",
                stats.iterations,
                bad.iter()
                    .map(|&i| (i, (sections[i].rcc * 100.0).round() / 100.0))
                    .collect::<Vec<_>>()
            );
        }
        if bad.is_empty() {
            break;
        }
        let mut bad_mask = vec![false; n];
        for &i in &bad {
            bad_mask[i] = true;
        }
        let blend = taper(&bad_mask, 2.0 * sigma);
        let coords: Vec<Vector3<f64>> = ctl.iter().map(|p| p.coords).collect();
        let smoothed: Vec<Point3<f64>> = smooth_masked(&coords, &blend, sigma)
            .into_iter()
            .map(Point3::from)
            .collect();
        let (_, normals) = polyline::curvature(&smoothed);
        let mut push = vec![Vector3::zeros(); n];
        for &i in &bad {
            let s = &sections[i];
            let inner = s
                .loop_points
                .iter()
                .map(|x| (x - s.center).dot(&normals[i]))
                .fold(0.0, f64::max);
            let excess = (s.rcc - 1.0).clamp(0.05, 1.0);
            push[i] = -normals[i] * (PUSH * inner * excess);
        }
        let push = smooth_masked(&push, &vec![1.0; n], sigma);
        ctl = smoothed.iter().zip(&push).map(|(p, d)| p + d).collect();
        // Smoothing bunches points toward corners: respace the whole curve
        // uniformly and recut every section (walked from its last loop, so
        // this costs the loops' length).
        ctl = polyline::resample_uniform(&ctl, n);
        cut_sections(&ctl, ctx, &mut sections, None);
        stats.iterations += 1;
    }
    // Stage 2: interpolate the planes that still violate, then widen until neighbours are disjoint.
    let tangents = polyline::tangents(&ctl);
    let mut marked: Vec<bool> = sections.iter().map(|s| s.rcc >= 1.0).collect();
    for _round in 0..12 {
        interpolate_marked(&ctl, &tangents, &marked, ctx, &mut sections);
        let pairs = crossing_pairs(&sections, CROSSING_WINDOW);
        if pairs.is_empty() || marked.iter().all(|&m| m) {
            break;
        }
        for (i, j) in pairs {
            for m in &mut marked[i..=j] {
                *m = true;
            }
        }
        marked = dilate(&marked, 1);
    }
    stats.interpolated = sections.iter().filter(|s| s.interpolated).count();
    let pairs = crossing_pairs(&sections, CROSSING_WINDOW);
    stats.intersecting_pairs = pairs.iter().filter(|(i, j)| j - i == 1).count();
    stats.crossing_pairs = pairs.clone();
    let mut in_pair = vec![false; n];
    for (i, j) in pairs {
        in_pair[i] = true;
        in_pair[j] = true;
    }
    stats.violating_after = (0..n)
        .filter(|&i| in_pair[i] || (!sections[i].interpolated && sections[i].rcc >= 1.0))
        .count();
    (ctl, sections, stats)
}

/// Replace the plane of every marked section by the slerp of the tangents of
/// the nearest unmarked sections on either side, and re-cut it.
fn interpolate_marked(
    ctl: &[Point3<f64>],
    t: &[Vector3<f64>],
    marked: &[bool],
    ctx: &CutContext,
    sections: &mut [CrossSection],
) {
    let n = ctl.len();
    let mut jobs: Vec<(usize, Vector3<f64>)> = Vec::new();
    let mut i = 0;
    while i < n {
        if !marked[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && marked[i] {
            i += 1;
        }
        let end = i; // exclusive
        let l = start.checked_sub(1);
        let r = (end < n).then_some(end);
        for j in start..end {
            let new_t = match (l, r) {
                (Some(l), Some(r)) => {
                    let w = (j - l) as f64 / (r - l) as f64;
                    slerp_dir(&t[l], &t[r], w)
                }
                (None, Some(r)) => t[r],
                (Some(l), None) => t[l],
                (None, None) => t[j],
            };
            jobs.push((j, new_t));
        }
    }
    let fresh: Vec<(usize, CrossSection)> = jobs
        .par_iter()
        .map(|&(j, nt)| {
            let (loop_points, loop_edges) = ctx.cut(j, &ctl[j], &nt, &sections[j].loop_edges);
            (
                j,
                CrossSection {
                    center: ctl[j],
                    normal: nt,
                    loop_points,
                    loop_edges,
                    interpolated: true,
                    rcc: sections[j].rcc,
                },
            )
        })
        .collect();
    for (j, s) in fresh {
        sections[j] = s;
    }
}

/// λ(1−w, α) a + λ(w, α) b with λ(t, α) = sin(tα)/sin α (t when α = 0), normalised.
pub fn slerp_dir(a: &Vector3<f64>, b: &Vector3<f64>, w: f64) -> Vector3<f64> {
    let alpha = a.dot(b).clamp(-1.0, 1.0).acos();
    let lam = |t: f64| {
        if alpha.abs() < 1e-9 {
            t
        } else {
            (t * alpha).sin() / alpha.sin()
        }
    };
    let v = a * lam(1.0 - w) + b * lam(w);
    if v.norm() > 1e-12 {
        v.normalize()
    } else {
        *a
    }
}

/// Pairs `(i, j)`, `i < j ≤ i + window`, of sections whose loops intersect
/// inside the tube (their planes meet within both enclosed regions: the
/// exact disc–disc test of [`loops_intersect`]), sorted.
pub fn crossing_pairs(sections: &[CrossSection], window: usize) -> Vec<(usize, usize)> {
    let n = sections.len();
    let mut pairs: Vec<(usize, usize)> = (0..n.saturating_sub(1))
        .into_par_iter()
        .flat_map_iter(|i| {
            let a = &sections[i];
            (i + 1..(i + window + 1).min(n)).filter_map(move |j| {
                let b = &sections[j];
                loops_intersect(
                    &a.loop_points,
                    &a.center,
                    &a.normal,
                    &b.loop_points,
                    &b.center,
                    &b.normal,
                )
                .then_some((i, j))
            })
        })
        .collect();
    pairs.sort_unstable();
    pairs
}
