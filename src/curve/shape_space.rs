//! Where a sequence's curves lie in the elastic shape space (issue 16): the
//! SRVF distance between curves, every pair of a sequence's frames, and a 2D
//! picture of them by classical multidimensional scaling.
//!
//! The distance is the one the `Geodesic` targets walk along
//! ([`crate::curve::geodesic`]): each curve (`#N` samples, τ = j/(N − 1))
//! becomes its square-root velocity function q, scaled to unit L² norm
//! (which removes length as well as translation), `b`'s is turned by the
//! rotation that best matches `a`'s (Kabsch on the q's, as `align: true`),
//! and the distance is the great-circle angle between them on the unit
//! sphere of L², in radians:
//!
//! ```text
//! d(a, b) = min_R arccos ⟨q̂a, R q̂b⟩ ∈ [0, π]
//! ```
//!
//! computed as `atan2(‖R q̂b − ⟨q̂a, R q̂b⟩ q̂a‖, ⟨q̂a, R q̂b⟩)`, accurate near
//! 0. Reparametrisation is not optimised: samples correspond by arc-length
//! fraction, as in the rig. So the point at `t` of [`srvf_geodesic`] from
//! `a` to `b` lies at `t · d(a, b)` from `a`.
//!
//! [`srvf_geodesic`]: crate::curve::geodesic::srvf_geodesic
//!
//! ```
//! use nalgebra::Point3;
//! use tubemorph::curve::shape_space::srvf_distance;
//! let line: Vec<Point3<f64>> = (0..50).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
//! let bent: Vec<Point3<f64>> = (0..50).map(|i| {
//!     let a = i as f64 / 20.0;
//!     Point3::new(20.0 * a.sin(), 20.0 * (1.0 - a.cos()), 0.0)
//! }).collect();
//! assert!(srvf_distance(&line, &line) < 1e-12);
//! let d = srvf_distance(&line, &bent);
//! assert!(d > 0.1 && (d - srvf_distance(&bent, &line)).abs() < 1e-12);
//! ```

use super::geodesic::{inner, l2_norm, srvf};
use super::kabsch::best_rotation;
use nalgebra::{DMatrix, Point3, Vector3};
use rayon::prelude::*;

/// The unit-norm SRVF of a polyline, or `None` for a curve of zero length
/// (or with non-finite points).
fn unit_srvf(points: &[Point3<f64>]) -> Option<Vec<Vector3<f64>>> {
    if points.len() < 2 {
        return None;
    }
    let q = srvf(points);
    let n = l2_norm(&q);
    (n > 0.0 && n.is_finite()).then(|| q.iter().map(|v| v / n).collect())
}

/// The rotation-aligned great-circle angle between two unit SRVFs.
fn angle(qa: &[Vector3<f64>], qb: &[Vector3<f64>]) -> f64 {
    let r = best_rotation(qb, qa);
    let qb: Vec<Vector3<f64>> = qb.iter().map(|q| r * q).collect();
    let cos = inner(qa, &qb);
    let ortho: Vec<Vector3<f64>> = qa.iter().zip(&qb).map(|(a, b)| b - a * cos).collect();
    l2_norm(&ortho).atan2(cos).clamp(0.0, std::f64::consts::PI)
}

/// The elastic shape distance between `a` and `b` (radians, see the module
/// docs), rotation aligned. Curves with different sample counts, fewer than
/// 2 samples or zero length have no distance: `NaN`.
pub fn srvf_distance(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    if a.len() != b.len() {
        return f64::NAN;
    }
    match (unit_srvf(a), unit_srvf(b)) {
        (Some(qa), Some(qb)) => angle(&qa, &qb),
        _ => f64::NAN,
    }
}

