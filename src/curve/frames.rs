//! Rotation minimizing frames by the double reflection method
//! (Wang, Jüttler, Zheng, Liu 2008, "Computation of rotation minimizing
//! frames", ACM TOG 27(1)), and frame interpolation between samples.

use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

/// An orthonormal right-handed frame on a curve: `t` the unit tangent, `u`
/// and `v` spanning the normal plane, `v = t × u`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    pub t: Vector3<f64>,
    pub u: Vector3<f64>,
    pub v: Vector3<f64>,
}

impl Frame {
    /// The frame with tangent `t` and first normal `u` projected to be orthogonal to `t`.
    /// Both must be non-zero and not parallel.
    pub fn from_tangent_normal(t: Vector3<f64>, u: Vector3<f64>) -> Frame {
        let t = t.normalize();
        let u = (u - t * t.dot(&u)).normalize();
        Frame {
            t,
            u,
            v: t.cross(&u),
        }
    }

    /// The rotation whose columns are `(t, u, v)`: world_from_frame.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_columns(&[self.t, self.u, self.v])
    }

    /// The frame rotated by `angle` radians about its tangent (u toward v).
    pub fn twisted(&self, angle: f64) -> Frame {
        let (s, c) = angle.sin_cos();
        Frame {
            t: self.t,
            u: self.u * c + self.v * s,
            v: self.v * c - self.u * s,
        }
    }

    /// Interpolate two frames by slerp of their rotations, `a` at `w = 0`, `b` at `w = 1`.
    pub fn slerp(a: &Frame, b: &Frame, w: f64) -> Frame {
        let qa =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(a.matrix()));
        let qb =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(b.matrix()));
        let q = qa
            .try_slerp(&qb, w, 1e-12)
            .unwrap_or(if w < 0.5 { qa } else { qb });
        let m = q.to_rotation_matrix().into_inner();
        Frame {
            t: m.column(0).into(),
            u: m.column(1).into(),
            v: m.column(2).into(),
        }
    }
}

/// A unit vector perpendicular to `t` (deterministic: built from the axis least aligned with `t`).
pub fn any_perpendicular(t: &Vector3<f64>) -> Vector3<f64> {
    let a = t.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vector3::x()
    } else if a.y <= a.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    (axis - t * t.dot(&axis)).normalize()
}

/// Rotation minimizing frames along a sampled curve by double reflection.
///
/// `points` and `tangents` (unit) have one entry per sample, `#N`; `u0` is
/// the first frame's normal (projected orthogonal to `tangents[0]`). Returns
/// `#N` frames with `frames[i].t == tangents[i]`.
///
/// # Panics
/// If `points` and `tangents` differ in length (a programmer error).
#[track_caller]
pub fn rotation_minimizing_frames(
    points: &[Point3<f64>],
    tangents: &[Vector3<f64>],
    u0: Vector3<f64>,
) -> Vec<Frame> {
    assert_eq!(points.len(), tangents.len(), "one tangent per point");
    let mut frames = Vec::with_capacity(points.len());
    if points.is_empty() {
        return frames;
    }
    frames.push(Frame::from_tangent_normal(tangents[0], u0));
    for i in 0..points.len() - 1 {
        let Frame { t: ti, u: ri, .. } = frames[i];
        let t_next = tangents[i + 1];
        // First reflection: in the plane bisecting x_i and x_{i+1}.
        let v1 = points[i + 1] - points[i];
        let c1 = v1.norm_squared();
        let (r_l, t_l) = if c1 > 0.0 {
            (
                ri - v1 * (2.0 / c1 * v1.dot(&ri)),
                ti - v1 * (2.0 / c1 * v1.dot(&ti)),
            )
        } else {
            (ri, ti)
        };
        // Second reflection: maps the reflected tangent onto the next tangent.
        let v2 = t_next - t_l;
        let c2 = v2.norm_squared();
        let r_next = if c2 > 1e-300 {
            r_l - v2 * (2.0 / c2 * v2.dot(&r_l))
        } else {
            r_l
        };
        frames.push(Frame::from_tangent_normal(t_next, r_next));
    }
    frames
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::polyline::tangents;

    fn helix(n: usize, radius: f64, pitch: f64, turns: f64) -> Vec<Point3<f64>> {
        (0..n)
            .map(|i| {
                let a = turns * std::f64::consts::TAU * i as f64 / (n - 1) as f64;
                Point3::new(
                    radius * a.cos(),
                    radius * a.sin(),
                    pitch * a / std::f64::consts::TAU,
                )
            })
            .collect()
    }

    #[test]
    fn frames_are_orthonormal_and_tangent_aligned() {
        let p = helix(400, 2.0, 3.0, 2.0);
        let t = tangents(&p);
        let f = rotation_minimizing_frames(&p, &t, Vector3::z());
        for (fr, ti) in f.iter().zip(&t) {
            assert!((fr.t - ti).norm() < 1e-12);
            assert!((fr.u.norm() - 1.0).abs() < 1e-12);
            assert!(fr.t.dot(&fr.u).abs() < 1e-12);
            assert!((fr.v - fr.t.cross(&fr.u)).norm() < 1e-12);
        }
    }

    #[test]
    fn planar_curve_keeps_plane_normal() {
        // A planar S curve in z = 0: the RMF keeps the plane normal as a frame axis.
        let p: Vec<Point3<f64>> = (0..300)
            .map(|i| {
                let x = i as f64 * 0.05;
                Point3::new(x, x.sin() * 2.0, 0.0)
            })
            .collect();
        let t = tangents(&p);
        let f = rotation_minimizing_frames(&p, &t, Vector3::z());
        for fr in &f {
            assert!((fr.u - Vector3::z()).norm() < 1e-9);
        }
    }

    #[test]
    fn helix_total_rotation_matches_torsion_integral() {
        // On a helix the RMF rotates against the Frenet frame by ∫τ ds = τ·L.
        let (r, pitch, turns) = (2.0, 3.0, 1.5);
        let c = pitch / std::f64::consts::TAU;
        let p = helix(4000, r, pitch, turns);
        let t = tangents(&p);
        // Frenet normal of a helix points at the axis: (−cos a, −sin a, 0).
        let normal = |a: f64| Vector3::new(-a.cos(), -a.sin(), 0.0);
        let f = rotation_minimizing_frames(&p, &t, normal(0.0));
        let a_end = turns * std::f64::consts::TAU;
        let n_end = normal(a_end);
        let b_end = t[t.len() - 1].cross(&n_end);
        let fe = f[f.len() - 1];
        let angle = fe.u.dot(&b_end).atan2(fe.u.dot(&n_end));
        let length = a_end * (r * r + c * c).sqrt();
        let tau = c / (r * r + c * c);
        let expected = -tau * length;
        let wrapped = (angle - expected + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(wrapped.abs() < 2e-3, "angle {angle} expected {expected}");
    }
}
