//! Stage 5: render a [`Scene`] into a folder of frames.
//!
//! [`prepare`] loads (or generates) the mesh and builds the [`Rig`] once —
//! the slow part. [`Prepared::render`] then evaluates frames in parallel
//! (rayon), a batch of a few frames per worker thread at a time, and hands
//! them in frame order to the writers of the single-file outputs, so memory
//! stays flat with the frame count (the morph-target file spools its
//! frames to an unnamed file beside it; the contact sheet keeps at most
//! [`crate::limits::MAX_CONTACT_THUMBNAILS`] thumbnails). Every per-frame file is written from its own frame's data
//! only, so the bytes do not depend on the thread count or on which frames
//! are rendered together.
//!
//! Layout under the output folder (frames numbered from 1, `NNNN` = four
//! digits or more):
//!
//! | file | what |
//! |---|---|
//! | `mesh/<scene>.NNNN.glb` | the frame's mesh, normals recomputed |
//! | `frames/<scene>.NNNN.exr`, `.png` | renders (RGBA half, Z, N.X/Y/Z) and previews |
//! | `<scene>.glb` | one morph target per frame, STEP weights animation at the scene fps |
//! | `<scene>.pc2`, `<scene>_rest.glb` | PC2 point cache (Blender Z-up axes) and its rest mesh |
//! | `<scene>.usda` | with `outputs: (usd: true)`: a USD stage, points, normals and extent time-sampled per frame ([`crate::output::usd`]) |
//! | `<scene>_contact.png` | contact sheet of the previews |
//! | `report.json` | per-frame parameters, RCC status, checksums, timings; `keyframes`; `shape_space` (below) |
//! | `report.html` | the report as a self-contained page to look at ([`crate::output::report_html`]) |
//! | `centerlines.json` | with a shape-space panel: `{scene, frames: [{frame, centerline: [[x,y,z], …]}]}`, each frame's target centerline |
//! | `<scene>_index_map.json` | unfolding scenes only: input vertex → output vertices |
//!
//! An unfolding scene (`unfold: (…)`, see the `scene` module) slits the
//! straightened tube once, in [`prepare`]; every frame then has the cut
//! topology (`#V_out` = the input's vertices, then the slit's duplicates),
//! whether its opening is 0 (the deformed positions, duplicates on their
//! originals) or more ([`unfold_positions`]). The frame meshes, the
//! morph-target GLB, the PC2 and its rest mesh all have `#V_out` vertices and
//! the slit's triangles; `<scene>_skeleton.glb` keeps the input mesh. The
//! index map (`{vertices_in, vertices_out, duplicated_vertices, index_map:
//! [[v], [v, dup], …], duplicates: [[v, dup], …]}`) is written by every
//! render, shards included, since every frame file needs it. Section
//! overlays are drawn only at opening 0.
//!
//! A sub-range (`--frames A..B`) writes the per-frame files with the same
//! numbering and bytes as a full render, and its report as
//! `report.AAAA-BBBB.json`; the single-file outputs (`<scene>.glb`, `.pc2`,
//! `_rest.glb`, `.usda`, contact sheet, `report.json`, `report.html`,
//! `timings.html`, `centerlines.json`) are written only by full renders. A
//! shard of a render farm ([`RenderOptions::shard`], [`shard`]) writes its
//! frames and a record under `shards/`; [`merge::merge`] then writes the
//! single-file outputs, byte for byte those of a full render
//! (`report.json` apart from `timings_ms`). For that, the single-file
//! outputs are built from the positions rounded to f32, as the frame GLBs
//! store them ([`singles`]), and `report.html` holds no timings (they are
//! in `timings.html`).
//!
//! The shape-space panel (a `Geodesic`, `Path` or `Morph` target, or
//! `outputs: (shape_space: true)`; at most
//! [`crate::limits::MAX_SHAPE_SPACE_FRAMES`] frames) puts in `report.json`
//! `shape_space: {path_length, from_start, distances, embedding}`: the
//! rotation-aligned SRVF distance ([`crate::curve::shape_space`], radians)
//! between every pair of frames' target centerlines — the polylines of
//! `centerlines.json`, exactly — their classical MDS in 2D, the sum of
//! consecutive distances and each frame's distance from frame 1.
//!
//! Safety: the output folder is locked for the render ([`crate::output::lock`]),
//! so a second render into it fails with one line; `.part` files left by a
//! killed render are removed first; no file of the render may be one of its
//! inputs (the scene, the mesh and what it names); every frame's target is
//! evaluated before anything is written, so a parameter that breaks at
//! frame 40 fails with `scene.ron:line:column: frame 40: …` and no output;
//! and a render that still fails half-way (a full disk) removes the files it
//! wrote and writes no report, so the folder never looks complete. The
//! morph-target GLB is refused up front when it would pass 4 GiB
//! ([`crate::limits::check_morph_glb`]), and the contact sheet shows at most
//! [`crate::limits::MAX_CONTACT_THUMBNAILS`] frames (every k-th).
//!
//! A frame whose target would fold the surface (the relative curvature
//! condition fails on the deformed skeleton) is *refused*: none of its files
//! are written (stale ones from an earlier run are removed) and the
//! single-file outputs are not written either — unless the scene says
//! `allow_folding: true`, which writes it and flags it in the report.
//!
//! The per-frame `checksum` in the report is FNV-1a (64 bit) over the frame's
//! positions as little-endian f32 `x y z` in the GLB's vertex order: exactly
//! the bytes of the frame GLB's `POSITION` data (glTF Y-up).
//!
//! Every GLB and the PC2 carry the input's attributes ([`Surface`]): texture
//! coordinates, vertex colours, glTF materials, textures and images
//! (embedded ones in every GLB, external ones copied once into each folder
//! that holds GLBs, as `<scene>_image<k>_<name>`), and normals smooth over
//! the welded surface. Their vertex order is the input's — the output
//! topology's, for unfolding — except for OBJ inputs whose `vt` indices
//! differ from their `v` indices: those are split by (vertex, `vt`) pair
//! ([`Surface::layout`]: the input's vertices first, then the extra pairs),
//! in the GLBs and the PC2 alike (`layout_vertices` in the report).
//!
//! ```
//! use tubemorph::scene::Scene;
//! use tubemorph::sequence::{prepare, RenderOptions};
//! let text = "Scene(mesh: Cuboid(around: 16, rings: 40), frames: 3, target: Line(), twist: Keys([(1, 0), (3, 90)]), outputs: (images: false))";
//! let prepared = prepare(Scene::parse(text, "bar.ron".as_ref())?)?;
//! let dir = tempfile::tempdir().unwrap();
//! let options = RenderOptions { out_dir: dir.path().to_owned(), range: None, images: false, shard: None };
//! let summary = prepared.render(&options, &mut |_| {})?;
//! assert_eq!(summary.records.len(), 3);
//! assert!(dir.path().join("mesh/bar.0003.glb").is_file() && dir.path().join("bar.pc2").is_file());
//! # Ok::<(), tubemorph::Error>(())
//! ```

