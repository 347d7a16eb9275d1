//! Fixed vertices (paper §5.2.1): vertices within ε of a cross-section loop
//! that satisfy the relative curvature condition. Each gets an arc-length
//! parameter and its coordinates in the interpolated rotation minimizing
//! frame there, so every frame maps it rigidly with the interpolated new frame.

use crate::curve::frames::Frame;
use crate::mesh::spatial::PointIndex;
use crate::skeleton::Skeleton;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

/// A vertex whose displacement the skeleton fixes.
#[derive(Clone, Copy, Debug)]
pub struct FixedVertex {
    pub vertex: u32,
    /// The centerline interval `[segment, segment + 1]` holding its parameter.
    pub segment: u32,
    /// Position in that interval, in [0, 1].
    pub weight: f64,
    /// Offset from the interpolated centre in the interpolated source frame's (t, u, v) coordinates.
    pub local: Vector3<f64>,
}

/// Frame and centre interpolated at `segment + weight` (slerp of rotations, linear centre).
pub fn interpolate(
    points: &[Point3<f64>],
    frames: &[Frame],
    segment: usize,
    weight: f64,
) -> (Point3<f64>, Frame) {
    let j = (segment + 1).min(points.len() - 1);
    let c = points[segment] + (points[j] - points[segment]) * weight;
    let f = if weight == 0.0 || j == segment {
        frames[segment]
    } else {
        Frame::slerp(&frames[segment], &frames[j], weight)
    };
    (c, f)
}

/// Choose the fixed vertices among `candidates` (the tube's vertices).
///
/// `epsilon` is the distance to a loop below which a vertex is fixed.
/// Sections whose plane was interpolated count as sound (Algorithm 1
/// verified them against their neighbours); others require the vertex to
/// satisfy κ·(x − c)·n < 1.
pub fn select_fixed(
    skeleton: &Skeleton,
    positions: &[Point3<f64>],
    candidates: &[usize],
    epsilon: f64,
) -> Vec<FixedVertex> {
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
    let index = PointIndex::new(&loop_points);
    let n = skeleton.centerline.len();
    let length = skeleton.length();
    let h = skeleton.spacing;
    candidates
        .par_iter()
        .filter_map(|&v| {
            let x = positions[v];
            let mut best: Option<(f64, usize)> = None;
            for (q, _) in index.nearest_n(&x, 6) {
                let (sec, k) = owner[q];
                let pts = &skeleton.sections[sec as usize].loop_points;
                let m = pts.len();
                let k = k as usize;
                for (a, b) in [(pts[(k + m - 1) % m], pts[k]), (pts[k], pts[(k + 1) % m])] {
                    let d = point_segment_distance(&x, &a, &b);
                    if best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, sec as usize));
                    }
                }
            }
            let (d, sec) = best?;
            if std::env::var("TUBEMORPH_DEBUG_VERTEX").ok().and_then(|x| x.parse::<usize>().ok()) == Some(v) {
                let s = &skeleton.sections[sec];
                eprintln!("vertex {v} at {x:?}: section {sec} centre {:?} distance {d} plane offset {} candidates {:?}", s.center, (x - s.center).dot(&s.normal), index.nearest_n(&x, 6).iter().map(|&(q, dd)| (owner[q], dd, loop_points[q])).collect::<Vec<_>>());
            }
            if d > epsilon {
                return None;
            }
            let s = &skeleton.sections[sec];
            if !s.interpolated
                && !crate::skeleton::rcc::point_satisfies(
                    &(x - s.center),
                    skeleton.curvature[sec],
                    &skeleton.normals[sec],
                )
            {
                return None;
            }
            // Arc-length parameter: the section's, moved by the distance to its plane.
            let param = (sec as f64 * h + (x - s.center).dot(&s.normal)).clamp(0.0, length);
            let pos = if h > 0.0 { param / h } else { 0.0 };
            let segment = (pos.floor() as usize).min(n.saturating_sub(2));
            let weight = (pos - segment as f64).clamp(0.0, 1.0);
            let (c, f) = interpolate(&skeleton.centerline, &skeleton.frames, segment, weight);
            let local = f.matrix().transpose() * (x - c);
            Some(FixedVertex {
                vertex: v as u32,
                segment: segment as u32,
                weight,
                local,
            })
        })
        .collect()
}

fn point_segment_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}
