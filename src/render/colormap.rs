//! Colour modes that derive per-vertex colours from the geometry: signed mean
//! curvature, mapped through viridis. Takes positions and triangles, gives
//! per-vertex values and linear RGB colours.
//!
//! The curvature is [`crate::mesh::operators::mean_curvature`] (cotangent
//! Laplacian, mixed Voronoi areas; 1/r on a sphere of radius r with outward
//! normals, 1/(2r) on a cylinder), the one unfolding chooses its slit by.
//! For colouring, boundary vertices (where the formula does not hold, see
//! [`crate::mesh::topology::boundary_vertices`]) take the mean of their
//! interior neighbours.

use crate::mesh::operators::{self, MeanCurvature};
use nalgebra::Point3;

/// Signed mean curvature per vertex for colouring, `#V` (1 / length units):
/// [`operators::mean_curvature`], with each boundary vertex given the mean
/// of its interior neighbours (0 without one).
///
/// Vertices referenced by no triangle (or without area) get 0. The sign follows the
/// triangles' orientation (counter-clockwise seen from outside → convex
/// parts positive).
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (the renderer checks
/// this before calling).
pub fn mean_curvature(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<f64> {
    let n = positions.len();
    let MeanCurvature {
        mut h,
        area,
        boundary,
    } = operators::mean_curvature(positions, triangles);
    for (x, &a) in h.iter_mut().zip(&area) {
        if a <= 0.0 {
            *x = 0.0;
        }
    }
    // Boundary vertices: mean of interior neighbours.
    if boundary.iter().any(|&b| b) {
        let mut sum = vec![0.0f64; n];
        let mut count = vec![0u32; n];
        for t in triangles {
            for c in 0..3 {
                let b = t[c] as usize;
                if !boundary[b] {
                    continue;
                }
                for d in 1..3 {
                    let v = t[(c + d) % 3] as usize;
                    if !boundary[v] {
                        sum[b] += h[v];
                        count[b] += 1;
                    }
                }
            }
        }
        for i in 0..n {
            if boundary[i] {
                h[i] = if count[i] > 0 {
                    sum[i] / f64::from(count[i])
                } else {
                    0.0
                };
            }
        }
    }
    h
}

/// A robust colour range for curvature values: the 2nd and 98th percentiles
/// (so that a few sharp corners do not wash out the map), widened to a
/// non-empty interval. Compute it once on the first frame and pass it as
/// `ColorMode::MeanCurvature { range: Some(..) }` to keep colours comparable
/// across a sequence.
pub fn curvature_range(values: &[f64]) -> (f32, f32) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (-1.0, 1.0);
    }
    let last = v.len() - 1;
    let lo_i = (0.02 * last as f64).round() as usize;
    let hi_i = (0.98 * last as f64).round() as usize;
    let lo = *v.select_nth_unstable_by(lo_i, f64::total_cmp).1;
    let hi = *v.select_nth_unstable_by(hi_i, f64::total_cmp).1;
    let (lo, hi) = (lo as f32, hi as f32);
    if hi > lo {
        (lo, hi)
    } else {
        let pad = (lo.abs() * 0.1).max(1e-6);
        (lo - pad, hi + pad)
    }
}

/// Viridis (matplotlib, van der Walt & Smith) at 11 evenly spaced stops, sRGB.
const VIRIDIS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

/// Viridis at `t` in [0, 1] (clamped), as linear RGB. Interpolated in sRGB,
/// where the map was designed to be perceptually uniform.
pub fn viridis(t: f32) -> [f32; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f32;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f32;
    let a = VIRIDIS[i];
    let b = VIRIDIS[i + 1];
    [0, 1, 2].map(|c| {
        let s = (f32::from(a[c]) * (1.0 - f) + f32::from(b[c]) * f) / 255.0;
        srgb_to_linear(s)
    })
}

