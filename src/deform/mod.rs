//! Stage 3: deformation (paper §5). A [`Rig`] is built once from a mesh —
//! skeleton, fixed vertices, regions and their factorized bending-energy
//! systems — and then [`Rig::deform`] maps the tube onto any target curve
//! cheaply, once per animation frame.
//!
//! ```
//! use tubemorph::mesh::procedural;
//! use tubemorph::curve::Target;
//! use tubemorph::deform::{Rig, RigSettings};
//! let tube = procedural::arc_tube(0.5, 4.0, 1.5, 24, 120, false);
//! let rig = Rig::build(&tube.mesh, &RigSettings::default()).unwrap();
//! let line = Target::parse("Line()").unwrap().load_files(std::path::Path::new(".")).unwrap();
//! let frame = rig.deform(&line, &|_| 0.0, 1.0).unwrap();
//! assert_eq!(frame.positions.len(), tube.mesh.positions().len());
//! assert!(!frame.safety.refused());
//! ```

pub mod bilaplacian;
pub mod cache;
pub mod fixed;
pub mod safety;
mod slerp;
pub mod sweep;

use crate::curve::frames::{rotation_minimizing_frames, Frame};
use crate::curve::kabsch::{fit_rigid, Rigid};
use crate::curve::polyline;
use crate::curve::target::{place, CurveError, ResolvedTarget};
use crate::mesh::intersect::{self, Threads};
use crate::mesh::spatial::PointIndex;
use crate::mesh::weld::Weld;
use crate::mesh::{operators, topology, TriMesh};
use crate::skeleton::{
    extract_skeleton_of_welded, weld_settings, Skeleton, SkeletonError, SkeletonSettings,
};
use crate::util::timing::ms;
use bilaplacian::RegionSystem;
use fixed::FixedVertex;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use std::time::Instant;

pub use fixed::Fixing;
pub use safety::Safety;

/// Errors while building a rig or deforming.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DeformError {
    /// The skeleton could not be extracted.
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    /// The target curve cannot be sampled.
    #[error(transparent)]
    Curve(#[from] crate::curve::target::CurveError),
    /// A stretch that is not a positive number.
    #[error("stretch must be a positive number, got {0}")]
    Stretch(f64),
    /// A vertex whose deformed position is not finite.
    #[error("vertex {0} gets a non-finite position (is a target parameter too large?)")]
    NonFiniteVertex(usize),
    /// A bug in tubemorph; please report it with the input mesh.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

/// Settings of the rig.
#[derive(Clone, Debug)]
pub struct RigSettings {
    pub skeleton: SkeletonSettings,
    /// ε as a multiple of the section spacing (paper: 0.1), for [`Fixing::Band`].
    pub epsilon_factor: f64,
    /// Which vertices the skeleton fixes.
    pub fixing: Fixing,
}

impl Default for RigSettings {
    fn default() -> Self {
        RigSettings {
            skeleton: SkeletonSettings::default(),
            epsilon_factor: 0.1,
            fixing: Fixing::Sweep,
        }
    }
}

/// Counts and timings of the rig, for reports.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct RigStats {
    pub fixed_vertices: usize,
    pub regions: usize,
    /// Vertices that follow one section rigidly (regions without a fixed vertex, other components).
    pub rigid_vertices: usize,
    pub largest_region: usize,
    pub epsilon: f64,
    /// Why the tube's other vertices were left to the bending energy.
    pub free_vertices: fixed::FixingStats,
    pub timings_ms: Vec<(String, f64)>,
}

/// A vertex set that moves with one cross section's rigid motion.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct RigidGroup {
    section: usize,
    vertices: Vec<u32>,
}

