//! `report.json` and the pages made from it, for a full render and for
//! `merge`: the report's head (the scene, mesh, skeleton and rig, from
//! `Prepared`, or from the shards) plus what depends on the frames
//! rendered, then the shape-space panel, `centerlines.json`, `report.html`
//! and `timings.html`.

use super::*;
use crate::output::atomic::write_atomic;
use crate::report::{RigFacts, SkeletonFacts, SlitFacts};
use crate::scene::Scene;
use nalgebra::Point3;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The head of `report.json`: what does not depend on the frames rendered.
#[derive(serde::Serialize)]
struct Head {
    scene: String,
    scene_file: String,
    mesh: String,
    vertices: usize,
    faces: usize,
    welded_vertices: usize,
    duplicate_faces: usize,
    weld_tolerance: f64,
    layout_vertices: usize,
    output_vertices: usize,
    /// The slit (unfolding scenes; `null` otherwise).
    unfold: Option<UnfoldHead>,
    frame_count: usize,
    fps: f64,
    images: bool,
    allow_folding: bool,
    keyframes: Vec<usize>,
    skeleton: SkeletonFacts,
    rig: RigHead,
}

/// The slit of an unfolding scene and where its index map is written.
#[derive(serde::Serialize)]
struct UnfoldHead {
    #[serde(flatten)]
    slit: SlitFacts,
    index_map: String,
}

/// The rig, with the timings of its build stages.
#[derive(serde::Serialize)]
struct RigHead {
    #[serde(flatten)]
    facts: RigFacts,
    timings_ms: std::collections::BTreeMap<String, f64>,
}

/// The pages written beside `report.json` by a full render.
pub(super) struct Pages {
    pub html: PathBuf,
    pub timings: PathBuf,
    pub centerlines: PathBuf,
}

impl Pages {
    pub fn of(out: &Path) -> Pages {
        Pages {
            html: out.join("report.html"),
            timings: out.join("timings.html"),
            centerlines: out.join("centerlines.json"),
        }
    }

    pub fn all(&self) -> [PathBuf; 3] {
        [
            self.html.clone(),
            self.timings.clone(),
            self.centerlines.clone(),
        ]
    }
}

/// What the report says that depends on the frames rendered.
pub(super) struct Tail<'a> {
    pub range: (usize, usize),
    pub full: bool,
    pub refused: &'a [usize],
    pub flagged: &'a [usize],
    pub sequence_files: &'a [PathBuf],
    /// The frame records, in order.
    pub frames: Value,
    pub timings: Value,
    pub contact_sheet: Option<Value>,
}

/// The report: `head` with the tail's fields.
pub(super) fn assemble(mut head: Value, t: Tail) -> Value {
    let names: Vec<String> = t
        .sequence_files
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let m = head.as_object_mut().expect("the head is an object");
    m.insert("range".into(), json!([t.range.0, t.range.1]));
    m.insert("full_render".into(), json!(t.full));
    m.insert("refused_frames".into(), json!(t.refused));
    m.insert("flagged_frames".into(), json!(t.flagged));
    m.insert("sequence_files".into(), json!(names));
    m.insert("timings_ms".into(), t.timings);
    m.insert("frames".into(), t.frames);
    if let Some(layout) = t.contact_sheet {
        // Where each frame sits on the sheet (report.html maps clicks).
        m.insert("contact_sheet".into(), layout);
    }
    head
}

/// How to finish a report.
pub(super) struct Finish<'a> {
    pub scene: &'a Scene,
    pub full: bool,
    /// Every frame's target centerline, for the shape-space panel (full
    /// renders of scenes that want one, up to the frame limit).
    pub curves: Option<Vec<Vec<Point3<f64>>>>,
    pub report_path: &'a Path,
    pub pages: &'a Pages,
    /// Whether the frames have PNG previews for the page to show.
    pub page_pngs: bool,
}

