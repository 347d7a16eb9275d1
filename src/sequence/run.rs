//! One render of a prepared scene, under the folder's lock: the options →
//! the frames rendered, the single-file outputs, and `report.json` (or a
//! shard's record), in named steps: [`Prepared::plan`] (which frames, which
//! files), the folders, the stale outputs removed, the once-per-render
//! files, the frame loop ([`Prepared::run_frames`]), the single-file
//! outputs finished, then the report or the shard record.

use super::*;
use crate::output::atomic::TempFile;

/// What a render renders and where its files go, fixed before anything is written.
struct Plan {
    /// The render folder.
    out: PathBuf,
    /// Frames to render, 1-based inclusive.
    range: RangeInclusive<usize>,
    /// The whole scene and not a shard: single-file outputs and pages are written.
    full: bool,
    /// Whether any image is rendered.
    images: bool,
    shard: Option<Shard>,
    /// `report.json`, a range's report, or the shard's record.
    report_path: PathBuf,
    paths: singles::Paths,
    pages: report::Pages,
    /// A shard's positions file (kept for merge when no frame GLB holds them).
    positions_path: Option<PathBuf>,
}

/// A shard's spool of positions: the temporary file and where it goes.
type Spool = Option<(TempFile, PathBuf)>;

/// What the frame loop leaves: the records in order and a shard's thumbnails.
struct FramesDone {
    records: Vec<FrameRecord>,
    shard_thumbs: Vec<Value>,
    frames_ms: f64,
}

impl Prepared {
    pub(super) fn render_locked(
        &self,
        options: &RenderOptions,
        progress: &mut dyn FnMut(&FrameRecord),
        written: &Mutex<Vec<PathBuf>>,
    ) -> Result<Summary, SequenceError> {
        let t_all = Instant::now();
        let scene = &self.scene;
        let plan = self.plan(options)?;
        self.make_folders(&plan)?;
        let inputs = self.input_ids();
        self.check_morph_limit(&plan)?;
        let job = Job::new(&options.out_dir, plan.images, written, &inputs);
        // Every frame's target first: a bad parameter fails before anything
        // in the folder changes.
        self.check_targets(&plan.range)?;
        self.remove_stale(&plan, &job)?;
        self.write_once_per_render(&job)?;

        let o = &scene.outputs;
        let contact = plan.images && o.contact_sheet && (plan.full || plan.shard.is_some());
        let sink = Sink {
            scene,
            surface: &self.surface,
            rest: self.output_rest(),
        };
        let mut singles = if plan.full {
            Some(Singles::open(&sink, &job, contact)?)
        } else {
            None
        };
        let mut spool = self.open_spool(&plan, &job)?;
        let (thumb_w, thumb_every) = singles::thumbnails(scene.frames);
        let (sequence_spheres, view) = if plan.images {
            self.camera_framing()?
        } else {
            (None, None)
        };
        let job = Job {
            keep_positions: singles.as_ref().is_some_and(|s| s.wants_positions())
                || spool.is_some(),
            thumb_width: contact.then_some(thumb_w),
            thumb_every,
            sequence_spheres,
            view,
            ..job
        };

        let done = self.run_frames(&plan, &job, &sink, &mut singles, &mut spool, progress)?;

        let refused: Vec<usize> = done
            .records
            .iter()
            .filter(|r| r.refused)
            .map(|r| r.frame)
            .collect();
        let flagged: Vec<usize> = done
            .records
            .iter()
            .filter(|r| r.rcc != "ok" && !r.refused)
            .map(|r| r.frame)
            .collect();
        let t_finish = Instant::now();
        let mut sheet_layout = None;
        let mut sequence_files = Vec::new();
        if let Some(s) = singles.take() {
            if refused.is_empty() {
                (sequence_files, sheet_layout) = s.finish(&sink, &job)?;
            }
        }
        let positions_file = match spool.take() {
            Some((file, path)) => {
                file.persist().map_err(io_err(&path))?;
                wrote(&job, &path);
                Some(path)
            }
            None => None,
        };
        let finish_ms = ms(t_finish);

        let summary = Summary {
            records: done.records,
            refused,
            flagged,
            full: plan.full,
            report_path: plan.report_path.clone(),
            sequence_files,
            frames_ms: done.frames_ms,
            finish_ms,
            total_ms: ms(t_all),
        };
        let head = self.report_head(plan.images);
        match plan.shard {
            Some(s) => self.write_shard_record(
                &plan,
                &job,
                s,
                head,
                &summary,
                done.shard_thumbs,
                positions_file,
            )?,
            None => self.write_report(&plan, &job, head, &summary, sheet_layout)?,
        }
        Ok(summary)
    }

