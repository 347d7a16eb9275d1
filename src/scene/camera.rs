//! The scene's camera at a frame: the scene's camera tracks at frame k and
//! the bounding spheres to frame → a [`Camera`]: an automatic camera
//! framing the spheres from its view (named, a direction, the centerlines'
//! plane or the unfolding's), orbited, rolled and fitted in the view's own
//! axes (all by [`crate::render::framing`]); or a keyframed look-at camera.

use super::*;
use crate::render::framing;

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
                let dir = framing::orbit(dir, up, a.orbit.value_at(f), a.elevation.value_at(f));
                let up = framing::rolled_up(dir, up, a.roll.value_at(f));
                framing::frame_spheres(
                    spheres,
                    dir,
                    up,
                    a.fov.value_at(f),
                    aspect,
                    a.margin.value_at(f),
                )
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
