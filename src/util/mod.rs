//! Small helpers that depend on nothing else in the crate, shared by every
//! layer: escaped text for messages ([`text`]), elapsed milliseconds for
//! timings ([`timing`]), the SplitMix64 generator and mixer
//! ([`splitmix`]) and the allocator's handling of freed memory
//! ([`memory`]).

pub mod memory;
pub mod splitmix;
pub mod text;
pub mod timing;