/// Skeleton, frames and factorizations of one mesh: built once, then deformed cheaply per frame.
/// `Rig` is `Send + Sync`; deform frames from several threads at once.
///
/// The rig works on the input welded by position ([`Rig::weld`]): its
/// `skeleton`, [`Rig::fixed_vertices`] and internal systems refer to the
/// welded vertices. Everything else is in the input's order: positions from
/// [`Rig::deform`] and [`Rig::map_vertices`] (`#V_in`, every copy of a welded
/// vertex bit-identical), [`Rig::rest_positions`], [`Rig::triangles`] and
/// [`Rig::region_of_vertices`].
pub struct Rig {
    /// The skeleton, on the welded vertices (`in_tube` and `loop_edges` use welded ids).
    pub skeleton: Skeleton,
    /// The input and its welded surface.
    weld: Weld,
    rest: Vec<Point3<f64>>,
    fixed: Vec<FixedVertex>,
    regions: Vec<RegionSystem>,
    /// For each region: the section whose motion stands in when its fixed vertices fix no rotation.
    region_sections: Vec<usize>,
    rigid: Vec<RigidGroup>,
    /// Direction the source first bends toward (its Frenet normal near the start, or the RMF normal).
    reference_normal: Vector3<f64>,
    pub stats: RigStats,
    /// The welded surface's audit and the faces that cross in the rest mesh (found at the first audit).
    rest_crossings: std::sync::OnceLock<(intersect::Audit, Vec<bool>)>,
    /// A k-d tree of the rest centerline points: the regions' sections at
    /// build, the audit's sections of crossing faces.
    centre_index: PointIndex,
    /// The section loops' balls, for each frame's RCC.
    loop_balls: safety::LoopBalls,
}

/// One deformed frame.
#[derive(Clone, Debug)]
pub struct Deformed {
    /// New positions, in the input's vertex order, `#V_in` (copies of a welded vertex identical).
    pub positions: Vec<Point3<f64>>,
    /// The target centerline samples, `#N`.
    pub centerline: Vec<Point3<f64>>,
    /// The new frames (target RMF with twist), `#N`.
    pub frames: Vec<Frame>,
    /// RCC on the deformed skeleton.
    pub safety: Safety,
}

impl Rig {
    /// Build the rig: skeleton, fixed vertices, regions, factorizations.
    ///
    /// # Errors
    /// Skeleton extraction errors; `Internal` if a factorization fails.
    pub fn build(mesh: &TriMesh, settings: &RigSettings) -> Result<Rig, DeformError> {
        let t_all = Instant::now();
        let weld = Weld::new(mesh, weld_settings(&settings.skeleton)?);
        Self::from_weld(weld, settings, t_all)
    }

    /// Build the rig of an already welded input (a [`Weld`] of it with the
    /// settings' tolerance, say), timing from `t_all`.
    ///
    /// # Errors
    /// As [`Rig::build`].
    pub fn from_weld(
        weld: Weld,
        settings: &RigSettings,
        t_all: Instant,
    ) -> Result<Rig, DeformError> {
        let skeleton = extract_skeleton_of_welded(&weld.mesh, &settings.skeleton)?;
        Self::on_weld(weld, skeleton, settings, t_all)
    }

    /// Build the rig on an already extracted skeleton of `mesh` (from
    /// [`crate::skeleton::extract_skeleton`] with the same settings).
    ///
    /// # Errors
    /// `Internal` if a factorization fails; `Skeleton` for a bad weld tolerance.
    pub fn from_skeleton(
        mesh: &TriMesh,
        skeleton: Skeleton,
        settings: &RigSettings,
        t_all: Instant,
    ) -> Result<Rig, DeformError> {
        let weld = Weld::new(mesh, weld_settings(&settings.skeleton)?);
        let skeleton = skeleton.on_welded(&weld);
        Self::on_weld(weld, skeleton, settings, t_all)
    }

