//! Deformation on procedural tubes with analytic ideals (issue 3).

use nalgebra::{Matrix3, Point3, Vector3};
use std::path::Path;
use tubemorph::curve::kabsch::fit_rigid;
use tubemorph::curve::target::ResolvedTarget;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::new_self_intersecting_faces;
use tubemorph::mesh::procedural::{self, ProceduralTube};
use tubemorph::mesh::TriMesh;
use tubemorph::skeleton::SkeletonSettings;

fn target(text: &str) -> ResolvedTarget {
    Target::parse(text)
        .unwrap()
        .load_files(Path::new("."))
        .unwrap()
}

fn rig(mesh: &TriMesh, sections: Option<usize>) -> Rig {
    Rig::build(
        mesh,
        &RigSettings {
            skeleton: SkeletonSettings {
                sections,
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .expect("rig")
}

fn no_twist(_: f64) -> f64 {
    0.0
}

/// RMS distance between `a` and `b` over `which`, after the best rigid alignment of a onto b.
fn aligned_rms(a: &[Point3<f64>], b: &[Point3<f64>], which: &[usize]) -> f64 {
    let pa: Vec<Point3<f64>> = which.iter().map(|&i| a[i]).collect();
    let pb: Vec<Point3<f64>> = which.iter().map(|&i| b[i]).collect();
    let t = fit_rigid(&pa, &pb).unwrap();
    let s: f64 = pa
        .iter()
        .zip(&pb)
        .map(|(p, q)| (t.apply(p) - q).norm_squared())
        .sum();
    (s / pa.len() as f64).sqrt()
}

fn volume(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum::<f64>()
        .abs()
}

fn area(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum()
}

/// The analytic straightening of a swept tube: ring k goes to distance s_k along
/// the first tangent, its offsets carried from the ring's RMF to the first frame.
fn straightened_ideal(tube: &ProceduralTube) -> Vec<Point3<f64>> {
    let a0 = tube.axis[0];
    let t0 = tube.frames[0].t;
    let f0 = tube.frames[0].matrix();
    let rings = tube.axis.len();
    let h = tubemorph::curve::polyline::length(&tube.axis) / (rings - 1) as f64;
    let mut out = tube.mesh.positions().to_vec();
    for k in 0..rings {
        let m: Matrix3<f64> = f0 * tube.frames[k].matrix().transpose();
        for j in 0..tube.around {
            let v = k * tube.around + j;
            out[v] = a0 + t0 * (h * k as f64) + m * (tube.mesh.positions()[v] - tube.axis[k]);
        }
    }
    out
}

/// Ring vertices at least `skip` of arc length from both ends.
fn interior_ring_vertices(tube: &ProceduralTube, skip: f64) -> Vec<usize> {
    let rings = tube.axis.len();
    let h = tubemorph::curve::polyline::length(&tube.axis) / (rings - 1) as f64;
    let len = h * (rings - 1) as f64;
    (0..rings)
        .filter(|&k| h * k as f64 > skip && h * (k as f64) < len - skip)
        .flat_map(|k| (0..tube.around).map(move |j| k * tube.around + j))
        .collect()
}

#[test]
fn source_target_without_twist_is_the_identity() {
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 40, 300, true);
    let rig = rig(&tube.mesh, None);
    let out = rig.deform(&target("Source"), &no_twist, 1.0).unwrap();
    let diag = tube.mesh.diagonal();
    let worst = out
        .positions
        .iter()
        .zip(tube.mesh.positions())
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9 * diag, "worst {worst}");
    assert!(!out.safety.refused());
}

#[test]
fn straightening_an_arc_tube_matches_the_analytic_ideal() {
    let r = 1.0;
    let tube = procedural::arc_tube(r, 5.0, 2.2, 48, 320, false);
    let rig = rig(&tube.mesh, None);
    let out = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    assert!(!out.safety.refused(), "{}", out.safety.describe());
    let ideal = straightened_ideal(&tube);
    let interior = interior_ring_vertices(&tube, 1.5 * r);
    let rms = aligned_rms(&out.positions, &ideal, &interior);
    assert!(rms < 0.01 * r, "rms {rms}");
    // Straight: every interior vertex keeps its distance to the line through the first tangent.
    let c0 = out.centerline[0];
    let t0 = (out.centerline[out.centerline.len() - 1] - c0).normalize();
    let max_dev = interior
        .iter()
        .map(|&v| {
            let d = out.positions[v] - c0;
            ((d - t0 * t0.dot(&d)).norm() - r).abs()
        })
        .fold(0.0, f64::max);
    assert!(max_dev < 0.03 * r, "radial deviation {max_dev}");
    assert_eq!(
        new_self_intersecting_faces(tube.mesh.positions(), &out.positions, tube.mesh.triangles()),
        0
    );
}

#[test]
fn straightening_keeps_volume_and_area() {
    let tube = procedural::arc_tube(1.0, 4.0, 2.5, 48, 300, true);
    let rig = rig(&tube.mesh, None);
    let out = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    let (v0, v1) = (
        volume(tube.mesh.positions(), tube.mesh.triangles()),
        volume(&out.positions, tube.mesh.triangles()),
    );
    let (a0, a1) = (
        area(tube.mesh.positions(), tube.mesh.triangles()),
        area(&out.positions, tube.mesh.triangles()),
    );
    assert!((v1 / v0 - 1.0).abs() < 0.02, "volume {v0} -> {v1}");
    assert!((a1 / a0 - 1.0).abs() < 0.02, "area {a0} -> {a1}");
    assert_eq!(
        new_self_intersecting_faces(tube.mesh.positions(), &out.positions, tube.mesh.triangles()),
        0
    );
}

#[test]
fn helix_straightened_and_bent_back_returns_near_the_input() {
    let (r, hr, pitch) = (0.5, 3.0, 4.0);
    let tube = procedural::helix_tube(r, hr, pitch, 1.25, 32, 500, false);
    let helix = target(&format!("Helix(radius: {hr}, pitch: {pitch})"));
    let rig_helix = rig(&tube.mesh, Some(300));
    // Straighten: clean, and the tube keeps its radius about the line.
    let straight = rig_helix.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    assert!(!straight.safety.refused());
    assert_eq!(
        new_self_intersecting_faces(
            tube.mesh.positions(),
            &straight.positions,
            tube.mesh.triangles()
        ),
        0
    );
    // Bend back onto its own helix from the rig: returns to the input.
    let back = rig_helix.deform(&helix, &no_twist, 1.0).unwrap();
    let interior = interior_ring_vertices(&tube, 2.0 * r);
    let rms = aligned_rms(&back.positions, tube.mesh.positions(), &interior);
    assert!(rms < 0.05 * r, "rms {rms}");
    // And from the straightened mesh, rigged anew: the centerline lands on the helix
    // and every wall vertex stays at the tube radius from it.
    let mut straight_mesh = tube.mesh.clone();
    straight_mesh
        .positions_mut()
        .copy_from_slice(&straight.positions);
    let again = rig(&straight_mesh, Some(300))
        .deform(&helix, &no_twist, 1.0)
        .unwrap();
    assert!(!again.safety.refused());
    assert_eq!(
        new_self_intersecting_faces(
            tube.mesh.positions(),
            &again.positions,
            tube.mesh.triangles()
        ),
        0
    );
    let (k, _) = tubemorph::curve::polyline::curvature(&again.centerline);
    let c = pitch / std::f64::consts::TAU;
    let kappa = hr / (hr * hr + c * c);
    for &ki in &k[5..k.len() - 5] {
        assert!(
            (ki - kappa).abs() < 0.01 * kappa,
            "curvature {ki} vs {kappa}"
        );
    }
    let line: Vec<Point3<f64>> =
        tubemorph::curve::polyline::resample_uniform(&again.centerline, 3000);
    let index = tubemorph::mesh::spatial::PointIndex::new(&line);
    let worst = interior
        .iter()
        .map(|&v| (index.nearest(&again.positions[v]).unwrap().1 - r).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.05 * r, "radial deviation {worst}");
}

#[test]
fn twist_of_360_degrees_turns_the_far_end_once_around() {
    let r = 1.0;
    let tube = procedural::straight_bumpy(r, 12.0, 48, 240, false);
    let rig = rig(&tube.mesh, None);
    let full = std::f64::consts::TAU;
    let out = rig.deform(&target("Source"), &|a| full * a, 1.0).unwrap();
    assert!(!out.safety.refused());
    let rings = tube.axis.len();
    let ring = |k: usize| (0..tube.around).map(move |j| k * tube.around + j);
    // Angle of each vertex about the x axis (the tube's axis), before and after.
    let angle = |p: &Point3<f64>| p.z.atan2(p.y);
    // Circular mean of each ring's turn, in [0, 2π).
    let turn = |k: usize| -> f64 {
        let (s, c) = ring(k).fold((0.0, 0.0), |(s, c), v| {
            let a = angle(&out.positions[v]) - angle(&tube.mesh.positions()[v]);
            (s + a.sin(), c + a.cos())
        });
        s.atan2(c).rem_euclid(full)
    };
    // The far end has turned a whole turn: back where it started.
    let far = rings - 1;
    // (turn() is in [0, 2π): a whole turn shows as ≈ 0 or ≈ 2π.)
    let far_turn = turn(far);
    let off = far_turn.min(full - far_turn);
    assert!(off < 0.05, "far end turned {far_turn}");
    let far_dev = ring(far)
        .map(|v| (out.positions[v] - tube.mesh.positions()[v]).norm())
        .fold(0.0, f64::max);
    assert!(far_dev < 0.05 * r, "far end moved by {far_dev}");
    // Halfway it has turned half a turn; a quarter of the way, a quarter turn.
    let mid = turn(rings / 2);
    assert!((mid - std::f64::consts::PI).abs() < 0.05, "mid {mid}");
    let quarter = turn(rings / 4);
    assert!(
        (quarter - std::f64::consts::FRAC_PI_2).abs() < 0.05,
        "quarter {quarter}"
    );
    assert_eq!(
        new_self_intersecting_faces(tube.mesh.positions(), &out.positions, tube.mesh.triangles()),
        0
    );
}

#[test]
fn a_target_tighter_than_the_tube_is_refused() {
    let tube = procedural::straight_bumpy(1.0, 12.0, 32, 200, true);
    let rig = rig(&tube.mesh, None);
    let out = rig
        .deform(&target("Arc(radius: 0.6)"), &no_twist, 1.0)
        .unwrap();
    assert!(out.safety.refused());
    assert!(out.safety.worst_rcc > 1.0);
    assert!(!out.safety.violating_ranges.is_empty());
    let ok = rig
        .deform(&target("Arc(radius: 3.0)"), &no_twist, 1.0)
        .unwrap();
    assert!(!ok.safety.refused(), "{}", ok.safety.describe());
}

#[test]
fn stretch_scales_the_centerline_length() {
    let tube = procedural::straight_bumpy(1.0, 12.0, 32, 200, false);
    let rig = rig(&tube.mesh, None);
    for s in [0.8, 1.5] {
        let out = rig.deform(&target("Line()"), &no_twist, s).unwrap();
        let len = tubemorph::curve::polyline::length(&out.centerline);
        assert!((len / rig.skeleton.length() - s).abs() < 1e-6);
    }
}

#[test]
fn rotating_the_mesh_rotates_the_output() {
    let tube = procedural::arc_tube(0.5, 3.0, 2.0, 24, 160, false);
    let rot = nalgebra::Rotation3::from_euler_angles(0.4, -0.7, 1.1);
    let mut turned = tube.mesh.clone();
    for p in turned.positions_mut() {
        *p = rot * *p + Vector3::new(3.0, -1.0, 2.0);
    }
    let a = rig(&tube.mesh, Some(120))
        .deform(&target("Line()"), &no_twist, 1.0)
        .unwrap();
    let b = rig(&turned, Some(120))
        .deform(&target("Line()"), &no_twist, 1.0)
        .unwrap();
    let all: Vec<usize> = (0..a.positions.len()).collect();
    let rms = aligned_rms(&a.positions, &b.positions, &all);
    assert!(rms < 1e-3, "rms {rms}");
}

#[test]
fn detached_pieces_follow_their_nearest_section_rigidly() {
    // A bent tube plus a small box floating beside its middle: the box is not
    // the tube, so it moves rigidly with the nearest cross section.
    let tube = procedural::arc_tube(1.0, 5.0, 2.0, 32, 200, true);
    let (mut positions, mut triangles) = tube.mesh.clone().into_parts();
    let base = positions.len() as u32;
    let mid = tube.axis[100];
    let corners = [
        (0.0, 0.0, 0.0),
        (0.3, 0.0, 0.0),
        (0.3, 0.3, 0.0),
        (0.0, 0.3, 0.0),
        (0.0, 0.0, 0.3),
        (0.3, 0.0, 0.3),
        (0.3, 0.3, 0.3),
        (0.0, 0.3, 0.3),
    ];
    for (x, y, z) in corners {
        positions.push(mid + Vector3::new(x, y, 2.0 + z));
    }
    for f in [
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ] {
        triangles.push(f.map(|i: u32| base + i));
    }
    let mesh = TriMesh::new(positions, triangles).unwrap();
    let rig = rig(&mesh, None);
    assert_eq!(rig.stats.rigid_vertices, 8);
    let out = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    let b = base as usize;
    for i in 0..8 {
        for j in 0..8 {
            let before = (mesh.positions()[b + i] - mesh.positions()[b + j]).norm();
            let after = (out.positions[b + i] - out.positions[b + j]).norm();
            assert!((before - after).abs() < 1e-9, "box not rigid");
        }
    }
    // It stays beside the straightened tube, at its distance from the centerline.
    let index = tubemorph::mesh::spatial::PointIndex::new(
        &tubemorph::curve::polyline::resample_uniform(&out.centerline, 2000),
    );
    let d = index.nearest(&out.positions[b]).unwrap().1;
    assert!((d - 2.0).abs() < 0.1, "distance {d}");
}

// ---- the region solver (paper §5.2.2) ----
//
// That a rig loaded from the rig cache deforms bit for bit like the one it
// was saved from is `deform::cache::tests::a_loaded_rig_deforms_bit_for_bit_like_the_built_one`
// (src/deform/cache.rs); not repeated here.

use tubemorph::deform::bilaplacian::RegionSystem;
use tubemorph::mesh::operators::{triangle_terms, TriangleTerms};

/// A deterministic generator of numbers in [−1, 1) (xorshift64*).
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        2.0 * (x as f64 / (1u64 << 53) as f64) - 1.0
    }

    fn vector(&mut self) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next())
    }
}

