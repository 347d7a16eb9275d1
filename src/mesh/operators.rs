//! Discrete differential operators on triangle meshes: per-triangle
//! cotangent weights and mixed Voronoi areas (Meyer, Desbrun, Schröder, Barr
//! 2003), from which the cotangent Laplacian and the mass matrix of any
//! sub-mesh are assembled (the rig's regions assemble theirs here too, on
//! their sub-meshes in local numbering).
//!
//! Convention: `L_ij = ½ (cot α_ij + cot β_ij)` for an edge (i, j),
//! `L_ii = −Σ_j L_ij`, so `L` is negative semi-definite and `L·1 = 0`; the
//! Laplace–Beltrami operator of the paper's eq. 3 is `Δ = M⁻¹ L`.
//!
//! Also the signed mean curvature per vertex ([`mean_curvature`]), from
//! the same terms: the one the renderer colours by and unfolding chooses
//! its slit by.

use nalgebra::{Point3, Vector3};
use std::borrow::Borrow;

/// Cotangent half-weights and mixed Voronoi areas of one triangle.
#[derive(Clone, Copy, Debug, Default)]
pub struct TriangleTerms {
    /// `half_cot[k] = ½ cot(angle at corner k)`: the weight of the edge opposite corner k.
    pub half_cot: [f64; 3],
    /// The mixed Voronoi area this triangle gives to each corner.
    pub mixed_area: [f64; 3],
}

/// Largest |cot| kept: sliver triangles would otherwise dominate the solve.
const COT_LIMIT: f64 = 1e4;

/// Per-triangle terms, `#F`.
pub fn triangle_terms(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> Vec<TriangleTerms> {
    triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| positions[i as usize]);
            let mut half_cot = [0.0; 3];
            let mut cos_sign = [0.0; 3];
            let twice_area = (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            for k in 0..3 {
                let a = p[(k + 1) % 3] - p[k];
                let b = p[(k + 2) % 3] - p[k];
                let dot = a.dot(&b);
                cos_sign[k] = dot;
                let cot = if twice_area > 0.0 {
                    (dot / twice_area).clamp(-COT_LIMIT, COT_LIMIT)
                } else {
                    0.0
                };
                half_cot[k] = 0.5 * cot;
            }
            let area = 0.5 * twice_area;
            let mut mixed_area = [0.0; 3];
            let obtuse = (0..3).find(|&k| cos_sign[k] < 0.0);
            match obtuse {
                None => {
                    for k in 0..3 {
                        // Voronoi area at corner k: ⅛ Σ |e|² cot(opposite angle) over its two edges.
                        let e1 = (p[(k + 1) % 3] - p[k]).norm_squared(); // opposite corner k+2
                        let e2 = (p[(k + 2) % 3] - p[k]).norm_squared(); // opposite corner k+1
                        mixed_area[k] =
                            0.25 * (e1 * half_cot[(k + 2) % 3] + e2 * half_cot[(k + 1) % 3]);
                    }
                }
                Some(o) => {
                    for (k, m) in mixed_area.iter_mut().enumerate() {
                        *m = if k == o { area / 2.0 } else { area / 4.0 };
                    }
                }
            }
            TriangleTerms {
                half_cot,
                mixed_area,
            }
        })
        .collect()
}

/// The cotangent Laplacian's entries as (row, col, value), triangle by
/// triangle and corner by corner: for the edge (i, j) opposite corner k,
/// `(i, j, w)`, `(j, i, w)`, `(i, i, −w)`, `(j, j, −w)` with
/// `w = ½ cot` of that corner. Duplicates are to be summed.
fn laplacian_entries<'a, T: Borrow<TriangleTerms>>(
    triangles: &'a [[u32; 3]],
    terms: &'a [T],
) -> impl Iterator<Item = (usize, usize, f64)> + 'a {
    triangles.iter().zip(terms).flat_map(|(t, term)| {
        let half_cot = term.borrow().half_cot;
        (0..3).flat_map(move |k| {
            let i = t[(k + 1) % 3] as usize;
            let j = t[(k + 2) % 3] as usize;
            let w = half_cot[k];
            [(i, j, w), (j, i, w), (i, i, -w), (j, j, -w)]
        })
    })
}