    /// The rig on `weld.mesh` with its `skeleton` (welded ids).
    fn on_weld(
        weld: Weld,
        skeleton: Skeleton,
        settings: &RigSettings,
        t_all: Instant,
    ) -> Result<Rig, DeformError> {
        let mesh = &weld.mesh;
        let mut stats = RigStats::default();
        stats.timings_ms.push(("skeleton".into(), ms(t_all)));
        let n_v = mesh.positions.len();
        // ε: the paper's 0.1 × spacing, but at least half an edge so each band is closed on coarse meshes.
        let t = Instant::now();
        let h = skeleton.spacing;
        let epsilon = (settings.epsilon_factor * h)
            .max(0.5 * mesh.mean_edge_length())
            .min(0.5 * h);
        stats.epsilon = epsilon;
        let candidates: Vec<usize> = (0..n_v).filter(|&v| skeleton.in_tube[v]).collect();
        let adjacency = topology::vertex_adjacency(mesh);
        let (fixed, fixing_stats) = fixed::select_fixed(
            &skeleton,
            &mesh.positions,
            &adjacency,
            &candidates,
            epsilon,
            settings.fixing,
        );
        let mut is_fixed = vec![false; n_v];
        for f in &fixed {
            is_fixed[f.vertex as usize] = true;
        }
        stats.fixed_vertices = fixed.len();
        stats.free_vertices = fixing_stats;
        stats.timings_ms.push(("fixed_vertices".into(), ms(t)));

        // Regions: connected components of the tube's free vertices.
        let t = Instant::now();
        let mut vertex_triangles: Vec<Vec<u32>> = vec![Vec::new(); n_v];
        for (f, tri) in mesh.triangles.iter().enumerate() {
            for &v in tri {
                vertex_triangles[v as usize].push(f as u32);
            }
        }
        let mut region_of = vec![u32::MAX; n_v];
        let mut region_members: Vec<Vec<u32>> = Vec::new();
        for start in 0..n_v {
            if !skeleton.in_tube[start] || is_fixed[start] || region_of[start] != u32::MAX {
                continue;
            }
            let id = region_members.len() as u32;
            let mut members = vec![start as u32];
            region_of[start] = id;
            let mut k = 0;
            while k < members.len() {
                let v = members[k] as usize;
                k += 1;
                for &w in &adjacency.neighbors[adjacency.offsets[v]..adjacency.offsets[v + 1]] {
                    let w = w as usize;
                    if !is_fixed[w] && region_of[w] == u32::MAX && skeleton.in_tube[w] {
                        region_of[w] = id;
                        members.push(w as u32);
                    }
                }
            }
            region_members.push(members);
        }
        let centre_index = PointIndex::new(&skeleton.centerline);
        let nearest_section = |pts: &mut dyn Iterator<Item = Point3<f64>>| -> usize {
            let (sum, count) = pts.fold((Vector3::zeros(), 0usize), |(s, c), p| {
                (s + p.coords, c + 1)
            });
            let centroid = Point3::from(sum / count.max(1) as f64);
            centre_index.nearest(&centroid).map_or(0, |x| x.0)
        };
        let terms = operators::triangle_terms(&mesh.positions, &mesh.triangles);
        let mut rigid: Vec<RigidGroup> = Vec::new();
        let mut jobs: Vec<(Vec<u32>, Vec<u32>, Vec<u32>)> = Vec::new();
        for members in region_members {
            let id = region_of[members[0] as usize];
            let mut tris: Vec<u32> = members
                .iter()
                .flat_map(|&v| vertex_triangles[v as usize].iter().copied())
                .collect();
            tris.sort_unstable();
            tris.dedup();
            let mut boundary: Vec<u32> = tris
                .iter()
                .flat_map(|&f| mesh.triangles[f as usize])
                .filter(|&v| region_of[v as usize] != id)
                .collect();
            boundary.sort_unstable();
            boundary.dedup();
            if boundary.is_empty() {
                let section =
                    nearest_section(&mut members.iter().map(|&v| mesh.positions[v as usize]));
                rigid.push(RigidGroup {
                    section,
                    vertices: members,
                });
            } else {
                jobs.push((members, boundary, tris));
            }
        }
        // Other components follow their nearest section rigidly.
        let others: Vec<usize> = (0..n_v).filter(|&v| !skeleton.in_tube[v]).collect();
        if !others.is_empty() {
            let comps = topology::connected_components(mesh);
            let mut by_comp: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
            for v in others {
                by_comp.entry(comps.label[v]).or_default().push(v as u32);
            }
            for (_, vertices) in by_comp {
                let section =
                    nearest_section(&mut vertices.iter().map(|&v| mesh.positions[v as usize]));
                rigid.push(RigidGroup { section, vertices });
            }
        }
        stats.rigid_vertices = rigid.iter().map(|g| g.vertices.len()).sum();
        stats.timings_ms.push(("regions".into(), ms(t)));

        let t = Instant::now();
        let built: Result<Vec<(RegionSystem, usize)>, DeformError> = jobs
            .into_par_iter()
            .map(|(unknown, boundary, tris)| {
                let tri_list: Vec<[u32; 3]> =
                    tris.iter().map(|&f| mesh.triangles[f as usize]).collect();
                let term_list: Vec<&operators::TriangleTerms> =
                    tris.iter().map(|&f| &terms[f as usize]).collect();
                let section =
                    nearest_section(&mut unknown.iter().map(|&v| mesh.positions[v as usize]));
                RegionSystem::new(&mesh.positions, unknown, boundary, &tri_list, &term_list)
                    .map(|r| (r, section))
            })
            .collect();
        let (regions, region_sections): (Vec<RegionSystem>, Vec<usize>) =
            built?.into_iter().unzip();
        stats.regions = regions.len();
        stats.largest_region = regions.iter().map(|r| r.unknown.len()).max().unwrap_or(0);
        stats.timings_ms.push(("factorize".into(), ms(t)));
        let loop_balls = safety::LoopBalls::new(&skeleton);
        stats.timings_ms.push(("total".into(), ms(t_all)));
        let reference_normal = start_bend_direction(&skeleton);
        Ok(Rig {
            skeleton,
            rest: mesh.positions.clone(),
            weld,
            fixed,
            regions,
            region_sections,
            rigid,
            reference_normal,
            stats,
            rest_crossings: Default::default(),
            centre_index,
            loop_balls,
        })
    }

