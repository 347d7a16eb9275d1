//! The per-region bending-energy solve (paper §5.2.2, eqs. 4–6).
//!
//! For a region with unknown vertices U and boundary (fixed) vertices F on
//! the sub-mesh of the triangles touching U, the energy
//! `E(g) = Σ_k A_k (Δg)_k²` with `Δ = M⁻¹L` gives the bi-Laplacian
//! `Q = Lᵀ M⁻¹ L`. With `g = x − T(x₀)` for the region's best rigid motion
//! T, minimising E with `g_F` given is `Q_UU g_U = −Q_UF g_F`. `Q` depends
//! only on the rest mesh and the fixed set, so `Q_UU` is factorized once
//! (faer sparse LLᵀ, dense Cholesky for tiny regions) and each frame costs a
//! sparse product and two triangular solves (Botsch & Sorkine 2008, "On
//! linear variational surface deformation methods").

use crate::deform::DeformError;
use crate::mesh::operators::{self, TriangleTerms};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, Mat, Par, Side};
use nalgebra::{DMatrix, Point3};
use std::collections::HashMap;

/// Regions with at most this many unknowns use a dense Cholesky.
const DENSE_LIMIT: usize = 48;

enum Factor {
    Dense(nalgebra::Cholesky<f64, nalgebra::Dyn>),
    /// faer's sparse LLᵀ, run sequentially (`Par::Seq` passed to every
    /// call: regions are factorized and solved in parallel with rayon, and
    /// the library sets no global faer parallelism).
    Sparse {
        symbolic: Box<SymbolicCholesky<usize>>,
        values: Vec<f64>,
    },
}

/// The assembled system of one region: `Q_UU` and `Q_UF` over its unknown
/// and fixed vertices.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RegionParts {
    /// Global ids of the unknown vertices, `#U`.
    pub unknown: Vec<u32>,
    /// Global ids of the region's fixed vertices, `#F`.
    pub fixed: Vec<u32>,
    /// Rest positions of the fixed vertices, `#F` (the source of each frame's Kabsch fit).
    pub rest_fixed: Vec<Point3<f64>>,
    /// `Q_UF` as rows: for each unknown `u`, `(fixed index, value)`.
    q_uf: Vec<Vec<(u32, f64)>>,
    /// `Q_UU`'s lower triangle as `(row, column, value)`, sorted by column then row.
    q_uu: Vec<(u32, u32, f64)>,
}

impl RegionParts {
    /// Whether every index is in range: vertex ids below `vertices`, one
    /// `Q_UF` row per unknown with fixed indices below `#F`, `Q_UU` entries
    /// in the lower triangle, sorted and unique, and every value finite.
    pub fn check(&self, vertices: usize) -> Result<(), String> {
        let (nu, nf) = (self.unknown.len(), self.fixed.len());
        if nu == 0 || nf == 0 {
            return Err("a region without unknown or fixed vertices".into());
        }
        if self
            .unknown
            .iter()
            .chain(&self.fixed)
            .any(|&v| v as usize >= vertices)
        {
            return Err(format!("a region vertex id is not below {vertices}"));
        }
        if self.rest_fixed.len() != nf || self.q_uf.len() != nu {
            return Err("region arrays of different lengths".into());
        }
        if self
            .rest_fixed
            .iter()
            .any(|p| !p.coords.iter().all(|x| x.is_finite()))
        {
            return Err("a non-finite rest position".into());
        }
        for row in &self.q_uf {
            if row.iter().any(|&(f, v)| f as usize >= nf || !v.is_finite()) {
                return Err("a Q_UF entry out of range".into());
            }
        }
        let mut last = None;
        for &(i, j, v) in &self.q_uu {
            if i as usize >= nu || j > i || !v.is_finite() || last >= Some((j, i)) {
                return Err("a Q_UU entry out of range or order".into());
            }
            last = Some((j, i));
        }
        Ok(())
    }
}

/// The factorized system of one region.
pub struct RegionSystem {
    parts: RegionParts,
    factor: Factor,
}

impl std::ops::Deref for RegionSystem {
    type Target = RegionParts;
    fn deref(&self) -> &RegionParts {
        &self.parts
    }
}

