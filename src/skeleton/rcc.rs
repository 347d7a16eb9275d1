//! The relative curvature condition (paper §4.3, after Damon): a cross
//! section point at offset `x − c` from its centerline point satisfies
//! `r < 1 / (κ cos θ)`, i.e. `κ · (x − c)·n < 1`, where `κ` and `n` are the
//! centerline's curvature and Frenet normal. We call `max κ · (x − c)·n` over
//! a loop its *relative curvature*; the RCC holds when it is below 1.
//!
//! Also here: an independent geometric test of whether two neighbouring
//! cross sections intersect inside the tube (their planes meet within both
//! enclosed regions), used to verify Algorithm 1's result.

use nalgebra::{Point3, Vector3};

/// `max_j κ · (x_j − c)·n` over the loop (0 for an empty loop or a straight centerline).
pub fn relative_curvature(
    loop_points: &[Point3<f64>],
    center: &Point3<f64>,
    kappa: f64,
    normal: &Vector3<f64>,
) -> f64 {
    if kappa == 0.0 {
        return 0.0;
    }
    loop_points
        .iter()
        .map(|x| kappa * (x - center).dot(normal))
        .fold(0.0, f64::max)
}

/// Whether a point at `offset` from its centerline point satisfies the RCC.
pub fn point_satisfies(offset: &Vector3<f64>, kappa: f64, normal: &Vector3<f64>) -> bool {
    kappa * offset.dot(normal) < 1.0
}

/// Do two planar closed loops (in planes with unit normals `na`, `nb`)
/// intersect inside the regions they enclose? True when the line where the
/// planes meet passes through both enclosed regions at a common point.
pub fn loops_intersect(
    a: &[Point3<f64>],
    ca: &Point3<f64>,
    na: &Vector3<f64>,
    b: &[Point3<f64>],
    cb: &Point3<f64>,
    nb: &Vector3<f64>,
) -> bool {
    if a.len() < 3 || b.len() < 3 {
        return false;
    }
    let dir = na.cross(nb);
    let s = dir.norm();
    if s < 1e-12 {
        return false; // parallel planes: coplanar loops are not a fold
    }
    let dir = dir / s;
    let ia = inside_intervals(a, cb, nb, &dir);
    let ib = inside_intervals(b, ca, na, &dir);
    for &(a0, a1) in &ia {
        for &(b0, b1) in &ib {
            if a0.max(b0) < a1.min(b1) {
                return true;
            }
        }
    }
    let _ = ca;
    false
}

/// Intervals (as coordinates along `dir`) where the line in which the
/// loop's plane meets the plane (point `c`, normal `n`) is inside the loop:
/// the loop's crossings of that plane, paired by the even–odd rule.
fn inside_intervals(
    points: &[Point3<f64>],
    c: &Point3<f64>,
    n: &Vector3<f64>,
    dir: &Vector3<f64>,
) -> Vec<(f64, f64)> {
    let m = points.len();
    let mut hits = Vec::new();
    for i in 0..m {
        let p = points[i];
        let q = points[(i + 1) % m];
        let dp = (p - c).dot(n);
        let dq = (q - c).dot(n);
        if (dp >= 0.0) != (dq >= 0.0) {
            let w = dp / (dp - dq);
            let x = p + (q - p) * w;
            hits.push(x.coords.dot(dir));
        }
    }
    hits.sort_by(f64::total_cmp);
    hits.chunks_exact(2).map(|w| (w[0], w[1])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(c: Point3<f64>, n: Vector3<f64>, r: f64) -> Vec<Point3<f64>> {
        let u = crate::curve::frames::any_perpendicular(&n);
        let v = n.cross(&u);
        (0..64)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 64.0;
                c + (u * a.cos() + v * a.sin()) * r
            })
            .collect()
    }

    #[test]
    fn tilted_neighbours_intersect_only_when_the_radius_reaches_the_axis_of_rotation() {
        // Two sections 0.1 apart whose planes are tilted by ±α about an axis at distance d = 0.05/tan α.
        let alpha: f64 = 0.05;
        let d = 0.05 / alpha.tan();
        let ca = Point3::new(0.0, 0.0, 0.0);
        let cb = Point3::new(0.1, 0.0, 0.0);
        let na = Vector3::new(alpha.cos(), alpha.sin(), 0.0);
        let nb = Vector3::new(alpha.cos(), -alpha.sin(), 0.0);
        // The planes meet on the line x = 0.05, y = d (direction z).
        let small_a = circle(ca, na, 0.9 * d);
        let small_b = circle(cb, nb, 0.9 * d);
        assert!(!loops_intersect(&small_a, &ca, &na, &small_b, &cb, &nb));
        let big_a = circle(ca, na, 1.1 * d);
        let big_b = circle(cb, nb, 1.1 * d);
        assert!(loops_intersect(&big_a, &ca, &na, &big_b, &cb, &nb));
    }

    #[test]
    fn relative_curvature_of_a_circle_on_a_bend() {
        let c = Point3::origin();
        let n = Vector3::y();
        let pts = circle(c, Vector3::x(), 2.0);
        let k = relative_curvature(&pts, &c, 0.25, &n);
        assert!((k - 0.5).abs() < 1e-3);
    }
}