/// Add the shape-space panel to `report` and write `centerlines.json`,
/// `report.json`, and for a full render `report.html` and `timings.html`.
///
/// # Errors
/// An output that is an input, an I/O error.
pub(super) fn write(job: &Job, report: &mut Value, f: &Finish) -> Result<(), SequenceError> {
    let scene = f.scene;
    let n = scene.frames;
    if f.full && scene.wants_shape_space() && n > crate::limits::MAX_SHAPE_SPACE_FRAMES {
        report["shape_space"] = json!({
            "skipped": format!("more than {} frames", crate::limits::MAX_SHAPE_SPACE_FRAMES),
        });
    }
    if let Some(curves) = &f.curves {
        let t = Instant::now();
        let space = crate::curve::shape_space::ShapeSpace::of(curves);
        report["shape_space"] = json!({
            "distance": "SRVF, rotation aligned: the great-circle angle (radians) between the unit-norm square-root velocity functions of the frames' target centerlines (crate::curve::shape_space)",
            "centerlines": "centerlines.json",
            "path_length": space.path_length,
            "from_start": space.from_start,
            "distances": space.distances,
            "embedding": space.embedding,
        });
        report["timings_ms"]["shape_space"] = json!(ms(t));
        let frames: Vec<Value> = curves
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let pts: Vec<[f64; 3]> = c.iter().map(|p| [p.x, p.y, p.z]).collect();
                json!({"frame": i + 1, "centerline": pts})
            })
            .collect();
        let text = serde_json::to_string(&json!({"scene": scene.name, "frames": frames}))
            .expect("plain JSON");
        let path = &f.pages.centerlines;
        guard(job, path)?;
        write_atomic(path, text.as_bytes()).map_err(io_err(path))?;
        wrote(job, path);
    }
    let text = serde_json::to_string_pretty(report).expect("a report is plain JSON");
    guard(job, f.report_path)?;
    write_atomic(f.report_path, text.as_bytes()).map_err(io_err(f.report_path))?;
    if f.full {
        let pages = [
            (
                &f.pages.html,
                crate::output::report_html::report_html(report, f.curves.as_deref(), f.page_pngs),
            ),
            (
                &f.pages.timings,
                crate::output::report_html::timings_html(report),
            ),
        ];
        for (path, page) in pages {
            guard(job, path)?;
            write_atomic(path, page.as_bytes()).map_err(io_err(path))?;
        }
    }
    Ok(())
}

impl super::Prepared {
    /// The report's parts that do not depend on which frames were rendered
    /// (nor on timings): the scene, mesh, skeleton and rig ([`Head`]).
    pub(super) fn report_head(&self, images: bool) -> Value {
        let scene = &self.scene;
        let weld = self.rig.weld();
        crate::report::to_json(&Head {
            scene: scene.name.clone(),
            scene_file: scene.path.display().to_string(),
            mesh: self.mesh_name.clone(),
            vertices: self.mesh.positions.len(),
            faces: self.mesh.triangles.len(),
            welded_vertices: weld.welded_vertices(),
            duplicate_faces: weld.duplicate_faces,
            weld_tolerance: weld.tolerance,
            layout_vertices: self.surface.layout_vertex_count(),
            output_vertices: self.out_rest.len(),
            unfold: self.slit.as_ref().map(|slit| UnfoldHead {
                slit: SlitFacts::of(
                    slit,
                    scene
                        .unfold
                        .as_ref()
                        .map_or(SlitChoice::LeastCurvature, |u| u.slit),
                ),
                index_map: format!("{}_index_map.json", scene.name),
            }),
            frame_count: scene.frames,
            fps: scene.fps,
            images,
            allow_folding: scene.allow_folding,
            keyframes: scene.keyframes(),
            skeleton: SkeletonFacts::of(&self.rig.skeleton),
            rig: RigHead {
                facts: RigFacts::of(&self.rig.stats),
                timings_ms: self.rig.stats.timings_ms.iter().cloned().collect(),
            },
        })
    }

    /// The render's `timings_ms`: loading, the rig (built or loaded from
    /// the cache, which `rig_cache` tells), the frames' stages summed, the
    /// single-file outputs and the whole.
    pub(super) fn timings_json(&self, s: &Summary) -> Value {
        let sum = |f: &dyn Fn(&FrameTimings) -> f64| -> f64 {
            (s.records.iter().map(|r| f(&r.timings_ms)).sum::<f64>() * 1e3).round() / 1e3
        };
        json!({
            "load": self.load_ms,
            "rig": self.rig_ms,
            "rig_cache": self.rig_cache.as_ref().map(|c| json!({
                "file": c.path.display().to_string(),
                "used": c.used,
                "write": c.write_ms,
            })),
            "slit": self.slit_ms,
            "frames_wall": s.frames_ms,
            "deform_sum": sum(&|t| t.deform),
            "render_sum": sum(&|t| t.render),
            "write_sum": sum(&|t| t.write),
            "self_intersection_audit_sum": sum(&|t| t.self_intersection_audit),
            "sequence_files": s.finish_ms,
            "total": s.total_ms + self.load_ms + self.rig_ms + self.slit_ms,
        })
    }
}