/// The sRGB electro-optical transfer function: encoded value → linear light.
pub fn srgb_to_linear(s: f32) -> f32 {
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light → sRGB encoded value (inverse of [`srgb_to_linear`]).
pub fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Per-vertex linear colours of mean curvature under `range` (auto when `None`).
pub fn curvature_colors(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    range: Option<(f32, f32)>,
) -> Vec<[f32; 3]> {
    let h = mean_curvature(positions, triangles);
    let (lo, hi) = range.unwrap_or_else(|| curvature_range(&h));
    let span = if hi > lo { hi - lo } else { 1.0 };
    h.iter().map(|&x| viridis((x as f32 - lo) / span)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn uv_sphere(r: f64, rings: usize, segs: usize) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        let mut p = vec![Point3::new(0.0, 0.0, r)];
        for i in 1..rings {
            let th = PI * i as f64 / rings as f64;
            for j in 0..segs {
                let ph = 2.0 * PI * j as f64 / segs as f64;
                p.push(Point3::new(
                    r * th.sin() * ph.cos(),
                    r * th.sin() * ph.sin(),
                    r * th.cos(),
                ));
            }
        }
        p.push(Point3::new(0.0, 0.0, -r));
        let south = (p.len() - 1) as u32;
        let idx = |i: usize, j: usize| (1 + (i - 1) * segs + j % segs) as u32;
        let mut t = Vec::new();
        for j in 0..segs {
            t.push([0, idx(1, j), idx(1, j + 1)]);
            t.push([south, idx(rings - 1, j + 1), idx(rings - 1, j)]);
        }
        for i in 1..rings - 1 {
            for j in 0..segs {
                t.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
                t.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
            }
        }
        (p, t)
    }

    fn open_cylinder(
        r: f64,
        len: f64,
        segs: usize,
        rings: usize,
    ) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for i in 0..=rings {
            for j in 0..segs {
                let a = 2.0 * PI * j as f64 / segs as f64;
                p.push(Point3::new(
                    r * a.cos(),
                    r * a.sin(),
                    len * i as f64 / rings as f64,
                ));
            }
        }
        let mut t = Vec::new();
        for i in 0..rings {
            for j in 0..segs {
                let a = (i * segs + j) as u32;
                let b = (i * segs + (j + 1) % segs) as u32;
                let c = a + segs as u32;
                let d = b + segs as u32;
                t.push([a, b, d]);
                t.push([a, d, c]);
            }
        }
        (p, t)
    }

    #[test]
    fn sphere_mean_curvature_is_one_over_r() {
        for r in [1e-3, 1.0, 1e3] {
            let (p, t) = uv_sphere(r, 40, 80);
            let h = mean_curvature(&p, &t);
            let mut sorted = h.clone();
            sorted.sort_by(f64::total_cmp);
            let median = sorted[sorted.len() / 2];
            assert!(
                (median * r - 1.0).abs() < 0.02,
                "r {r}: median H·r = {}",
                median * r
            );
        }
    }

    #[test]
    fn cylinder_is_half_over_r_and_flipping_flips_sign() {
        let (p, t) = open_cylinder(2.0, 10.0, 48, 40);
        let h = mean_curvature(&p, &t);
        for (i, x) in h.iter().enumerate() {
            assert!((x - 0.25).abs() < 0.01, "vertex {i}: {x}");
        }
        let flipped: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let hf = mean_curvature(&p, &flipped);
        assert!(hf.iter().all(|x| (x + 0.25).abs() < 0.01));
    }

    #[test]
    fn viridis_ends_and_range() {
        let a = viridis(0.0);
        let b = viridis(1.0);
        assert!((linear_to_srgb(a[0]) * 255.0 - 68.0).abs() < 0.5);
        assert!((linear_to_srgb(b[1]) * 255.0 - 231.0).abs() < 0.5);
        assert!(curvature_range(&[2.0; 10]).0 < 2.0);
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        assert_eq!(curvature_range(&v), (2.0, 98.0));
    }
}