/// One region of a tube's wall and the bending energy written out from its
/// definition, independently of `RegionSystem`: local vertices `0..#U` are
/// the unknowns, `#U..` the fixed ones; `laplacian[k]` is row k of the
/// cotangent Laplacian of the region's sub-mesh and `mass[k]` the mixed
/// Voronoi area of vertex k (Meyer et al. 2003), both computed here.
struct Region {
    system: RegionSystem,
    nu: usize,
    laplacian: Vec<Vec<(usize, f64)>>,
    mass: Vec<f64>,
}

impl Region {
    /// The wall vertices with arc length in `[s0, s1)` are the unknowns; the
    /// other corners of the triangles touching them are fixed.
    fn band(tube: &ProceduralTube, s0: f64, s1: f64) -> Region {
        let mesh = &tube.mesh;
        let unknown: Vec<u32> = (0..mesh.positions().len())
            .filter(|&v| !tube.sweep[v].cap && (s0..s1).contains(&tube.sweep[v].s))
            .map(|v| v as u32)
            .collect();
        let is_unknown = |v: u32| unknown.binary_search(&v).is_ok();
        let tris: Vec<[u32; 3]> = mesh
            .triangles()
            .iter()
            .filter(|t| t.iter().any(|&v| is_unknown(v)))
            .copied()
            .collect();
        let mut fixed: Vec<u32> = tris
            .iter()
            .flatten()
            .copied()
            .filter(|&v| !is_unknown(v))
            .collect();
        fixed.sort_unstable();
        fixed.dedup();
        let terms = triangle_terms(mesh.positions(), &tris);
        let term_refs: Vec<&TriangleTerms> = terms.iter().collect();
        let system = RegionSystem::new(
            mesh.positions(),
            unknown.clone(),
            fixed.clone(),
            &tris,
            &term_refs,
        )
        .expect("factorize");
        // The energy from scratch: cotangents and mixed areas of each triangle.
        let local: std::collections::HashMap<u32, usize> = unknown
            .iter()
            .chain(&fixed)
            .enumerate()
            .map(|(i, &v)| (v, i))
            .collect();
        let n = local.len();
        let mut dense_l = vec![std::collections::BTreeMap::<usize, f64>::new(); n];
        let mut mass = vec![0.0; n];
        for t in &tris {
            let p = t.map(|v| mesh.positions()[v as usize]);
            let l = t.map(|v| local[&v]);
            let angle = |k: usize| {
                let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                a.cross(&b).norm().atan2(a.dot(&b))
            };
            let angles = [angle(0), angle(1), angle(2)];
            let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            for k in 0..3 {
                // The edge opposite corner k weighs ½ cot(angle k).
                let (i, j) = (l[(k + 1) % 3], l[(k + 2) % 3]);
                let w = 0.5 / angles[k].tan();
                *dense_l[i].entry(j).or_default() += w;
                *dense_l[j].entry(i).or_default() += w;
                *dense_l[i].entry(i).or_default() -= w;
                *dense_l[j].entry(j).or_default() -= w;
                let obtuse = angles.iter().position(|&a| a > std::f64::consts::FRAC_PI_2);
                mass[l[k]] += match obtuse {
                    Some(o) if o == k => area / 2.0,
                    Some(_) => area / 4.0,
                    None => {
                        let (e1, e2) = (
                            (p[(k + 1) % 3] - p[k]).norm_squared(),
                            (p[(k + 2) % 3] - p[k]).norm_squared(),
                        );
                        (e1 / angles[(k + 2) % 3].tan() + e2 / angles[(k + 1) % 3].tan()) / 8.0
                    }
                };
            }
        }
        Region {
            nu: unknown.len(),
            system,
            laplacian: dense_l
                .into_iter()
                .map(|r| r.into_iter().collect())
                .collect(),
            mass,
        }
    }