    /// The self-intersection audit of a deformed frame: counts the faces
    /// that cross in `frame` but not in the rest mesh (the rest mesh's
    /// crossings are found once and kept) and where they lie along the target,
    /// into `frame.safety` (whose [`Safety::refused`] then accounts for them).
    /// `threads`: [`Threads::One`] for frames that run side by side.
    pub fn audit(&self, frame: &mut Deformed, threads: Threads) {
        let (audit, rest) = self.rest_crossings();
        // On the welded surface: seam copies are one vertex there.
        let welded = self.weld.compress(&frame.positions);
        let new = audit.new_faces(rest, &welded, threads);
        let n = frame.centerline.len();
        let h = polyline::length(&frame.centerline) / (n - 1).max(1) as f64;
        let spans: Vec<(usize, usize)> = new
            .iter()
            .map(|&f| {
                let i = self.section_of_face(f);
                (i, i)
            })
            .collect();
        frame.safety.new_crossing_faces = Some(new.len());
        frame.safety.crossing_ranges = crate::skeleton::section_ranges(spans, h, n);
    }

    /// The welded surface's audit (shaped by the rest mesh) and the rest
    /// mesh's crossing faces, found on first use and kept.
    fn rest_crossings(&self) -> (&intersect::Audit, &[bool]) {
        let (audit, rest) = self.rest_crossings.get_or_init(|| {
            let audit = intersect::Audit::new(&self.weld.mesh.positions, &self.weld.mesh.triangles);
            let rest = audit.faces(&self.weld.mesh.positions, Threads::All);
            (audit, rest)
        });
        (audit, rest)
    }

    /// What [`Rig::audit`] finds once and keeps (the rest mesh's
    /// crossings), found now. Call it before auditing frames on rayon's
    /// workers: the audit runs on rayon itself, and a worker that waited on
    /// a lazy initialization it had started further up its own stack would
    /// wait for ever.
    pub fn prepare_audit(&self) {
        self.rest_crossings();
    }

    /// The section nearest to a face's rest centroid (through its vertices' sweep parameters where fixed).
    fn section_of_face(&self, f: usize) -> usize {
        let index = &self.centre_index;
        let c = self.weld.mesh.triangles[f]
            .iter()
            .fold(Vector3::zeros(), |a, &v| {
                a + self.weld.mesh.positions[v as usize].coords
            })
            / 3.0;
        index.nearest(&Point3::from(c)).map_or(0, |x| x.0)
    }

