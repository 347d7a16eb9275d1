//! Curves: polylines and arc length ([`polyline`]), the parametric target
//! curves a tube can be bent onto ([`target`]), rotation minimizing
//! frames ([`frames`]), shape-space geodesics between curves
//! ([`geodesic`]), distances in that space ([`shape_space`]), and the best
//! rotation between point sets ([`kabsch`]: curves in shape space, the
//! rig's regions).

pub mod frames;
pub mod geodesic;
pub mod kabsch;
pub mod polyline;
pub mod shape_space;
pub mod target;

pub use frames::{rotation_minimizing_frames, Frame};
pub use target::Target;
