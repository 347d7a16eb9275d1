//! Cameras: a pinhole perspective camera (vertical field of view) or an
//! orthographic one, looking from `eye` at `target` with `up` towards the top
//! of the frame (framing one is [`super::framing`]'s: [`Camera::auto`]).
//!
//! Camera space (pbrt's names: `camera_from_world`) is right-handed: x to the
//! right of the frame, y up, and the camera looking down −z. Raster space has
//! its origin at the top-left corner of the image, x to the right and y down,
//! pixel (i, j) covering [i, i+1) × [j, j+1).

use super::RenderError;
use nalgebra::{Matrix3, Point3, Vector3};

/// How camera space is projected onto the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// Pinhole camera with a vertical field of view in degrees, in (0, 180).
    Perspective { fov_y_deg: f64 },
    /// Parallel projection; `height` is the world-space height of the frame.
    Orthographic { height: f64 },
}

/// A camera: position, aim, roll (through `up`) and projection.
///
/// `near` is the distance in front of the eye where geometry is clipped; the
/// constructors set it to 10⁻³ × the eye–target distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Point3<f64>,
    pub target: Point3<f64>,
    /// Towards the top of the frame; need not be orthogonal to the view direction.
    pub up: Vector3<f64>,
    pub projection: Projection,
    /// Clipping distance in front of the eye (> 0).
    pub near: f64,
}

/// A named view direction for [`Camera::auto`]: the direction the camera
/// looks in, with a matching `up`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Looking down −z (the eye on the +z side), y up.
    Front,
    /// Looking down +z, y up.
    Back,
    /// Looking down +x (the eye on the −x side), y up.
    Left,
    /// Looking down −x, y up.
    Right,
    /// Looking down −y, −z up.
    Top,
    /// Looking down +y, +z up.
    Bottom,
    /// From (+1, +1, +1) towards the origin, y up.
    Iso,
}

impl View {
    /// `(view_dir, up)`: the direction the camera looks in, and the up vector.
    pub fn direction_and_up(self) -> (Vector3<f64>, Vector3<f64>) {
        let y = Vector3::y();
        match self {
            View::Front => (-Vector3::z(), y),
            View::Back => (Vector3::z(), y),
            View::Left => (Vector3::x(), y),
            View::Right => (-Vector3::x(), y),
            View::Top => (-Vector3::y(), -Vector3::z()),
            View::Bottom => (Vector3::y(), Vector3::z()),
            View::Iso => (-Vector3::new(1.0, 1.0, 1.0), y),
        }
    }

    /// Parse `front`, `back`, `left`, `right`, `top`, `bottom` or `iso`.
    pub fn parse(name: &str) -> Option<View> {
        Some(match name.to_ascii_lowercase().as_str() {
            "front" => View::Front,
            "back" => View::Back,
            "left" => View::Left,
            "right" => View::Right,
            "top" => View::Top,
            "bottom" => View::Bottom,
            "iso" => View::Iso,
            _ => return None,
        })
    }
}

impl Camera {
    /// A perspective camera with a vertical field of view of `fov_y_deg` degrees.
    pub fn perspective(
        eye: Point3<f64>,
        target: Point3<f64>,
        up: Vector3<f64>,
        fov_y_deg: f64,
    ) -> Camera {
        Camera {
            eye,
            target,
            up,
            projection: Projection::Perspective { fov_y_deg },
            near: 1e-3 * (target - eye).norm(),
        }
    }

    /// An orthographic camera whose frame is `height` world units tall.
    pub fn orthographic(
        eye: Point3<f64>,
        target: Point3<f64>,
        up: Vector3<f64>,
        height: f64,
    ) -> Camera {
        Camera {
            eye,
            target,
            up,
            projection: Projection::Orthographic { height },
            near: 1e-3 * (target - eye).norm(),
        }
    }

    /// The vertical field of view in degrees, for a perspective camera.
    pub fn fov_deg(&self) -> Option<f64> {
        match self.projection {
            Projection::Perspective { fov_y_deg } => Some(fov_y_deg),
            Projection::Orthographic { .. } => None,
        }
    }

