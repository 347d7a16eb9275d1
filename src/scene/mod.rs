//! Stage 4: RON scenes with keyframed parameters.
//!
//! A scene file is parsed into plain records ([`raw`], `deny_unknown_fields`
//! throughout), then validated into a [`Scene`]: files resolved relative to
//! the scene file and read, names checked. Every numeric parameter is a
//! [`track::Track`]: a constant or `Keys([(frame, value), …], Smooth)`.
//! Each error names the file, line and column ([`SceneError::At`]).
//!
//! Per frame, [`Scene::frame`] evaluates the tracks into [`FrameParams`],
//! and [`Scene::deform`] maps the mesh with a [`Rig`] built once.
//!
//! # The format
//!
//! `Scene(` … `)` with these fields (`T` = a track; only `mesh`, `frames`
//! and `target` are required; examples in `scenes/`):
//!
//! | field | value (default) |
//! |---|---|
//! | `name` | output folder and file prefix (the scene file's stem) |
//! | `mesh` | `File("path/relative/to/scene.obj")`, or a built-in: `Snake(..)`, `Colon(..)`, `Cuboid(..)`, `Hose(..)` (see [`builtin`]; every parameter optional) |
//! | `skeleton` | `(sections: N, ends: ((x,y,z), (x,y,z)), centerline: "file.txt", max_iterations: N, epsilon_factor: 0.1, weld_tolerance: 1e-12)` (automatic; `weld_tolerance` relative to the bounding-box diagonal, see [`crate::mesh::weld`]) |
//! | `frames`, `fps` | frame count, numbered from 1; frames per second (24) |
//! | `target` | `Line()`, `Arc(radius: T)`, `Helix(radius: T, pitch: T)`, `Sine(amplitude: T, wavelength: T)`, `Spline(points: [(x,y,z), …])`, `Polyline(file: "c.txt")`, `Source`, `Morph(from: …, to: …, amount: T)` (a length-preserving shape-space path between two of those, [`morph_curves`]), `Geodesic(from: …, to: …, t: T, method: Srvf \| Bishop, align: true)` ([`crate::curve::geodesic`]), or `Path(through: [A, B, C, …], t: T, method, align)` (geodesics through the targets in turn, `t` from 0 to n − 1) |
//! | `twist` | T: total degrees from the first to the last section, linear in arc length (0) |
//! | `stretch` | T: target length / source length (1) |
//! | `allow_folding` | write frames that violate the RCC instead of refusing them (false) |
//! | `camera` | `Auto(view: Iso \| Front \| … \| Plane \| Unfold \| Direction(x,y,z), up: (x,y,z), orbit: T, elevation: T, roll: T, fov: T, margin: T, framing: Sequence \| Frame)` or `LookAt(eye: (T,T,T), target: (T,T,T), up: (x,y,z), fov: T)` (`Auto()`) |
//! | `lights` | `KeyFillRim`, `Ambient(level)`, `Custom(lights: [(direction: (x,y,z), color: (r,g,b), intensity: T, space: Camera \| World)], sky: (r,g,b), ground: (r,g,b))` |
//! | `color` | `Clay`, `Rgb(r, g, b)`, `Curvature()` (range fixed from the rest mesh) or `Curvature(range: (lo, hi))`, `Normals` |
//! | `material` | `(roughness: 0.45, specular: 0.04, back_face: 0.7)` |
//! | `image` | `(width: 640, height: 360, samples: 4, filter: Box \| Tent, background: (r,g,b,a), two_sided: true)` |
//! | `overlay` | `(centerline: false, sections: 0, width: 1.5)`: draw the deformed centerline / every n-th section loop |
//! | `outputs` | `(frame_meshes, morph, morph_normals, pc2, skeleton, images, exr, png, contact_sheet, self_intersections: true, usd: false, shape_space: false)`, `exr_compression: Rle` (`None`, `Rle`, `Zips`, `Zip`, `Piz`, all lossless), `png_compression: Fast` (`Fast`, `Balanced`, `Best`) (the audit refuses a frame whose faces newly cross, unless `allow_folding: true`; `shape_space` adds the shape-space panel to `report.html` for any target, always there for `Geodesic`, `Path` and `Morph`) |
//! | `unfold` | `(opening: T, slit: LeastCurvature \| Degrees(a))`: slit the straightened tube open and unroll it (below; off) |
//!
//! A track is a number or `Keys([(frame, value), …], Step | Linear | Smooth | EaseInOut)`
//! ([`track`]); `Some(…)` may be left out around optional values, and a
//! built-in's parameters are written directly (`Snake(seed: 2)`).
//!
//! ```
//! use tubemorph::scene::Scene;
//! let text = r#"Scene(
//!     mesh: Cuboid(rings: 60),
//!     frames: 24,
//!     target: Line(),
//!     twist: Keys([(1, 0.0), (24, 180.0)], EaseInOut),
//! )"#;
//! let scene = Scene::parse(text, std::path::Path::new("bar.ron")).unwrap();
//! assert_eq!(scene.name, "bar");
//! assert_eq!(scene.frame(24).twist_degrees, 180.0);
//!
//! let err = Scene::parse("Scene(mesh: Cuboid(), frames: 0, target: Line())", "bad.ron".as_ref());
//! assert!(err.unwrap_err().to_string().starts_with("bad.ron:1:"));
//! ```
//!
//! ## Unfolding
//!
//! `unfold: (opening: Keys([(18, 0.0), (36, 1.0)]), slit: LeastCurvature)`
//! opens the tube as in a virtual dissection of a colon ([`crate::unfold`]):
//!
//! - The slit is cut once, in the tube straightened onto `Line()` (no
//!   twist, stretch 1): along the longitudinal line that crosses the least
//!   mean curvature (`LeastCurvature`, the default), or at `Degrees(a)` in
//!   the first cross section's frame.
//! - `opening` is a track in [0, 1]. Where it is 0, the frame is deformed
//!   as the scene says. Where it is above 0, the frame is the straightened
//!   tube opened by that much; at 1 the wall lies on a half-cylinder of
//!   twice the tube's median radius.
//! - So the tube must be straight wherever `opening > 0`: the target is
//!   `Line()`, or a `Morph` whose `to` is `Line()` with `amount` 1 there
//!   (or whose `from` is `Line()` with `amount` 0), `twist` is 0 and
//!   `stretch` is 1 there. Anything else is an error that names the frame
//!   and points at the field.
//! - `camera: Auto(view: Unfold)` looks into the opened sheet: along the
//!   slit's view direction (from the straightened axis toward the line
//!   opposite the slit), the axis pointing right. It needs `unfold`.
//! - Every frame has the cut topology, so the frame meshes, the
//!   morph-target GLB and the PC2 share one vertex count: the input's
//!   vertices in their order, then duplicates of the vertices on the slit,
//!   which sit on their originals while `opening` is 0.
//!   `<scene>_index_map.json`, written beside the frames, says which
//!   output vertices copy which input vertex. Section overlays are not
//!   drawn on opened frames; `<scene>_skeleton.glb` keeps the input mesh.
//!
//! ```
//! use tubemorph::scene::Scene;
//! let ok = "Scene(mesh: Colon(rings: 60), frames: 10, target: Line(), unfold: (opening: Keys([(1, 0.0), (10, 1.0)])))";
//! assert!(Scene::parse(ok, "u.ron".as_ref()).unwrap().unfold.is_some());
//! let bent = "Scene(mesh: Colon(rings: 60), frames: 10, target: Arc(radius: 50.0), unfold: (opening: 1.0))";
//! let err = Scene::parse(bent, "u.ron".as_ref()).unwrap_err().to_string();
//! assert!(err.starts_with("u.ron:1:43: frame 1: unfold opens the tube there"), "{err}");
//! ```

