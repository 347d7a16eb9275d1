//! A scene as written: plain serde records read from RON, every struct with
//! `deny_unknown_fields`. Value checks that need no other field (a positive
//! radius, increasing key frames, at least two spline points) run while
//! parsing, so RON reports their line and column; [`super::Scene`] then
//! resolves files and builds the validated scene.
//!
//! RON is read with the `implicit_some` and `unwrap_variant_newtypes`
//! extensions: `sections: 200` instead of `Some(200)`, `Snake(seed: 2)`
//! instead of `Snake((seed: 2))`.

use super::track::Track;
use crate::mesh::builtin::{Colon, Cuboid, Hose, Snake};
use serde::de::{Deserialize, Deserializer, Error as _};

type Vec3 = (f64, f64, f64);

/// The whole scene file: `Scene(mesh: …, frames: …, target: …, …)`.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, rename = "Scene")]
pub struct RawScene {
    /// Output name (folder and file prefix); default: the scene file's stem.
    #[serde(default, deserialize_with = "scene_name")]
    pub name: Option<String>,
    pub mesh: RawMesh,
    #[serde(default)]
    pub skeleton: RawSkeleton,
    /// Number of frames, numbered from 1.
    #[serde(deserialize_with = "frame_count")]
    pub frames: usize,
    #[serde(default = "default_fps", deserialize_with = "positive_f64")]
    pub fps: f64,
    pub target: RawTarget,
    /// Total twist in degrees from the first to the last cross section, linear in arc length.
    #[serde(default = "zero")]
    pub twist: Track,
    /// Target length as a multiple of the source centerline length.
    #[serde(default = "one", deserialize_with = "positive_track")]
    pub stretch: Track,
    /// Write frames that violate the relative curvature condition instead of refusing them.
    #[serde(default)]
    pub allow_folding: bool,
    #[serde(default)]
    pub camera: RawCamera,
    #[serde(default)]
    pub lights: RawLights,
    #[serde(default)]
    pub color: RawColor,
    #[serde(default)]
    pub material: RawMaterial,
    #[serde(default)]
    pub image: RawImage,
    #[serde(default)]
    pub overlay: RawOverlay,
    #[serde(default)]
    pub outputs: RawOutputs,
    /// Slit the straightened tube open and unroll it toward a half-cylinder.
    #[serde(default)]
    pub unfold: Option<RawUnfold>,
}

/// `unfold: (opening: T, slit: LeastCurvature | Degrees(a))`: colon
/// unfolding (see [`crate::unfold`]). `opening` 0 is the tube as the
/// frame deforms it, 1 the half-cylinder.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawUnfold {
    #[serde(deserialize_with = "unit_interval_track")]
    pub opening: Track,
    #[serde(default)]
    pub slit: RawSlit,
}

/// Where the tube is slit (see [`crate::unfold::SlitChoice`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawSlit {
    /// The longitudinal line that crosses the least excess mean curvature.
    #[default]
    LeastCurvature,
    /// This angle in degrees, in the first cross section's frame (from u toward v).
    Degrees(#[serde(deserialize_with = "finite_f64")] f64),
}

/// The mesh: a file (relative to the scene file) or a built-in tube.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawMesh {
    File(String),
    Snake(#[serde(with = "SnakeDef")] Snake),
    Colon(#[serde(with = "ColonDef")] Colon),
    Cuboid(#[serde(with = "CuboidDef")] Cuboid),
    Hose(#[serde(with = "HoseDef")] Hose),
}

// ---- the built-in meshes' parameters as a scene writes them ----
//
// Mirrors of `crate::mesh::builtin`'s parameter structs (serde's remote
// derive): the field names, the mesh's own defaults for what is left out,
// and the checks below on each value.

#[derive(serde::Deserialize, serde::Serialize)]
#[serde(
    remote = "Snake",
    rename = "Snake",
    deny_unknown_fields,
    default = "Snake::default"
)]
pub(crate) struct SnakeDef {
    #[serde(deserialize_with = "positive_f64")]
    pub length: f64,
    #[serde(deserialize_with = "positive_f64")]
    pub radius: f64,
    #[serde(deserialize_with = "unit_fraction")]
    pub wave: f64,
    #[serde(deserialize_with = "at_least_3")]
    pub around: usize,
    #[serde(deserialize_with = "at_least_3")]
    pub rings: usize,
    pub seed: u64,
}

#[derive(serde::Deserialize, serde::Serialize)]
#[serde(
    remote = "Colon",
    rename = "Colon",
    deny_unknown_fields,
    default = "Colon::default"
)]
pub(crate) struct ColonDef {
    #[serde(deserialize_with = "positive_f64")]
    pub length: f64,
    #[serde(deserialize_with = "positive_f64")]
    pub radius: f64,
    pub haustra: usize,
    #[serde(deserialize_with = "unit_fraction")]
    pub fold_depth: f64,
    #[serde(deserialize_with = "at_least_3")]
    pub around: usize,
    #[serde(deserialize_with = "at_least_3")]
    pub rings: usize,
    pub capped: bool,
    pub seed: u64,
}

