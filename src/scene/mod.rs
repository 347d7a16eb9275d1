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
//! | `outputs` | `(frame_meshes, morph, morph_normals, pc2, skeleton, images, exr, png, contact_sheet, self_intersections: true, usd: false, shape_space: false)` (the audit refuses a frame whose faces newly cross, unless `allow_folding: true`; `shape_space` adds the shape-space panel to `report.html` for any target, always there for `Geodesic`, `Path` and `Morph`) |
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
//! opens the tube as in a virtual dissection of a colon ([`crate::deform::unfold`]):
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
pub mod raw;
pub mod track;

use crate::curve::frames::{rotation_minimizing_frames, Frame};
use crate::curve::polyline;
use crate::curve::target::{read_polyline_file_in, ResolvedTarget};
use crate::curve::Target;
use crate::deform::unfold::SlitChoice;
use crate::deform::{DeformError, Deformed, Rig, RigSettings};
use crate::mesh::{LoadedMesh, MeshError};
use crate::render::{self, Camera, ColorMode, LightRig, RenderSettings};
use crate::sandbox::Sandbox;
use builtin::Builtin;
use nalgebra::{Point3, Rotation3, Unit, UnitQuaternion, Vector3};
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

/// One end of a target: a curve whose numeric parameters are tracks.
#[derive(Clone, Debug, PartialEq)]
pub enum TargetTrack {
    Line,
    Arc {
        radius: Track,
    },
    Helix {
        radius: Track,
        pitch: Track,
    },
    Sine {
        amplitude: Track,
        wavelength: Track,
    },
    /// A target without tracks (Spline, Polyline with its file read, Source).
    Fixed {
        target: Target,
        resolved: ResolvedTarget,
    },
}

impl TargetTrack {
    /// The target at `frame`, as written and ready to sample.
    pub fn at(&self, frame: f64) -> (Target, ResolvedTarget) {
        let target = match self {
            TargetTrack::Line => Target::Line(),
            TargetTrack::Arc { radius } => Target::Arc {
                radius: radius.value_at(frame),
            },
            TargetTrack::Helix { radius, pitch } => Target::Helix {
                radius: radius.value_at(frame),
                pitch: pitch.value_at(frame),
            },
            TargetTrack::Sine {
                amplitude,
                wavelength,
            } => Target::Sine {
                amplitude: amplitude.value_at(frame),
                wavelength: wavelength.value_at(frame),
            },
            TargetTrack::Fixed { target, resolved } => return (target.clone(), resolved.clone()),
        };
        (target.clone(), ResolvedTarget::Analytic(target))
    }
}

/// The scene's target curve.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneTarget {
    Plain(TargetTrack),
    /// Shape-space geodesics through `through` in turn; `t` from 0 to n − 1.
    Path {
        through: Vec<TargetTrack>,
        t: Track,
        method: crate::curve::target::GeodesicMethod,
        align: bool,
    },
    /// A length-preserving path from `from` (amount 0) to `to` (amount 1).
    Morph {
        from: TargetTrack,
        to: TargetTrack,
        amount: Track,
    },
}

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

/// The evaluated target of one frame.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameTarget {
    Plain(Target, ResolvedTarget),
    Morph {
        from: (Target, ResolvedTarget),
        to: (Target, ResolvedTarget),
        amount: f64,
    },
}

/// Every track of a scene evaluated at one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameParams {
    /// Frame number, from 1.
    pub frame: usize,
    pub target: FrameTarget,
    pub twist_degrees: f64,
    pub stretch: f64,
    /// The unfolding opening in [0, 1] (`None` when the scene does not unfold).
    pub opening: Option<f64>,
}

impl FrameParams {
    /// The target parameters as JSON, e.g. `{"Helix": {"radius": 2.0, "pitch": 3.0}}`.
    pub fn target_json(&self) -> serde_json::Value {
        let one = |t: &Target| serde_json::to_value(t).unwrap_or(serde_json::Value::Null);
        match &self.target {
            FrameTarget::Plain(t, _) => one(t),
            FrameTarget::Morph { from, to, amount } => serde_json::json!({
                "Morph": { "from": one(&from.0), "to": one(&to.0), "amount": amount }
            }),
        }
    }
}