/// Distances between every pair of `curves` (symmetric, zero diagonal; `NaN`
/// where a pair has no distance), in parallel.
pub fn distance_matrix(curves: &[Vec<Point3<f64>>]) -> Vec<Vec<f64>> {
    let n = curves.len();
    let q: Vec<Option<Vec<Vector3<f64>>>> = curves.par_iter().map(|c| unit_srvf(c)).collect();
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| {
            (0..n)
                .map(|j| match (j > i, &q[i], &q[j]) {
                    (true, Some(a), Some(b)) if a.len() == b.len() => angle(a, b),
                    (true, _, _) => f64::NAN,
                    _ => 0.0,
                })
                .collect()
        })
        .collect();
    let mut d = rows;
    for i in 0..n {
        let upper: Vec<f64> = (0..i).map(|j| d[j][i]).collect();
        d[i][..i].copy_from_slice(&upper);
        if q[i].is_none() {
            d[i][i] = f64::NAN;
        }
    }
    d
}

/// Classical (Torgerson) MDS of a distance matrix into 2D: the squared
/// distances double-centred, B = −½ J D² J, and the points are the top two
/// eigenvectors scaled by √λ (0 for a non-positive λ). Each axis is signed
/// so that the last point lies at or right of/above the first. `NaN`
/// distances count as 0; an empty matrix gives no points.
pub fn classical_mds(d: &[Vec<f64>]) -> Vec<[f64; 2]> {
    let n = d.len();
    if n == 0 {
        return Vec::new();
    }
    let sq = DMatrix::from_fn(n, n, |i, j| {
        let x = d[i].get(j).copied().unwrap_or(0.0);
        if x.is_finite() {
            x * x
        } else {
            0.0
        }
    });
    let row_mean: Vec<f64> = (0..n).map(|i| sq.row(i).mean()).collect();
    let all = sq.mean();
    let b = DMatrix::from_fn(n, n, |i, j| {
        -0.5 * (sq[(i, j)] - row_mean[i] - row_mean[j] + all)
    });
    let eig = nalgebra::SymmetricEigen::new(b);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
    let mut out = vec![[0.0; 2]; n];
    for (axis, &k) in order.iter().take(2).enumerate() {
        let lambda = eig.eigenvalues[k];
        if lambda.is_nan() || lambda <= 0.0 {
            continue;
        }
        let s = lambda.sqrt();
        let v = eig.eigenvectors.column(k);
        let sign = if v[n - 1] - v[0] < 0.0 { -1.0 } else { 1.0 };
        for (i, p) in out.iter_mut().enumerate() {
            p[axis] = sign * s * v[i];
        }
    }
    out
}

/// A sequence's path through shape space.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ShapeSpace {
    /// `d(frame i, frame j)`, `#F × #F`, radians.
    pub distances: Vec<Vec<f64>>,
    /// Classical MDS of `distances`, `#F` points `[x, y]`.
    pub embedding: Vec<[f64; 2]>,
    /// Σ d(frame k, frame k + 1): the length of the path the frames walk.
    pub path_length: f64,
    /// d(frame 1, frame k), `#F`.
    pub from_start: Vec<f64>,
}

