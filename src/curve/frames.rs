//! Rotation minimizing frames. PLACEHOLDER.
use nalgebra::Vector3;

/// An orthonormal frame on a curve: `t` the unit tangent, `u` and `v` spanning the normal plane, `v = t × u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub t: Vector3<f64>,
    pub u: Vector3<f64>,
    pub v: Vector3<f64>,
}
