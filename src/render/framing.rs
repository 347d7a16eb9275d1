//! Camera framing, in one place: what a camera frames (bounding spheres of
//! a tube's sections or of an opened sheet's groups, the best-fit plane of
//! centerlines) and how it is placed to frame it (a box, points or spheres
//! seen along a view, an orthographic view of a sheet). Takes plain points,
//! radii and directions, gives spheres, views and [`Camera`]s; scenes,
//! sequences and the command line decide what to pass.

use super::camera::{Camera, Projection};
use nalgebra::{Matrix3, Point3, Rotation3, Unit, Vector3};

impl Camera {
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

/// A perspective camera looking along `dir` with `up` that frames
/// `spheres` (centre, radius) as tightly as the view allows: the spheres'
/// box is taken in the view's own axes (so a diagonal tube fills the
/// frame) and framed with [`Camera::auto`] there. No spheres frame the origin.
pub fn frame_spheres(
    spheres: &[(Point3<f64>, f64)],
    dir: Vector3<f64>,
    up: Vector3<f64>,
    fov_deg: f64,
    aspect: f64,
    margin: f64,
) -> Camera {
    // The view's axes: right, up, back (camera space of a camera looking along dir).
    let probe = Camera::auto(Point3::origin(), Point3::origin(), dir, up, 35.0, 1.0, 0.0);
    let view_from_world = probe
        .camera_from_world()
        .unwrap_or_else(|_| Matrix3::identity());
    let mut lo = Point3::from(Vector3::repeat(f64::INFINITY));
    let mut hi = Point3::from(Vector3::repeat(f64::NEG_INFINITY));
    for (c, r) in spheres {
        let q = Point3::from(view_from_world * c.coords);
        let r = Vector3::repeat(*r);
        lo = lo.inf(&(q - r));
        hi = hi.sup(&(q + r));
    }
    if spheres.is_empty() {
        (lo, hi) = (Point3::origin(), Point3::origin());
    }
    let in_view = Camera::auto(lo, hi, -Vector3::z(), Vector3::y(), fov_deg, aspect, margin);
    let world_from_view = view_from_world.transpose();
    Camera {
        eye: Point3::from(world_from_view * in_view.eye.coords),
        target: Point3::from(world_from_view * in_view.target.coords),
        up: world_from_view * in_view.up,
        ..in_view
    }
}

/// `up` rolled by `roll_deg` about the view direction `dir` (clockwise as
/// seen by the camera for a positive roll; unchanged for no roll or a zero `dir`).
pub fn rolled_up(dir: Vector3<f64>, up: Vector3<f64>, roll_deg: f64) -> Vector3<f64> {
    let roll = roll_deg.to_radians();
    match Unit::try_new(dir, 1e-12) {
        Some(axis) if roll != 0.0 => Rotation3::from_axis_angle(&axis, -roll) * up,
        _ => up,
    }
}

/// Turn the view direction `dir` by `orbit_deg` about `up`, then tilt it
/// down by `elevation_deg` (the eye rises).
pub fn orbit(
    dir: Vector3<f64>,
    up: Vector3<f64>,
    orbit_deg: f64,
    elevation_deg: f64,
) -> Vector3<f64> {
    let Some(axis) = Unit::try_new(up, 1e-12) else {
        return dir;
    };
    let d = Rotation3::from_axis_angle(&axis, orbit_deg.to_radians()) * dir;
    if elevation_deg == 0.0 {
        return d;
    }
    match Unit::try_new(d.cross(&up), 1e-12) {
        Some(right) => Rotation3::from_axis_angle(&right, -elevation_deg.to_radians()) * d,
        None => d,
    }
}

/// Bounding spheres of a tube about its centerline: one per `step`
/// centerline points, about the first of them, with the radius that holds
/// the sections of all of them (`radii`: each section's radius about its
/// centerline point, `#centerline`), grown by 2 %.
pub fn section_spheres(
    centerline: &[Point3<f64>],
    radii: &[f64],
    step: usize,
) -> Vec<(Point3<f64>, f64)> {
    let step = step.max(1);
    let n = centerline.len();
    (0..n)
        .step_by(step)
        .map(|i| {
            let end = (i + step).min(n);
            let r = (i..end)
                .map(|j| radii[j] + (centerline[j] - centerline[i]).norm())
                .fold(0.0, f64::max)
                * 1.02;
            (centerline[i], r)
        })
        .collect()
}

/// Bounding spheres of an opened sheet: its `positions` are grouped by
/// `step` of the `section_count` sections (`sections`: each position's
/// section, as many as positions) and by twelfths of the angle about the
/// axis through `axis_point`, measured from `toward` to `across` (unit,
/// orthogonal to the axis); each group gets the sphere about its bounding
/// box's centre that holds it, grown by 2 %. Tight, so that the open sheet
/// fills the frame (a sphere per section about the axis would also bound
/// the empty half in front of it).
pub fn sheet_spheres(
    positions: &[Point3<f64>],
    sections: &[usize],
    section_count: usize,
    step: usize,
    axis_point: Point3<f64>,
    toward: Vector3<f64>,
    across: Vector3<f64>,
) -> Vec<(Point3<f64>, f64)> {
    const BINS: usize = 12;
    let step = step.max(1);
    let groups = section_count.div_ceil(step) * BINS;
    let group = |p: &Point3<f64>, sec: usize| {
        let r = p - axis_point;
        let a = r.dot(&across).atan2(r.dot(&toward)); // (−π, π]
        let bin = (((a + std::f64::consts::PI) / std::f64::consts::TAU * BINS as f64) as usize)
            .min(BINS - 1);
        (sec / step) * BINS + bin
    };
    let mut lo = vec![Point3::from(Vector3::repeat(f64::INFINITY)); groups];
    let mut hi = vec![Point3::from(Vector3::repeat(f64::NEG_INFINITY)); groups];
    for (p, &sec) in positions.iter().zip(sections) {
        let g = group(p, sec);
        lo[g] = lo[g].inf(p);
        hi[g] = hi[g].sup(p);
    }
    let centre: Vec<Point3<f64>> = lo
        .iter()
        .zip(&hi)
        .map(|(a, b)| nalgebra::center(a, b))
        .collect();
    let mut radius = vec![f64::NEG_INFINITY; groups];
    for (p, &sec) in positions.iter().zip(sections) {
        let g = group(p, sec);
        radius[g] = radius[g].max((p - centre[g]).norm());
    }
    radius
        .iter()
        .zip(&centre)
        .filter(|(r, _)| r.is_finite())
        .map(|(r, c)| (*c, r * 1.02))
        .collect()
}

/// An orthographic camera looking along `view` with `up` towards the top
/// and `right` to the right (unit, orthogonal), framing `positions` with a
/// 4 % margin, and the image height (64 to `width` pixels) that fits the
/// framed extent at `width` pixels.
pub fn orthographic_along(
    positions: &[Point3<f64>],
    right: Vector3<f64>,
    up: Vector3<f64>,
    view: Vector3<f64>,
    width: u32,
) -> (Camera, u32) {
    let (d, t) = (view, right);
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in positions {
        let q = [p.coords.dot(&t), p.coords.dot(&up), p.coords.dot(&d)];
        for k in 0..3 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let margin = 1.08;
    let span_x = (hi[0] - lo[0]).max(1e-12) * margin;
    let span_y = (hi[1] - lo[1]).max(1e-12) * margin;
    let height = ((f64::from(width) * span_y / span_x).round() as u32).clamp(64, width.max(64));
    let frame_height = span_y.max(span_x * f64::from(height) / f64::from(width));
    let depth = (hi[2] - lo[2]).max(1e-12);
    let centre = Point3::from(
        t * (0.5 * (lo[0] + hi[0])) + up * (0.5 * (lo[1] + hi[1])) + d * (0.5 * (lo[2] + hi[2])),
    );
    let eye = centre - d * depth * 2.0;
    (Camera::orthographic(eye, centre, up, frame_height), height)
}

/// Second moments of points: `(count, Σp, Σppᵀ)`; add them up over frames
/// (in a fixed order, for bit-identical results) and pass them to [`plane_view`].
pub fn point_moments(points: &[Point3<f64>]) -> (f64, Vector3<f64>, nalgebra::Matrix3<f64>) {
    let mut sum = Vector3::zeros();
    let mut outer = nalgebra::Matrix3::zeros();
    for p in points {
        sum += p.coords;
        outer += p.coords * p.coords.transpose();
    }
    (points.len() as f64, sum, outer)
}

/// `(view direction, up)` facing the best-fit plane of points with the
/// moments `m` (see [`point_moments`]): the camera looks along the
/// smallest principal axis, with the largest one across the frame, and
/// `first → last` (the curve's direction) pointing right. `None` for
/// fewer than three points.
pub fn plane_view(
    m: &(f64, Vector3<f64>, nalgebra::Matrix3<f64>),
    first: &Point3<f64>,
    last: &Point3<f64>,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let (n, sum, outer) = m;
    if *n < 3.0 {
        return None;
    }
    let mean = sum / *n;
    let cov = outer / *n - mean * mean.transpose();
    let eig = nalgebra::SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let mut long = eig.eigenvectors.column(order[0]).into_owned();
    if long.dot(&(last - first)) < 0.0 {
        long = -long;
    }
    let mut normal = eig.eigenvectors.column(order[2]).into_owned();
    // Look from the side the world's +y / +z sees, for a stable choice of sign.
    if normal.dot(&Vector3::new(0.1, 1.0, 0.5)) > 0.0 {
        normal = -normal;
    }
    // Right-handed: right = dir × up must be `long`.
    let up = long.cross(&normal);
    Some((normal, up))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::View;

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
}
