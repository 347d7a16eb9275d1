//! Curves: polylines and arc length ([`polyline`]), the parametric target
//! curves a tube can be bent onto ([`target`]), rotation minimizing
//! frames ([`frames`]), and shape-space geodesics between curves
//! ([`geodesic`]).

pub mod frames;
pub mod geodesic;
pub mod polyline;
pub mod target;

pub use frames::{rotation_minimizing_frames, Frame};
pub use target::Target;
