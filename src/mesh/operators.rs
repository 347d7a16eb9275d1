//! Discrete differential operators on triangle meshes: per-triangle
//! cotangent weights and mixed Voronoi areas (Meyer, Desbrun, Schröder, Barr
//! 2003), from which the cotangent Laplacian and the mass matrix of any
//! sub-mesh are assembled.
//!
//! Convention: `L_ij = ½ (cot α_ij + cot β_ij)` for an edge (i, j),
//! `L_ii = −Σ_j L_ij`, so `L` is negative semi-definite and `L·1 = 0`; the
//! Laplace–Beltrami operator of the paper's eq. 3 is `Δ = M⁻¹ L`.

use nalgebra::Point3;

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

/// The cotangent Laplacian of the whole mesh as (row, col, value) triplets, duplicates to be summed.
pub fn cotan_laplacian_triplets(
    triangles: &[[u32; 3]],
    terms: &[TriangleTerms],
) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::with_capacity(triangles.len() * 12);
    for (t, term) in triangles.iter().zip(terms) {
        for k in 0..3 {
            let i = t[(k + 1) % 3] as usize;
            let j = t[(k + 2) % 3] as usize;
            let w = term.half_cot[k];
            out.push((i, j, w));
            out.push((j, i, w));
            out.push((i, i, -w));
            out.push((j, j, -w));
        }
    }
    out
}

/// Lumped mixed Voronoi mass per vertex, `#V` (0 for unreferenced vertices).
pub fn mass_diagonal(
    vertex_count: usize,
    triangles: &[[u32; 3]],
    terms: &[TriangleTerms],
) -> Vec<f64> {
    let mut m = vec![0.0; vertex_count];
    for (t, term) in triangles.iter().zip(terms) {
        for k in 0..3 {
            m[t[k] as usize] += term.mixed_area[k];
        }
    }
    m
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
}