    /// The fixed vertices: each with its centerline parameter and offset
    /// (vertex ids are welded: see [`Rig::weld`]).
    pub fn fixed_vertices(&self) -> &[FixedVertex] {
        &self.fixed
    }

    /// The input, its welded surface and the maps between them.
    pub fn weld(&self) -> &Weld {
        &self.weld
    }

    /// For each input vertex, the region it was solved in (`None` for fixed and rigid vertices), `#V_in`.
    pub fn region_of_vertices(&self) -> Vec<Option<u32>> {
        let mut out = vec![None; self.rest.len()];
        for (r, region) in self.regions.iter().enumerate() {
            for &v in &region.unknown {
                out[v as usize] = Some(r as u32);
            }
        }
        self.weld.expand(&out)
    }

    /// The input's rest positions, `#V_in`.
    pub fn rest_positions(&self) -> &[Point3<f64>] {
        &self.weld.input.positions
    }

    /// The input's triangles, `#F_in`.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.weld.input.triangles
    }

    /// The target centerline samples and new frames for `target`, `twist` and `stretch`.
    ///
    /// `twist(a)` is the twist in radians at arc-length fraction `a ∈ [0, 1]`
    /// (0 at the start keeps the first section where it is).
    ///
    /// # Errors
    /// `Target` when `stretch` is not positive or the target cannot be sampled.
    pub fn target_skeleton(
        &self,
        target: &ResolvedTarget,
        twist: &dyn Fn(f64) -> f64,
        stretch: f64,
    ) -> Result<(Vec<Point3<f64>>, Vec<Frame>), DeformError> {
        if !(stretch.is_finite() && stretch > 0.0) {
            return Err(DeformError::Stretch(stretch));
        }
        let sk = &self.skeleton;
        let n = sk.centerline.len();
        let p0 = sk.centerline[0];
        let points: Vec<Point3<f64>> = match target {
            ResolvedTarget::Source => sk
                .centerline
                .iter()
                .map(|p| p0 + (p - p0) * stretch)
                .collect(),
            other => {
                // A geodesic with a `Source` end needs the (stretched) source in canonical space.
                let source = other.uses_source().then(|| {
                    let stretched: Vec<Point3<f64>> = sk
                        .centerline
                        .iter()
                        .map(|p| p0 + (p - p0) * stretch)
                        .collect();
                    crate::curve::target::canonical_from_world(
                        &stretched,
                        sk.tangents[0],
                        self.reference_normal,
                    )
                });
                let canonical = other.canonical(sk.length() * stretch, n, source.as_ref())?;
                place(&canonical, p0, sk.tangents[0], self.reference_normal)
            }
        };
        check_target_samples(&points, sk.length() * stretch, sk.stats.typical_radius)?;
        let tangents = if matches!(target, ResolvedTarget::Source) {
            sk.tangents.clone()
        } else {
            polyline::tangents(&points)
        };
        let rmf = if matches!(target, ResolvedTarget::Source) && stretch == 1.0 {
            sk.frames.clone()
        } else {
            rotation_minimizing_frames(&points, &tangents, sk.frames[0].u)
        };
        let frames = rmf
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let a = twist(i as f64 / (n - 1).max(1) as f64);
                if a == 0.0 {
                    *f
                } else {
                    f.twisted(a)
                }
            })
            .collect();
        Ok((points, frames))
    }

    /// Deform the mesh onto `target` with `twist` (radians at arc-length
    /// fraction) and `stretch` (target length / source length).
    ///
    /// The result always holds positions; check `safety.refused()` before
    /// using them: a refused frame would fold the surface.
    ///
    /// # Errors
    /// `Target` for an unusable target or stretch.
    pub fn deform(
        &self,
        target: &ResolvedTarget,
        twist: &dyn Fn(f64) -> f64,
        stretch: f64,
    ) -> Result<Deformed, DeformError> {
        let (centerline, frames) = self.target_skeleton(target, twist, stretch)?;
        let keeps_source = matches!(target, ResolvedTarget::Source) && stretch == 1.0;
        Ok(self.deform_onto(centerline, frames, keeps_source))
    }

    /// Deform the mesh onto already sampled target centerline points and
    /// frames (`#N` each, as [`Self::target_skeleton`] gives them), with the
    /// fold check; `keeps_source` marks a frame that is the source's own
    /// shape (not judged by the RCC).
    pub fn deform_onto(
        &self,
        centerline: Vec<Point3<f64>>,
        frames: Vec<Frame>,
        keeps_source: bool,
    ) -> Deformed {
        let motions = self.section_motions(&centerline, &frames);
        let mut safety = safety::check(
            &self.skeleton,
            &self.loop_balls,
            &centerline,
            &motions,
            keeps_source,
        );
        let (welded, any_non_finite) = self.map_with_motions(&centerline, &motions);
        let positions = self.weld.expand_owned(welded);
        // Seen as the vertices were written; counted on the input's only
        // then (a weld repeats some, and a later write may replace one).
        safety.non_finite_vertices = if any_non_finite {
            positions.iter().filter(|p| !is_finite(p)).count()
        } else {
            0
        };
        Deformed {
            positions,
            centerline,
            frames,
            safety,
        }
    }

    /// The rigid motion of every cross section for new centerline samples and
    /// frames: `x ↦ to + rotation·(x − from)` with `rotation = NEWF·RMFᵀ`.
    ///
    /// A run of interpolated (tilted) sections instead turns by the slerp of
    /// the motions of the orthogonal sections bounding it, so the tilted
    /// planes keep turning evenly on the target as they did on the source.
    pub fn section_motions(&self, centerline: &[Point3<f64>], frames: &[Frame]) -> Vec<Motion> {
        let sk = &self.skeleton;
        let n = centerline.len();
        let quat = |m: nalgebra::Matrix3<f64>| {
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m))
        };
        let mut rotations: Vec<UnitQuaternion<f64>> = (0..n)
            .map(|i| quat(frames[i].matrix() * sk.frames[i].matrix().transpose()))
            .collect();
        let mut i = 0;
        while i < n {
            if !sk.sections[i].interpolated {
                i += 1;
                continue;
            }
            let start = i;
            while i < n && sk.sections[i].interpolated {
                i += 1;
            }
            let (l, r) = (start.checked_sub(1), (i < n).then_some(i));
            for j in start..i {
                rotations[j] = match (l, r) {
                    (Some(l), Some(r)) => {
                        let w = (j - l) as f64 / (r - l) as f64;
                        rotations[l]
                            .try_slerp(&rotations[r], w, 1e-12)
                            .unwrap_or(rotations[l])
                    }
                    (Some(l), None) => rotations[l],
                    (None, Some(r)) => rotations[r],
                    (None, None) => rotations[j],
                };
            }
        }
        (0..n)
            .map(|i| Motion {
                rotation: rotations[i],
                from: sk.centerline[i],
                to: centerline[i],
            })
            .collect()
    }

    /// Map every vertex given the new centerline samples and frames, `#V_in`
    /// in the input's order.
    pub fn map_vertices(&self, centerline: &[Point3<f64>], frames: &[Frame]) -> Vec<Point3<f64>> {
        let motions = self.section_motions(centerline, frames);
        self.weld
            .expand_owned(self.map_with_motions(centerline, &motions).0)
    }

    /// The welded vertices' new positions (`#V_w`), and whether any value
    /// written on the way was not finite.
    fn map_with_motions(
        &self,
        centerline: &[Point3<f64>],
        motions: &[Motion],
    ) -> (Vec<Point3<f64>>, bool) {
        let n = centerline.len();
        let spans: Vec<SweepSpan> = (0..n)
            .map(|i| SweepSpan::new(i, centerline, motions))
            .collect();
        // Every vertex is fixed, rigid or solved; the rest positions only
        // stand in for any that is none of them. One parallel pass, block by
        // block, writes each vertex once: the fixed vertices are in
        // increasing vertex order, so each block's are one run of them, and
        // the rest position fills the gaps between them. The buffer starts
        // as untouched zero pages (no copy of the rest positions first).
        let mut out = zeroed_points(self.rest.len());
        const BLOCK: usize = 8192;
        let (fixed, rest) = (&self.fixed[..], &self.rest[..]);
        let mut any_non_finite = out
            .par_chunks_mut(BLOCK)
            .enumerate()
            .map(|(b, block)| {
                let lo = b * BLOCK;
                let start = fixed.partition_point(|f| (f.vertex as usize) < lo);
                let mut run = fixed[start..].iter().peekable();
                let mut any = false;
                for (k, slot) in block.iter_mut().enumerate() {
                    *slot = match run.next_if(|f| f.vertex as usize == lo + k) {
                        Some(f) => spans[f.segment as usize].sweep(f),
                        None => rest[lo + k],
                    };
                    any |= !is_finite(slot);
                }
                any
            })
            .reduce(|| false, |a, b| a || b);
        let mut set = |out: &mut [Point3<f64>], v: u32, p: Point3<f64>| {
            any_non_finite |= !is_finite(&p);
            out[v as usize] = p;
        };
        let rigid_motions: Vec<Rigid> = motions.iter().map(Motion::rigid).collect();
        for g in &self.rigid {
            let m = &rigid_motions[g.section];
            for &v in &g.vertices {
                set(&mut out, v, m.apply(&self.rest[v as usize]));
            }
        }
        let solved: Vec<Vec<Point3<f64>>> = self
            .regions
            .par_iter()
            .zip(self.region_sections.par_iter())
            .map(|(region, &section)| {
                let from = &region.rest_fixed;
                let to = region.fixed_positions(&out);
                let t = fit_rigid(from, &to).unwrap_or(rigid_motions[section]);
                let g_fixed: Vec<Vector3<f64>> =
                    from.iter().zip(&to).map(|(a, b)| b - t.apply(a)).collect();
                let g = region.solve(&g_fixed);
                region
                    .unknown
                    .iter()
                    .zip(g)
                    .map(|(&v, gv)| t.apply(&self.rest[v as usize]) + gv)
                    .collect()
            })
            .collect();
        for (region, pts) in self.regions.iter().zip(solved) {
            for (&v, p) in region.unknown.iter().zip(pts) {
                set(&mut out, v, p);
            }
        }
        (out, any_non_finite)
    }
}

