//! Curves: polylines, arc length, target curves and rotation minimizing frames.
pub mod frames;
