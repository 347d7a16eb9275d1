//! Stage 5a: files written from positions — glTF (skeleton debug, frames,
//! morph-target sequences), PC2 point caches, EXR/PNG images, and atomic
//! file writes.

pub mod atomic;
pub mod gltf;
pub mod image;
pub mod pc2;
