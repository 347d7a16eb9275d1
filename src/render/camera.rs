//! Cameras: a pinhole perspective camera (vertical field of view) or an
//! orthographic one, looking from `eye` at `target` with `up` towards the top
//! of the frame, and [`Camera::auto`], which frames a bounding box.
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

    /// A perspective camera looking along `view_dir` (from the eye towards the
    /// target) that frames the box `[bounds_min, bounds_max]`.
    ///
    /// The eye backs off until every corner of the box lies inside the frame
    /// shrunk by `margin` (a fraction of the half-width and half-height, in
    /// [0, 1): 0.1 leaves a 10 % border) for an image of aspect `aspect` =
    /// width / height, and the corners' image is centred. Use the bounding
    /// box of the whole sequence so that the camera does not move between
    /// frames. A zero `view_dir` means −z; an `up` parallel to `view_dir` is
    /// replaced by a perpendicular axis.
    pub fn auto(
        bounds_min: Point3<f64>,
        bounds_max: Point3<f64>,
        view_dir: Vector3<f64>,
        up: Vector3<f64>,
        fov_deg: f64,
        aspect: f64,
        margin: f64,
    ) -> Camera {
        let corners: Vec<Point3<f64>> = (0..8)
            .map(|k| {
                Point3::new(
                    if k & 1 == 0 {
                        bounds_min.x
                    } else {
                        bounds_max.x
                    },
                    if k & 2 == 0 {
                        bounds_min.y
                    } else {
                        bounds_max.y
                    },
                    if k & 4 == 0 {
                        bounds_min.z
                    } else {
                        bounds_max.z
                    },
                )
            })
            .collect();
        Camera::auto_points(&corners, view_dir, up, fov_deg, aspect, margin)
    }

    /// Like [`Camera::auto`], but framing the points themselves (tighter than
    /// their bounding box for oblique views). For a sequence, pass the points
    /// of every frame (or of a subsample of frames) so that the camera stays
    /// put. Non-finite points are ignored; no points frames the origin.
    pub fn auto_points(
        points: &[Point3<f64>],
        view_dir: Vector3<f64>,
        up: Vector3<f64>,
        fov_deg: f64,
        aspect: f64,
        margin: f64,
    ) -> Camera {
        let forward = view_dir
            .try_normalize(1e-300)
            .unwrap_or_else(|| -Vector3::z());
        let up = orthogonal_up(&forward, &up);
        let right = forward.cross(&up);
        let (lo, hi) = bounds(points).unwrap_or((Point3::origin(), Point3::origin()));
        let centre = nalgebra::center(&lo, &hi);
        let size = (hi - lo).norm();
        let fov = fov_deg.clamp(1e-3, 179.0).to_radians();
        let margin = margin.clamp(0.0, 0.95);
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let ty = (0.5 * fov).tan() * (1.0 - margin);
        let tx = ty * aspect;
        // View coordinates relative to the box centre: x right, y up, z towards the eye.
        let q: Vec<[f64; 3]> = points
            .iter()
            .filter(|p| p.coords.iter().all(|x| x.is_finite()))
            .map(|p| {
                let d = p - centre;
                [d.dot(&right), d.dot(&up), -d.dot(&forward)]
            })
            .collect();
        let closest = q.iter().fold(0.0f64, |m, p| m.max(p[2]));
        let distance_for = |cx: f64, cy: f64| {
            q.iter().fold(0.0f64, |d, p| {
                d.max(p[2] + (p[0] - cx).abs() / tx)
                    .max(p[2] + (p[1] - cy).abs() / ty)
            })
        };
        // Centre the lateral extent, then the perspective image of the points.
        let extent = |k: usize| {
            q.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    (a.min(p[k]), b.max(p[k]))
                })
        };
        let ((x0, x1), (y0, y1)) = (extent(0), extent(1));
        let (mut cx, mut cy) = if q.is_empty() {
            (0.0, 0.0)
        } else {
            (0.5 * (x0 + x1), 0.5 * (y0 + y1))
        };
        let mut distance = distance_for(cx, cy);
        for _ in 0..3 {
            if !(distance > closest && distance.is_finite()) {
                break;
            }
            let (mut u0, mut u1, mut v0, mut v1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for p in &q {
                let depth = distance - p[2];
                let (u, v) = ((p[0] - cx) / depth, (p[1] - cy) / depth);
                u0 = u0.min(u);
                u1 = u1.max(u);
                v0 = v0.min(v);
                v1 = v1.max(v);
            }
            cx += 0.5 * (u0 + u1) * distance;
            cy += 0.5 * (v0 + v1) * distance;
            distance = distance_for(cx, cy);
        }
        if distance.is_nan() || distance <= closest || !distance.is_finite() {
            // A single point or a degenerate set: stand back one unit (or the size).
            distance = closest + size.max(1.0);
        }
        let target = centre + right * cx + up * cy;
        Camera {
            eye: target - forward * distance,
            target,
            up,
            projection: Projection::Perspective { fov_y_deg: fov_deg },
            near: 1e-3 * distance,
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

/// `up` made orthogonal to `forward` (unit); a perpendicular axis when they are parallel.
fn orthogonal_up(forward: &Vector3<f64>, up: &Vector3<f64>) -> Vector3<f64> {
    let candidate = up - forward * forward.dot(up);
    if let Some(u) = candidate.try_normalize(1e-9 * up.norm().max(1e-300)) {
        return u;
    }
    // Pick the world axis least aligned with forward.
    let axis = [Vector3::y(), Vector3::z(), Vector3::x()]
        .into_iter()
        .min_by(|a, b| a.dot(forward).abs().total_cmp(&b.dot(forward).abs()))
        .unwrap_or_else(Vector3::y);
    (axis - forward * forward.dot(&axis)).normalize()
}

/// Axis-aligned bounding box of `positions`, `None` when empty. Non-finite
/// coordinates are ignored.
pub fn bounds(positions: &[Point3<f64>]) -> Option<(Point3<f64>, Point3<f64>)> {
    let mut it = positions
        .iter()
        .filter(|p| p.coords.iter().all(|x| x.is_finite()));
    let first = *it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))))
}

