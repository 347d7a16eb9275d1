//! The crate-wide error: one variant per pipeline stage.

pub use crate::deform::DeformError;
pub use crate::mesh::MeshError;
pub use crate::output::OutputError;
pub use crate::render::RenderError;
pub use crate::scene::SceneError;
pub use crate::skeleton::SkeletonError;

/// Any error tubemorph reports. Each stage has its own enum.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    #[error(transparent)]
    Deform(#[from] DeformError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Unfold(#[from] crate::unfold::UnfoldError),
    #[error("{path}: {error}")]
    Io {
        path: std::path::PathBuf,
        error: std::io::Error,
    },
}

/// Kept here too: the message helpers moved to [`crate::util::text`].
pub use crate::util::text::{excerpt, printable};