mod frame;
mod framing;
pub mod merge;
mod prepare;
mod report;
mod run;
pub mod shard;
mod singles;

use prepare::duplicate;
pub use prepare::{prepare, prepare_with_cache, rig_of, RigCacheUse};

pub use shard::{Shard, ShardError, SHARD_DIR};
use singles::{Singles, Sink};

use crate::curve::target::ResolvedTarget;
use crate::deform::{DeformError, Deformed, Rig};
use crate::mesh::intersect::{self, Threads};
use crate::mesh::{MeshError, Surface, TriMesh};
use crate::output::atomic::write_atomic;
use crate::output::gltf::{write_external_images, write_surface_glb};
use crate::output::image::{
    frame_file_name, to_rgba8, write_exr_with, write_rgba8_png_with, ImageEncoding,
};
use crate::output::lock::{remove_stale_temporaries, FolderLock};
use crate::output::OutputError;
use crate::render::{self, overlay::Polyline, RenderError};
use crate::sandbox::FileId;
use crate::scene::{FrameParams, Scene, SceneError};
use crate::unfold::{unfold_positions, Slit, SlitChoice, UnfoldError};
use crate::util::timing::ms_rounded as ms;
use image::RgbaImage;
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::collections::HashSet;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Errors while rendering a sequence; each names the frame or file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SequenceError {
    #[error("{0}")]
    Mesh(#[from] MeshError),
    #[error("building the rig of {mesh}: {error}")]
    Rig { mesh: String, error: DeformError },
    /// The straightened tube of an unfolding scene cannot be slit.
    #[error("slitting {mesh} for unfolding: {error}")]
    Unfold { mesh: String, error: UnfoldError },
    #[error("frame {frame}: {error}")]
    Deform { frame: usize, error: DeformError },
    #[error("frame {frame}: {error}")]
    Render { frame: usize, error: RenderError },
    /// A frame's image that cannot be written.
    #[error("frame {frame}: {error}")]
    Output { frame: usize, error: OutputError },
    #[error("{}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A frame range outside the scene.
    #[error("frames {start}..{end} are not within the scene's 1..{frames}")]
    Range {
        start: usize,
        end: usize,
        frames: usize,
    },
    /// An error found while evaluating a frame, placed in the scene file.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An output over a size limit (see [`crate::limits`]).
    #[error("{0}")]
    Limit(String),
    /// A rig cache that cannot be used or replaced.
    #[error("{}: {error}", path.display())]
    RigCache {
        path: PathBuf,
        error: crate::deform::cache::CacheError,
    },
    /// A shard that cannot be rendered (`--shard`).
    #[error("shard {shard}: {error}")]
    Shard { shard: Shard, error: ShardError },
    /// Shards that cannot be merged; the message names them and their frames.
    #[error("{0}")]
    Merge(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SequenceError + '_ {
    move |error| SequenceError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// A scene with its mesh loaded and its rig built: ready to render any frames.
pub struct Prepared {
    pub scene: Scene,
    pub mesh: TriMesh,
    /// Where the mesh came from (a path or `<built-in …>`).
    pub mesh_name: String,
    /// The loader's notes (welded vertices, skipped data, …).
    pub mesh_notes: Vec<String>,
    pub rig: Rig,
    pub load_ms: f64,
    /// Milliseconds to build the rig, or to load it from the rig cache.
    pub rig_ms: f64,
    /// The rig cache used or written (`render --rig-cache`), if any.
    pub rig_cache: Option<RigCacheUse>,
    /// Per section: the largest distance of a rest vertex whose nearest
    /// centerline point is this section's (a bounding sphere for framing).
    section_radii: Vec<f64>,
    /// Fixed colour range for `Curvature()` without a range.
    rest_curvature: Option<(f32, f32)>,
    /// How frames are audited for self-intersections (`None`: the scene turned it off).
    audit: Option<FrameAudit>,
    /// The slit of an unfolding scene, cut once in the rig's `Line()` straightening.
    pub slit: Option<Slit>,
    /// Milliseconds spent straightening and slitting (0 without unfolding).
    pub slit_ms: f64,
    /// Rest positions of the output topology, `#V_out` (the input's, plus the slit's duplicates).
    out_rest: Vec<Point3<f64>>,
    /// Per output vertex, the straight section its arc length falls on (unfolding only).
    unfold_sections: Vec<usize>,
    /// The output topology with the input's attributes and surface points (normals, renders).
    surface: Surface,
}

/// A sequence's self-intersection audit of its frames.
enum FrameAudit {
    /// The rig's, on the welded surface (`Rig::audit`).
    Rig,
    /// An opened frame's, on the slit mesh's triangles: the audit shaped by
    /// the rest of the cut mesh and the rest faces that already cross (`#F`).
    Slit(Box<intersect::Audit>, Vec<bool>),
}

/// What to render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// The output folder (created if missing).
    pub out_dir: PathBuf,
    /// Frames to render, 1-based inclusive; `None` = the whole scene.
    pub range: Option<RangeInclusive<usize>>,
    /// `false` skips every render (`--no-images`).
    pub images: bool,
    /// Render this shard of the frames (`--shard K/N`; `range` is then ignored).
    pub shard: Option<Shard>,
}

/// Milliseconds spent on one frame, by stage (on its worker thread).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct FrameTimings {
    pub deform: f64,
    pub render: f64,
    pub write: f64,
    pub self_intersection_audit: f64,
}

/// One frame of the report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FrameRecord {
    pub frame: usize,
    /// The target with this frame's parameters, e.g. `{"Helix": {"radius": 2.0, "pitch": 3.0}}`.
    pub target: Value,
    pub twist_degrees: f64,
    pub stretch: f64,
    /// The `Path` (or `Geodesic`) target's `t`, 0 to n − 1 (those targets only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub path_t: Option<f64>,
    /// The unfolding opening (unfolding scenes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub opening: Option<f64>,
    /// `"ok"` or `"violated"`: the relative curvature condition on the deformed skeleton.
    pub rcc: &'static str,
    /// The worst RCC value, where it is, and the ranges that violate it.
    #[serde(flatten)]
    pub rcc_facts: crate::report::RccFacts,
    pub violating_sections: usize,
    /// The frame violates the RCC and folding is not allowed: nothing was written for it.
    pub refused: bool,
    /// Faces that intersect in this frame but not at rest (`null` unless audited).
    pub new_self_intersecting_faces: Option<usize>,
    /// FNV-1a 64 of the positions as f32 (see the module docs), `fnv1a64:<16 hex digits>`.
    pub checksum: String,
    pub timings_ms: FrameTimings,
    /// The fold description, for messages.
    #[serde(skip)]
    pub fold: Option<String>,
}