/// The union of two bounding boxes (for framing a whole sequence).
pub fn union_bounds(
    a: Option<(Point3<f64>, Point3<f64>)>,
    b: Option<(Point3<f64>, Point3<f64>)>,
) -> Option<(Point3<f64>, Point3<f64>)> {
    match (a, b) {
        (Some((a0, a1)), Some((b0, b1))) => Some((a0.inf(&b0), a1.sup(&b1))),
        (x, None) | (None, x) => x,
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
    fn auto_frames_every_corner_inside_the_margin() {
        let lo = Point3::new(-1.0, -0.2, -0.3);
        let hi = Point3::new(5.0, 0.4, 0.3);
        for view in [View::Front, View::Top, View::Iso, View::Left] {
            let (dir, up) = view.direction_and_up();
            let cam = Camera::auto(lo, hi, dir, up, 40.0, 16.0 / 9.0, 0.1);
            let r = cam.camera_from_world().unwrap();
            let t = (20f64.to_radians()).tan();
            let mut worst: f64 = 0.0;
            for k in 0..8 {
                let c = Point3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let q = r * (c - cam.eye);
                assert!(q.z < 0.0);
                let nx = q.x / (-q.z * t * 16.0 / 9.0);
                let ny = q.y / (-q.z * t);
                worst = worst.max(nx.abs()).max(ny.abs());
            }
            assert!(worst <= 0.9 + 1e-9, "{view:?}: {worst}");
            assert!(worst > 0.85, "{view:?} frames loosely: {worst}");
        }
    }

    #[test]
    fn auto_points_fits_and_centres_the_points() {
        // A diagonal line: its bounding box is much larger than it in an oblique view.
        let pts: Vec<Point3<f64>> = (0..=20)
            .map(|i| {
                let t = f64::from(i) / 20.0;
                Point3::new(4.0 * t, 3.0 * t * t, 1.0 - 2.0 * t)
            })
            .collect();
        let dir = Vector3::new(-1.0, -0.7, -1.3);
        let cam = Camera::auto_points(&pts, dir, Vector3::y(), 35.0, 1.5, 0.1);
        let r = cam.camera_from_world().unwrap();
        let t = (17.5f64.to_radians()).tan();
        let (mut u0, mut u1, mut v0, mut v1) = (1e9f64, -1e9f64, 1e9f64, -1e9f64);
        for p in &pts {
            let q = r * (p - cam.eye);
            let (u, v) = (q.x / (-q.z * t * 1.5), q.y / (-q.z * t));
            u0 = u0.min(u);
            u1 = u1.max(u);
            v0 = v0.min(v);
            v1 = v1.max(v);
        }
        let worst = u0.abs().max(u1.abs()).max(v0.abs()).max(v1.abs());
        assert!(worst <= 0.9 + 1e-9 && worst > 0.88, "{worst}");
        // Centred along the tighter axis to within 1 % of the frame.
        assert!(
            (u0 + u1).abs() < 0.02 || (v0 + v1).abs() < 0.02,
            "{u0} {u1} {v0} {v1}"
        );
        let boxed = Camera::auto(
            Point3::new(0.0, 0.0, -1.0),
            Point3::new(4.0, 3.0, 1.0),
            dir,
            Vector3::y(),
            35.0,
            1.5,
            0.1,
        );
        assert!((cam.eye - cam.target).norm() < (boxed.eye - boxed.target).norm());
    }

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