#[derive(serde::Deserialize, serde::Serialize)]
#[serde(
    remote = "Cuboid",
    rename = "Cuboid",
    deny_unknown_fields,
    default = "Cuboid::default"
)]
pub(crate) struct CuboidDef {
    #[serde(deserialize_with = "positive_f64")]
    pub length: f64,
    #[serde(deserialize_with = "positive_f64")]
    pub width: f64,
    #[serde(deserialize_with = "positive_f64")]
    pub height: f64,
    #[serde(deserialize_with = "at_least_3")]
    pub around: usize,
    #[serde(deserialize_with = "at_least_3")]
    pub rings: usize,
}

#[derive(serde::Deserialize, serde::Serialize)]
#[serde(
    remote = "Hose",
    rename = "Hose",
    deny_unknown_fields,
    default = "Hose::default"
)]
pub(crate) struct HoseDef {
    #[serde(deserialize_with = "positive_f64")]
    pub length: f64,
    #[serde(deserialize_with = "positive_f64")]
    pub radius: f64,
    pub ribs: usize,
    #[serde(deserialize_with = "unit_fraction")]
    pub rib_depth: f64,
    pub bend: f64,
    #[serde(deserialize_with = "at_least_3")]
    pub around: usize,
    #[serde(deserialize_with = "at_least_3")]
    pub rings: usize,
    pub capped: bool,
}

/// Skeleton settings (see [`crate::skeleton::SkeletonSettings`]).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawSkeleton {
    #[serde(deserialize_with = "opt_at_least_3")]
    pub sections: Option<usize>,
    pub ends: Option<(Vec3, Vec3)>,
    /// A centerline polyline file, relative to the scene file.
    pub centerline: Option<String>,
    #[serde(deserialize_with = "opt_iterations")]
    pub max_iterations: Option<usize>,
    /// ε as a multiple of the section spacing (paper: 0.1).
    #[serde(deserialize_with = "positive_f64")]
    pub epsilon_factor: f64,
    /// Weld vertices closer than this fraction of the bounding-box diagonal
    /// ([`crate::mesh::weld`]; default 1e-12).
    #[serde(deserialize_with = "opt_weld_tolerance")]
    pub weld_tolerance: Option<f64>,
}

impl Default for RawSkeleton {
    fn default() -> Self {
        RawSkeleton {
            sections: None,
            ends: None,
            centerline: None,
            max_iterations: None,
            epsilon_factor: 0.1,
            weld_tolerance: None,
        }
    }
}