    /// `(L g)_k` for every local vertex.
    fn apply_l(&self, g: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        self.laplacian
            .iter()
            .map(|row| row.iter().map(|&(j, w)| g[j] * w).sum())
            .collect()
    }

    /// E(g) = Σ_k |(L g)_k|² / M_k = gᵀ Lᵀ M⁻¹ L g.
    fn energy(&self, g: &[Vector3<f64>]) -> f64 {
        self.apply_l(g)
            .iter()
            .zip(&self.mass)
            .map(|(x, m)| x.norm_squared() / m)
            .sum()
    }

    /// ½ ∂E/∂g_U = (Lᵀ M⁻¹ L g)_U = Q_UU g_U + Q_UF g_F.
    fn half_gradient(&self, g: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let lg = self.apply_l(g);
        let mut out = vec![Vector3::zeros(); self.nu];
        for (k, row) in self.laplacian.iter().enumerate() {
            for &(u, w) in row.iter().filter(|e| e.0 < self.nu) {
                out[u] += lg[k] * (w / self.mass[k]);
            }
        }
        out
    }

    /// The full local displacement: the solve's `g_U` followed by `g_F`.
    fn solved(&self, g_fixed: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let mut g = self.system.solve(g_fixed);
        assert_eq!(g.len(), self.nu);
        g.extend_from_slice(g_fixed);
        g
    }