    /// The rotation `camera_from_world` (rows: right, up, back) after checking
    /// the camera. Camera-space positions are `R · (p − eye)`.
    ///
    /// # Errors
    /// [`RenderError::Camera`] when eye and target coincide, `up` is parallel
    /// to the view direction, a value is not finite, or the projection or
    /// `near` is out of range.
    pub fn camera_from_world(&self) -> Result<Matrix3<f64>, RenderError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !finite(self.eye.coords.as_slice())
            || !finite(self.target.coords.as_slice())
            || !finite(self.up.as_slice())
        {
            return Err(RenderError::Camera(format!(
                "eye {:?}, target {:?} and up {:?} must be finite",
                self.eye.coords.as_slice(),
                self.target.coords.as_slice(),
                self.up.as_slice()
            )));
        }
        let forward = (self.target - self.eye).try_normalize(0.0).ok_or_else(|| {
            RenderError::Camera(format!(
                "eye and target are the same point {:?}",
                self.eye.coords.as_slice()
            ))
        })?;
        let right = forward
            .cross(&self.up)
            .try_normalize(1e-12 * self.up.norm());
        let right = right.ok_or_else(|| {
            RenderError::Camera(format!(
                "up {:?} is zero or parallel to the view direction {:?}",
                self.up.as_slice(),
                forward.as_slice()
            ))
        })?;
        let up = right.cross(&forward);
        match self.projection {
            Projection::Perspective { fov_y_deg } if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) => {
                return Err(RenderError::Camera(format!(
                    "field of view {fov_y_deg}° must be in (0, 180)"
                )))
            }
            Projection::Orthographic { height } if !(height > 0.0 && height.is_finite()) => {
                return Err(RenderError::Camera(format!(
                    "orthographic height {height} must be positive"
                )))
            }
            _ => {}
        }
        if !(self.near > 0.0 && self.near.is_finite()) {
            return Err(RenderError::Camera(format!(
                "near distance {} must be positive",
                self.near
            )));
        }
        Ok(Matrix3::from_rows(&[
            right.transpose(),
            up.transpose(),
            (-forward).transpose(),
        ]))
    }
}

/// Camera space → raster space.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Proj {
    pub(crate) perspective: bool,
    pub(crate) cx: f64,
    pub(crate) cy: f64,
    /// Focal length in pixels (perspective) or pixels per world unit (orthographic).
    pub(crate) f: f64,
}

impl Proj {
    /// Homogeneous raster coordinates `[X, Y, w, depth]`: raster `(X/w, Y/w)`,
    /// `depth = −z`, `w = depth` (perspective) or 1 (orthographic).
    #[inline]
    pub(crate) fn clip(&self, p: &[f64; 3]) -> [f64; 4] {
        let d = -p[2];
        if self.perspective {
            [
                self.cx * d + self.f * p[0],
                self.cy * d - self.f * p[1],
                d,
                d,
            ]
        } else {
            [self.cx + self.f * p[0], self.cy - self.f * p[1], 1.0, d]
        }
    }

    /// Raster position of a camera-space point in front of the eye.
    pub(crate) fn raster_of(&self, p: &nalgebra::Vector3<f64>) -> [f64; 2] {
        let c = self.clip(&[p.x, p.y, p.z]);
        [c[0] / c[2], c[1] / c[2]]
    }

    /// Depth-test key, linear in raster space and larger when nearer.
    #[inline]
    pub(crate) fn key(&self, depth: f64) -> f64 {
        if self.perspective {
            1.0 / depth
        } else {
            -depth
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_cameras_are_errors() {
        let p = Point3::new(1.0, 2.0, 3.0);
        let cam = Camera::perspective(p, p, Vector3::y(), 40.0);
        assert!(matches!(
            cam.camera_from_world(),
            Err(RenderError::Camera(_))
        ));
        let cam = Camera::perspective(Point3::origin(), p, p.coords, 40.0);
        assert!(cam.camera_from_world().is_err());
        let cam = Camera::perspective(Point3::origin(), p, Vector3::y(), 180.0);
        assert!(cam.camera_from_world().is_err());
        // auto never produces a degenerate camera, even for a point.
        let cam = Camera::auto(p, p, Vector3::y(), Vector3::y(), 40.0, 1.0, 0.1);
        assert!(cam.camera_from_world().is_ok());
    }
}