/// The target curve, its numeric parameters tracks (see [`crate::curve::Target`]).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawTarget {
    Line(),
    Arc {
        #[serde(deserialize_with = "positive_track")]
        radius: Track,
    },
    Helix {
        #[serde(deserialize_with = "positive_track")]
        radius: Track,
        pitch: Track,
    },
    Sine {
        amplitude: Track,
        #[serde(deserialize_with = "positive_track")]
        wavelength: Track,
    },
    Spline {
        #[serde(deserialize_with = "spline_points")]
        points: Vec<Vec3>,
    },
    Polyline {
        file: String,
    },
    Source,
    /// A shape-space path from one target to another: unit tangents are
    /// interpolated by slerp at each arc length, so every in-between curve
    /// keeps the length. `amount` 0 is `from`, 1 is `to`.
    Morph {
        #[serde(deserialize_with = "basic_target")]
        from: Box<RawTarget>,
        #[serde(deserialize_with = "basic_target")]
        to: Box<RawTarget>,
        #[serde(deserialize_with = "unit_interval_track")]
        amount: Track,
    },
    /// A point on the shape-space geodesic from `from` (t = 0) to `to`
    /// (t = 1), see [`crate::curve::geodesic`].
    Geodesic {
        #[serde(deserialize_with = "basic_target")]
        from: Box<RawTarget>,
        #[serde(deserialize_with = "basic_target")]
        to: Box<RawTarget>,
        #[serde(deserialize_with = "unit_interval_track")]
        t: Track,
        #[serde(default)]
        method: crate::curve::target::GeodesicMethod,
        #[serde(default = "yes")]
        align: bool,
    },
    /// Geodesics through several targets in turn: `t` runs from 0 (the
    /// first) to n − 1 (the last), e.g. `Path(through: [Source, Line(), Sine(..)], t: ..)`.
    Path {
        #[serde(deserialize_with = "basic_targets")]
        through: Vec<RawTarget>,
        t: Track,
        #[serde(default)]
        method: crate::curve::target::GeodesicMethod,
        #[serde(default = "yes")]
        align: bool,
    },
}

fn yes() -> bool {
    true
}

/// The camera.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawCamera {
    /// Frame the tube automatically from a view direction.
    Auto(AutoCamera),
    /// An explicit perspective camera.
    LookAt(LookAtCamera),
}

impl Default for RawCamera {
    fn default() -> Self {
        RawCamera::Auto(AutoCamera::default())
    }
}

/// `Auto(view: Iso, orbit: 0.0, elevation: 0.0, roll: 0.0, fov: 35.0, margin: 0.08, framing: Sequence)`.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AutoCamera {
    pub view: RawView,
    /// Up direction (default: the view's own).
    pub up: Option<Vec3>,
    /// Degrees the view direction turns about `up` (a turntable when keyed).
    pub orbit: Track,
    /// Degrees the view direction tilts down towards the subject from above.
    pub elevation: Track,
    /// Degrees the camera rolls about its view direction (counter-clockwise on screen).
    pub roll: Track,
    /// Vertical field of view in degrees.
    #[serde(deserialize_with = "fov_track")]
    pub fov: Track,
    /// Empty border, as a fraction of the half frame, in [0, 1).
    #[serde(deserialize_with = "unit_fraction_track")]
    pub margin: Track,
    pub framing: Framing,
}

impl Default for AutoCamera {
    fn default() -> Self {
        AutoCamera {
            view: RawView::Iso,
            up: None,
            orbit: Track::constant(0.0),
            elevation: Track::constant(0.0),
            roll: Track::constant(0.0),
            fov: Track::constant(35.0),
            margin: Track::constant(0.08),
            framing: Framing::Sequence,
        }
    }
}

/// What an automatic camera frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Framing {
    /// The bounds of the whole sequence: the camera holds still (unless orbit or fov are keyed).
    Sequence,
    /// Each frame's own bounds.
    Frame,
}

/// A named view direction, or the direction the camera looks along.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawView {
    Front,
    Back,
    Left,
    Right,
    Top,
    Bottom,
    Iso,
    /// Face the best-fit plane of the deformed centerlines over the whole
    /// sequence, their long axis across the frame (a planar target seen flat).
    Plane,
    Direction(f64, f64, f64),
    /// Look into the opened sheet of an unfolding scene: along the slit's
    /// view direction (from the straightened axis toward the line opposite
    /// the slit), the axis pointing right. Needs `unfold`.
    Unfold,
}

/// `LookAt(eye: (x, y, z), target: (x, y, z), up: (0, 1, 0), fov: 35.0)`; each coordinate a track.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LookAtCamera {
    pub eye: (Track, Track, Track),
    pub target: (Track, Track, Track),
    #[serde(default = "y_up")]
    pub up: Vec3,
    #[serde(default = "default_fov", deserialize_with = "fov_track")]
    pub fov: Track,
}