impl ShapeSpace {
    /// Distances, embedding, path length and distances from the start of
    /// `curves` (one per frame, in frame order).
    pub fn of(curves: &[Vec<Point3<f64>>]) -> ShapeSpace {
        let distances = distance_matrix(curves);
        let embedding = classical_mds(&distances);
        let path_length = (1..distances.len())
            .map(|k| distances[k - 1][k])
            .filter(|d| d.is_finite())
            .sum();
        let from_start = distances.first().cloned().unwrap_or_default();
        ShapeSpace {
            distances,
            embedding,
            path_length,
            from_start,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::geodesic::srvf_geodesic;
    use crate::curve::polyline;
    use nalgebra::Rotation3;

    const N: usize = 151;

    fn sample(f: impl Fn(f64) -> Point3<f64>) -> Vec<Point3<f64>> {
        let dense: Vec<Point3<f64>> = (0..=6000).map(|k| f(k as f64 / 6000.0)).collect();
        polyline::resample_uniform(&dense, N)
    }

    fn helix() -> Vec<Point3<f64>> {
        sample(|u| {
            let a = 9.0 * u;
            Point3::new(2.0 * a.cos(), 2.0 * a.sin(), 1.5 * a)
        })
    }

    fn wiggle() -> Vec<Point3<f64>> {
        sample(|u| Point3::new(3.0 * u, (5.0 * u).sin(), 0.5 * (3.0 * u).cos()))
    }

    fn arc() -> Vec<Point3<f64>> {
        sample(|u| Point3::new(4.0 * (2.5 * u).sin(), 4.0 * (1.0 - (2.5 * u).cos()), 0.0))
    }

    #[test]
    fn a_rotated_moved_scaled_copy_is_at_zero() {
        let r = Rotation3::from_scaled_axis(Vector3::new(0.4, -1.1, 0.7));
        for c in [helix(), wiggle(), arc()] {
            let b: Vec<Point3<f64>> = c
                .iter()
                .map(|p| Point3::from(r * p.coords * 2.5 + Vector3::new(1.0, -2.0, 3.0)))
                .collect();
            assert!(srvf_distance(&c, &b) < 1e-7, "{}", srvf_distance(&c, &b));
        }
    }

    #[test]
    fn it_is_symmetric_and_obeys_the_triangle_inequality() {
        let (a, b, c) = (helix(), wiggle(), arc());
        let (ab, ba) = (srvf_distance(&a, &b), srvf_distance(&b, &a));
        assert!(ab > 0.1 && (ab - ba).abs() < 1e-12, "{ab} {ba}");
        let (bc, ac) = (srvf_distance(&b, &c), srvf_distance(&a, &c));
        assert!(ac <= ab + bc + 1e-12);
        let m = distance_matrix(&[a, b, c]);
        assert!((m[0][1] - ab).abs() < 1e-15 && (m[1][0] - ab).abs() < 1e-15);
        assert!((m[1][2] - bc).abs() < 1e-15 && m[2][2] == 0.0);
    }

    #[test]
    fn a_point_on_a_geodesic_lies_at_t_times_the_distance() {
        for (a, b) in [(helix(), wiggle()), (arc(), helix()), (wiggle(), arc())] {
            let d = srvf_distance(&a, &b);
            for t in [0.2, 0.5, 0.9] {
                let c = srvf_geodesic(&a, &b, t, true);
                let (dac, dcb) = (srvf_distance(&a, &c), srvf_distance(&c, &b));
                assert!((dac - t * d).abs() < 1e-9, "{t}: {dac} vs {}", t * d);
                assert!((dcb - (1.0 - t) * d).abs() < 1e-9, "{t}");
            }
        }
    }

    #[test]
    fn mds_of_points_on_a_line_recovers_their_spacing() {
        let x: [f64; 5] = [0.0, 0.5, 1.7, 2.0, 4.5];
        let d: Vec<Vec<f64>> = x
            .iter()
            .map(|a| x.iter().map(|b| (a - b).abs()).collect())
            .collect();
        let e = classical_mds(&d);
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        for (p, xi) in e.iter().zip(x) {
            assert!((p[0] - (xi - mean)).abs() < 1e-9, "{p:?} vs {xi}");
            assert!(p[1].abs() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn mds_of_a_square_recovers_its_distances() {
        let pts = [[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [0.0, 1.0]];
        let dist = |a: &[f64; 2], b: &[f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let d: Vec<Vec<f64>> = pts
            .iter()
            .map(|a| pts.iter().map(|b| dist(a, b)).collect())
            .collect();
        let e = classical_mds(&d);
        for i in 0..4 {
            for j in 0..4 {
                assert!((dist(&e[i], &e[j]) - d[i][j]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn path_length_and_bad_curves() {
        let (a, b) = (helix(), wiggle());
        let mid = srvf_geodesic(&a, &b, 0.5, true);
        let s = ShapeSpace::of(&[a.clone(), mid, b.clone()]);
        assert!((s.path_length - srvf_distance(&a, &b)).abs() < 1e-9);
        assert_eq!(s.from_start.len(), 3);
        // A point curve, a short one, mismatched counts: NaN, never a panic.
        let dot = vec![Point3::origin(); N];
        assert!(srvf_distance(&a, &dot).is_nan());
        assert!(srvf_distance(&a, &a[..10]).is_nan());
        assert!(srvf_distance(&a[..1], &a[..1]).is_nan());
        let s = ShapeSpace::of(&[a, dot]);
        assert!(s.distances[0][1].is_nan() && s.path_length == 0.0);
        assert!(classical_mds(&[]).is_empty());
    }
}