/// 1-based line and column of byte `offset` in `text` (columns count characters).
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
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

    /// [`Scene::parse`] with the files it names resolved through `sandbox`.
    ///
    /// # Errors
    /// As [`Scene::parse`]; a file outside the sandbox is an error at its literal.
    pub fn parse_in(text: &str, path: &Path, sandbox: &Sandbox) -> Result<Scene, SceneError> {
        let at = |offset: usize, message: String| {
            let (line, column) = line_col(text, offset);
            SceneError::At {
                path: path.to_path_buf(),
                line,
                column,
                message,
            }
        };
        // Where a string literal sits in the text, for errors found after parsing.
        let literal = |s: &str, fallback: &str| {
            text.find(&format!("{s:?}"))
                .or_else(|| text.find(fallback))
                .unwrap_or(0)
        };
        let options = ron::Options::default().with_default_extension(
            ron::extensions::Extensions::IMPLICIT_SOME
                | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
        );
        let raw: RawScene = options.from_str(text).map_err(|e| SceneError::At {
            path: path.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: crate::util::text::excerpt(&e.code.to_string(), 200),
        })?;
        if let Some((offset, name)) = raw::check_call_names(text) {
            return Err(at(
                offset,
                format!("unknown name `{name}` (a track is a number or Keys([(frame, value), ...], Linear))"),
            ));
        }
        let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
        // A file the scene names: inside its folder tree (or an allowed folder).
        let resolve = |p: &str, what: &str, fallback: &str| {
            sandbox.resolve(&base, Path::new(p)).map_err(|e| {
                let message = match e {
                    crate::sandbox::ReadError::Io { path: looked, error }
                        if error.kind() == std::io::ErrorKind::NotFound =>
                    {
                        format!(
                            "{what} '{}' not found (looked for {}; paths are relative to the scene file)",
                            crate::util::text::excerpt(p, 80),
                            crate::util::text::printable(&looked.display().to_string())
                        )
                    }
                    crate::sandbox::ReadError::Io { error, .. } => format!(
                        "{what} '{}': {error}",
                        crate::util::text::excerpt(p, 80)
                    ),
                    crate::sandbox::ReadError::Refused { reason, .. } => format!(
                        "{what} '{}': {reason}",
                        crate::util::text::excerpt(p, 80)
                    ),
                };
                at(literal(p, fallback), message)
            })
        };

        let name = match &raw.name {
            Some(n) => n.clone(),
            None => {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                raw::check_scene_name(&stem)
                    .map_err(|e| at(0, format!("{e}; give the scene a name: (name: \"...\")")))?;
                stem
            }
        };

        let mesh = match &raw.mesh {
            raw::RawMesh::File(f) => MeshSource::File(resolve(f, "mesh file", "File(")?),
            raw::RawMesh::Snake(p) => MeshSource::Builtin(Builtin::Snake(p.clone())),
            raw::RawMesh::Colon(p) => MeshSource::Builtin(Builtin::Colon(p.clone())),
            raw::RawMesh::Cuboid(p) => MeshSource::Builtin(Builtin::Cuboid(p.clone())),
            raw::RawMesh::Hose(p) => MeshSource::Builtin(Builtin::Hose(p.clone())),
        };

        if let MeshSource::Builtin(b) = &mesh {
            b.check_size().map_err(|e| {
                at(
                    raw::find_identifier(text, "mesh", Some(1), true).unwrap_or(0),
                    e,
                )
            })?;
        }

        let sk = &raw.skeleton;
        let centerline = match &sk.centerline {
            Some(f) => {
                let p = resolve(f, "skeleton centerline", "centerline")?;
                Some(read_polyline_file_in(&p, sandbox).map_err(|e| {
                    at(
                        literal(f, "centerline"),
                        format!("skeleton centerline: {e}"),
                    )
                })?)
            }
            None => None,
        };
        let to_point = |p: (f64, f64, f64)| Point3::new(p.0, p.1, p.2);
        let rig = RigSettings {
            skeleton: crate::skeleton::SkeletonSettings {
                sections: sk.sections,
                ends: sk.ends.map(|(a, b)| [to_point(a), to_point(b)]),
                centerline,
                max_iterations: sk.max_iterations,
                weld_tolerance: sk.weld_tolerance,
            },
            epsilon_factor: sk.epsilon_factor,
            ..RigSettings::default()
        };

        let plain = |t: &RawTarget| -> Result<TargetTrack, SceneError> {
            Ok(match t {
                RawTarget::Line() => TargetTrack::Line,
                RawTarget::Arc { radius } => TargetTrack::Arc {
                    radius: radius.clone(),
                },
                RawTarget::Helix { radius, pitch } => TargetTrack::Helix {
                    radius: radius.clone(),
                    pitch: pitch.clone(),
                },
                RawTarget::Sine {
                    amplitude,
                    wavelength,
                } => TargetTrack::Sine {
                    amplitude: amplitude.clone(),
                    wavelength: wavelength.clone(),
                },
                RawTarget::Spline { points } => {
                    let target = Target::Spline {
                        points: points.clone(),
                    };
                    let resolved = target
                        .load_files_in(&base, sandbox)
                        .map_err(|e| at(literal("Spline", "Spline"), e))?;
                    TargetTrack::Fixed { target, resolved }
                }
                RawTarget::Polyline { file } => {
                    let target = Target::Polyline {
                        file: PathBuf::from(file),
                    };
                    let resolved = target.load_files_in(&base, sandbox).map_err(|e| {
                        at(literal(file, "Polyline"), format!("target polyline: {e}"))
                    })?;
                    TargetTrack::Fixed { target, resolved }
                }
                RawTarget::Source => TargetTrack::Fixed {
                    target: Target::Source,
                    resolved: ResolvedTarget::Source,
                },
                RawTarget::Morph { .. } | RawTarget::Geodesic { .. } | RawTarget::Path { .. } => {
                    unreachable!("nested Morph, Geodesic or Path is rejected while parsing")
                }
            })
        };
        let target = match &raw.target {
            RawTarget::Morph { from, to, amount } => SceneTarget::Morph {
                from: plain(from)?,
                to: plain(to)?,
                amount: amount.clone(),
            },
            RawTarget::Geodesic {
                from,
                to,
                t,
                method,
                align,
            } => SceneTarget::Path {
                through: vec![plain(from)?, plain(to)?],
                t: t.clone(),
                method: *method,
                align: *align,
            },
            RawTarget::Path {
                through,
                t,
                method,
                align,
            } => {
                let n = through.len() as f64 - 1.0;
                let (lo, hi) = t.range();
                if lo < 0.0 || hi > n {
                    return Err(at(
                        raw::find_identifier(text, "Path", None, false).unwrap_or(0),
                        format!(
                            "Path t must stay in [0, {n}] (0 is the first target, {n} the last)"
                        ),
                    ));
                }
                SceneTarget::Path {
                    through: through.iter().map(&plain).collect::<Result<_, _>>()?,
                    t: t.clone(),
                    method: *method,
                    align: *align,
                }
            }
            other => SceneTarget::Plain(plain(other)?),
        };
        let unfold = match &raw.unfold {
            Some(u) => {
                let field = |name: &str| raw::find_identifier(text, name, Some(1), true);
                check_straight_when_open(&raw, &target, &u.opening).map_err(
                    |(name, message)| {
                        at(
                            field(name).or_else(|| field("unfold")).unwrap_or(0),
                            message,
                        )
                    },
                )?;
                Some(Unfold {
                    opening: u.opening.clone(),
                    slit: match u.slit {
                        raw::RawSlit::LeastCurvature => SlitChoice::LeastCurvature,
                        raw::RawSlit::Degrees(d) => SlitChoice::Degrees(d),
                    },
                })
            }
            None => None,
        };
        if unfold.is_none() {
            if let RawCamera::Auto(a) = &raw.camera {
                if a.view == raw::RawView::Unfold {
                    return Err(at(
                        raw::find_identifier(text, "Unfold", None, false).unwrap_or(0),
                        "view: Unfold looks into the opened tube of an unfolding scene; add unfold: (opening: …) or choose another view".into(),
                    ));
                }
            }
        }

        let m = &raw.material;
        let material = render::Material {
            roughness: m.roughness,
            specular: m.specular,
            back_face: m.back_face,
        };
        let field_at = |name: &str| {
            raw::find_identifier(text, name, Some(1), true).map_or((0, 0), |o| line_col(text, o))
        };
        let locations = SceneLocations {
            target: field_at("target"),
            camera: field_at("camera"),
            twist: field_at("twist"),
            stretch: field_at("stretch"),
            mesh: field_at("mesh"),
        };
        let scene = Scene {
            name,
            path: path.to_path_buf(),
            mesh,
            rig,
            frames: raw.frames,
            fps: raw.fps,
            target,
            twist: raw.twist,
            stretch: raw.stretch,
            allow_folding: raw.allow_folding,
            camera: raw.camera,
            lights: raw.lights,
            color: raw.color,
            material,
            image: raw.image,
            overlay: raw.overlay,
            outputs: raw.outputs,
            unfold,
            sandbox: sandbox.clone(),
            locations,
        };
        scene.check_frames().map_err(|(field, message)| {
            let (line, column) = field;
            SceneError::At {
                path: path.to_path_buf(),
                line,
                column,
                message,
            }
        })?;
        scene.render_settings(None).validate().map_err(|e| {
            at(
                text.find("image")
                    .or_else(|| text.find("material"))
                    .unwrap_or(0),
                e.to_string(),
            )
        })?;
        Ok(scene)
    }

    /// Checks of every frame that need no mesh: the stretch stays in
    /// [`crate::limits::STRETCH_RANGE`], the twist within
    /// [`crate::limits::MAX_TWIST_DEGREES`], and a `LookAt` camera can form
    /// an image (eye off its target, up not along the view). Errors carry
    /// the field's `(line, column)`.
    fn check_frames(&self) -> Result<(), ((usize, usize), String)> {
        let loc = |at: (usize, usize)| if at == (0, 0) { (1, 1) } else { at };
        for k in 1..=self.frames {
            let f = k as f64;
            let stretch = self.stretch.value_at(f);
            crate::limits::check_stretch(stretch)
                .map_err(|e| (loc(self.locations.stretch), format!("frame {k}: {e}")))?;
            let twist = self.twist.value_at(f);
            if !(twist.is_finite() && twist.abs() <= crate::limits::MAX_TWIST_DEGREES) {
                return Err((
                    loc(self.locations.twist),
                    format!(
                        "frame {k}: twist must be finite and within ±{} degrees, got {}",
                        crate::limits::num(crate::limits::MAX_TWIST_DEGREES),
                        crate::limits::num(twist)
                    ),
                ));
            }
            let ends: Vec<&TargetTrack> = match &self.target {
                SceneTarget::Plain(t) => vec![t],
                SceneTarget::Morph { from, to, .. } => vec![from, to],
                SceneTarget::Path { through, .. } => through.iter().collect(),
            };
            for t in ends {
                // A fixed target (spline, polyline, source) is the same every frame.
                if matches!(t, TargetTrack::Fixed { .. }) && k > 1 {
                    continue;
                }
                t.at(f)
                    .0
                    .validate()
                    .map_err(|e| (loc(self.locations.target), format!("frame {k}: {e}")))?;
            }
            if let RawCamera::LookAt(_) = &self.camera {
                self.camera(k, &[], None)
                    .camera_from_world()
                    .map_err(|e| (loc(self.locations.camera), format!("frame {k}: {e}")))?;
            }
        }
        Ok(())
    }

    /// Load or generate the mesh.
    ///
    /// # Errors
    /// The loader's error for a mesh file.
    pub fn load_mesh(&self) -> Result<LoadedMesh, MeshError> {
        match &self.mesh {
            MeshSource::File(p) => crate::mesh::load_mesh_in(p, &self.sandbox),
            MeshSource::Builtin(b) => Ok(LoadedMesh {
                mesh: b.mesh(),
                path: PathBuf::from(format!("<built-in {}>", b.describe())),
                welded_from: None,
                notes: Vec::new(),
                attributes: Default::default(),
            }),
        }
    }

    /// Every track evaluated at `frame` (1-based).
    pub fn frame(&self, frame: usize) -> FrameParams {
        let f = frame as f64;
        let target = match &self.target {
            SceneTarget::Plain(t) => {
                let (a, b) = t.at(f);
                FrameTarget::Plain(a, b)
            }
            SceneTarget::Morph { from, to, amount } => FrameTarget::Morph {
                from: from.at(f),
                to: to.at(f),
                amount: amount.value_at(f),
            },
            SceneTarget::Path {
                through,
                t,
                method,
                align,
            } => {
                let n = through.len() - 1;
                let tv = t.value_at(f).clamp(0.0, n as f64);
                let k = (tv.floor() as usize).min(n - 1);
                let (from, to) = (through[k].at(f), through[k + 1].at(f));
                let target = Target::Geodesic {
                    from: Box::new(from.0),
                    to: Box::new(to.0),
                    t: tv - k as f64,
                    method: *method,
                    align: *align,
                };
                let resolved = ResolvedTarget::Geodesic {
                    from: Box::new(from.1),
                    to: Box::new(to.1),
                    t: tv - k as f64,
                    method: *method,
                    align: *align,
                };
                FrameTarget::Plain(target, resolved)
            }
        };
        FrameParams {
            frame,
            target,
            twist_degrees: self.twist.value_at(f),
            stretch: self.stretch.value_at(f),
            opening: self.unfold.as_ref().map(|u| u.opening.value_at(f)),
        }
    }

    /// The deformed centerline and frames of one frame (no vertex mapping: cheap).
    ///
    /// # Errors
    /// [`DeformError::Target`] for a target that cannot be sampled.
    pub fn target_skeleton(
        &self,
        rig: &Rig,
        params: &FrameParams,
    ) -> Result<(Vec<Point3<f64>>, Vec<Frame>), DeformError> {
        let twist_rad = params.twist_degrees.to_radians();
        let twist = move |a: f64| twist_rad * a;
        let stretch = params.stretch;
        match &params.target {
            FrameTarget::Plain(_, resolved) => rig.target_skeleton(resolved, &twist, stretch),
            FrameTarget::Morph { from, to, amount } => {
                if *amount <= 0.0 {
                    return rig.target_skeleton(&from.1, &twist, stretch);
                }
                if *amount >= 1.0 {
                    return rig.target_skeleton(&to.1, &twist, stretch);
                }
                let none = |_: f64| 0.0;
                let (a, _) = rig.target_skeleton(&from.1, &none, stretch)?;
                let (b, _) = rig.target_skeleton(&to.1, &none, stretch)?;
                let points = morph_curves(&a, &b, *amount, rig.skeleton.frames[0].u);
                let tangents = polyline::tangents(&points);
                let n = points.len();
                let frames =
                    rotation_minimizing_frames(&points, &tangents, rig.skeleton.frames[0].u)
                        .into_iter()
                        .enumerate()
                        .map(|(i, f)| {
                            let angle = twist(i as f64 / (n - 1).max(1) as f64);
                            if angle == 0.0 {
                                f
                            } else {
                                f.twisted(angle)
                            }
                        })
                        .collect();
                Ok((points, frames))
            }
        }
    }

    /// Deform the rig's mesh for one frame: new positions, the target
    /// skeleton and the fold check.
    ///
    /// # Errors
    /// [`DeformError::Target`] for a target that cannot be sampled.
    pub fn deform(&self, rig: &Rig, params: &FrameParams) -> Result<Deformed, DeformError> {
        if let FrameTarget::Plain(_, resolved) = &params.target {
            let twist_rad = params.twist_degrees.to_radians();
            return rig.deform(resolved, &|a| twist_rad * a, params.stretch);
        }
        let (centerline, frames) = self.target_skeleton(rig, params)?;
        Ok(rig.deform_onto(centerline, frames, false))
    }

    /// Render settings of the scene (lights, colour, image size, overlay
    /// style) at frame 1; `rest_curvature` is the fixed colour range used by
    /// `Curvature()` without an explicit range.
    pub fn render_settings(&self, rest_curvature: Option<(f32, f32)>) -> RenderSettings {
        self.render_settings_at(1, rest_curvature)
    }

    /// Render settings at `frame` (light intensities may be keyed).
    pub fn render_settings_at(
        &self,
        frame: usize,
        rest_curvature: Option<(f32, f32)>,
    ) -> RenderSettings {
        let f = frame as f64;
        let img = &self.image;
        let lights = match &self.lights {
            RawLights::KeyFillRim => LightRig::key_fill_rim(),
            RawLights::Ambient(level) => LightRig::ambient_only(*level as f32),
            RawLights::Custom(c) => LightRig {
                lights: c
                    .lights
                    .iter()
                    .map(|l| render::Light {
                        direction: Vector3::new(l.direction.0, l.direction.1, l.direction.2),
                        color: [l.color.0, l.color.1, l.color.2],
                        intensity: l.intensity.value_at(f) as f32,
                        space: match l.space {
                            raw::RawLightSpace::Camera => render::LightSpace::Camera,
                            raw::RawLightSpace::World => render::LightSpace::World,
                        },
                    })
                    .collect(),
                ambient: render::HemisphereAmbient {
                    sky: [c.sky.0, c.sky.1, c.sky.2],
                    ground: [c.ground.0, c.ground.1, c.ground.2],
                    up: Vector3::y(),
                    space: render::LightSpace::Camera,
                },
            },
        };
        let color_mode = match &self.color {
            RawColor::Clay => ColorMode::Base(render::CLAY),
            RawColor::Rgb(r, g, b) => ColorMode::Base([*r, *g, *b]),
            RawColor::Curvature(c) => ColorMode::MeanCurvature {
                range: c.range.or(rest_curvature),
            },
            RawColor::Normals => ColorMode::Normals,
        };
        RenderSettings {
            width: img.width,
            height: img.height,
            samples: img.samples,
            filter: match img.filter {
                raw::RawFilter::Box => render::Filter::Box,
                raw::RawFilter::Tent => render::Filter::Tent,
            },
            background: [
                img.background.0,
                img.background.1,
                img.background.2,
                img.background.3,
            ],
            color_mode,
            lights,
            material: self.material,
            two_sided: img.two_sided,
            overlay: render::OverlayStyle {
                width_px: self.overlay.width,
                ..render::OverlayStyle::default()
            },
        }
    }

    /// The camera of `frame`. An automatic camera frames `spheres` (centre,
    /// radius: bounding spheres of the surface, of the whole sequence or of
    /// this frame as the scene's `framing` says; the caller passes the right
    /// ones) as tightly as its view allows: the box is taken in the view's
    /// own axes, so a diagonal tube fills the frame.
    ///
    /// `derived` is the `(view direction, up)` of a view that depends on the
    /// render: for [`raw::RawView::Plane`] from [`plane_view`] over the
    /// sequence's centerlines, for [`raw::RawView::Unfold`] the slit's
    /// [`view_direction`](crate::deform::unfold::Slit::view_direction) and
    /// [`across_direction`](crate::deform::unfold::Slit::across_direction)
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

    /// True when the camera frames each frame's own bounds instead of the sequence's.
    pub fn frames_each_frame(&self) -> bool {
        matches!(&self.camera, RawCamera::Auto(a) if a.framing == raw::Framing::Frame)
    }

    /// Whether a full render writes the shape-space panel: a `Geodesic`,
    /// `Path` or `Morph` target, or `outputs: (shape_space: true)`.
    pub fn wants_shape_space(&self) -> bool {
        self.outputs.shape_space
            || match &self.target {
                // A `Geodesic` is a `Path` through its two ends.
                SceneTarget::Path { .. } | SceneTarget::Morph { .. } => true,
                SceneTarget::Plain(_) => false,
            }
    }

    /// The `Path` (or `Geodesic`) target's `t` at `frame` (0 at the first
    /// target, n − 1 at the last), `None` for other targets.
    pub fn path_t(&self, frame: usize) -> Option<f64> {
        match &self.target {
            SceneTarget::Path { through, t, .. } => Some(
                t.value_at(frame as f64)
                    .clamp(0.0, (through.len() - 1) as f64),
            ),
            _ => None,
        }
    }

    /// The frames (within `1..=frames`, increasing) where any track of the
    /// scene (target parameters, `Path` t, `Morph` amount, twist, stretch,
    /// opening, camera) has a key: the keyframes the report labels.
    pub fn keyframes(&self) -> Vec<usize> {
        let mut tracks: Vec<&Track> = vec![&self.twist, &self.stretch];
        fn of(t: &TargetTrack) -> Vec<&Track> {
            match t {
                TargetTrack::Arc { radius } => vec![radius],
                TargetTrack::Helix { radius, pitch } => vec![radius, pitch],
                TargetTrack::Sine {
                    amplitude,
                    wavelength,
                } => vec![amplitude, wavelength],
                TargetTrack::Line | TargetTrack::Fixed { .. } => Vec::new(),
            }
        }
        match &self.target {
            SceneTarget::Plain(t) => tracks.extend(of(t)),
            SceneTarget::Path { through, t, .. } => {
                tracks.push(t);
                tracks.extend(through.iter().flat_map(of));
            }
            SceneTarget::Morph { from, to, amount } => {
                tracks.push(amount);
                tracks.extend(of(from));
                tracks.extend(of(to));
            }
        }
        if let Some(u) = &self.unfold {
            tracks.push(&u.opening);
        }
        if let RawCamera::Auto(a) = &self.camera {
            tracks.extend([&a.orbit, &a.elevation, &a.roll, &a.fov, &a.margin]);
        }
        let mut frames: Vec<usize> = tracks
            .iter()
            .filter(|t| !t.is_constant())
            .flat_map(|t| t.key_list().iter().map(|k| k.0))
            .filter(|f| f.is_finite() && *f >= 1.0 && *f <= self.frames as f64)
            .map(|f| f.round() as usize)
            .collect();
        frames.sort_unstable();
        frames.dedup();
        frames
    }
}

