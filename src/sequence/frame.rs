//! One frame: deformed (and opened, for unfolding), audited, written
//! (frame GLB), rendered (EXR, PNG, thumbnail) and recorded, on a worker
//! thread, from its own data only.

use super::*;

impl Prepared {
    /// The opening of `params` when the frame is opened (unfolding, opening > 0).
    pub(super) fn opened(&self, params: &FrameParams) -> Option<(&Slit, f64)> {
        match (&self.slit, params.opening) {
            (Some(s), Some(o)) if o > 0.0 => Some((s, o)),
            _ => None,
        }
    }

    /// Deform frame `k` as the scene says and, for an unfolding scene, put
    /// it in the output topology: `positions` has `#V_out` entries, the
    /// deformed positions with duplicates on their originals at opening 0,
    /// [`unfold_positions`] of the straightened tube where the opening is
    /// above 0. The centerline, frames and fold check are the frame's own.
    ///
    /// # Errors
    /// [`SequenceError::Deform`] for a target that cannot be sampled or a
    /// non-finite position.
    pub fn deform_frame(&self, k: usize) -> Result<(FrameParams, Deformed), SequenceError> {
        let params = self.scene.frame(k);
        let mut d = self
            .scene
            .deform(&self.rig, &params)
            .map_err(|error| SequenceError::Deform { frame: k, error })?;
        if let Some(v) = d
            .positions
            .iter()
            .position(|p| !p.coords.iter().all(|x| x.is_finite()))
        {
            return Err(SequenceError::Deform {
                frame: k,
                error: DeformError::NonFiniteVertex(v),
            });
        }
        if let Some(slit) = &self.slit {
            d.positions = match self.opened(&params) {
                Some((_, o)) => unfold_positions(slit, o),
                None => duplicate(&d.positions, slit),
            };
        }
        Ok((params, d))
    }

    /// The overlay lines of a deformed frame (no section loops on an opened frame).
    pub(super) fn overlay(&self, d: &Deformed, opened: bool) -> Vec<Polyline> {
        let o = &self.scene.overlay;
        let mut lines = Vec::new();
        if o.sections > 0 && !opened {
            let sk = &self.rig.skeleton;
            for i in (0..d.centerline.len()).step_by(o.sections) {
                let s = &sk.sections[i];
                if s.loop_points.len() < 2 {
                    continue;
                }
                let rot = d.frames[i].matrix() * sk.frames[i].matrix().transpose();
                let pts = s
                    .loop_points
                    .iter()
                    .map(|p| d.centerline[i] + rot * (p - sk.centerline[i]))
                    .collect();
                lines.push(Polyline::new(pts, [0.15, 0.8, 0.3], true));
            }
        }
        if o.centerline {
            lines.push(Polyline::new(d.centerline.clone(), [1.0, 0.85, 0.1], false));
        }
        lines
    }

