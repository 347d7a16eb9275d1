//! Discrete differential operators on triangle meshes: per-triangle
//! cotangent weights and mixed Voronoi areas (Meyer, Desbrun, Schröder, Barr
//! 2003), from which the cotangent Laplacian and the mass matrix of any
//! sub-mesh are assembled (the rig's regions assemble theirs here too, on
//! their sub-meshes in local numbering).
//!
//! Convention: `L_ij = ½ (cot α_ij + cot β_ij)` for an edge (i, j),
//! `L_ii = −Σ_j L_ij`, so `L` is negative semi-definite and `L·1 = 0`; the
//! Laplace–Beltrami operator of the paper's eq. 3 is `Δ = M⁻¹ L`.

use nalgebra::Point3;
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
}