/// The cotangent Laplacian of the whole mesh as (row, col, value) triplets, duplicates to be summed.
pub fn cotan_laplacian_triplets<T: Borrow<TriangleTerms>>(
    triangles: &[[u32; 3]],
    terms: &[T],
) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::with_capacity(triangles.len() * 12);
    out.extend(laplacian_entries(triangles, terms));
    out
}

/// The cotangent Laplacian as `vertex_count` sparse rows: row i holds
/// `(column, value)` sorted by column, each value the sum of its entries in
/// the order of [`cotan_laplacian_triplets`].
pub fn cotan_laplacian_rows<T: Borrow<TriangleTerms>>(
    vertex_count: usize,
    triangles: &[[u32; 3]],
    terms: &[T],
) -> Vec<Vec<(usize, f64)>> {
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); vertex_count];
    for (i, j, w) in laplacian_entries(triangles, terms) {
        rows[i].push((j, w));
    }
    rows.into_iter()
        .map(|mut r| {
            r.sort_by_key(|e| e.0);
            let mut out: Vec<(usize, f64)> = Vec::with_capacity(r.len() / 2);
            for (c, v) in r {
                match out.last_mut() {
                    Some(last) if last.0 == c => last.1 += v,
                    _ => out.push((c, v)),
                }
            }
            out
        })
        .collect()
}

/// Lumped mixed Voronoi mass per vertex, `#V` (0 for unreferenced vertices).
pub fn mass_diagonal<T: Borrow<TriangleTerms>>(
    vertex_count: usize,
    triangles: &[[u32; 3]],
    terms: &[T],
) -> Vec<f64> {
    let mut m = vec![0.0; vertex_count];
    for (t, term) in triangles.iter().zip(terms) {
        let term = term.borrow();
        for k in 0..3 {
            m[t[k] as usize] += term.mixed_area[k];
        }
    }
    m
}

/// Signed mean curvature per vertex, with the vertex areas and boundary
/// flags it was computed with; each `#V`.
#[derive(Clone, Debug, Default)]
pub struct MeanCurvature {
    /// H (1 / length units): 1/r on a sphere of radius r with outward
    /// normals, 1/(2r) on a cylinder; NaN where it is not defined (a
    /// boundary vertex, or no area: unreferenced or in degenerate faces only).
    pub h: Vec<f64>,
    /// The lumped mixed Voronoi area of each vertex ([`mass_diagonal`]).
    pub area: Vec<f64>,
    /// Whether the vertex lies on a boundary edge
    /// ([`super::topology::boundary_vertices`]).
    pub boundary: Vec<bool>,
}