    /// Q_UU and Q_UF as dense matrices, column by column from the half gradient.
    fn dense_q(&self) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
        let n = self.laplacian.len();
        let nf = n - self.nu;
        let mut quu = nalgebra::DMatrix::zeros(self.nu, self.nu);
        let mut quf = nalgebra::DMatrix::zeros(self.nu, nf);
        for j in 0..n {
            let mut e = vec![Vector3::zeros(); n];
            e[j] = Vector3::x();
            for (u, col) in self.half_gradient(&e).iter().enumerate() {
                if j < self.nu {
                    quu[(u, j)] = col.x;
                } else {
                    quf[(u, j - self.nu)] = col.x;
                }
            }
        }
        (quu, quf)
    }
}

fn region_tube() -> ProceduralTube {
    // 16 vertices per ring, rings 0.1 apart along an arc of 6.
    procedural::arc_tube(0.5, 4.0, 1.5, 16, 61, false)
}

#[test]
fn region_solve_minimises_the_bending_energy() {
    let tube = region_tube();
    let h = 0.1;
    // 3 rings (48 unknowns: the dense Cholesky), 4 rings (64: sparse) and
    // 20 rings (320: sparse, with fill-in).
    for rings in [3, 4, 20] {
        let s0 = 2.0 - 0.5 * h;
        let region = Region::band(&tube, s0, s0 + rings as f64 * h);
        assert_eq!(region.nu, 16 * rings);
        let nf = region.system.fixed.len();
        assert_eq!(nf, 32, "one ring of fixed vertices on either side");
        assert_eq!(region.laplacian.len(), region.nu + nf);
        let mut noise = Noise(0x9e37_79b9_7f4a_7c15 ^ rings as u64);
        let g_fixed: Vec<Vector3<f64>> = (0..nf).map(|_| noise.vector() * 0.1).collect();
        let g = region.solved(&g_fixed);

        // Residual of Q_UU g_U = −Q_UF g_F, against the size of Q_UF g_F.
        let mut g0 = vec![Vector3::zeros(); region.nu];
        g0.extend_from_slice(&g_fixed);
        let rhs = region
            .half_gradient(&g0)
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let residual = region
            .half_gradient(&g)
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        eprintln!(
            "{} unknowns: residual {:.1e} of {rhs:.1e}",
            region.nu, residual
        );
        assert!(rhs > 1e-3, "a real right-hand side: {rhs}");
        assert!(
            residual < 1e-9 * rhs,
            "{} unknowns: residual {residual}",
            region.nu
        );

        // A minimum: no small step in any direction, either sign, lowers E.
        let e = region.energy(&g);
        let scale = g[..region.nu].iter().map(|v| v.norm()).fold(0.0, f64::max);
        for _ in 0..20 {
            let dir: Vec<Vector3<f64>> = (0..region.nu).map(|_| noise.vector()).collect();
            for step in [1e-4 * scale, -1e-4 * scale, 0.1 * scale] {
                let mut moved = g.clone();
                for (x, d) in moved.iter_mut().zip(&dir) {
                    *x += d * step;
                }
                let e_moved = region.energy(&moved);
                assert!(
                    e_moved >= e * (1.0 - 1e-12),
                    "{} unknowns: a step of {step:.1e} lowers E from {e} to {e_moved}",
                    region.nu
                );
            }
        }

        // The same solution as a dense solve of the system assembled here.
        let (quu, quf) = region.dense_q();
        let chol = quu.clone().cholesky().expect("Q_UU is positive definite");
        let mut worst: f64 = 0.0;
        for c in 0..3 {
            let gf = nalgebra::DVector::from_iterator(nf, g_fixed.iter().map(|v| v[c]));
            let want = chol.solve(&(-(&quf * gf)));
            for u in 0..region.nu {
                worst = worst.max((want[u] - g[u][c]).abs());
            }
        }
        assert!(
            worst < 1e-9 * scale,
            "{} unknowns: {worst:.1e} from the dense solve",
            region.nu
        );

        // A translation of the fixed rings costs no energy (L·1 = 0): the
        // unknowns follow it, up to the solver's ridge of 1e-12 × the mean
        // diagonal (measured: 5e-9 relative on 320 unknowns, 1e-11 on 48).
        let shift = Vector3::new(0.3, -0.2, 0.1);
        let g = region.solved(&vec![shift; nf]);
        let off = g[..region.nu]
            .iter()
            .map(|v| (v - shift).norm())
            .fold(0.0, f64::max);
        eprintln!("{} unknowns: a translation is off by {off:.1e}", region.nu);
        assert!(
            off < 1e-7 * shift.norm(),
            "{} unknowns: a translation is off by {off:.1e}",
            region.nu
        );
    }
}