/// A sampled target the deformation cannot follow: a non-finite point,
/// samples that collapse (a length or a bend radius far below the tube's
/// radius), or a length that is not the one asked for.
fn check_target_samples(
    points: &[Point3<f64>],
    length: f64,
    radius: f64,
) -> Result<(), DeformError> {
    if let Some(i) = points.iter().position(|p| !is_finite(p)) {
        return Err(CurveError::NotFinite {
            sample: i,
            of: points.len(),
        }
        .into());
    }
    let n = points.len().max(2);
    let h = length / (n - 1) as f64;
    let scale = radius.max(1e-300);
    if !(length.is_finite() && length > 1e-6 * scale && length < 1e9 * scale) {
        return Err(CurveError::LengthOutOfReach { length, radius }.into());
    }
    // Consecutive samples must be about one spacing apart: a curve that
    // bends with a radius far below the tube's (or overflows) collapses.
    if let Some(i) = points.windows(2).position(|w| {
        (w[1] - w[0]).norm().partial_cmp(&(0.01 * h)) != Some(std::cmp::Ordering::Greater)
    }) {
        return Err(CurveError::Collapses { at: i as f64 * h }.into());
    }
    let got = polyline::length(points);
    if (got - length).abs() > 0.05 * length {
        return Err(CurveError::Undersampled {
            samples: n,
            got,
            want: length,
            spacing: h,
        }
        .into());
    }
    Ok(())
}