impl RegionSystem {
    /// Assemble and factorize the region's `Q_UU`, `Q_UF`.
    ///
    /// `rest` are the rest positions (`#V`); `unknown` and `fixed` are global vertex ids; `triangles` the region's
    /// sub-mesh (every triangle touching an unknown) with their `terms`.
    ///
    /// # Errors
    /// `DeformError::Internal` if the factorization fails (the matrix is SPD whenever F is non-empty).
    pub fn new(
        rest: &[Point3<f64>],
        unknown: Vec<u32>,
        fixed: Vec<u32>,
        triangles: &[[u32; 3]],
        terms: &[&TriangleTerms],
    ) -> Result<RegionSystem, DeformError> {
        let nu = unknown.len();
        // Local numbering: unknowns 0..nu, fixed nu..nu+nf.
        let mut local: HashMap<u32, u32> = HashMap::with_capacity(nu + fixed.len());
        for (i, &v) in unknown.iter().chain(fixed.iter()).enumerate() {
            local.insert(v, i as u32);
        }
        let nv = local.len();
        let local_triangles: Vec<[u32; 3]> =
            triangles.iter().map(|t| t.map(|v| local[&v])).collect();
        // The sub-mesh's Laplacian rows and lumped mass.
        let rows = operators::cotan_laplacian_rows(nv, &local_triangles, terms);
        let mass = operators::mass_diagonal(nv, &local_triangles, terms);
        let mean_mass = mass.iter().sum::<f64>() / nv.max(1) as f64;
        // Q = Σ_k L_kᵀ L_k / M_k, split into UU (lower triangle) and UF.
        let mut uu: HashMap<(usize, usize), f64> = HashMap::new();
        let mut uf: Vec<HashMap<usize, f64>> = vec![HashMap::new(); nu];
        for (k, row) in rows.iter().enumerate() {
            let m = mass[k].max(1e-12 * mean_mass).max(1e-300);
            for &(i, a) in row {
                if i >= nu {
                    continue;
                }
                for &(j, b) in row {
                    let v = a * b / m;
                    if j < nu {
                        if j <= i {
                            *uu.entry((i, j)).or_insert(0.0) += v;
                        }
                    } else {
                        *uf[i].entry(j - nu).or_insert(0.0) += v;
                    }
                }
            }
        }
        let mut q_uf: Vec<Vec<(u32, f64)>> = uf
            .into_iter()
            .map(|m| {
                let mut r: Vec<(u32, f64)> = m.into_iter().map(|(j, v)| (j as u32, v)).collect();
                r.sort_by_key(|e| e.0);
                r
            })
            .collect();
        q_uf.shrink_to_fit();
        let mut q_uu: Vec<(u32, u32, f64)> = uu
            .into_iter()
            .map(|((i, j), v)| (i as u32, j as u32, v))
            .collect();
        q_uu.sort_unstable_by_key(|&(i, j, _)| (j, i));
        let rest_fixed = fixed.iter().map(|&v| rest[v as usize]).collect();
        Self::factorize(RegionParts {
            unknown,
            fixed,
            rest_fixed,
            q_uf,
            q_uu,
        })
    }