    /// Which frames `options` render (checked against the scene), whether
    /// that is the full render, whether it renders images, and its files' paths.
    ///
    /// # Errors
    /// A bad shard or range.
    fn plan(&self, options: &RenderOptions) -> Result<Plan, SequenceError> {
        let scene = &self.scene;
        let n = scene.frames;
        let range = match options.shard {
            Some(shard) => shard
                .frames(n)
                .map_err(|error| SequenceError::Shard { shard, error })?,
            None => options.range.clone().unwrap_or(1..=n),
        };
        if range.is_empty() || *range.start() < 1 || *range.end() > n {
            return Err(SequenceError::Range {
                start: *range.start(),
                end: *range.end(),
                frames: n,
            });
        }
        // A shard is never the full render, even 1/1: merge finishes it.
        let full = *range.start() == 1 && *range.end() == n && options.shard.is_none();
        let out = &options.out_dir;
        let images = options.images
            && scene.outputs.images
            && (scene.outputs.exr || scene.outputs.png || scene.outputs.contact_sheet);
        let shard = options.shard;
        let shard_dir = out.join(SHARD_DIR);
        let report_path = match shard {
            Some(s) => shard_dir.join(s.record_name()),
            None if full => out.join("report.json"),
            None => out.join(format!(
                "report.{:04}-{:04}.json",
                range.start(),
                range.end()
            )),
        };
        Ok(Plan {
            paths: singles::Paths::of(out, &scene.name),
            pages: report::Pages::of(out),
            positions_path: shard.map(|s| shard_dir.join(s.positions_name())),
            out: out.clone(),
            range,
            full,
            images,
            shard,
            report_path,
        })
    }

    /// Create the folders the render writes into and, unless other shards
    /// may be writing there too, remove stale temporary files.
    ///
    /// # Errors
    /// An I/O error.
    fn make_folders(&self, plan: &Plan) -> Result<(), SequenceError> {
        let out = &plan.out;
        let mut dirs = Vec::new();
        if self.scene.outputs.frame_meshes {
            dirs.push(out.join("mesh"));
        }
        if plan.images {
            dirs.push(out.join("frames"));
        }
        dirs.push(out.clone());
        if plan.shard.is_some() {
            dirs.push(out.join(SHARD_DIR));
        }
        for d in &dirs {
            std::fs::create_dir_all(d).map_err(io_err(d))?;
        }
        // Other shards, maybe on other machines, write into the folder at
        // the same time: their temporaries are not stale (merge cleans up).
        if plan.shard.is_none() {
            remove_stale_temporaries(&dirs);
        }
        Ok(())
    }

    /// A full render's morph GLB must fit its size limit.
    ///
    /// # Errors
    /// [`SequenceError::Limit`].
    fn check_morph_limit(&self, plan: &Plan) -> Result<(), SequenceError> {
        let scene = &self.scene;
        let o = &scene.outputs;
        if plan.full && o.morph {
            crate::limits::check_morph_glb(
                self.surface.layout_vertex_count(),
                self.output_triangles().len(),
                scene.frames,
                o.morph_normals,
            )
            .map_err(|e| SequenceError::Limit(format!("{}: {e}", scene.path.display())))?;
        }
        Ok(())
    }