// ---- invariance ----

fn rig_fixing(mesh: &TriMesh, fixing: tubemorph::deform::Fixing) -> Rig {
    Rig::build(
        mesh,
        &RigSettings {
            fixing,
            ..Default::default()
        },
    )
    .expect("rig")
}

#[test]
fn the_rig_is_invariant_to_scale() {
    use tubemorph::deform::Fixing;
    let tube = procedural::helix_tube(0.5, 3.0, 4.0, 1.0, 24, 240, false);
    let size = tube.mesh.diagonal();
    // (target at scale s, whether the fold check refuses it): a helix and an
    // arc both looser than the tube, a line, and an arc far tighter than the
    // tube's radius.
    let targets = |s: f64| {
        [
            (
                format!("Helix(radius: {}, pitch: {})", 2.0 * s, 3.0 * s),
                false,
            ),
            (format!("Arc(radius: {})", 4.0 * s), false),
            ("Line()".to_string(), false),
            (format!("Arc(radius: {})", 0.3 * s), true),
        ]
    };
    // `Sweep` (the default) fixes nearly every vertex; `Band` leaves most to
    // the regions' bending-energy solve.
    for fixing in [Fixing::Sweep, Fixing::Band] {
        let build = |s: f64| {
            let mut mesh = tube.mesh.clone();
            for p in mesh.positions_mut() {
                *p = Point3::from(p.coords * s);
            }
            let rig = rig_fixing(&mesh, fixing);
            let frames: Vec<_> = targets(s)
                .iter()
                .map(|(t, refused)| {
                    let out = rig.deform(&target(t), &|a| 0.5 * a, 1.1).unwrap();
                    let why = out.safety.describe();
                    assert_eq!(
                        out.safety.refused(),
                        *refused,
                        "{fixing:?} ×{s}, {t}: {why}"
                    );
                    out
                })
                .collect();
            (rig, frames)
        };
        let (rig1, frames1) = build(1.0);
        if fixing == Fixing::Band {
            assert!(rig1.stats.regions > 10, "{:?}", rig1.stats);
        }
        // Scaling by a power of two rounds nothing: the rig must then be the
        // same bit for bit (no absolute threshold anywhere). Scaling by 10^±3
        // rounds every coordinate, which moves discrete choices a little (the
        // median radius of the initial centerline by 1.5e-5 relative):
        // measured within 6.6e-7 of the tube's size.
        for (s, tol) in [
            (1.0 / 1024.0, 0.0),
            (1024.0, 0.0),
            (1e-3, 2e-6),
            (1e3, 2e-6),
        ] {
            let (rig, frames) = build(s);
            let what = format!("{fixing:?} ×{s}");
            assert_eq!(
                rig.stats.fixed_vertices, rig1.stats.fixed_vertices,
                "{what}"
            );
            assert_eq!(rig.stats.regions, rig1.stats.regions, "{what}");
            assert_eq!(
                rig.stats.largest_region, rig1.stats.largest_region,
                "{what}"
            );
            assert_eq!(
                rig.stats.rigid_vertices, rig1.stats.rigid_vertices,
                "{what}"
            );
            assert_eq!(
                rig.skeleton.centerline.len(),
                rig1.skeleton.centerline.len()
            );
            for ((a, b), (t, _)) in frames.iter().zip(&frames1).zip(targets(s)) {
                let worst = a
                    .positions
                    .iter()
                    .zip(&b.positions)
                    .map(|(p, q)| (p.coords / s - q.coords).norm())
                    .fold(0.0, f64::max);
                eprintln!(
                    "{what}, {t}: positions / s within {:.1e} of the tube's size",
                    worst / size
                );
                assert!(
                    worst <= tol * size,
                    "{what}, {t}: positions / s off by {worst:.3e}"
                );
                // The fold check is dimensionless (it refuses at κ·r·cos θ = 1):
                // the same verdict, the same sections, the same worst value.
                let (x, y) = (&a.safety, &b.safety);
                assert_eq!(x.refused(), y.refused(), "{what}, {t}");
                assert_eq!(x.violating_sections, y.violating_sections, "{what}, {t}");
                assert!(
                    (x.worst_rcc - y.worst_rcc).abs() <= tol,
                    "{what}, {t}: worst RCC {} vs {}",
                    x.worst_rcc,
                    y.worst_rcc
                );
            }
        }
    }
}