/// The lights.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawLights {
    /// Key, fill and rim lights that follow the camera, plus a soft ambient.
    #[default]
    KeyFillRim,
    /// A uniform ambient of the given level only.
    Ambient(#[serde(deserialize_with = "non_negative_f64")] f64),
    Custom(CustomLights),
}

/// `Custom(lights: [(direction: (…), intensity: 1.0), …], sky: (…), ground: (…))`.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CustomLights {
    pub lights: Vec<RawLight>,
    pub sky: (f32, f32, f32),
    pub ground: (f32, f32, f32),
}

impl Default for CustomLights {
    fn default() -> Self {
        CustomLights {
            lights: Vec::new(),
            sky: (0.1, 0.105, 0.12),
            ground: (0.04, 0.035, 0.03),
        }
    }
}

/// One directional light.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLight {
    /// Direction towards the light.
    pub direction: Vec3,
    #[serde(default = "white")]
    pub color: (f32, f32, f32),
    #[serde(default = "one", deserialize_with = "non_negative_track")]
    pub intensity: Track,
    #[serde(default)]
    pub space: RawLightSpace,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawLightSpace {
    /// The light moves with the camera.
    #[default]
    Camera,
    World,
}

/// The surface colour.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawColor {
    /// The default clay albedo.
    #[default]
    Clay,
    /// A linear-RGB albedo.
    Rgb(f32, f32, f32),
    /// Mean curvature through viridis; without a range, the rest mesh's 2nd–98th percentile (fixed over the sequence).
    Curvature(CurvatureColor),
    /// Unlit world-space normals.
    Normals,
}

#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurvatureColor {
    pub range: Option<(f32, f32)>,
}

/// Surface reflectance (see [`crate::render::Material`]).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawMaterial {
    pub roughness: f32,
    pub specular: f32,
    pub back_face: f32,
}

impl Default for RawMaterial {
    fn default() -> Self {
        let m = crate::render::Material::default();
        RawMaterial {
            roughness: m.roughness,
            specular: m.specular,
            back_face: m.back_face,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RawFilter {
    #[default]
    Box,
    Tent,
}

/// Image size and sampling.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawImage {
    #[serde(deserialize_with = "image_side")]
    pub width: u32,
    #[serde(deserialize_with = "image_side")]
    pub height: u32,
    #[serde(deserialize_with = "sample_count")]
    pub samples: u32,
    pub filter: RawFilter,
    /// Linear RGBA.
    pub background: (f32, f32, f32, f32),
    /// Shade back faces too (the inside of an open tube).
    pub two_sided: bool,
}

impl Default for RawImage {
    fn default() -> Self {
        let bg = crate::render::RenderSettings::default().background;
        RawImage {
            width: 640,
            height: 360,
            samples: 4,
            filter: RawFilter::Box,
            background: (bg[0], bg[1], bg[2], bg[3]),
            two_sided: true,
        }
    }
}

/// Lines drawn over the renders.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawOverlay {
    /// Draw the deformed centerline (the target curve).
    pub centerline: bool,
    /// Draw every n-th deformed cross-section loop (0: none).
    pub sections: usize,
    /// Line width in pixels.
    pub width: f32,
}

impl Default for RawOverlay {
    fn default() -> Self {
        RawOverlay {
            centerline: false,
            sections: 0,
            width: 1.5,
        }
    }
}

/// Which files `render` writes (see the `sequence` module for the layout).
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawOutputs {
    /// `mesh/<scene>.0001.glb`, one per frame.
    pub frame_meshes: bool,
    /// `<scene>.glb`: one morph target per frame and a STEP weights animation.
    pub morph: bool,
    /// Store normal deltas in the morph targets too (twice the size).
    pub morph_normals: bool,
    /// `<scene>.pc2` + `<scene>_rest.glb`.
    pub pc2: bool,
    /// `<scene>.usda`: one USD stage, points time-sampled at every frame.
    pub usd: bool,
    /// `<scene>_skeleton.glb`: the rest mesh, centerline and cross sections.
    pub skeleton: bool,
    /// Renders under `frames/` (off with `--no-images`).
    pub images: bool,
    pub exr: bool,
    pub png: bool,
    /// How the EXR frames are compressed (lossless): `None`, `Rle`, `Zips`, `Zip`, `Piz` (default).
    pub exr_compression: crate::output::image::ExrCompression,
    /// How the PNG previews are deflated: `Fast` (default), `Balanced`, `Best`.
    pub png_compression: crate::output::image::PngCompression,
    /// `<scene>_contact.png`.
    pub contact_sheet: bool,
    /// Audit every frame for faces that cross in it but not at rest; a frame
    /// with such faces is refused unless the scene allows folding.
    pub self_intersections: bool,
    /// The shape-space panel of `report.html` (SRVF distances between every
    /// pair of frames' target centerlines, `shape_space` in `report.json`,
    /// `centerlines.json`) for any target; always on for `Geodesic`, `Path`
    /// and `Morph` targets.
    pub shape_space: bool,
}

impl Default for RawOutputs {
    fn default() -> Self {
        RawOutputs {
            frame_meshes: true,
            morph: true,
            morph_normals: true,
            pc2: true,
            usd: false,
            skeleton: true,
            images: true,
            exr: true,
            png: true,
            exr_compression: Default::default(),
            png_compression: Default::default(),
            contact_sheet: true,
            self_intersections: true,
            shape_space: false,
        }
    }
}

// ---- defaults ----

fn default_fps() -> f64 {
    24.0
}
fn default_fov() -> Track {
    Track::constant(35.0)
}
fn zero() -> Track {
    Track::constant(0.0)
}
fn one() -> Track {
    Track::constant(1.0)
}
fn y_up() -> Vec3 {
    (0.0, 1.0, 0.0)
}
fn white() -> (f32, f32, f32) {
    (1.0, 1.0, 1.0)
}

// ---- value checks run while parsing (RON reports their position) ----

pub(crate) fn positive_f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a number > 0, got {}",
            crate::limits::num(v)
        )))
    }
}

