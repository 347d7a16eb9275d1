//! Best rotations (Kabsch 1976), for the rig's per-region rigid fit
//! ([`fit_rigid`]: the rotation R and translation t that minimise
//! Σ |R pᵢ + t − qᵢ|²) and for aligning curves in shape space
//! ([`best_rotation`]: the R that maximises Σ xᵢ·(R pᵢ), about the
//! origin). Both take the SVD of a 3×3 correlation and end in
//! [`proper_rotation`], which keeps R a rotation (det +1).
//!
//! The two correlations are transposes of each other (`Σ q pᵀ` for the fit,
//! `Σ p xᵀ` for curves) and stay so: their SVDs round differently, and the
//! rig and the shape-space distances keep the bits they had.

use nalgebra::{Matrix3, Point3, Rotation3, Vector3};

/// A rigid transform `x ↦ rotation · x + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Rigid {
    pub fn identity() -> Rigid {
        Rigid {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    pub fn apply(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation * p.coords + self.translation)
    }
}

/// Fit `to[i] ≈ T(from[i])`. Returns `None` when the points do not fix a
/// rotation (fewer than 3, or all on a line).
pub fn fit_rigid(from: &[Point3<f64>], to: &[Point3<f64>]) -> Option<Rigid> {
    let n = from.len();
    if n < 3 || to.len() != n {
        return None;
    }
    let ca = from.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let cb = to.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n as f64;
    let mut h = Matrix3::zeros();
    let mut spread = Matrix3::zeros();
    for (p, q) in from.iter().zip(to) {
        let a = p.coords - ca;
        h += (q.coords - cb) * a.transpose();
        spread += a * a.transpose();
    }
    // Collinear (or coincident) source points leave a rotation free.
    let eig = spread.symmetric_eigenvalues();
    let mut e = [eig[0], eig[1], eig[2]];
    e.sort_by(f64::total_cmp);
    if e[1] <= 1e-12 * e[2].max(1e-300) {
        return None;
    }
    let svd = h.svd(true, true);
    let rotation = proper_rotation(&svd.u?, &svd.v_t?);
    Some(Rigid {
        rotation,
        translation: cb - rotation * ca,
    })
}

/// The rotation R maximising Σⱼ xⱼ·(R pⱼ) over vectors about the origin
/// (Kabsch, SO(3) only); the identity when the SVD fails.
pub fn best_rotation(p: &[Vector3<f64>], x: &[Vector3<f64>]) -> Rotation3<f64> {
    let h: Matrix3<f64> = p.iter().zip(x).map(|(p, x)| p * x.transpose()).sum();
    let svd = h.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Rotation3::identity();
    };
    // h = Σ p xᵀ = U S Vᵀ is the transpose of the fit's correlation: the
    // roles of U and V swap.
    Rotation3::from_matrix_unchecked(proper_rotation(&v_t.transpose(), &u.transpose()))
}

/// `U · diag(1, 1, ±1) · Vᵀ` for the SVD `U S Vᵀ` of a correlation
/// `Σ targetᵢ sourceᵢᵀ`: the closest rotation, the sign chosen so that the
/// determinant is +1 (a reflection is never returned).
pub fn proper_rotation(u: &Matrix3<f64>, v_t: &Matrix3<f64>) -> Matrix3<f64> {
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    u * d * v_t
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn recovers_a_known_motion() {
        let from: Vec<Point3<f64>> = (0..20)
            .map(|i| {
                let a = i as f64 * 0.3;
                Point3::new(a.cos(), a.sin(), 0.1 * i as f64)
            })
            .collect();
        let r = Rotation3::from_euler_angles(0.3, -1.2, 2.0).into_inner();
        let t = Vector3::new(1.0, -2.0, 0.5);
        let to: Vec<Point3<f64>> = from
            .iter()
            .map(|p| Point3::from(r * p.coords + t))
            .collect();
        let fit = fit_rigid(&from, &to).unwrap();
        assert!((fit.rotation - r).norm() < 1e-10);
        assert!((fit.translation - t).norm() < 1e-10);
    }

    #[test]
    fn collinear_points_fix_no_rotation() {
        let from: Vec<Point3<f64>> = (0..5).map(|i| Point3::new(i as f64, 0.0, 0.0)).collect();
        assert!(fit_rigid(&from, &from).is_none());
    }
}
