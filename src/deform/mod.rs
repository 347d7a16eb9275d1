//! Stage 3: deformation. PLACEHOLDER API — being implemented.
//!
//! `Rig::build(mesh, settings)` = skeleton + fixed vertices + factorizations, once;
//! `rig.deform(&target, &twist, stretch)` = one cheap evaluation per frame.

/// Errors while building a rig or deforming.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DeformError {
    #[error("{0}")]
    Target(String),
    /// A bug in tubemorph; please report it.
    #[error("internal error (please report): {0}")]
    Internal(String),
}