#[test]
fn deform_gives_the_same_positions_with_one_and_two_threads() {
    // `Band` fixing: most of the wall is solved region by region, in parallel.
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 32, 240, true);
    let band = tubemorph::deform::Fixing::Band;
    let targets = [
        target("Helix(radius: 3.0, pitch: 5.0)"),
        target("Line()"),
        target("Geodesic(from: Source, to: Sine(amplitude: 2.0, wavelength: 12.0), t: 0.5)"),
    ];
    let pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    let deform_all = |rig: &Rig| {
        targets
            .iter()
            .map(|t| {
                let mut out = rig.deform(t, &|a| 0.3 * a, 1.05).unwrap();
                rig.audit(&mut out, tubemorph::mesh::intersect::Threads::All);
                out
            })
            .collect::<Vec<_>>()
    };
    let rig2 = pool(2).install(|| rig_fixing(&tube.mesh, band));
    let st = &rig2.stats;
    assert!(
        st.regions > 10 && st.fixed_vertices > 1000,
        "work to split: {st:?}"
    );
    let one = pool(1).install(|| deform_all(&rig2));
    let two = pool(2).install(|| deform_all(&rig2));
    // A rig built on one thread is the same rig.
    let rig1 = pool(1).install(|| rig_fixing(&tube.mesh, band));
    let built_on_one = pool(2).install(|| deform_all(&rig1));
    for k in 0..targets.len() {
        for other in [&two[k], &built_on_one[k]] {
            assert_eq!(one[k].positions, other.positions, "target {k}");
            assert_eq!(one[k].centerline, other.centerline, "target {k}");
            let (a, b) = (&one[k].safety, &other.safety);
            assert_eq!(a.worst_rcc.to_bits(), b.worst_rcc.to_bits(), "target {k}");
            assert_eq!(a.new_crossing_faces, b.new_crossing_faces, "target {k}");
        }
        assert_ne!(
            one[k].positions,
            tube.mesh.positions(),
            "target {k} moves the tube"
        );
    }
}
