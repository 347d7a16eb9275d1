//! Fold safety (paper §6.5): evaluate the relative curvature condition on
//! the deformed skeleton. Each cross section keeps its shape and moves with
//! its frame; a section whose mapped loop has κ'·(x' − c')·n' ≥ 1 on the
//! target curve (and more than on the source) would make the surface fold,
//! and so would two neighbouring interpolated sections whose mapped loops
//! intersect. The self-intersection audit ([`crate::deform::Rig::audit`])
//! then counts what the frame really made cross; either refuses the frame.

use crate::curve::polyline;
use crate::deform::Motion;
use crate::skeleton::rcc::loops_intersect;
use crate::skeleton::{section_ranges, Skeleton};
use nalgebra::Point3;
use rayon::prelude::*;

/// The fold verdict of one deformed frame: the RCC on the deformed
/// skeleton, and (once [`crate::deform::Rig::audit`] has run) the faces the
/// deformation made cross, and positions that are not finite.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Safety {
    /// Largest κ·r·cos θ over all sections on the target curve.
    pub worst_rcc: f64,
    /// Arc length (along the target) where the worst value occurs.
    pub worst_at: f64,
    /// Sections that violate, in order: their relative curvature reaches 1
    /// and exceeds the source's own at that section (a deformation is judged
    /// by how much it worsens the source, not by the source's own state).
    pub violating_sections: Vec<usize>,
    /// Violating arc-length ranges `[start, end]` on the target, merged.
    pub violating_ranges: Vec<(f64, f64)>,
    /// The frame keeps the source's own shape (`Source` without stretch, any
    /// twist): the RCC does not judge it, whatever the source's own condition
    /// (the identity crosses nothing; a twist is refused only for faces it
    /// really makes cross).
    pub keeps_source: bool,
    /// Faces that cross in the output but not in the input; `None` until audited.
    pub new_crossing_faces: Option<usize>,
    /// Arc-length ranges `[start, end]` along the target where those faces lie, merged.
    pub crossing_ranges: Vec<(f64, f64)>,
    /// Output vertices whose position is not finite.
    pub non_finite_vertices: usize,
}

impl Safety {
    /// True when the frame must not be written: it would fold the surface
    /// (the RCC, except for the source's own shape; or faces that newly
    /// cross, once audited), or a position is not finite.
    pub fn refused(&self) -> bool {
        self.non_finite_vertices > 0
            || (!self.keeps_source && !self.violating_sections.is_empty())
            || self.new_crossing_faces.is_some_and(|n| n > 0)
    }

    /// One line for the user: what is wrong, where and how badly.
    pub fn describe(&self) -> String {
        let ranges = |r: &[(f64, f64)]| -> String {
            let shown: Vec<String> = r
                .iter()
                .take(6)
                .map(|(a, b)| format!("s ∈ [{a:.4}, {b:.4}]"))
                .collect();
            let more = if r.len() > 6 {
                format!(" and {} more", r.len() - 6)
            } else {
                String::new()
            };
            format!("{}{more}", shown.join(", "))
        };
        let mut parts = Vec::new();
        if self.non_finite_vertices > 0 {
            parts.push(format!(
                "{} output positions are not finite",
                self.non_finite_vertices
            ));
        }
        if !self.violating_sections.is_empty() {
            parts.push(format!(
                "the target bends too tightly for the tube: relative curvature condition violated at {} (worst κ·r·cos θ = {:.3} at s = {:.4}, must stay below 1)",
                ranges(&self.violating_ranges),
                self.worst_rcc,
                self.worst_at
            ));
        }
        if let Some(n) = self.new_crossing_faces.filter(|&n| n > 0) {
            let at = if self.crossing_ranges.is_empty() {
                String::new()
            } else {
                format!(", at {}", ranges(&self.crossing_ranges))
            };
            parts.push(format!(
                "{n} faces would cross that do not cross in the input{at}"
            ));
        }
        if parts.is_empty() {
            "no fold".into()
        } else {
            parts.join("; ")
        }
    }
}

/// Consecutive loop points a [`LoopBalls`] ball holds.
const BALL_POINTS: usize = 16;

