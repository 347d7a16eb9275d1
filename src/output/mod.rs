//! Stage 5a: files written from positions — glTF (skeleton debug, frames,
//! morph-target sequences), PC2 point caches, EXR/PNG images, atomic file
//! writes that replace only regular files, and the render folder lock.

pub mod atomic;
pub mod gltf;
pub mod image;
pub mod lock;
pub mod pc2;
pub mod usd;