pub mod builtin;
mod camera;
mod frame;
mod parse;
pub mod raw;
mod spans;
pub mod track;
mod validate;

use crate::curve::frames::Frame;
use crate::curve::target::{read_polyline_file_in, ResolvedTarget, TargetSpec};
use crate::curve::Target;
use crate::deform::{DeformError, Deformed, Rig, RigSettings};
use crate::mesh::{LoadedMesh, MeshError};
use crate::render::{self, Camera, ColorMode, LightRig, RenderSettings};
use crate::sandbox::Sandbox;
use crate::unfold::SlitChoice;
use builtin::Builtin;
use nalgebra::{Point3, Vector3};
use raw::{RawCamera, RawColor, RawImage, RawLights, RawOutputs, RawOverlay, RawScene, RawTarget};
use std::path::{Path, PathBuf};
use track::Track;

/// Errors in a scene file; each names the file, line and column.
///
/// ```
/// use tubemorph::scene::{Scene, SceneError};
/// let err = Scene::parse("Scene(mesh: Snake(), frames: 4, target: Arc(radius: -1.0))", "s.ron".as_ref()).unwrap_err();
/// assert!(matches!(err, SceneError::At { line: 1, .. }));
/// assert!(err.to_string().contains("expected a value > 0, got -1"), "{err}");
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    #[error("{path}:{line}:{column}: {message}")]
    At {
        path: std::path::PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: {message}")]
    File {
        path: std::path::PathBuf,
        message: String,
    },
}

/// Where the mesh comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshSource {
    /// A mesh file (resolved against the scene file's folder; it exists).
    File(PathBuf),
    Builtin(Builtin),
}

/// A scene's target: the target algebra of [`crate::curve::target`] with
/// keyframed tracks for parameters; [`Scene::frame`] evaluates it.
pub type SceneTarget = TargetSpec<Track>;

