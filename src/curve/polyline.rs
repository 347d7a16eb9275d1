//! Polylines: arc length, uniform resampling, tangents, discrete curvature,
//! and a centripetal Catmull–Rom spline through points.

use nalgebra::{Point3, Vector3};

/// Cumulative arc length, `#N`, starting at 0.
pub fn arc_lengths(points: &[Point3<f64>]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut acc = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            acc += (p - points[i - 1]).norm();
        }
        s.push(acc);
    }
    s
}

/// Total length of a polyline.
pub fn length(points: &[Point3<f64>]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

/// The point at arc length `s` (clamped to the polyline), given `arc = arc_lengths(points)`.
pub fn point_at(points: &[Point3<f64>], arc: &[f64], s: f64) -> Point3<f64> {
    let n = points.len();
    if n == 1 || s <= 0.0 {
        return points[0];
    }
    if s >= arc[n - 1] {
        return points[n - 1];
    }
    let j = arc.partition_point(|&a| a <= s).clamp(1, n - 1);
    let (a, b) = (arc[j - 1], arc[j]);
    let w = if b > a { (s - a) / (b - a) } else { 0.0 };
    points[j - 1] + (points[j] - points[j - 1]) * w
}

/// Resample a polyline to `n ≥ 2` points equally spaced in arc length (ends kept).
pub fn resample_uniform(points: &[Point3<f64>], n: usize) -> Vec<Point3<f64>> {
    let arc = arc_lengths(points);
    let total = *arc.last().unwrap_or(&0.0);
    (0..n)
        .map(|i| point_at(points, &arc, total * i as f64 / (n - 1) as f64))
        .collect()
}

/// Unit tangents: central differences inside, second-order one-sided at the ends.
pub fn tangents(points: &[Point3<f64>]) -> Vec<Vector3<f64>> {
    let n = points.len();
    let mut t = Vec::with_capacity(n);
    for i in 0..n {
        let d = if n < 2 {
            Vector3::x()
        } else if i == 0 {
            if n > 2 {
                (points[1] - points[0]) * 4.0 - (points[2] - points[0])
            } else {
                points[1] - points[0]
            }
        } else if i == n - 1 {
            if n > 2 {
                (points[n - 1] - points[n - 3]) - (points[n - 2] - points[n - 1]) * 4.0
            } else {
                points[1] - points[0]
            }
        } else {
            points[i + 1] - points[i - 1]
        };
        let len = d.norm();
        t.push(if len > 0.0 { d / len } else { Vector3::x() });
    }
    // Any degenerate tangent copies its neighbour so frames stay defined.
    for i in 1..n {
        if (points[i] - points[i - 1]).norm() == 0.0 {
            t[i] = t[i - 1];
        }
    }
    t
}

/// Discrete curvature κ and unit Frenet normal at each sample, from the
/// circle through each point and its two neighbours. Where κ is 0 the normal
/// is the zero vector. Ends copy their neighbour.
pub fn curvature(points: &[Point3<f64>]) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let n = points.len();
    let mut k = vec![0.0; n];
    let mut nrm = vec![Vector3::zeros(); n];
    for i in 1..n.saturating_sub(1) {
        let a = points[i] - points[i - 1];
        let b = points[i + 1] - points[i];
        let (la, lb) = (a.norm(), b.norm());
        let chord = (points[i + 1] - points[i - 1]).norm();
        if la == 0.0 || lb == 0.0 || chord == 0.0 {
            continue;
        }
        let cross = a.cross(&b).norm();
        k[i] = 2.0 * cross / (la * lb * chord);
        let d = b / lb - a / la;
        let dl = d.norm();
        if dl > 1e-14 && k[i] > 0.0 {
            nrm[i] = d / dl;
        } else {
            k[i] = 0.0;
        }
    }
    if n >= 3 {
        k[0] = k[1];
        nrm[0] = nrm[1];
        k[n - 1] = k[n - 2];
        nrm[n - 1] = nrm[n - 2];
    }
    (k, nrm)
}