fn finite_f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a finite number, got {}",
            crate::limits::num(v)
        )))
    }
}

pub(crate) fn non_negative_f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a number ≥ 0, got {}",
            crate::limits::num(v)
        )))
    }
}

pub(crate) fn unit_fraction<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a number in [0, 1), got {}",
            crate::limits::num(v)
        )))
    }
}

pub(crate) fn at_least_3<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    let v = usize::deserialize(d)?;
    if (3..=1_000_000).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "expected a count in 3..=1000000, got {v}"
        )))
    }
}

fn opt_weld_tolerance<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    let v = f64::deserialize(d)?;
    crate::mesh::weld::check_tolerance(v)
        .map(Some)
        .map_err(D::Error::custom)
}

fn opt_at_least_3<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    use crate::limits::MAX_SECTIONS;
    match Option::<usize>::deserialize(d)? {
        Some(v) if !(3..=MAX_SECTIONS).contains(&v) => Err(D::Error::custom(format!(
            "sections must be in 3..={MAX_SECTIONS} (the limit), got {v}"
        ))),
        other => Ok(other),
    }
}

fn opt_iterations<'de, D: Deserializer<'de>>(d: D) -> Result<Option<usize>, D::Error> {
    use crate::limits::MAX_SMOOTHING_ITERATIONS;
    match Option::<usize>::deserialize(d)? {
        Some(v) if v > MAX_SMOOTHING_ITERATIONS => Err(D::Error::custom(format!(
            "max_iterations must be in 0..={MAX_SMOOTHING_ITERATIONS} (the limit), got {v}"
        ))),
        other => Ok(other),
    }
}

fn frame_count<'de, D: Deserializer<'de>>(d: D) -> Result<usize, D::Error> {
    let v = usize::deserialize(d)?;
    if (1..=1_000_000).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "frames must be in 1..=1000000, got {v}"
        )))
    }
}

fn image_side<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if (1..=16384).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "image sides must be in 1..=16384 pixels, got {v}"
        )))
    }
}

fn sample_count<'de, D: Deserializer<'de>>(d: D) -> Result<u32, D::Error> {
    let v = u32::deserialize(d)?;
    if (1..=64).contains(&v) {
        Ok(v)
    } else {
        Err(D::Error::custom(format!(
            "samples must be in 1..=64, got {v}"
        )))
    }
}