/// Frames where `opening > 0` must show the tube straightened onto `Line()`
/// with no twist and stretch 1 (the tube the slit was cut in). `Err((field, message))`.
fn check_straight_when_open(
    raw: &RawScene,
    target: &SceneTarget,
    opening: &Track,
) -> Result<(), (&'static str, String)> {
    const TOL: f64 = 1e-9;
    for k in 1..=raw.frames {
        let f = k as f64;
        let o = opening.value_at(f);
        if o <= 0.0 {
            continue;
        }
        let why = |what: String| {
            format!(
                "frame {k}: unfold opens the tube there (opening {o}), so it must be straight: {what}"
            )
        };
        match target {
            SceneTarget::Plain(TargetTrack::Line) => {}
            SceneTarget::Plain(_) => {
                return Err((
                    "target",
                    why("the target must be Line(), or a Morph(…, to: Line(), amount: …) that reaches 1 where opening > 0".into()),
                ))
            }
            SceneTarget::Path { .. } => {
                return Err((
                    "target",
                    why("a Geodesic or Path target is not straight; use Line() or a Morph(…, to: Line(), …) where the tube opens".into()),
                ))
            }
            SceneTarget::Morph { from, to, amount } => {
                let a = amount.value_at(f);
                let to_line = *to == TargetTrack::Line && a >= 1.0 - TOL;
                let from_line = *from == TargetTrack::Line && a <= TOL;
                if !(to_line || from_line) {
                    let what = if *to == TargetTrack::Line {
                        format!("the Morph amount is {a}, not 1")
                    } else if *from == TargetTrack::Line {
                        format!("the Morph amount is {a}, not 0 (its from is Line())")
                    } else {
                        "neither end of the Morph is Line()".into()
                    };
                    return Err(("target", why(what)));
                }
            }
        }
        let twist = raw.twist.value_at(f);
        if twist.abs() > TOL {
            return Err(("twist", why(format!("twist is {twist}°, not 0"))));
        }
        let stretch = raw.stretch.value_at(f);
        if (stretch - 1.0).abs() > TOL {
            return Err(("stretch", why(format!("stretch is {stretch}, not 1"))));
        }
    }
    Ok(())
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

/// The curve part way from `a` to `b` (same start, same start tangent, same
/// number of points) in the space of curve shapes: both curves are written
/// as their rotation minimizing frames' turning from point to point (the
/// discrete Bishop curvatures, Bishop 1975, "There is more than one way to
/// frame a curve") and segment lengths; those are blended by `w` and
/// integrated again from the common start frame (`u0` its normal).
/// Curvature never exceeds the larger of the two ends', arc length
/// interpolates linearly, and `w = 0` / `w = 1` give `a` / `b` up to rounding.
///
/// # Panics
/// If `a` and `b` differ in length (a caller bug).
#[track_caller]
pub fn morph_curves(
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    w: f64,
    u0: Vector3<f64>,
) -> Vec<Point3<f64>> {
    assert_eq!(a.len(), b.len(), "morph ends differ in point count");
    let n = a.len();
    if n < 2 {
        return a.to_vec();
    }
    let frames = |p: &[Point3<f64>]| -> Vec<UnitQuaternion<f64>> {
        rotation_minimizing_frames(p, &polyline::tangents(p), u0)
            .iter()
            .map(|f| {
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(f.matrix()))
            })
            .collect()
    };
    let (fa, fb) = (frames(a), frames(b));
    let mut out = Vec::with_capacity(n);
    out.push(a[0]);
    // The start frames agree up to the tangent estimate at the first point; blend them too.
    let mut f = fa[0].try_slerp(&fb[0], w, 1e-12).unwrap_or(fa[0]);
    for i in 0..n - 1 {
        // Turning of the frame and direction of the segment, in the local frame.
        let turn_a = (fa[i].inverse() * fa[i + 1]).scaled_axis();
        let turn_b = (fb[i].inverse() * fb[i + 1]).scaled_axis();
        let (da, db) = (a[i + 1] - a[i], b[i + 1] - b[i]);
        let (la, lb) = (da.norm(), db.norm());
        let local_a = fa[i].inverse() * da;
        let local_b = fb[i].inverse() * db;
        let local = match (
            Unit::try_new(local_a, 1e-300),
            Unit::try_new(local_b, 1e-300),
        ) {
            (Some(ua), Some(ub)) => ua.try_slerp(&ub, w, 1e-9).map_or_else(
                || (local_a / la).lerp(&(local_b / lb), w),
                |u| u.into_inner(),
            ),
            (Some(u), None) | (None, Some(u)) => u.into_inner(),
            (None, None) => Vector3::x(),
        };
        let p = out[i] + f * local * (la + (lb - la) * w);
        out.push(p);
        f *= UnitQuaternion::from_scaled_axis(turn_a.lerp(&turn_b, w));
    }
    out
}

/// Where `tubemorph render` puts a scene's outputs by default: `out/<name>`.
pub fn default_out_dir(scene: &Scene) -> PathBuf {
    PathBuf::from("out").join(&scene.name)
}
