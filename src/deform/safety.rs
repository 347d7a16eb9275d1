//! Fold safety (paper §6.5): evaluate the relative curvature condition on
//! the deformed skeleton. Each cross section keeps its shape and moves with
//! its frame; a section whose mapped loop has κ'·(x' − c')·n' ≥ 1 on the
//! target curve would make the surface fold, and so would two neighbouring
//! interpolated sections whose mapped loops intersect.

use crate::curve::polyline;
use crate::deform::Motion;
use crate::skeleton::rcc::{loops_intersect, relative_curvature};
use crate::skeleton::Skeleton;
use nalgebra::Point3;
use rayon::prelude::*;

/// The RCC on a deformed skeleton.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Safety {
    /// Largest κ·r·cos θ over all sections on the target curve.
    pub worst_rcc: f64,
    /// Arc length (along the target) where the worst value occurs.
    pub worst_at: f64,
    /// Sections that violate, in order.
    pub violating_sections: Vec<usize>,
    /// Violating arc-length ranges `[start, end]` on the target, merged.
    pub violating_ranges: Vec<(f64, f64)>,
}

impl Safety {
    /// True when the deformation would fold the surface.
    pub fn refused(&self) -> bool {
        !self.violating_sections.is_empty()
    }

    /// One line for the user: where and how badly.
    pub fn describe(&self) -> String {
        let ranges: Vec<String> = self
            .violating_ranges
            .iter()
            .map(|(a, b)| format!("s ∈ [{a:.4}, {b:.4}]"))
            .collect();
        format!(
            "the target bends too tightly for the tube: relative curvature condition violated at {} (worst κ·r·cos θ = {:.3} at s = {:.4}, must stay below 1)",
            ranges.join(", "),
            self.worst_rcc,
            self.worst_at
        )
    }
}

/// Check the deformed skeleton given the new centerline samples and the sections' motions.
pub fn check(skeleton: &Skeleton, centerline: &[Point3<f64>], motions: &[Motion]) -> Safety {
    let n = centerline.len();
    let (kappa, normals) = polyline::curvature(centerline);
    let h = polyline::length(centerline) / (n - 1).max(1) as f64;
    let mapped: Vec<Vec<Point3<f64>>> = (0..n)
        .into_par_iter()
        .map(|i| {
            skeleton.sections[i]
                .loop_points
                .iter()
                .map(|x| motions[i].apply(x))
                .collect()
        })
        .collect();
    let values: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            let s = &skeleton.sections[i];
            if s.interpolated {
                return 0.0;
            }
            relative_curvature(&mapped[i], &centerline[i], kappa[i], &normals[i])
        })
        .collect();
    let mut bad: Vec<usize> = (0..n)
        .filter(|&i| values[i] >= 1.0 && skeleton.sections[i].rcc < 1.0)
        .collect();
    // Interpolated spans: check their mapped loops geometrically.
    for i in 0..n.saturating_sub(1) {
        let (a, b) = (&skeleton.sections[i], &skeleton.sections[i + 1]);
        if !(a.interpolated || b.interpolated) {
            continue;
        }
        let (na, nb) = (
            motions[i].rotation * a.normal,
            motions[i + 1].rotation * b.normal,
        );
        if loops_intersect(
            &mapped[i],
            &centerline[i],
            &na,
            &mapped[i + 1],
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
    let mut ranges: Vec<(f64, f64)> = Vec::new();
    for &i in &bad {
        let (a, b) = (
            (i as f64 - 0.5).max(0.0) * h,
            ((i as f64 + 0.5) * h).min(h * (n - 1) as f64),
        );
        match ranges.last_mut() {
            Some(last) if a <= last.1 + 1e-12 => last.1 = b,
            _ => ranges.push((a, b)),
        }
    }
    Safety {
        worst_rcc: worst,
        worst_at: worst_i as f64 * h,
        violating_sections: bad,
        violating_ranges: ranges,
    }
}