/// Every section loop's points in runs of 16 (`BALL_POINTS`), each run's
/// bounding ball: the largest value of a linear function over a loop is
/// found by evaluating only the runs whose ball could reach it (a few per
/// loop instead of all its points; at a million vertices the loops are
/// 24 MB that every frame's RCC would otherwise read).
#[derive(Clone, Debug, Default)]
pub struct LoopBalls {
    /// Section `i`'s balls are `balls[first[i]..first[i + 1]]`, run by run.
    first: Vec<u32>,
    /// Centre and radius (rounded up) of each run's points.
    balls: Vec<(Point3<f64>, f64)>,
}

impl LoopBalls {
    /// The balls of every section of `skeleton`.
    pub fn new(skeleton: &Skeleton) -> LoopBalls {
        let mut first = Vec::with_capacity(skeleton.sections.len() + 1);
        let mut balls = Vec::new();
        first.push(0);
        for s in &skeleton.sections {
            for run in s.loop_points.chunks(BALL_POINTS) {
                let (lo, hi) = run
                    .iter()
                    .fold((run[0], run[0]), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
                let centre = nalgebra::center(&lo, &hi);
                let radius = run.iter().map(|p| (p - centre).norm()).fold(0.0, f64::max);
                balls.push((centre, radius * (1.0 + 1e-9)));
            }
            first.push(balls.len() as u32);
        }
        LoopBalls { first, balls }
    }

    /// `max(0, max over section i's loop points x of kappa·((x − from)·back + shift))`,
    /// exactly as a pass over every point gives it: the runs in turn whose
    /// ball's bound exceeds the best value so far, starting at the most
    /// promising (every run when a bound is not finite); and how many runs
    /// that read.
    fn max_of(
        &self,
        skeleton: &Skeleton,
        i: usize,
        kappa: f64,
        from: &Point3<f64>,
        back: &nalgebra::Vector3<f64>,
        shift: f64,
    ) -> (f64, usize) {
        let points = &skeleton.sections[i].loop_points;
        let value = |x: &Point3<f64>| kappa * ((x - from).dot(back) + shift);
        let over = |run: &[Point3<f64>], best: f64| run.iter().map(value).fold(best, f64::max);
        let balls = &self.balls[self.first[i] as usize..self.first[i + 1] as usize];
        let reach = back.norm();
        // A point's value is at most its ball's centre's plus the radius
        // along `back`; the relative slack covers the rounding of both.
        let bound = |(c, r): &(Point3<f64>, f64)| {
            let along = (c - from).dot(back);
            let slack = 1e-9 * (((c - from).norm() + r) * reach + shift.abs());
            kappa * (along + shift + r * reach + slack)
        };
        let bounds: Vec<f64> = balls.iter().map(bound).collect();
        let run = |k: usize| &points[k * BALL_POINTS..((k + 1) * BALL_POINTS).min(points.len())];
        if balls.len() != points.len().div_ceil(BALL_POINTS)
            || kappa.is_nan()
            || kappa <= 0.0
            || !bounds.iter().all(|b| b.is_finite())
        {
            return (over(points, 0.0), balls.len());
        }
        let Some(top) = (0..bounds.len()).max_by(|&a, &b| bounds[a].total_cmp(&bounds[b])) else {
            return (0.0, 0);
        };
        let (mut best, mut read) = (over(run(top), 0.0), 1);
        for (k, &b) in bounds.iter().enumerate() {
            if k != top && b > best {
                best = over(run(k), best);
                read += 1;
            }
        }
        (best, read)
    }
}

/// Check the deformed skeleton given the new centerline samples and the
/// sections' motions (`balls`: [`LoopBalls::new`] of `skeleton`).
/// `keeps_source`: the frame is the source's own shape (not judged by the RCC).
pub fn check(
    skeleton: &Skeleton,
    balls: &LoopBalls,
    centerline: &[Point3<f64>],
    motions: &[Motion],
    keeps_source: bool,
) -> Safety {
    let n = centerline.len();
    let (kappa, normals) = polyline::curvature(centerline);
    let h = polyline::length(centerline) / (n - 1).max(1) as f64;
    // κ·(m(x) − c)·n over a section's loop with m(x) = to + R(x − from):
    // (x − from)·(Rᵀn) + (to − c)·n, so the loop need not be moved.
    let values: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            let s = &skeleton.sections[i];
            if s.interpolated || kappa[i] == 0.0 {
                return 0.0;
            }
            let m = &motions[i];
            let back = m.rotation.inverse_transform_vector(&normals[i]);
            let shift = (m.to - centerline[i]).dot(&normals[i]);
            balls.max_of(skeleton, i, kappa[i], &m.from, &back, shift).0
        })
        .collect();
    let mapped = |i: usize| -> Vec<Point3<f64>> {
        skeleton.sections[i]
            .loop_points
            .iter()
            .map(|x| motions[i].apply(x))
            .collect()
    };
    // Worse than the source's own condition, and beyond the RCC.
    let mut bad: Vec<usize> = (0..n)
        .filter(|&i| values[i] >= 1.0 && values[i] > skeleton.sections[i].rcc + 1e-9)
        .collect();
    // Interpolated spans: check their mapped loops geometrically, except
    // pairs whose loops already cross on the source.
    let source_crossing: std::collections::HashSet<(usize, usize)> =
        skeleton.stats.crossing_pairs.iter().copied().collect();
    for i in 0..n.saturating_sub(1) {
        let (a, b) = (&skeleton.sections[i], &skeleton.sections[i + 1]);
        if !(a.interpolated || b.interpolated) || source_crossing.contains(&(i, i + 1)) {
            continue;
        }
        let (na, nb) = (
            motions[i].rotation * a.normal,
            motions[i + 1].rotation * b.normal,
        );
        if loops_intersect(
            &mapped(i),
            &centerline[i],
            &na,
            &mapped(i + 1),
            &centerline[i + 1],
            &nb,
        ) {
            bad.push(i);
            bad.push(i + 1);
        }
    }
    bad.sort_unstable();
    bad.dedup();
    let (worst_i, worst) =
        values.iter().enumerate().fold(
            (0, 0.0),
            |(bi, bv), (i, &v)| if v > bv { (i, v) } else { (bi, bv) },
        );
    let ranges = section_ranges(bad.iter().map(|&i| (i, i)).collect(), h, n);
    Safety {
        worst_rcc: worst,
        worst_at: worst_i as f64 * h,
        violating_sections: bad,
        violating_ranges: ranges,
        keeps_source,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;
    use crate::skeleton::{extract_skeleton, SkeletonSettings};
    use crate::util::splitmix::SplitMix64;
    use nalgebra::Vector3;

    /// The balls' search gives every section's largest value bit for bit as
    /// a pass over all its points, for directions and offsets of every kind
    /// (along the loop's plane, across it, tiny, huge, zero shift).
    #[test]
    fn loop_balls_give_the_full_maximum() {
        let tube = procedural::s_bend_bumpy(1.0, 12.0, 37, 120, true);
        let sk = extract_skeleton(&tube.mesh, &SkeletonSettings::default()).unwrap();
        let balls = LoopBalls::new(&sk);
        let mut rng = SplitMix64::new(11);
        let mut u = || rng.uniform() * 2.0 - 1.0;
        let (mut read, mut runs) = (0, 0);
        for i in 0..sk.sections.len() {
            let points = &sk.sections[i].loop_points;
            for k in 0..40 {
                let scale = [1e-6, 1.0, 1e3][k % 3];
                let back = Vector3::new(u(), u(), u()) * scale;
                let from = sk.sections[i].center + Vector3::new(u(), u(), u()) * 0.1;
                let shift = if k % 4 == 0 { 0.0 } else { u() * 2.0 };
                let kappa = (u() + 1.0) * 0.7;
                let full = points
                    .iter()
                    .map(|x| kappa * ((x - from).dot(&back) + shift))
                    .fold(0.0, f64::max);
                let (got, r) = balls.max_of(&sk, i, kappa, &from, &back, shift);
                assert_eq!(got.to_bits(), full.to_bits(), "section {i}, case {k}");
                read += r;
                runs += points.len().div_ceil(BALL_POINTS);
            }
        }
        // And it reads fewer than half the loops' points.
        assert!(2 * read < runs, "read {read} of {runs} runs");
    }
}