    /// A report from an earlier render would describe other frames: it
    /// goes first, and comes back only when this render completes. So do
    /// a full render's single-file outputs, and a shard's record.
    ///
    /// # Errors
    /// One of them is an input, an I/O error.
    fn remove_stale(&self, plan: &Plan, job: &Job) -> Result<(), SequenceError> {
        let paths = &plan.paths;
        let mut stale = vec![plan.report_path.clone()];
        if plan.full {
            stale.extend([
                paths.morph.clone(),
                paths.pc2.clone(),
                paths.usd.clone(),
                paths.rest.clone(),
                paths.sheet.clone(),
            ]);
            stale.extend(plan.pages.all());
        }
        stale.extend(plan.positions_path.clone());
        for p in &stale {
            if std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()) {
                guard(job, p)?;
                std::fs::remove_file(p).map_err(io_err(p))?;
            }
        }
        Ok(())
    }

    /// The files written once, whatever the frames: an unfolding scene's
    /// index map, and the external textures beside the frame GLBs (the
    /// single-file writers put them beside theirs).
    ///
    /// # Errors
    /// An output that is an input, an I/O error.
    fn write_once_per_render(&self, job: &Job) -> Result<(), SequenceError> {
        let name = &self.scene.name;
        let out = job.out_dir;
        if let Some(slit) = &self.slit {
            let path = out.join(format!("{name}_index_map.json"));
            let text = serde_json::to_string(&index_map_json(slit)).expect("plain JSON");
            guard(job, &path)?;
            write_atomic(&path, text.as_bytes()).map_err(io_err(&path))?;
            wrote(job, &path);
        }
        if let (Some(m), true) = (
            &self.surface.attributes.materials,
            self.scene.outputs.frame_meshes,
        ) {
            write_external_images(m, &out.join("mesh"), name)
                .map_err(|(path, error)| SequenceError::Io { path, error })?;
        }
        Ok(())
    }

    /// A shard keeps its frames' positions for merge when no frame GLB holds them.
    ///
    /// # Errors
    /// The positions file is an input, an I/O error.
    fn open_spool(&self, plan: &Plan, job: &Job) -> Result<Spool, SequenceError> {
        let o = &self.scene.outputs;
        Ok(match &plan.positions_path {
            Some(p) if !o.frame_meshes && (o.morph || o.pc2 || o.usd) => {
                guard(job, p)?;
                Some((TempFile::beside(p).map_err(io_err(p))?, p.clone()))
            }
            _ => None,
        })
    }

    /// The frames, in parallel batches, each handed on in order: its
    /// positions to the single-file outputs (or a shard's spool), its
    /// thumbnail to the contact sheet (or a shard's thumbnail file), its
    /// record to `progress`.
    ///
    /// # Errors
    /// The first frame's error, in frame order.
    fn run_frames(
        &self,
        plan: &Plan,
        job: &Job,
        sink: &Sink,
        singles: &mut Option<Singles>,
        spool: &mut Spool,
        progress: &mut dyn FnMut(&FrameRecord),
    ) -> Result<FramesDone, SequenceError> {
        let name = &self.scene.name;
        let t_frames = Instant::now();
        let frames: Vec<usize> = plan.range.clone().collect();
        let mut records = Vec::with_capacity(frames.len());
        let mut shard_thumbs = Vec::new();
        // Frames are deformed, rendered and written on the worker threads, a
        // window of a few ahead of the one this thread takes next; this
        // thread takes them in order and feeds the single-file outputs while
        // the workers go on (no batch waits for its slowest frame).
        let mut take = |f: FrameOut| -> Result<(), SequenceError> {
            let k = f.record.frame;
            if let Some(p) = &f.positions {
                if let Some(s) = singles.as_mut() {
                    s.add(sink, k, p)?;
                }
                if let Some((file, path)) = spool.as_mut() {
                    use std::io::Write;
                    let stored = singles::as_stored(p);
                    let bytes = f32_bytes(&self.surface.layout(&stored));
                    file.as_file_mut().write_all(&bytes).map_err(io_err(path))?;
                }
            }
            if let Some(t) = f.thumbnail {
                match singles.as_mut() {
                    Some(s) => s.add_thumbnail(t),
                    None => {
                        let file = shard::thumbnail_name(name, k);
                        let path = job.out_dir.join(&file);
                        guard(job, &path)?;
                        write_png_rgba8(&path, &t)?;
                        wrote(job, &path);
                        shard_thumbs.push(json!({
                            "frame": k,
                            "file": file,
                            "checksum": format!("fnv1a64:{:016x}", fnv1a64(FNV_OFFSET, t.as_raw())),
                        }));
                    }
                }
            }
            progress(&f.record);
            records.push(f.record);
            Ok(())
        };
        if matches!(self.audit, Some(FrameAudit::Rig)) {
            // Before the frames run on the workers (see `Rig::prepare_audit`).
            self.rig.prepare_audit();
        }
        let window = (2 * rayon::current_num_threads()).max(2);
        in_order_on_workers(&frames, window, |k| self.frame(k, job), &mut take)?;
        Ok(FramesDone {
            records,
            shard_thumbs,
            frames_ms: ms(t_frames),
        })
    }

    /// The shard's record: what merge needs to finish the sequence.
    ///
    /// # Errors
    /// A frame's target centerline cannot be sampled, the record is an
    /// input, an I/O error.
    #[allow(clippy::too_many_arguments)]
    fn write_shard_record(
        &self,
        plan: &Plan,
        job: &Job,
        shard: Shard,
        head: Value,
        summary: &Summary,
        thumbnails: Vec<Value>,
        positions_file: Option<PathBuf>,
    ) -> Result<(), SequenceError> {
        let scene = &self.scene;
        let centerlines = (scene.wants_shape_space()
            && scene.frames <= crate::limits::MAX_SHAPE_SPACE_FRAMES)
            .then(|| self.target_centerlines_of(plan.range.clone()))
            .transpose()?;
        let record = merge::ShardRecord {
            shard,
            frames: plan.range.clone(),
            scene: scene_identity(scene)?,
            mesh_key: hex(&crate::deform::cache::rig_key(&self.mesh, &scene.rig)),
            images: plan.images,
            allow_folding: scene.allow_folding,
            rig_cache: self.rig_cache.as_ref().map(|c| c.path.clone()),
            head,
            records: serde_json::to_value(&summary.records).expect("plain JSON"),
            thumbnails,
            positions: positions_file.map(|p| {
                json!({
                    "file": format!("{SHARD_DIR}/{}", p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()),
                    "layout_vertices": self.surface.layout_vertex_count(),
                })
            }),
            centerlines,
            timings: self.timings_json(summary),
        };
        let text = serde_json::to_string_pretty(&record.to_json()).expect("plain JSON");
        let path = &plan.report_path;
        guard(job, path)?;
        write_atomic(path, text.as_bytes()).map_err(io_err(path))
    }

    /// `report.json` (a range's report), with the shape-space panel and,
    /// for a full render, the pages.
    ///
    /// # Errors
    /// A frame's target centerline cannot be sampled, an output is an
    /// input, an I/O error.
    fn write_report(
        &self,
        plan: &Plan,
        job: &Job,
        head: Value,
        summary: &Summary,
        sheet_layout: Option<Value>,
    ) -> Result<(), SequenceError> {
        let scene = &self.scene;
        let full = plan.full;
        let tail = report::Tail {
            range: (*plan.range.start(), *plan.range.end()),
            full,
            refused: &summary.refused,
            flagged: &summary.flagged,
            sequence_files: &summary.sequence_files,
            frames: serde_json::to_value(&summary.records).expect("plain JSON"),
            timings: self.timings_json(summary),
            contact_sheet: sheet_layout,
        };
        let mut report = report::assemble(head, tail);
        // The shape-space panel: every frame's target centerline and the
        // distances between them (full renders).
        let curves = if full
            && scene.wants_shape_space()
            && scene.frames <= crate::limits::MAX_SHAPE_SPACE_FRAMES
        {
            Some(self.target_centerlines()?)
        } else {
            None
        };
        report::write(
            job,
            &mut report,
            &report::Finish {
                scene,
                full,
                curves,
                report_path: &plan.report_path,
                pages: &plan.pages,
                page_pngs: plan.images && scene.outputs.png,
            },
        )
    }
}