    /// Factorize an assembled system (from [`RegionSystem::new`] or a rig
    /// cache, checked by [`RegionParts::check`]).
    ///
    /// # Errors
    /// `DeformError::Internal` if the factorization fails.
    pub fn factorize(parts: RegionParts) -> Result<RegionSystem, DeformError> {
        let nu = parts.unknown.len();
        let uu = &parts.q_uu;
        // A tiny ridge keeps round-off from breaking positive definiteness.
        let diag_mean = uu
            .iter()
            .filter(|&&(i, j, _)| i == j)
            .map(|&(_, _, v)| v)
            .sum::<f64>()
            / nu.max(1) as f64;
        let ridge = 1e-12 * diag_mean.max(1e-300);
        let factor = if nu <= DENSE_LIMIT {
            let mut a = DMatrix::<f64>::zeros(nu, nu);
            for &(i, j, v) in uu {
                let (i, j) = (i as usize, j as usize);
                a[(i, j)] += v;
                if i != j {
                    a[(j, i)] += v;
                }
            }
            for i in 0..nu {
                a[(i, i)] += ridge;
            }
            Factor::Dense(nalgebra::Cholesky::new(a).ok_or_else(|| {
                DeformError::Internal(format!(
                    "dense Cholesky failed on a region of {nu} vertices"
                ))
            })?)
        } else {
            let mut trip: Vec<Triplet<usize, usize, f64>> = uu
                .iter()
                .map(|&(i, j, v)| Triplet {
                    row: i as usize,
                    col: j as usize,
                    val: v,
                })
                .collect();
            trip.extend((0..nu).map(|i| Triplet {
                row: i,
                col: i,
                val: ridge,
            }));
            trip.sort_by_key(|t| (t.col, t.row));
            let a = SparseColMat::<usize, f64>::try_new_from_triplets(nu, nu, &trip)
                .map_err(|e| DeformError::Internal(format!("assembling a region matrix: {e:?}")))?;
            let symbolic = factorize_symbolic_cholesky(
                a.symbolic(),
                Side::Lower,
                Default::default(),
                Default::default(),
            )
            .map_err(|e| DeformError::Internal(format!("symbolic Cholesky: {e:?}")))?;
            let mut values = vec![0.0; symbolic.len_val()];
            let mut buffer = MemBuffer::try_new(
                symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            )
            .map_err(|e| DeformError::Internal(format!("Cholesky workspace: {e:?}")))?;
            symbolic
                .factorize_numeric_llt::<f64>(
                    &mut values,
                    a.as_ref(),
                    Side::Lower,
                    Default::default(),
                    Par::Seq,
                    MemStack::new(&mut buffer),
                    Default::default(),
                )
                .map_err(|e| {
                    DeformError::Internal(format!(
                        "numeric Cholesky on a region of {nu} vertices: {e:?}"
                    ))
                })?;
            Factor::Sparse {
                symbolic: Box::new(symbolic),
                values,
            }
        };
        Ok(RegionSystem { parts, factor })
    }

    /// The assembled system, without its factor (what a rig cache stores).
    pub fn parts(&self) -> &RegionParts {
        &self.parts
    }

    /// Solve for the unknowns' displacement `g_U` given the fixed displacement `g_F` (`#F`).
    pub fn solve(&self, g_fixed: &[nalgebra::Vector3<f64>]) -> Vec<nalgebra::Vector3<f64>> {
        let nu = self.unknown.len();
        let mut rhs = Mat::<f64>::zeros(nu, 3);
        for (u, row) in self.q_uf.iter().enumerate() {
            let mut acc = nalgebra::Vector3::zeros();
            for &(f, v) in row {
                acc -= g_fixed[f as usize] * v;
            }
            rhs[(u, 0)] = acc.x;
            rhs[(u, 1)] = acc.y;
            rhs[(u, 2)] = acc.z;
        }
        match &self.factor {
            Factor::Sparse { symbolic, values } => {
                let mut buffer =
                    MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(3, Par::Seq));
                LltRef::<'_, usize, f64>::new(symbolic, values).solve_in_place_with_conj(
                    Conj::No,
                    rhs.as_mut(),
                    Par::Seq,
                    MemStack::new(&mut buffer),
                );
                (0..nu)
                    .map(|u| nalgebra::Vector3::new(rhs[(u, 0)], rhs[(u, 1)], rhs[(u, 2)]))
                    .collect()
            }
            Factor::Dense(ch) => {
                let mut b = DMatrix::<f64>::zeros(nu, 3);
                for u in 0..nu {
                    for c in 0..3 {
                        b[(u, c)] = rhs[(u, c)];
                    }
                }
                ch.solve_mut(&mut b);
                (0..nu)
                    .map(|u| nalgebra::Vector3::new(b[(u, 0)], b[(u, 1)], b[(u, 2)]))
                    .collect()
            }
        }
    }

    /// Positions of the fixed vertices from a full position array, `#F`.
    pub fn fixed_positions(&self, positions: &[Point3<f64>]) -> Vec<Point3<f64>> {
        self.fixed.iter().map(|&v| positions[v as usize]).collect()
    }
}
