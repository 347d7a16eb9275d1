//! What the camera frames: bounding spheres of a frame's surface (per
//! section about the deformed centerline, or per group of an opened sheet)
//! and of the whole sequence, so that every frame and every shard frames
//! alike.

use super::*;

impl Prepared {
    /// Bounding spheres of one frame's surface: one per section around the
    /// deformed centerline, or one per `step` sections (radii grown to cover
    /// the sections skipped).
    pub(super) fn frame_spheres(
        &self,
        centerline: &[Point3<f64>],
        step: usize,
    ) -> Vec<(Point3<f64>, f64)> {
        let step = step.max(1);
        let n = centerline.len();
        (0..n)
            .step_by(step)
            .map(|i| {
                let end = (i + step).min(n);
                let r = (i..end)
                    .map(|j| self.section_radii[j] + (centerline[j] - centerline[i]).norm())
                    .fold(0.0, f64::max);
                (centerline[i], r * 1.02)
            })
            .collect()
    }

    /// Bounding spheres of an opened frame (`positions` in the output
    /// topology, `opening > 0`): the vertices are grouped by `step`
    /// sections of the straight centerline (by arc length) and by twelfths
    /// of the angle about the half-cylinder's axis, and each group gets the
    /// sphere about its bounding box's centre that holds it. Tight, so
    /// that the open sheet fills the frame (a sphere per section about the
    /// axis would also bound the empty half in front of it).
    pub(super) fn unfolded_spheres(
        &self,
        slit: &Slit,
        positions: &[Point3<f64>],
        opening: f64,
        step: usize,
    ) -> Vec<(Point3<f64>, f64)> {
        const BINS: usize = 12;
        let step = step.max(1);
        let n = self.rig.skeleton.centerline.len();
        let (c0, _) = slit.half_cylinder(opening);
        let (d, e) = (slit.view_direction(), slit.across_direction());
        let groups = n.div_ceil(step) * BINS;
        let group = |p: &Point3<f64>, sec: usize| {
            let r = p - c0;
            let a = r.dot(&e).atan2(r.dot(&d)); // (−π, π]
            let bin = (((a + std::f64::consts::PI) / std::f64::consts::TAU * BINS as f64) as usize)
                .min(BINS - 1);
            (sec / step) * BINS + bin
        };
        let mut lo = vec![Point3::from(Vector3::repeat(f64::INFINITY)); groups];
        let mut hi = vec![Point3::from(Vector3::repeat(f64::NEG_INFINITY)); groups];
        for (p, &sec) in positions.iter().zip(&self.unfold_sections) {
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
        for (p, &sec) in positions.iter().zip(&self.unfold_sections) {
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

    /// Bounding spheres over every frame of the scene (all of them, whatever
    /// range is rendered, so shards frame alike; at most 64 per frame), and
    /// the plane view of all their centerlines (see [`crate::scene::plane_view`]).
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
                Ok((
                    spheres,
                    crate::scene::point_moments(&c),
                    c[0],
                    c[c.len() - 1],
                ))
            })
            .collect::<Result<_, SequenceError>>()?;
        let mut it = per_frame.into_iter();
        let (mut spheres, mut m, first, last) = it.next().expect("a scene has at least one frame");
        for (s, mk, _, _) in it {
            spheres.extend(s);
            m = (m.0 + mk.0, m.1 + mk.1, m.2 + mk.2);
        }
        Ok((spheres, crate::scene::plane_view(&m, &first, &last)))
    }
}
