//! The single-file outputs of a sequence — morph-target GLB, PC2 with its
//! rest mesh, USD stage, contact sheet — fed frame by frame in order, by a
//! full render from its frames and by `merge` from the shards' files.
//!
//! Both feed the same values: each frame's positions rounded to f32 (what
//! the frame GLB stores) and its thumbnail, so a merged farm render and a
//! full one are the same bytes.

use super::{guard, io_err, wrote, Job, SequenceError};
use crate::mesh::Surface;
use crate::output::gltf::{write_external_images, write_surface_glb, MorphSequenceWriter};
use crate::output::image::contact_sheet;
use crate::output::pc2::{yup_to_blender, Pc2Writer};
use crate::output::usd::UsdaWriter;
use crate::scene::Scene;
use image::RgbaImage;
use nalgebra::Point3;
use serde_json::{json, Value};
use std::path::PathBuf;

/// What the single-file outputs are made of: the scene, its output surface
/// and that surface's rest positions (`#V_out`).
pub(super) struct Sink<'a> {
    pub scene: &'a Scene,
    pub surface: &'a Surface,
    pub rest: &'a [Point3<f64>],
}

/// The single-file outputs' paths in the render folder.
pub(super) struct Paths {
    pub morph: PathBuf,
    pub pc2: PathBuf,
    pub usd: PathBuf,
    pub rest: PathBuf,
    pub sheet: PathBuf,
}

impl Paths {
    pub fn of(out: &std::path::Path, name: &str) -> Paths {
        Paths {
            morph: out.join(format!("{name}.glb")),
            pc2: out.join(format!("{name}.pc2")),
            usd: out.join(format!("{name}.usda")),
            rest: out.join(format!("{name}_rest.glb")),
            sheet: out.join(format!("{name}_contact.png")),
        }
    }
}

/// The contact sheet's thumbnail width for `frames` frames, and which frames
/// it shows (`1, 1 + k, 1 + 2k, …`, `k` returned).
pub(super) fn thumbnails(frames: usize) -> (u32, usize) {
    (
        if frames <= 64 { 320 } else { 160 },
        frames.div_ceil(crate::limits::MAX_CONTACT_THUMBNAILS),
    )
}

/// Positions as the frame GLB stores them: each coordinate rounded to f32.
pub(super) fn as_stored(positions: &[Point3<f64>]) -> Vec<Point3<f64>> {
    positions
        .iter()
        .map(|p| p.map(|c| f64::from(c as f32)))
        .collect()
}

/// The open writers of one sequence.
pub(super) struct Singles {
    paths: Paths,
    morph: Option<MorphSequenceWriter>,
    pc2: Option<Pc2Writer>,
    usd: Option<UsdaWriter>,
    contact: bool,
    every: usize,
    thumbs: Vec<RgbaImage>,
}

impl Singles {
    /// Open the writers the scene asks for (`contact`: images are rendered
    /// and the scene wants a contact sheet), after checking that none would
    /// replace an input; external textures are copied beside them.
    ///
    /// # Errors
    /// An output that is an input, too little memory for the morph GLB's
    /// bookkeeping, an I/O error.
    pub fn open(sink: &Sink, job: &Job, contact: bool) -> Result<Singles, SequenceError> {
        let scene = sink.scene;
        let o = &scene.outputs;
        let n = scene.frames;
        let name = &scene.name;
        let paths = Paths::of(job.out_dir, name);
        let morph = match o.morph {
            true => {
                let mut m = MorphSequenceWriter::for_surface(
                    sink.surface.clone(),
                    sink.rest,
                    scene.fps,
                    name,
                )
                .with_normals(o.morph_normals)
                .with_spool_dir(job.out_dir);
                m.try_reserve_frames(n).map_err(|_| {
                    SequenceError::Limit(format!(
                        "{}: not enough memory for the morph-target GLB of {n} frames ({}); \
                         set outputs: (morph: false)",
                        scene.path.display(),
                        crate::limits::human_bytes(crate::limits::morph_glb_bytes(
                            sink.surface.layout_vertex_count() as u64,
                            sink.surface.triangles.len() as u64,
                            n as u64,
                            o.morph_normals
                        ))
                    ))
                })?;
                guard(job, &paths.morph)?;
                Some(m)
            }
            false => None,
        };
        let pc2 = if o.pc2 {
            guard(job, &paths.pc2)?;
            guard(job, &paths.rest)?;
            Some(
                Pc2Writer::create(&paths.pc2, sink.surface.layout_vertex_count(), 0.0, 1.0)
                    .map_err(io_err(&paths.pc2))?,
            )
        } else {
            None
        };
        let usd = if o.usd {
            guard(job, &paths.usd)?;
            Some(
                UsdaWriter::new(
                    sink.surface.clone(),
                    sink.rest,
                    name,
                    scene.fps,
                    Some(job.out_dir),
                )
                .map_err(io_err(&paths.usd))?,
            )
        } else {
            None
        };
        if let Some(m) = &sink.surface.attributes.materials {
            if o.morph || o.pc2 {
                write_external_images(m, job.out_dir, name)
                    .map_err(|(path, error)| SequenceError::Io { path, error })?;
            }
        }
        if contact {
            guard(job, &paths.sheet)?;
        }
        Ok(Singles {
            paths,
            morph,
            pc2,
            usd,
            contact,
            every: thumbnails(n).1,
            thumbs: Vec::new(),
        })
    }

