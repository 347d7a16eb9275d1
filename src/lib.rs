//! tubemorph: deform tubular meshes (generalized cylinders) along parametric
//! center curves without self-intersection, after Chen et al., "Deforming
//! generalized cylinders without self-intersection by means of a parametric
//! center curve".
//!
//! The pipeline, one module per stage:
//!
//! ```text
//! mesh file ─► mesh::TriMesh ─► skeleton::Skeleton ─► deform::Rig ─► positions ─► output / render
//!              (load, validate)  (centerline, sections,  (frames, fixed vertices,
//!                                 RCC smoothing, RMF)      cached factorizations)
//! ```
//!
//! Meshes come as exporters write them (UV seams, repeated positions and
//! faces): the skeleton and the rig work on the mesh welded by position
//! (`mesh::weld`) and give positions back in the input's order, and outputs
//! carry the input's texture coordinates, colours and glTF materials
//! (`mesh::attributes`, `mesh::Surface`).
//!
//! `unfold` slits a straightened tube open and unrolls it onto a
//! half-cylinder (colon unfolding), after `deform`.
//!
//! `curve` holds the target curves and rotation minimizing frames; `scene`
//! reads RON scenes with keyframed parameters; `output` writes mesh files,
//! glTF, PC2, EXR and PNG; `render` is a CPU rasterizer that knows nothing
//! about skeletons.
//! `report` is the JSON report model the command line and `render` share.
//! `sandbox` reads the files inputs name (only inside their own folders,
//! only regular files, size-capped), `limits` holds every size limit, and
//! `util` the few helpers every layer shares (message text, timings,
//! SplitMix64).

pub mod curve;
pub mod deform;
pub mod error;
pub mod limits;
pub mod mesh;
pub mod output;
pub mod render;
pub mod report;
pub mod sandbox;
pub mod scene;
pub mod sequence;
pub mod skeleton;
pub mod unfold;
pub mod util;

pub use error::Error;
