//! Stage 4: RON scenes with keyframed parameters. PLACEHOLDER — implemented by the scene work.

/// Errors in a scene file; each names the file, line and column.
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
