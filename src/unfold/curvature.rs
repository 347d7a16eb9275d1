//! The least-curvature slit ([`SlitChoice::LeastCurvature`](super::SlitChoice)):
//! the straightened surface, its vertices' cylinder coordinates and which
//! of them are wall → the slit angle whose longitudinal band crosses the
//! least excess mean curvature, and every candidate's score. The mean
//! curvature is [`operators::mean_curvature`], the renderer's (boundary
//! vertices, where it is not defined, do not count).

use super::{median, wrap, CylinderCoords, SLIT_CANDIDATES};
use crate::mesh::operators::{self, MeanCurvature};
use nalgebra::Point3;
use std::f64::consts::{PI, TAU};

/// The angle θ* whose band crosses the least excess mean curvature, and every candidate's score.
pub(super) fn least_curvature_angle(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    coords: &[CylinderCoords],
    wall: &dyn Fn(usize) -> bool,
    mean_radius: f64,
) -> (f64, Vec<(f64, f64)>) {
    let MeanCurvature { h, area, .. } = operators::mean_curvature(positions, triangles);
    let wall_vertices: Vec<usize> = (0..positions.len())
        .filter(|&v| wall(v) && h[v].is_finite())
        .collect();
    let reference = median(wall_vertices.iter().map(|&v| h[v]).collect()).unwrap_or(0.0);
    // Band half-width: 1.5 candidate steps, and at least two edges of the wall.
    let mut edge = 0.0;
    for tri in triangles {
        edge += (positions[tri[1] as usize] - positions[tri[0] as usize]).norm();
    }
    let edge = edge / triangles.len().max(1) as f64;
    let step = TAU / SLIT_CANDIDATES as f64;
    let half_width = (1.5 * step).max(2.0 * edge / mean_radius).min(PI / 4.0);
    let mut scores: Vec<(f64, f64)> = (0..SLIT_CANDIDATES)
        .map(|k| (k as f64 * step, 0.0))
        .collect();
    for &v in &wall_vertices {
        let excess = (h[v] - reference).abs() * area[v];
        for (angle, score) in &mut scores {
            let x = wrap(coords[v].theta - *angle).abs() / half_width;
            if x < 1.0 {
                *score += excess * (1.0 - x);
            }
        }
    }
    let best = scores
        .iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0.0, |s| s.0);
    (best, scores)
}