/// Signed mean curvature per vertex (Meyer, Desbrun, Schröder, Barr 2003):
/// the mean curvature normal at vertex i is
/// `K(xᵢ) = (1 / 2Aᵢ) Σⱼ (cot αᵢⱼ + cot βᵢⱼ)(xᵢ − xⱼ) = 2 H n`, with Aᵢ
/// the mixed Voronoi area and the cotangents of [`triangle_terms`]
/// (clamped to ±10⁴). `H = |K| / 2`, positive when `K` points along the
/// area-weighted vertex normal (so it follows the triangles' orientation:
/// counter-clockwise seen from outside → convex parts positive; a `K`
/// exactly perpendicular to the normal takes the sign of that zero). The
/// formula does not hold at boundary vertices: they get NaN, as do
/// vertices without area.
///
/// # Panics
/// If a triangle refers to a vertex outside `positions`.
pub fn mean_curvature(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> MeanCurvature {
    let n = positions.len();
    let terms = triangle_terms(positions, triangles);
    let area = mass_diagonal(n, triangles, &terms);
    let normals = super::vertex_normals(positions, triangles);
    // Σ ½ (cot α + cot β)(xᵢ − xⱼ) per vertex: A·K.
    let mut k = vec![Vector3::<f64>::zeros(); n];
    for (tri, term) in triangles.iter().zip(&terms) {
        for c in 0..3 {
            let i = tri[(c + 1) % 3] as usize;
            let j = tri[(c + 2) % 3] as usize;
            let dx = (positions[i] - positions[j]) * term.half_cot[c];
            k[i] += dx;
            k[j] -= dx;
        }
    }
    let boundary = super::topology::boundary_vertices(n, triangles);
    let h = (0..n)
        .map(|v| {
            if boundary[v] || area[v] <= 0.0 {
                return f64::NAN;
            }
            let kv = k[v] / area[v];
            0.5 * kv.norm() * kv.dot(&normals[v]).signum()
        })
        .collect();
    MeanCurvature { h, area, boundary }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn laplacian_kills_constants_and_is_symmetric() {
        let mesh = procedural::straight_tube(1.0, 6.0, 24, 40, true);
        let terms = triangle_terms(&mesh.positions, &mesh.triangles);
        let trip = cotan_laplacian_triplets(&mesh.triangles, &terms);
        let n = mesh.positions.len();
        let mut row_sum = vec![0.0; n];
        let mut sym = std::collections::HashMap::new();
        for &(i, j, w) in &trip {
            row_sum[i] += w;
            *sym.entry((i, j)).or_insert(0.0) += w;
        }
        assert!(row_sum.iter().all(|s| s.abs() < 1e-9));
        for (&(i, j), &w) in &sym {
            assert!((w - sym[&(j, i)]).abs() < 1e-12);
        }
    }

    #[test]
    fn rows_are_the_summed_triplets() {
        let mesh = procedural::straight_tube(1.0, 6.0, 12, 20, true);
        let terms = triangle_terms(&mesh.positions, &mesh.triangles);
        let refs: Vec<&TriangleTerms> = terms.iter().collect();
        let n = mesh.positions.len();
        let rows = cotan_laplacian_rows(n, &mesh.triangles, &refs);
        let mut sum = std::collections::HashMap::new();
        for (i, j, w) in cotan_laplacian_triplets(&mesh.triangles, &terms) {
            *sum.entry((i, j)).or_insert(0.0) += w;
        }
        assert_eq!(rows.len(), n);
        assert_eq!(rows.iter().map(Vec::len).sum::<usize>(), sum.len());
        for (i, row) in rows.iter().enumerate() {
            assert!(row.windows(2).all(|w| w[0].0 < w[1].0));
            for &(j, v) in row {
                assert_eq!(v, sum[&(i, j)]);
            }
        }
    }

    #[test]
    fn mass_sums_to_area_and_scales_quadratically() {
        let mesh = procedural::straight_tube(1.0, 6.0, 24, 40, false);
        let terms = triangle_terms(&mesh.positions, &mesh.triangles);
        let m = mass_diagonal(mesh.positions.len(), &mesh.triangles, &terms);
        let area: f64 = (0..mesh.triangles.len())
            .map(|f| {
                let [a, b, c] = mesh.triangle_points(f);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum();
        let total: f64 = m.iter().sum();
        assert!((total - area).abs() < 1e-9 * area);
        assert!(m.iter().all(|&x| x > 0.0));
        for scale in [1e-6, 1e6] {
            let scaled: Vec<_> = mesh.positions.iter().map(|p| p * scale).collect();
            let ts = triangle_terms(&scaled, &mesh.triangles);
            let ms = mass_diagonal(scaled.len(), &mesh.triangles, &ts);
            for (a, b) in m.iter().zip(&ms) {
                assert!((b / (scale * scale) - a).abs() < 1e-9 * a);
            }
            for (a, b) in terms.iter().zip(&ts) {
                for k in 0..3 {
                    assert!((a.half_cot[k] - b.half_cot[k]).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn mean_curvature_of_an_open_tube_is_half_over_r_inside_and_nan_on_its_rims() {
        let mesh = procedural::straight_tube(2.0, 10.0, 48, 40, false);
        let m = mean_curvature(&mesh.positions, &mesh.triangles);
        let rims = m.boundary.iter().filter(|&&b| b).count();
        assert_eq!(rims, 2 * 48);
        for (v, (&h, &b)) in m.h.iter().zip(&m.boundary).enumerate() {
            if b {
                assert!(h.is_nan(), "rim vertex {v}: {h}");
            } else {
                assert!((h.abs() - 0.25).abs() < 0.01, "vertex {v}: {h}");
            }
        }
        let flipped: Vec<[u32; 3]> = mesh.triangles.iter().map(|&[a, b, c]| [a, c, b]).collect();
        let f = mean_curvature(&mesh.positions, &flipped);
        for (a, b) in m.h.iter().zip(&f.h).filter(|(a, _)| a.is_finite()) {
            assert!((a + b).abs() < 1e-12, "flipping flips the sign: {a}, {b}");
        }
    }
}
