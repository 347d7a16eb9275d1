//! The crate-wide error: every error the library's public functions
//! return, one variant per stage (and per typed error beside the stages),
//! each with a `From` impl, so that code calling several stages can use
//! `?` throughout and still match on the stage that failed. Messages are
//! the stage errors' own (`#[error(transparent)]`).
//!
//! ```
//! use tubemorph::curve::Target;
//! use tubemorph::deform::{Rig, RigSettings};
//! use tubemorph::mesh::{load_mesh, procedural};
//! use tubemorph::output::write_mesh;
//!
//! fn straighten(dir: &std::path::Path) -> Result<usize, tubemorph::Error> {
//!     let bent = dir.join("bent.obj");
//!     let tube = procedural::arc_tube(0.5, 4.0, 2.0, 16, 60, false).mesh;
//!     write_mesh(&bent, &tube, tube.positions())?; // MeshError
//!     let mesh = load_mesh(&bent)?.mesh; // MeshError
//!     let rig = Rig::build(&mesh, &RigSettings::default())?; // DeformError
//!     let line = Target::parse("Line()")?.load_files(dir).expect("a Line reads no file"); // TargetError
//!     let straight = rig.deform(&line, &|_| 0.0, 1.0)?; // DeformError
//!     write_mesh(&dir.join("straight.obj"), &mesh, &straight.positions)?;
//!     Ok(straight.positions.len())
//! }
//! let dir = tempfile::tempdir().unwrap();
//! assert_eq!(straighten(dir.path()).unwrap(), 16 * 60);
//! let missing = load_mesh(&dir.path().join("missing.obj")).map_err(tubemorph::Error::from);
//! assert!(matches!(missing, Err(tubemorph::Error::Mesh(_))));
//! ```

pub use crate::curve::target::{CurveError, TargetError};
pub use crate::deform::cache::CacheError;
pub use crate::deform::DeformError;
pub use crate::mesh::MeshError;
pub use crate::output::pc2::Pc2ReadError;
pub use crate::output::OutputError;
pub use crate::render::RenderError;
pub use crate::sandbox::ReadError;
pub use crate::scene::track::TrackError;
pub use crate::scene::SceneError;
pub use crate::sequence::{SequenceError, ShardError};
pub use crate::skeleton::SkeletonError;
pub use crate::unfold::UnfoldError;

/// Any error tubemorph reports. Each stage has its own enum.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// Reading, writing or checking a mesh (stage 1; mesh files both ways).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Extracting the skeleton (stage 2).
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    /// Building the rig or deforming (stage 3).
    #[error(transparent)]
    Deform(#[from] DeformError),
    /// A rig cache that is not one, stale or damaged.
    #[error(transparent)]
    Cache(#[from] CacheError),
    /// A target that cannot be parsed or resolved (`Target::parse`, its files).
    #[error(transparent)]
    Target(#[from] TargetError),
    /// A target curve that cannot be sampled.
    #[error(transparent)]
    Curve(#[from] CurveError),
    /// A scene file (stage 4), placed at its line and column.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A track's keys (`Track::keys`).
    #[error(transparent)]
    Track(#[from] TrackError),
    /// Rendering a sequence of frames, or merging shards (stage 4).
    #[error(transparent)]
    Sequence(#[from] SequenceError),
    /// A `--shard K/N` that cannot be used.
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// Rendering an image (stage 5b).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// Writing or reading an image file (stage 5a).
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Reading a PC2 point cache.
    #[error(transparent)]
    Pc2(#[from] Pc2ReadError),
    /// Slitting a straightened tube for unfolding.
    #[error(transparent)]
    Unfold(#[from] UnfoldError),
    /// A file an input names that is not read (sandbox, size, I/O).
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{path}: {error}")]
    Io {
        path: std::path::PathBuf,
        error: std::io::Error,
    },
}

/// Kept here too: the message helpers moved to [`crate::util::text`].
pub use crate::util::text::{excerpt, printable};
