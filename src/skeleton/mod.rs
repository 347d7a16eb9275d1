//! Stage 2: the skeleton — centerline, cross sections, RCC smoothing
//! (paper §4) and rotation minimizing frames (§5.1).
//! PLACEHOLDER API — being implemented.

use crate::curve::frames::Frame;
use nalgebra::{Point3, Vector3};

/// Errors while extracting a skeleton.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SkeletonError {
    #[error("not a tube: {0}")]
    NotATube(String),
    #[error("{0}")]
    Input(String),
}

/// One planar cross section: the closed loop where the section plane cuts the mesh.
#[derive(Clone, Debug)]
pub struct CrossSection {
    /// The centerline point the section belongs to.
    pub center: Point3<f64>,
    /// Unit normal of the section plane (the tangent, or an interpolated direction).
    pub normal: Vector3<f64>,
    /// The closed loop, in order (the last point connects to the first). Empty if the plane cuts no loop.
    pub loop_points: Vec<Point3<f64>>,
    /// True when Algorithm 1 replaced the orthogonal plane by an interpolated one.
    pub interpolated: bool,
    /// Worst relative curvature max κ·r·cos θ over the loop (RCC holds when < 1).
    pub rcc: f64,
}

/// Counts and timings of the extraction, for reports.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct SkeletonStats {
    pub violating_sections_before: usize,
    pub violating_sections_after: usize,
    pub smoothing_iterations: usize,
    pub interpolated_sections: usize,
    pub intersecting_neighbour_pairs: usize,
    pub timings_ms: Vec<(String, f64)>,
}

/// The skeleton of a tube: a uniformly sampled centerline with one cross section and one RMF per point.
#[derive(Clone, Debug)]
pub struct Skeleton {
    /// The modified centerline, uniformly spaced, `N` points.
    pub centerline: Vec<Point3<f64>>,
    /// Unit tangents of `centerline`, `N`.
    pub tangents: Vec<Vector3<f64>>,
    /// Rotation minimizing frames on `centerline`, `N`.
    pub frames: Vec<Frame>,
    /// Cross sections, `N`, in centerline order.
    pub sections: Vec<CrossSection>,
    /// Arc length between neighbouring centerline points.
    pub spacing: f64,
    pub stats: SkeletonStats,
}
