//! Colour modes that derive per-vertex colours from the geometry: signed mean
//! curvature from the cotangent Laplacian, mapped through viridis.
//!
//! Mean curvature (Meyer, Desbrun, Schröder, Barr 2003, "Discrete
//! differential-geometry operators for triangulated 2-manifolds"): the mean
//! curvature normal at vertex i is
//! `K(xᵢ) = (1 / 2Aᵢ) Σⱼ (cot αᵢⱼ + cot βᵢⱼ)(xᵢ − xⱼ) = 2 H n`,
//! with Aᵢ the mixed Voronoi area. `H = |K| / 2`, positive when `K` points
//! along the area-weighted vertex normal: 1/r on a sphere of radius r with
//! outward normals, 1/(2r) on a cylinder. Boundary vertices, where the
//! formula does not hold, take the mean of their interior neighbours.

use nalgebra::{Point3, Vector3};

/// Largest |cot| used: sliver triangles would otherwise dominate.
const COT_LIMIT: f64 = 1e4;

/// Signed mean curvature per vertex, `#V` (1 / length units).
///
/// Vertices referenced by no triangle get 0. The sign follows the
/// triangles' orientation (counter-clockwise seen from outside → convex
/// parts positive).
///
/// # Panics
/// If a triangle refers to a vertex outside `positions` (the renderer checks
/// this before calling).
pub fn mean_curvature(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<f64> {
    let n = positions.len();
    let mut k = vec![Vector3::<f64>::zeros(); n];
    let mut normal = vec![Vector3::<f64>::zeros(); n];
    let mut area = vec![0.0f64; n];
    // Boundary detection without a hash map: for a consistently oriented
    // manifold fan, the targets of a vertex's outgoing half-edges and the
    // sources of its incoming ones are the same set. Compare hashed sums.
    let mut ring = vec![0u64; n];
    let hash = |v: u32| crate::util::splitmix::hash(u64::from(v));
    for t in triangles {
        let p = t.map(|i| positions[i as usize]);
        let face = (p[1] - p[0]).cross(&(p[2] - p[0]));
        let twice_area = face.norm();
        let mut cot = [0.0; 3];
        let mut dots = [0.0; 3];
        for c in 0..3 {
            let a = p[(c + 1) % 3] - p[c];
            let b = p[(c + 2) % 3] - p[c];
            dots[c] = a.dot(&b);
            cot[c] = if twice_area > 0.0 {
                (dots[c] / twice_area).clamp(-COT_LIMIT, COT_LIMIT)
            } else {
                0.0
            };
        }
        let tri_area = 0.5 * twice_area;
        let obtuse = (0..3).find(|&c| dots[c] < 0.0);
        for c in 0..3 {
            let i = t[c] as usize;
            let j = t[(c + 1) % 3] as usize;
            let l = t[(c + 2) % 3] as usize;
            // Edge (i, j) is opposite corner c+2; edge (i, l) opposite corner c+1.
            k[i] += (positions[i] - positions[j]) * cot[(c + 2) % 3]
                + (positions[i] - positions[l]) * cot[(c + 1) % 3];
            normal[i] += face;
            area[i] += match obtuse {
                None => {
                    0.125
                        * ((positions[j] - positions[i]).norm_squared() * cot[(c + 2) % 3]
                            + (positions[l] - positions[i]).norm_squared() * cot[(c + 1) % 3])
                }
                Some(o) if o == c => 0.5 * tri_area,
                Some(_) => 0.25 * tri_area,
            };
            ring[i] = ring[i].wrapping_add(hash(t[(c + 1) % 3]));
            ring[i] = ring[i].wrapping_sub(hash(t[(c + 2) % 3]));
        }
    }
    let mut h: Vec<f64> = (0..n)
        .map(|i| {
            if area[i] <= 0.0 {
                return 0.0;
            }
            let kv = k[i] / (2.0 * area[i]);
            let m = 0.5 * kv.norm();
            if kv.dot(&normal[i]) < 0.0 {
                -m
            } else {
                m
            }
        })
        .collect();
    // Boundary vertices: mean of interior neighbours.
    let boundary: Vec<bool> = ring.iter().map(|&r| r != 0).collect();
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