/// The outcome of a render.
#[derive(Clone, Debug)]
pub struct Summary {
    pub records: Vec<FrameRecord>,
    /// Frames refused because they would fold.
    pub refused: Vec<usize>,
    /// Frames that violate the RCC but were written (`allow_folding`).
    pub flagged: Vec<usize>,
    /// Whether this was the whole scene (single-file outputs written).
    pub full: bool,
    pub report_path: PathBuf,
    /// Files written once per render (morph GLB, PC2, rest, contact sheet).
    pub sequence_files: Vec<PathBuf>,
    /// Wall time of the frame loop and of the single-file outputs, ms.
    pub frames_ms: f64,
    pub finish_ms: f64,
    pub total_ms: f64,
}

/// The FNV-1a 64 checksum of positions as little-endian f32 `x y z`.
pub fn positions_checksum(positions: &[Point3<f64>]) -> u64 {
    fnv1a64(FNV_OFFSET, &f32_bytes(positions))
}

/// FNV-1a 64's starting value.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// FNV-1a 64 of `bytes`, continuing from `h`.
fn fnv1a64(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Positions as little-endian f32 `x y z` (a GLB's `POSITION` data).
fn f32_bytes(positions: &[Point3<f64>]) -> Vec<u8> {
    let mut out = Vec::with_capacity(12 * positions.len());
    for p in positions {
        for c in [p.x as f32, p.y as f32, p.z as f32] {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    out
}

/// Lower-case hex of `bytes`.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The scene file a shard renders: its absolute path and a hash of its bytes.
fn scene_identity(scene: &Scene) -> Result<merge::SceneIdentity, SequenceError> {
    let path = scene.path.canonicalize().map_err(io_err(&scene.path))?;
    let bytes = std::fs::read(&path).map_err(io_err(&path))?;
    Ok(merge::SceneIdentity {
        hash: merge::hash_hex(&bytes),
        path,
    })
}

/// Paths of the per-frame files.
pub fn frame_mesh_path(out_dir: &Path, scene: &str, frame: usize) -> PathBuf {
    out_dir
        .join("mesh")
        .join(frame_file_name(scene, frame, "glb"))
}

/// Path of a frame's render (`ext` = `exr` or `png`).
pub fn frame_image_path(out_dir: &Path, scene: &str, frame: usize, ext: &str) -> PathBuf {
    out_dir
        .join("frames")
        .join(frame_file_name(scene, frame, ext))
}

/// A rendered frame, handed to the in-order writers.
struct FrameOut {
    record: FrameRecord,
    positions: Option<Vec<Point3<f64>>>,
    thumbnail: Option<RgbaImage>,
}

/// Per-render settings shared by the workers.
struct Job<'a> {
    out_dir: &'a Path,
    images: bool,
    keep_positions: bool,
    thumb_width: Option<u32>,
    /// Thumbnails for frames `1, 1 + k, 1 + 2k, …`.
    thumb_every: usize,
    /// Files this render wrote (removed again if it fails).
    written: &'a Mutex<Vec<PathBuf>>,
    /// The render's inputs, which no output may replace.
    inputs: &'a HashSet<FileId>,
    sequence_spheres: Option<Vec<(Point3<f64>, f64)>>,
    /// `(view direction, up)` of a `Plane` or `Unfold` view.
    view: Option<(Vector3<f64>, Vector3<f64>)>,
}

impl<'a> Job<'a> {
    /// A job writing into `out_dir` that keeps no positions or thumbnails
    /// and frames nothing yet (the frame loop fills those in).
    fn new(
        out_dir: &'a Path,
        images: bool,
        written: &'a Mutex<Vec<PathBuf>>,
        inputs: &'a HashSet<FileId>,
    ) -> Job<'a> {
        Job {
            out_dir,
            images,
            keep_positions: false,
            thumb_width: None,
            thumb_every: 1,
            written,
            inputs,
            sequence_spheres: None,
            view: None,
        }
    }
}

impl Prepared {
    /// The output topology's triangles, `#F`: the slit's for an unfolding scene, else the input's.
    pub fn output_triangles(&self) -> &[[u32; 3]] {
        self.slit
            .as_ref()
            .map_or(&self.mesh.triangles[..], |s| s.triangles())
    }

    /// The output topology's rest positions, `#V_out` (the input's, then
    /// the slit's duplicates on their originals).
    pub fn output_rest(&self) -> &[Point3<f64>] {
        &self.out_rest
    }

    /// The output topology with the input's attributes: what the GLBs and
    /// the PC2 hold ([`Surface::layout`]: split by (vertex, `vt`) pair for
    /// OBJ inputs whose `vt` indices differ from their `v` indices).
    pub fn output_surface(&self) -> &Surface {
        &self.surface
    }

    /// Render `options.range` (or every frame) into `options.out_dir`.
    /// `progress` is called once per frame, in frame order.
    ///
    /// The folder is locked for the render; see the module docs for what is
    /// checked before and cleaned up after.
    ///
    /// # Errors
    /// A frame that cannot be deformed or rendered (placed in the scene file
    /// as [`SequenceError::Scene`]), a file that cannot be written, another
    /// render holding the folder.
    pub fn render(
        &self,
        options: &RenderOptions,
        progress: &mut dyn FnMut(&FrameRecord),
    ) -> Result<Summary, SequenceError> {
        let out = &options.out_dir;
        // Shards share the folder; a full render has it to itself.
        let lock = match options.shard {
            Some(_) => FolderLock::acquire_shared(out),
            None => FolderLock::acquire(out),
        }
        .map_err(io_err(out))?;
        let written = Mutex::new(Vec::new());
        let result = self.render_locked(options, progress, &written);
        if result.is_err() {
            // Leave no half-written render that looks complete.
            for p in written.lock().unwrap_or_else(|e| e.into_inner()).iter() {
                let _ = std::fs::remove_file(p);
            }
        }
        drop(lock);
        result.map_err(|e| self.locate(e))
    }

    /// Place a frame's deformation or camera error in the scene file.
    fn locate(&self, e: SequenceError) -> SequenceError {
        let scene = &self.scene;
        match e {
            SequenceError::Deform { frame, error } => SequenceError::Scene(scene.frame_error(
                scene.locations.target,
                frame,
                &error.to_string(),
            )),
            SequenceError::Render {
                frame,
                error: RenderError::Camera(m),
            } => SequenceError::Scene(scene.frame_error(
                scene.locations.camera,
                frame,
                &format!("camera: {m}"),
            )),
            other => other,
        }
    }

    /// The files this render read, which none of its outputs may replace.
    fn input_ids(&self) -> HashSet<FileId> {
        let mut ids: HashSet<FileId> = self
            .scene
            .sandbox
            .files_read()
            .into_iter()
            .map(|(id, _)| id)
            .collect();
        ids.extend(FileId::of(&self.scene.path));
        if let crate::scene::MeshSource::File(p) = &self.scene.mesh {
            ids.extend(FileId::of(p));
        }
        ids
    }

    /// Every frame's target centerline (the one the rig bends the tube onto,
    /// stretch included), in frame order.
    ///
    /// # Errors
    /// A frame whose target cannot be sampled.
    pub fn target_centerlines(&self) -> Result<Vec<Vec<Point3<f64>>>, SequenceError> {
        self.target_centerlines_of(1..=self.scene.frames)
    }

    /// The target centerlines of `frames`, in order.
    ///
    /// # Errors
    /// A frame whose target cannot be sampled.
    pub fn target_centerlines_of(
        &self,
        frames: RangeInclusive<usize>,
    ) -> Result<Vec<Vec<Point3<f64>>>, SequenceError> {
        frames
            .into_par_iter()
            .map(|k| {
                let params = self.scene.frame(k);
                self.scene
                    .target_skeleton(&self.rig, &params)
                    .map(|(c, _)| c)
                    .map_err(|error| SequenceError::Deform { frame: k, error })
            })
            .collect()
    }

    /// Evaluate every frame's target before anything is written: it must
    /// sample and give finite points.
    fn check_targets(&self, range: &RangeInclusive<usize>) -> Result<(), SequenceError> {
        let frames: Vec<usize> = range.clone().collect();
        frames.par_iter().try_for_each(|&k| {
            let params = self.scene.frame(k);
            let (c, f) = self
                .scene
                .target_skeleton(&self.rig, &params)
                .map_err(|error| SequenceError::Deform { frame: k, error })?;
            let finite = c.iter().all(|p| p.coords.iter().all(|x| x.is_finite()))
                && f.iter().all(|f| f.matrix().iter().all(|x| x.is_finite()));
            if finite {
                Ok(())
            } else {
                Err(SequenceError::Deform {
                    frame: k,
                    error: crate::curve::target::CurveError::NotFiniteThere.into(),
                })
            }
        })
    }
}

/// Refuse to replace or remove one of the render's inputs.
fn guard(job: &Job, path: &Path) -> Result<(), SequenceError> {
    match FileId::of(path) {
        Some(id) if job.inputs.contains(&id) => Err(SequenceError::Io {
            path: path.to_path_buf(),
            error: std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "is an input of this render (the scene, its mesh or a file they name); \
                 refusing to overwrite it (choose another --out)",
            ),
        }),
        _ => Ok(()),
    }
}

/// Remember that this render wrote `path`.
fn wrote(job: &Job, path: &Path) {
    job.written
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .push(path.to_path_buf());
}

fn write_png_rgba8(path: &Path, img: &RgbaImage) -> Result<(), SequenceError> {
    crate::output::image::write_rgba8_png(path, img).map_err(|e| SequenceError::Io {
        path: path.to_path_buf(),
        error: std::io::Error::other(match e {
            OutputError::File { detail, .. } => detail,
        }),
    })
}

/// The index map of a slit as written to `<scene>_index_map.json` (and by
/// `tubemorph unfold --index-map`): `{vertices_in, vertices_out,
/// duplicated_vertices, index_map: [[v], [v, dup], …], duplicates: [[v, dup], …]}`.
pub fn index_map_json(slit: &Slit) -> Value {
    let duplicates: Vec<[u32; 2]> = slit
        .index_map()
        .iter()
        .enumerate()
        .filter(|(_, m)| m.len() > 1)
        .map(|(v, m)| [v as u32, m[1]])
        .collect();
    json!({
        "vertices_in": slit.input_vertex_count(),
        "vertices_out": slit.output_vertex_count(),
        "duplicated_vertices": slit.duplicated_vertices(),
        "index_map": slit.index_map(),
        "duplicates": duplicates,
    })
}
