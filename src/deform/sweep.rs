//! The sweep parameter of a point: where along the centerline the pencil of
//! section planes passes through it. Between sections `j` and `j + 1` with
//! signed plane distances `d_j ≥ 0 > d_{j+1}`, the point lies on the
//! interpolated plane at `w = d_j / (d_j − d_{j+1})`. Unlike the distance to
//! one plane, this accounts for planes that converge on the inner side of a
//! bend and spread on the outer side.

use crate::mesh::spatial::PointIndex;
use crate::skeleton::Skeleton;
use nalgebra::Point3;

/// Finds sweep parameters: the nearest loop point chooses the part of the
/// tube, the planes around it give the interval.
pub struct SweepLocator<'a> {
    skeleton: &'a Skeleton,
    index: PointIndex,
    owner: Vec<u32>,
}

impl<'a> SweepLocator<'a> {
    pub fn new(skeleton: &'a Skeleton) -> SweepLocator<'a> {
        let mut points = Vec::new();
        let mut owner = Vec::new();
        for (i, s) in skeleton.sections.iter().enumerate() {
            for p in &s.loop_points {
                points.push(*p);
                owner.push(i as u32);
            }
        }
        SweepLocator {
            skeleton,
            index: PointIndex::new(&points),
            owner,
        }
    }

    /// `(segment, weight)` with the point between sections `segment` and `segment + 1`;
    /// `None` when no section loop is near or the point lies outside every interval.
    pub fn locate(&self, x: &Point3<f64>) -> Option<(usize, f64)> {
        let sk = self.skeleton;
        let n = sk.sections.len();
        let (q, _) = self.index.nearest(x)?;
        let i = self.owner[q] as usize;
        let d = |j: usize| (x - sk.sections[j].center).dot(&sk.sections[j].normal);
        let lo = i.saturating_sub(4);
        let hi = (i + 4).min(n - 1);
        let mut best: Option<(usize, f64, usize)> = None;
        for j in lo..hi {
            let (a, b) = (d(j), d(j + 1));
            if a >= 0.0 && b < 0.0 {
                let w = a / (a - b);
                let dist = if w < 0.5 {
                    j.abs_diff(i)
                } else {
                    (j + 1).abs_diff(i)
                };
                if best.is_none_or(|(_, _, bd)| dist < bd) {
                    best = Some((j, w, dist));
                }
            }
        }
        if let Some((j, w, _)) = best {
            return Some((j, w));
        }
        // Past an end: clamp to the end interval.
        if i <= 4 && d(0) < 0.0 {
            return Some((0, 0.0));
        }
        if i + 4 >= n - 1 && d(n - 1) >= 0.0 {
            return Some((n - 2, 1.0));
        }
        None
    }
}