    /// Whether the writers need each frame's positions.
    pub fn wants_positions(&self) -> bool {
        self.morph.is_some() || self.pc2.is_some() || self.usd.is_some()
    }

    /// Add frame `frame`'s positions (`#V_out`), in frame order.
    ///
    /// # Errors
    /// The I/O error.
    pub fn add(
        &mut self,
        sink: &Sink,
        frame: usize,
        positions: &[Point3<f64>],
    ) -> Result<(), SequenceError> {
        if !self.wants_positions() {
            return Ok(());
        }
        let p = as_stored(positions);
        if let Some(w) = &mut self.pc2 {
            w.write_frame_mapped(&sink.surface.layout(&p), yup_to_blender)
                .map_err(io_err(&self.paths.pc2))?;
        }
        // The morph file and the stage take the same normals: computed once.
        let morph_normals = self.morph.as_ref().is_some_and(|m| m.writes_normals());
        let normals = (morph_normals && self.usd.is_some()).then(|| sink.surface.normals(&p));
        if let Some(m) = &mut self.morph {
            m.add_frame_with_normals(
                &format!("{}.{frame:04}", sink.scene.name),
                &p,
                normals.as_deref(),
            );
        }
        if let Some(u) = &mut self.usd {
            u.add_frame(frame, &p, normals.as_deref())
                .map_err(io_err(&self.paths.usd))?;
        }
        Ok(())
    }

    /// Add the next thumbnail of the contact sheet.
    pub fn add_thumbnail(&mut self, thumbnail: RgbaImage) {
        self.thumbs.push(thumbnail);
    }

    /// Write the files (call only when no frame was refused); returns their
    /// paths in order and the contact sheet's layout for the report.
    ///
    /// # Errors
    /// The I/O error.
    pub fn finish(
        self,
        sink: &Sink,
        job: &Job,
    ) -> Result<(Vec<PathBuf>, Option<Value>), SequenceError> {
        let Singles {
            paths,
            morph,
            pc2,
            usd,
            contact,
            every,
            thumbs,
        } = self;
        let name = &sink.scene.name;
        let mut files = Vec::new();
        if let Some(m) = morph {
            m.finish(&paths.morph).map_err(io_err(&paths.morph))?;
            wrote(job, &paths.morph);
            files.push(paths.morph);
        }
        if let Some(u) = usd {
            u.finish(&paths.usd).map_err(io_err(&paths.usd))?;
            wrote(job, &paths.usd);
            files.push(paths.usd);
        }
        if let Some(w) = pc2 {
            w.finish().map_err(io_err(&paths.pc2))?;
            wrote(job, &paths.pc2);
            write_surface_glb(&paths.rest, sink.surface, sink.rest, name)
                .map_err(io_err(&paths.rest))?;
            wrote(job, &paths.rest);
            files.push(paths.pc2);
            files.push(paths.rest);
        }
        let mut layout = None;
        if contact && !thumbs.is_empty() {
            // Columns for a roughly 16:9 sheet whatever the frame's aspect.
            let (tw, th) = thumbs[0].dimensions();
            let columns = (thumbs.len() as f64 * 16.0 / 9.0 * f64::from(th) / f64::from(tw))
                .sqrt()
                .ceil()
                .clamp(1.0, thumbs.len() as f64) as u32;
            layout = Some(json!({
                "file": format!("{name}_contact.png"),
                "columns": columns,
                "thumbnails": thumbs.len(),
                "every": every,
            }));
            let sheet = contact_sheet(&thumbs, columns, tw);
            super::write_png_rgba8(&paths.sheet, &sheet)?;
            wrote(job, &paths.sheet);
            files.push(paths.sheet);
        }
        Ok((files, layout))
    }
}
