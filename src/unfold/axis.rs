//! The straight axis of a straightened frame: its centerline and frame →
//! the line (origin, direction, length, sample spacing) and the frame the
//! angles are measured in; then any vertex → its cylinder coordinates.

use super::{CylinderCoords, UnfoldError};
use crate::curve::frames::Frame;
use nalgebra::{Point3, Vector3};

/// The straight centerline the coordinates are measured about.
pub(super) struct Axis {
    /// The first centerline point (s = 0).
    pub origin: Point3<f64>,
    /// Unit direction, s increasing.
    pub t: Vector3<f64>,
    /// Distance from the first centerline point to the last.
    pub length: f64,
    /// Distance between centerline samples.
    pub spacing: f64,
    /// The frame the angles are measured in: the given frame's u, v made
    /// exactly orthogonal to the line.
    pub frame: Frame,
}

impl Axis {
    /// The axis of `centerline`, checked to be straight, with `frame`'s u.
    ///
    /// # Errors
    /// [`UnfoldError::Degenerate`] for fewer than two points or no length,
    /// [`UnfoldError::NotStraight`] for a point off the line by more than
    /// 1e-6 of the length.
    pub fn of(centerline: &[Point3<f64>], frame: &Frame) -> Result<Axis, UnfoldError> {
        let n = centerline.len();
        let length = if n >= 2 {
            (centerline[n - 1] - centerline[0]).norm()
        } else {
            0.0
        };
        if !(n >= 2 && length > 0.0 && length.is_finite()) {
            return Err(UnfoldError::Degenerate { points: n, length });
        }
        let origin = centerline[0];
        let t = (centerline[n - 1] - origin) / length;
        for (i, c) in centerline.iter().enumerate() {
            let d = c - origin;
            let distance = (d - t * d.dot(&t)).norm();
            if distance > 1e-6 * length {
                return Err(UnfoldError::NotStraight {
                    point: i,
                    distance,
                    length,
                });
            }
        }
        Ok(Axis {
            origin,
            t,
            length,
            spacing: length / (n - 1) as f64,
            frame: Frame::from_tangent_normal(t, frame.u),
        })
    }

    /// `(s, x, y)`: arc length along the axis and the (u, v) coordinates in the section plane.
    pub fn in_plane(&self, p: &Point3<f64>) -> (f64, f64, f64) {
        let d = p - self.origin;
        (d.dot(&self.t), d.dot(&self.frame.u), d.dot(&self.frame.v))
    }

    /// Cylinder coordinates of `positions` about the axis, or, with
    /// `offset`, each about the axis moved by its `(x, y)` in the section plane.
    pub fn coordinates(
        &self,
        positions: &[Point3<f64>],
        offset: Option<&[(f64, f64)]>,
    ) -> Vec<CylinderCoords> {
        positions
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let (s, x, y) = self.in_plane(p);
                let (x, y) = match offset {
                    Some(o) => (x - o[v].0, y - o[v].1),
                    None => (x, y),
                };
                CylinderCoords {
                    s,
                    theta: y.atan2(x),
                    rho: x.hypot(y),
                }
            })
            .collect()
    }
}