/// The rigid motion of one cross section: `x ↦ to + rotation·(x − from)`.
#[derive(Clone, Copy, Debug)]
pub struct Motion {
    pub rotation: UnitQuaternion<f64>,
    pub from: Point3<f64>,
    pub to: Point3<f64>,
}

impl Motion {
    /// Apply the motion to a point.
    pub fn apply(&self, x: &Point3<f64>) -> Point3<f64> {
        self.to + self.rotation * (x - self.from)
    }

    /// As a rotation matrix and translation.
    pub fn rigid(&self) -> Rigid {
        let rotation = self.rotation.to_rotation_matrix().into_inner();
        Rigid {
            rotation,
            translation: self.to.coords - rotation * self.from.coords,
        }
    }
}

/// One centerline segment's share of a frame's sweep: its start, its
/// direction, its start section's rotation and the slerp to the next.
struct SweepSpan {
    start: Point3<f64>,
    step: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    /// `None` for the last sample (no segment after it).
    turn: Option<slerp::SegmentSlerp>,
}

impl SweepSpan {
    fn new(i: usize, centerline: &[Point3<f64>], motions: &[Motion]) -> SweepSpan {
        let j = (i + 1).min(centerline.len() - 1);
        SweepSpan {
            start: centerline[i],
            step: centerline[j] - centerline[i],
            rotation: motions[i].rotation,
            turn: (i != j)
                .then(|| slerp::SegmentSlerp::new(&motions[i].rotation, &motions[j].rotation)),
        }
    }

