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

/// Check the deformed skeleton given the new centerline samples and the
/// sections' motions. `keeps_source`: the frame is the source's own shape
/// (not judged by the RCC).
pub fn check(
    skeleton: &Skeleton,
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
            s.loop_points
                .iter()
                .map(|x| kappa[i] * ((x - m.from).dot(&back) + shift))
                .fold(0.0, f64::max)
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
