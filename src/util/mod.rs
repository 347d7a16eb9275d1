//! Small helpers that depend on nothing else in the crate, shared by every
//! layer: escaped text for messages ([`text`]), elapsed milliseconds for
//! timings ([`timing`]) and the SplitMix64 generator and mixer
//! ([`splitmix`]).

pub mod splitmix;
pub mod text;
pub mod timing;