/// A centripetal Catmull–Rom spline through `points`, sampled with `per_span`
/// points per span (C¹, passes through every point, no cusps or overshoot
/// loops). Consecutive duplicates are dropped.
pub fn catmull_rom(points: &[Point3<f64>], per_span: usize) -> Vec<Point3<f64>> {
    let mut p: Vec<Point3<f64>> = Vec::with_capacity(points.len());
    for q in points {
        if p.last().is_none_or(|l: &Point3<f64>| (q - l).norm() > 0.0) {
            p.push(*q);
        }
    }
    if p.len() < 3 {
        return p;
    }
    let n = p.len();
    // Reflected end points so the spline reaches the first and last point.
    let first = p[0] + (p[0] - p[1]);
    let last = p[n - 1] + (p[n - 1] - p[n - 2]);
    let get = |i: isize| -> Point3<f64> {
        if i < 0 {
            first
        } else if i as usize >= n {
            last
        } else {
            p[i as usize]
        }
    };
    let mut out = Vec::with_capacity((n - 1) * per_span + 1);
    for seg in 0..n - 1 {
        let (p0, p1, p2, p3) = (
            get(seg as isize - 1),
            get(seg as isize),
            get(seg as isize + 1),
            get(seg as isize + 2),
        );
        let knot = |a: &Point3<f64>, b: &Point3<f64>| (b - a).norm().sqrt().max(1e-12);
        let t0 = 0.0;
        let t1 = t0 + knot(&p0, &p1);
        let t2 = t1 + knot(&p1, &p2);
        let t3 = t2 + knot(&p2, &p3);
        for k in 0..per_span {
            let t = t1 + (t2 - t1) * k as f64 / per_span as f64;
            let lerp = |a: &Point3<f64>, b: &Point3<f64>, ta: f64, tb: f64| {
                a + (b - a) * ((t - ta) / (tb - ta))
            };
            let a1 = lerp(&p0, &p1, t0, t1);
            let a2 = lerp(&p1, &p2, t1, t2);
            let a3 = lerp(&p2, &p3, t2, t3);
            let b1 = lerp(&a1, &a2, t0, t2);
            let b2 = lerp(&a2, &a3, t1, t3);
            out.push(lerp(&b1, &b2, t1, t2));
        }
    }
    out.push(p[n - 1]);
    out
}

/// Distance from `p` to the segment `a`–`b` (to `a` when the segment is a point).
pub fn point_segment_distance(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_is_uniform_and_keeps_ends() {
        let p = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(1.0, 3.0, 0.0),
        ];
        let r = resample_uniform(&p, 9);
        assert_eq!(r.len(), 9);
        assert_eq!(r[0], p[0]);
        assert!((r[8] - p[2]).norm() < 1e-12);
        for w in r.windows(2) {
            assert!(((w[1] - w[0]).norm() - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn circle_curvature_is_inverse_radius_and_normal_points_inward() {
        let r = 3.0;
        let p: Vec<Point3<f64>> = (0..100)
            .map(|i| {
                let a = i as f64 * 0.03;
                Point3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let (k, n) = curvature(&p);
        for i in 1..99 {
            assert!((k[i] - 1.0 / r).abs() < 1e-9);
            let inward = -(p[i] - Point3::origin()).normalize();
            assert!((n[i] - inward).norm() < 1e-9);
        }
    }

    #[test]
    fn catmull_rom_passes_through_points() {
        let p = vec![
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 1.0, 0.0),
            Point3::new(2.0, 0.0, 1.0),
            Point3::new(4.0, 0.0, 0.0),
        ];
        let s = catmull_rom(&p, 10);
        assert_eq!(s.len(), 31);
        for (k, q) in p.iter().enumerate() {
            assert!((s[k * 10] - q).norm() < 1e-12);
        }
    }
}
