//! The scene's camera at a frame: an automatic camera framing bounding
//! spheres from its view (named, a direction, the centerlines' plane or the
//! unfolding's), orbited, rolled and fitted in the view's own axes; or a
//! keyframed look-at camera. Also the plane view of a set of centerlines.

use super::*;

impl Scene {
    /// The camera of `frame`. An automatic camera frames `spheres` (centre,
    /// radius: bounding spheres of the surface, of the whole sequence or of
    /// this frame as the scene's `framing` says; the caller passes the right
    /// ones) as tightly as its view allows: the box is taken in the view's
    /// own axes, so a diagonal tube fills the frame.
    ///
    /// `derived` is the `(view direction, up)` of a view that depends on the
    /// render: for [`raw::RawView::Plane`] from [`plane_view`] over the
    /// sequence's centerlines, for [`raw::RawView::Unfold`] the slit's
    /// [`view_direction`](crate::unfold::Slit::view_direction) and
    /// [`across_direction`](crate::unfold::Slit::across_direction)
    /// (ignored by other views; `None` falls back to `Iso`).
    pub fn camera(
        &self,
        frame: usize,
        spheres: &[(Point3<f64>, f64)],
        derived: Option<(Vector3<f64>, Vector3<f64>)>,
    ) -> Camera {
        let f = frame as f64;
        let aspect = f64::from(self.image.width) / f64::from(self.image.height);
        match &self.camera {
            RawCamera::Auto(a) => {
                let (dir, view_up) = match a.view {
                    raw::RawView::Direction(x, y, z) => (Vector3::new(x, y, z), Vector3::y()),
                    raw::RawView::Plane | raw::RawView::Unfold => {
                        derived.unwrap_or_else(|| render::View::Iso.direction_and_up())
                    }
                    named => view_of(named).direction_and_up(),
                };
                let up = a.up.map_or(view_up, |(x, y, z)| Vector3::new(x, y, z));
                let dir = orbit(dir, up, a.orbit.value_at(f), a.elevation.value_at(f));
                let roll = a.roll.value_at(f).to_radians();
                let up = match Unit::try_new(dir, 1e-12) {
                    Some(axis) if roll != 0.0 => Rotation3::from_axis_angle(&axis, -roll) * up,
                    _ => up,
                };
                // The view's axes: right, up, back (camera space of a camera looking along dir).
                let probe =
                    Camera::auto(Point3::origin(), Point3::origin(), dir, up, 35.0, 1.0, 0.0);
                let view_from_world = probe
                    .camera_from_world()
                    .unwrap_or_else(|_| nalgebra::Matrix3::identity());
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
                let in_view = Camera::auto(
                    lo,
                    hi,
                    -Vector3::z(),
                    Vector3::y(),
                    a.fov.value_at(f),
                    aspect,
                    a.margin.value_at(f),
                );
                let world_from_view = view_from_world.transpose();
                Camera {
                    eye: Point3::from(world_from_view * in_view.eye.coords),
                    target: Point3::from(world_from_view * in_view.target.coords),
                    up: world_from_view * in_view.up,
                    ..in_view
                }
            }
            RawCamera::LookAt(c) => {
                let v = |t: &(Track, Track, Track)| {
                    Point3::new(t.0.value_at(f), t.1.value_at(f), t.2.value_at(f))
                };
                Camera::perspective(
                    v(&c.eye),
                    v(&c.target),
                    Vector3::new(c.up.0, c.up.1, c.up.2),
                    c.fov.value_at(f),
                )
            }
        }
    }
}

fn view_of(v: raw::RawView) -> render::View {
    use raw::RawView as R;
    use render::View as V;
    match v {
        R::Front => V::Front,
        R::Back => V::Back,
        R::Left => V::Left,
        R::Right => V::Right,
        R::Top => V::Top,
        R::Bottom => V::Bottom,
        R::Iso | R::Plane | R::Unfold | R::Direction(..) => V::Iso,
    }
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

/// Turn the view direction `dir` by `orbit_deg` about `up`, then tilt it
/// down by `elevation_deg` (the eye rises).
fn orbit(dir: Vector3<f64>, up: Vector3<f64>, orbit_deg: f64, elevation_deg: f64) -> Vector3<f64> {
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
