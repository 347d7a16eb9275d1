//! Stage 5b: a headless CPU rasterizer. PLACEHOLDER — implemented by the renderer work.

/// Errors from rendering and image output.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    #[error("{path}: {detail}")]
    Output { path: std::path::PathBuf, detail: String },
    #[error("invalid render settings: {0}")]
    Settings(String),
}