    /// Evaluate, check, write and render one frame.
    pub(super) fn frame(&self, k: usize, job: &Job) -> Result<FrameOut, SequenceError> {
        let scene = &self.scene;
        let t = Instant::now();
        let (params, mut d) = self.deform_frame(k)?;
        let opened = self.opened(&params);
        let mut timings = FrameTimings {
            deform: ms(t),
            ..FrameTimings::default()
        };
        // The audit decides with the RCC whether the frame may be written.
        let mut new_faces = None;
        if let Some(audit) = &self.audit {
            let t = Instant::now();
            match audit {
                // The rig's audit: on the welded surface, with where along the tube.
                // On this worker alone: the other workers run other frames.
                FrameAudit::Rig => self.rig.audit(&mut d, Threads::One),
                FrameAudit::Slit(audit, rest) => {
                    let new = audit.new_faces(rest, &d.positions, Threads::One);
                    d.safety.new_crossing_faces = Some(new.len());
                }
            }
            new_faces = d.safety.new_crossing_faces;
            timings.self_intersection_audit = ms(t);
        }
        let violates = d.safety.refused();
        let refused = violates && !scene.allow_folding;
        let name = &scene.name;
        let mesh_path = frame_mesh_path(job.out_dir, name, k);
        let exr_path = frame_image_path(job.out_dir, name, k, "exr");
        let png_path = frame_image_path(job.out_dir, name, k, "png");
        let mut thumbnail = None;
        if refused {
            for p in [&mesh_path, &exr_path, &png_path] {
                if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()) {
                    guard(job, p)?;
                    std::fs::remove_file(p).map_err(io_err(p))?;
                }
            }
        } else {
            let t = Instant::now();
            if scene.outputs.frame_meshes {
                guard(job, &mesh_path)?;
                write_surface_glb(&mesh_path, &self.surface, &d.positions, name)
                    .map_err(io_err(&mesh_path))?;
                wrote(job, &mesh_path);
            }
            timings.write = ms(t);
            if job.images {
                let t = Instant::now();
                let own;
                let spheres = match &job.sequence_spheres {
                    Some(s) => s,
                    None => {
                        own = match opened {
                            Some((slit, o)) => self.unfolded_spheres(slit, &d.positions, o, 1),
                            None => self.frame_spheres(&d.centerline, 1),
                        };
                        &own
                    }
                };
                let camera = scene.camera(k, spheres, job.view);
                let settings = scene.render_settings_at(k, self.rest_curvature);
                // The welded surface: no shading crease or colour seam at UV seams.
                let (welded, welded_triangles) = self.surface.welded_view(&d.positions);
                let image = render::render(
                    &welded,
                    welded_triangles,
                    None,
                    &self.overlay(&d, opened.is_some()),
                    &camera,
                    &settings,
                )
                .map_err(|error| SequenceError::Render { frame: k, error })?;
                timings.render = ms(t);
                let t = Instant::now();
                let write = |r: Result<(), OutputError>| {
                    r.map_err(|error| SequenceError::Output { frame: k, error })
                };
                // On this worker thread: frames are written in parallel already.
                let encoding = ImageEncoding {
                    exr: scene.outputs.exr_compression,
                    png: scene.outputs.png_compression,
                    exr_threads: false,
                };
                if scene.outputs.exr {
                    guard(job, &exr_path)?;
                    write(write_exr_with(&exr_path, &image, &encoding))?;
                    wrote(job, &exr_path);
                }
                let thumb_width = job
                    .thumb_width
                    .filter(|_| (k - 1).is_multiple_of(job.thumb_every));
                // The 8-bit preview once, for the PNG and the thumbnail.
                let preview =
                    (scene.outputs.png || thumb_width.is_some()).then(|| to_rgba8(&image));
                if let (true, Some(rgba)) = (scene.outputs.png, &preview) {
                    guard(job, &png_path)?;
                    write(write_rgba8_png_with(&png_path, rgba, encoding.png))?;
                    wrote(job, &png_path);
                }
                if let (Some(tw), Some(rgba)) = (thumb_width, preview) {
                    let th = ((u64::from(rgba.height()) * u64::from(tw))
                        / u64::from(rgba.width().max(1)))
                    .max(1) as u32;
                    thumbnail = Some(image::imageops::resize(
                        &rgba,
                        tw,
                        th,
                        image::imageops::FilterType::Triangle,
                    ));
                }
                timings.write += ms(t);
            }
        }
        let s = &d.safety;
        let record = FrameRecord {
            frame: k,
            target: params.target_json(),
            twist_degrees: params.twist_degrees,
            stretch: params.stretch,
            path_t: scene.path_t(k),
            opening: params.opening,
            rcc: if violates { "violated" } else { "ok" },
            rcc_facts: crate::report::RccFacts::of(s),
            violating_sections: s.violating_sections.len(),
            refused,
            new_self_intersecting_faces: new_faces,
            checksum: format!(
                "fnv1a64:{:016x}",
                positions_checksum(&self.surface.layout(&d.positions))
            ),
            timings_ms: timings,
            fold: violates.then(|| s.describe()),
        };
        Ok(FrameOut {
            record,
            positions: (job.keep_positions && !refused).then_some(d.positions),
            thumbnail,
        })
    }
}