/// The next result from the workers. On a rayon worker thread (a render
/// run inside a pool) this thread runs queued work while it waits, so a
/// one-thread pool cannot wait on itself.
fn next_result<T>(results: &std::sync::mpsc::Receiver<T>) -> Option<T> {
    if rayon::current_thread_index().is_none() {
        return results.recv().ok();
    }
    loop {
        match results.try_recv() {
            Ok(r) => return Some(r),
            Err(std::sync::mpsc::TryRecvError::Disconnected) => return None,
            Err(std::sync::mpsc::TryRecvError::Empty) => {
                if !matches!(rayon::yield_now(), Some(rayon::Yield::Executed)) {
                    std::thread::yield_now();
                }
            }
        }
    }
}

/// `work(k)` for every `k` of `frames` on rayon's workers, at most `window`
/// ahead of the next one in order, each result handed to `take` in the
/// order of `frames` on the calling thread. The first error (from `work`
/// in order, or from `take`) stops it: no further frame is started, the
/// ones under way finish, and the error is returned.
fn in_order_on_workers<T: Send>(
    frames: &[usize],
    window: usize,
    work: impl Fn(usize) -> Result<T, SequenceError> + Sync,
    take: &mut dyn FnMut(T) -> Result<(), SequenceError>,
) -> Result<(), SequenceError> {
    let (sender, results) = std::sync::mpsc::channel();
    rayon::in_place_scope(|scope| {
        let work = &work;
        let mut pending = std::collections::BTreeMap::new();
        let (mut started, mut next) = (0, 0);
        while next < frames.len() {
            while started < frames.len() && started < next + window.max(1) {
                let (i, k, sender) = (started, frames[started], sender.clone());
                scope.spawn(move |_| {
                    // The receiver outlives the scope; a send fails only if it stopped early.
                    let _ = sender.send((i, work(k)));
                });
                started += 1;
            }
            let Some((i, r)) = next_result(&results) else {
                break;
            };
            pending.insert(i, r);
            while let Some(r) = pending.remove(&next) {
                next += 1;
                take(r?)?;
            }
        }
        Ok(())
    })
}