/// Colon unfolding of a scene (see the module docs, *Unfolding*).
#[derive(Clone, Debug, PartialEq)]
pub struct Unfold {
    /// Opening per frame, in [0, 1].
    pub opening: Track,
    /// Where the straightened tube is slit.
    pub slit: SlitChoice,
}

/// A validated scene. Paths are resolved; tracks are ready to evaluate.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Output folder name and file prefix.
    pub name: String,
    /// The scene file (for messages).
    pub path: PathBuf,
    pub mesh: MeshSource,
    pub rig: RigSettings,
    pub frames: usize,
    pub fps: f64,
    pub target: SceneTarget,
    /// Each `Polyline` file the target names (as written), read once.
    pub curve_files: Vec<(PathBuf, ResolvedTarget)>,
    /// Total twist in degrees, first to last cross section, linear in arc length.
    pub twist: Track,
    pub stretch: Track,
    pub allow_folding: bool,
    pub camera: RawCamera,
    pub lights: RawLights,
    pub color: RawColor,
    pub material: render::Material,
    pub image: RawImage,
    pub overlay: RawOverlay,
    pub outputs: RawOutputs,
    /// Slit open and unroll the straightened tube (`None`: no unfolding).
    pub unfold: Option<Unfold>,
    /// How the files the scene names are read (its folder tree, plus any
    /// folders allowed on the command line); records every file read.
    pub sandbox: Sandbox,
    /// Where fields sit in the scene text, for errors found while rendering.
    pub locations: SceneLocations,
}

/// `line:column` of a scene's fields, for errors found only when a frame is
/// evaluated (after parsing). `(0, 0)` for a field the text does not have.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SceneLocations {
    pub target: (usize, usize),
    pub camera: (usize, usize),
    pub twist: (usize, usize),
    pub stretch: (usize, usize),
    pub mesh: (usize, usize),
}

impl Scene {
    /// `file:line:column: frame k: message` for an error found at frame `k`
    /// about the field at `at` (one of [`Scene::locations`]).
    pub fn frame_error(&self, at: (usize, usize), frame: usize, message: &str) -> SceneError {
        let (line, column) = if at == (0, 0) { (1, 1) } else { at };
        SceneError::At {
            path: self.path.clone(),
            line,
            column,
            message: format!("frame {frame}: {message}"),
        }
    }
}

/// Every track of a scene evaluated at one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameParams {
    /// Frame number, from 1.
    pub frame: usize,
    /// The target with this frame's numbers (what the report shows; a
    /// `Path` as the `Geodesic` its `t` lies on).
    pub target: Target,
    /// Its sampler.
    pub resolved: ResolvedTarget,
    pub twist_degrees: f64,
    pub stretch: f64,
    /// The unfolding opening in [0, 1] (`None` when the scene does not unfold).
    pub opening: Option<f64>,
}

impl FrameParams {
    /// The target parameters as JSON, e.g. `{"Helix": {"radius": 2.0, "pitch": 3.0}}`.
    pub fn target_json(&self) -> serde_json::Value {
        serde_json::to_value(&self.target).unwrap_or(serde_json::Value::Null)
    }
}

impl Scene {
    /// Read and validate a scene file.
    ///
    /// # Errors
    /// [`SceneError::File`] if it cannot be read; [`SceneError::At`] for
    /// anything wrong inside it.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        Scene::load_in(path, &Sandbox::new())
    }

    /// [`Scene::load`] with the files the scene names resolved through
    /// `sandbox` (the scene's own folder tree and the folders it allows).
    /// The scene file itself must be a regular file of at most
    /// [`crate::limits::MAX_TEXT_FILE_BYTES`].
    ///
    /// # Errors
    /// As [`Scene::load`].
    pub fn load_in(path: &Path, sandbox: &Sandbox) -> Result<Scene, SceneError> {
        let text = sandbox
            .read_text(path, crate::limits::MAX_TEXT_FILE_BYTES)
            .map_err(|e| SceneError::File {
                path: path.to_path_buf(),
                message: match e {
                    crate::sandbox::ReadError::Io { error, .. } => error.to_string(),
                    crate::sandbox::ReadError::Refused { reason, .. } => reason,
                },
            })?;
        Scene::parse_in(&text, path, sandbox)
    }

    /// Parse and validate scene `text` read from `path` (relative files are
    /// resolved against `path`'s folder; the default name is its stem).
    ///
    /// # Errors
    /// [`SceneError::At`] with the position of the offending item.
    pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
        Scene::parse_in(text, path, &Sandbox::new())
    }
}

/// Where `tubemorph render` puts a scene's outputs by default: `out/<name>`.
pub fn default_out_dir(scene: &Scene) -> PathBuf {
    PathBuf::from("out").join(&scene.name)
}
