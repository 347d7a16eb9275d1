//! Curves: polylines and arc length ([`polyline`]), the parametric target
//! curves a tube can be bent onto ([`target`]), and rotation minimizing
//! frames ([`frames`]).

pub mod frames;
pub mod polyline;
pub mod target;

pub use frames::{rotation_minimizing_frames, Frame};
pub use target::Target;
