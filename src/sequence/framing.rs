//! What the camera frames in a render: a frame's deformed centerline or
//! opened sheet → its bounding spheres, and every frame of the scene → the
//! whole sequence's spheres and plane view, so that every frame and every
//! shard frames alike. The geometry is [`crate::render::framing`]'s; this
//! file chooses the frames and what of them to pass.

use super::*;
use crate::render::framing;

impl Prepared {
    /// Bounding spheres of one frame's surface: one per section around the
    /// deformed centerline, or one per `step` sections (radii grown to cover
    /// the sections skipped; [`framing::section_spheres`]).
    pub(super) fn frame_spheres(
        &self,
        centerline: &[Point3<f64>],
        step: usize,
    ) -> Vec<(Point3<f64>, f64)> {
        framing::section_spheres(centerline, &self.section_radii, step)
    }

    /// Bounding spheres of an opened frame (`positions` in the output
    /// topology, `opening > 0`): the vertices grouped by `step` sections of
    /// the straight centerline (by arc length) and by twelfths of the angle
    /// about the half-cylinder's axis ([`framing::sheet_spheres`]).
    pub(super) fn unfolded_spheres(
        &self,
        slit: &Slit,
        positions: &[Point3<f64>],
        opening: f64,
        step: usize,
    ) -> Vec<(Point3<f64>, f64)> {
        let (c0, _) = slit.half_cylinder(opening);
        framing::sheet_spheres(
            positions,
            &self.unfold_sections,
            self.rig.skeleton.centerline.len(),
            step,
            c0,
            slit.view_direction(),
            slit.across_direction(),
        )
    }

    /// Bounding spheres over every frame of the scene (all of them, whatever
    /// range is rendered, so shards frame alike; at most 64 per frame), and
    /// the plane view of all their centerlines (see [`framing::plane_view`]).
    /// A scene of more than [`crate::limits::MAX_FRAMING_FRAMES`] frames is
    /// framed from that many frames evenly spread over it (the first and
    /// last included), so memory does not grow with the frame count.
    ///
    /// # Errors
    /// A frame whose target cannot be sampled.
    #[allow(clippy::type_complexity)]
    pub fn sequence_framing(
        &self,
    ) -> Result<
        (
            Vec<(Point3<f64>, f64)>,
            Option<(Vector3<f64>, Vector3<f64>)>,
        ),
        SequenceError,
    > {
        let step = self.rig.skeleton.centerline.len().div_ceil(64);
        let n = self.scene.frames;
        let m = crate::limits::MAX_FRAMING_FRAMES;
        let mut frames: Vec<usize> = if n <= m {
            (1..=n).collect()
        } else {
            (0..m)
                .map(|i| 1 + ((i as u128 * (n - 1) as u128) / (m - 1) as u128) as usize)
                .collect()
        };
        frames.dedup();
        let per_frame: Vec<_> = frames
            .into_par_iter()
            .map(|k| {
                let params = self.scene.frame(k);
                let (c, _) = self
                    .scene
                    .target_skeleton(&self.rig, &params)
                    .map_err(|error| SequenceError::Deform { frame: k, error })?;
                let spheres = match self.opened(&params) {
                    Some((slit, o)) => {
                        self.unfolded_spheres(slit, &unfold_positions(slit, o), o, step)
                    }
                    None => self.frame_spheres(&c, step),
                };
                Ok((spheres, framing::point_moments(&c), c[0], c[c.len() - 1]))
            })
            .collect::<Result<_, SequenceError>>()?;
        let mut it = per_frame.into_iter();
        let (mut spheres, mut m, first, last) = it.next().expect("a scene has at least one frame");
        for (s, mk, _, _) in it {
            spheres.extend(s);
            m = (m.0 + mk.0, m.1 + mk.1, m.2 + mk.2);
        }
        Ok((spheres, framing::plane_view(&m, &first, &last)))
    }

    /// What every frame's camera frames: the whole sequence's spheres
    /// (`None` when the scene re-frames each frame) and the view derived
    /// from the render (the slit's for a `view: Unfold` camera, else the
    /// plane of the centerlines), for [`Scene::camera`](crate::scene::Scene::camera).
    ///
    /// # Errors
    /// A frame whose target cannot be sampled.
    #[allow(clippy::type_complexity)]
    pub(super) fn camera_framing(
        &self,
    ) -> Result<
        (
            Option<Vec<(Point3<f64>, f64)>>,
            Option<(Vector3<f64>, Vector3<f64>)>,
        ),
        SequenceError,
    > {
        let scene = &self.scene;
        let (s, plane) = self.sequence_framing()?;
        let unfold_view = matches!(&scene.camera,
            crate::scene::raw::RawCamera::Auto(a) if a.view == crate::scene::raw::RawView::Unfold);
        let view = match &self.slit {
            Some(slit) if unfold_view => Some((slit.view_direction(), slit.across_direction())),
            _ => plane,
        };
        Ok(((!scene.frames_each_frame()).then_some(s), view))
    }
}