fn scene_name<'de, D: Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let name = Option::<String>::deserialize(d)?;
    if let Some(n) = &name {
        if let Err(e) = check_scene_name(n) {
            return Err(D::Error::custom(e));
        }
    }
    Ok(name)
}

/// A scene name becomes a folder and a file prefix: letters, digits, `_`, `-`, `.`, not starting with `.`.
pub(crate) fn check_scene_name(n: &str) -> Result<(), String> {
    let ok = !n.is_empty()
        && !n.starts_with('.')
        && n.len() <= 128
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "scene name '{}' must be 1–128 letters, digits, '_', '-' or '.', not starting with '.'",
            crate::util::text::excerpt(n, 40)
        ))
    }
}

fn track_in<'de, D: Deserializer<'de>>(
    d: D,
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<Track, D::Error> {
    let t = Track::deserialize(d)?;
    if let Some(&(frame, v)) = t.key_list().iter().find(|k| !ok(k.1)) {
        let at = if t.key_list().len() > 1 {
            format!(" (key at frame {frame})")
        } else {
            String::new()
        };
        return Err(D::Error::custom(format!(
            "expected {what}, got {}{at}",
            crate::limits::num(v)
        )));
    }
    Ok(t)
}

fn positive_track<'de, D: Deserializer<'de>>(d: D) -> Result<Track, D::Error> {
    track_in(d, |v| v > 0.0, "a value > 0")
}

fn non_negative_track<'de, D: Deserializer<'de>>(d: D) -> Result<Track, D::Error> {
    track_in(d, |v| v >= 0.0, "a value ≥ 0")
}

fn unit_interval_track<'de, D: Deserializer<'de>>(d: D) -> Result<Track, D::Error> {
    track_in(d, |v| (0.0..=1.0).contains(&v), "a value in [0, 1]")
}

fn unit_fraction_track<'de, D: Deserializer<'de>>(d: D) -> Result<Track, D::Error> {
    track_in(d, |v| (0.0..1.0).contains(&v), "a value in [0, 1)")
}

fn fov_track<'de, D: Deserializer<'de>>(d: D) -> Result<Track, D::Error> {
    track_in(
        d,
        |v| v > 0.0 && v < 180.0,
        "a field of view in (0, 180) degrees",
    )
}

fn spline_points<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec3>, D::Error> {
    let p = Vec::<Vec3>::deserialize(d)?;
    if p.len() < 2 {
        return Err(D::Error::custom(format!(
            "a Spline needs at least 2 points, got {}",
            p.len()
        )));
    }
    if let Some(i) = p
        .iter()
        .position(|q| !(q.0.is_finite() && q.1.is_finite() && q.2.is_finite()))
    {
        return Err(D::Error::custom(format!("Spline point {i} is not finite")));
    }
    Ok(p)
}

fn basic_target<'de, D: Deserializer<'de>>(d: D) -> Result<Box<RawTarget>, D::Error> {
    let t = RawTarget::deserialize(d)?;
    if !t.is_basic() {
        return Err(D::Error::custom(
            "the ends of a Morph, Geodesic or Path must be plain targets (Line(), Arc, Helix, Sine, Spline, Polyline, Source)",
        ));
    }
    Ok(Box::new(t))
}

fn basic_targets<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<RawTarget>, D::Error> {
    let v = Vec::<RawTarget>::deserialize(d)?;
    if v.len() < 2 {
        return Err(D::Error::custom(format!(
            "a Path needs at least 2 targets to pass through, got {}",
            v.len()
        )));
    }
    if v.iter().any(|t| !t.is_basic()) {
        return Err(D::Error::custom(
            "a Path passes through plain targets (Line(), Arc, Helix, Sine, Spline, Polyline, Source)",
        ));
    }
    Ok(v)
}

impl RawTarget {
    /// Not a Morph, Geodesic or Path.
    fn is_basic(&self) -> bool {
        !matches!(
            self,
            RawTarget::Morph { .. } | RawTarget::Geodesic { .. } | RawTarget::Path { .. }
        )
    }
}