    /// Where the fixed vertex `f` (in this segment) goes: the interpolated
    /// centre plus its offset turned by the slerped rotation.
    #[inline]
    fn sweep(&self, f: &FixedVertex) -> Point3<f64> {
        let c = self.start + self.step * f.weight;
        let q = match &self.turn {
            Some(turn) if f.weight != 0.0 => turn.at(f.weight).unwrap_or(self.rotation),
            _ => self.rotation,
        };
        c + q * f.offset
    }
}

fn is_finite(p: &Point3<f64>) -> bool {
    p.coords.iter().all(|c| c.is_finite())
}

/// `n` points at the origin in freshly allocated zero pages (no pass over
/// the memory: the kernel supplies zeros on first touch).
fn zeroed_points(n: usize) -> Vec<Point3<f64>> {
    bytemuck::allocation::cast_vec(vec![0.0f64; 3 * n])
}

/// The direction the source centerline first bends toward: its Frenet
/// normal at the start, estimated robustly by a curvature-weighted linear fit
/// of the normal's angle in the RMF over the first tenth of the curve,
/// evaluated at the start. A source that does not bend gives the first RMF normal.
fn start_bend_direction(sk: &Skeleton) -> Vector3<f64> {
    let n = sk.centerline.len();
    let window = (n / 10).max(4).min(n - 1);
    let mut rows: Vec<(f64, f64, f64)> = Vec::new(); // (s, angle, weight)
    let mut last: Option<f64> = None;
    for i in 1..window {
        let (k, nrm, f) = (sk.curvature[i], sk.normals[i], sk.frames[i]);
        if k <= 0.0 || nrm.norm() < 0.5 {
            continue;
        }
        let mut a = nrm.dot(&f.v).atan2(nrm.dot(&f.u));
        if let Some(prev) = last {
            a = prev + (a - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
        }
        last = Some(a);
        rows.push((i as f64 * sk.spacing, a, k));
    }
    let weight: f64 = rows.iter().map(|r| r.2).sum();
    let mean_k = weight / rows.len().max(1) as f64;
    if rows.len() < 3 || mean_k * sk.length() < 0.5 {
        return sk.frames[0].u;
    }
    let (ms, ma) = rows
        .iter()
        .fold((0.0, 0.0), |(s, a), r| (s + r.0 * r.2, a + r.1 * r.2));
    let (ms, ma) = (ms / weight, ma / weight);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for r in &rows {
        sxx += r.2 * (r.0 - ms).powi(2);
        sxy += r.2 * (r.0 - ms) * (r.1 - ma);
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let a0 = ma - slope * ms;
    let f0 = sk.frames[0];
    f0.u * a0.cos() + f0.v * a0.sin()
}
