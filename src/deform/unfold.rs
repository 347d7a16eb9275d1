//! Stage 3b: colon unfolding (paper §6.4). A straightened tube is slit open
//! along one longitudinal line and its cylinder is mapped onto a
//! half-cylinder, so that the whole inner surface faces one viewer.
//!
//! Takes one straightened frame — positions `#V`, triangles `#F`, the
//! straight centerline and its (single) frame, as [`Rig::deform`](super::Rig::deform)
//! gives them for a `Line()` target — and gives a [`Slit`], built once:
//! every vertex's cylinder coordinates (s along the line, θ in the first
//! frame's (u, v) plane from u toward v, ρ from the axis), the slit angle,
//! the cut mesh and the index map. [`unfold_positions`] then maps the cut
//! mesh for any opening in [0, 1], cheaply, once per animation frame.
//!
//! The cut: a face is *on the slit* when one of its edges crosses the slit
//! half-plane (θ = θ*, ρ > 0): its ends' angles differ by more than π the
//! short way round. Each face on the slit joins the lip it reaches past the
//! slit least; its vertices from the other side are replaced by duplicates
//! (unwrapped by ±2π), so the mesh comes apart along a path of edges through
//! the faces on the slit. Original vertices keep their indices (`0..#V`);
//! duplicates follow at `#V..`, in the order of their originals; no vertex
//! has more than one duplicate. A vertex used only by faces that joined the
//! other lip moves there whole, without a duplicate. Face order, face count
//! and orientation are kept, and no output vertex is left unused.
//!
//! The map, with opening `o ∈ [0, 1]`, β the angle from the line opposite
//! the slit (β = ±π on the slit, duplicates unwrapped past ±π), R
//! the median radius of the tube wall and ρ − R each vertex's relief:
//!
//! ```text
//! β′ = β / (1 + o)          the angle range [−π, π) closes to [−π/(1+o), π/(1+o))
//! ρ′ = ρ + o·R              the mean circle R grows to (1 + o)·R; relief is kept
//! centre′ = centre − o·R·d  the line opposite the slit (β = 0) stays where it is
//! ```
//!
//! `R·β` is kept, so the mean circle keeps its circumference: at `o = 1` a
//! circle of radius R (length 2πR) becomes a half circle of radius 2R. The
//! relief ρ − R is kept along the new radial direction, the half-cylinder's
//! normal, so folds keep their height and shape; arc length at radius ρ
//! scales by (ρ + o·R)/((1 + o)·ρ), 1 on the mean circle. `o = 0` is the
//! straightened tube exactly. For fixed o the map is one to one on the slit
//! open space (β′ depends on β only, ρ′ grows with ρ, s is kept), so it adds
//! no self-intersection beyond what the triangles' straight edges cannot
//! follow.
//!
//! Open ends need nothing special. A closed end (no boundary edge in its
//! half of the tube, as on a colon whose cut ends were capped) is where the
//! axis leaves the surface: the map's branch point. If a vertex there lies
//! within half the end's radius R_end of the axis, it becomes the end's
//! *pole*: near it (within R_end in space, with weight w = 1 − distance /
//! R_end) the polar coordinates are taken about a centre moved toward the
//! pole by w, and the radial push is o·R·(1 − w). The pole itself has ρ = 0:
//! its edges cross nothing, it is never duplicated, and it lands on the
//! half-cylinder's axis, so a cap opens into a half disc, the end wall of
//! the half pipe. (The moved centre keeps the map one to one as long as the
//! pole is within R_end of the axis.) A closed end without such a vertex is
//! mapped like the wall: its cap becomes a half annulus.
//! [`Slit::radial_push`] is 1 exactly where the relief is kept exactly.
//!
//! The slit line is either given ([`SlitChoice::Degrees`], in the first
//! frame) or chosen ([`SlitChoice::LeastCurvature`]): of 72 candidate angles
//! the one whose longitudinal band crosses the least excess mean curvature
//! ∫ |H − H̃| dA (H̃ the median over the wall, so the cylinder's own 1/(2R)
//! does not count), so that haustral folds are cut through as little as a
//! straight slit allows (the paper, §6.4, names this limitation).
//!
//! The viewer looks along [`Slit::view_direction`], from the axis side
//! toward the line opposite the slit: at `o = 1` that is straight into the
//! half pipe, "from the inside".
//!
//! ```
//! use tubemorph::curve::Target;
//! use tubemorph::deform::unfold::{unfold_positions, Slit, SlitChoice};
//! use tubemorph::deform::{Rig, RigSettings};
//! use tubemorph::mesh::procedural;
//! let tube = procedural::s_bend_bumpy(1.0, 5.0, 32, 160, false);
//! let rig = Rig::build(&tube.mesh, &RigSettings::default()).unwrap();
//! let line = Target::parse("Line()").unwrap().load_files(std::path::Path::new(".")).unwrap();
//! let straight = rig.deform(&line, &|_| 0.0, 1.0).unwrap();
//! let slit = Slit::from_deformed(&straight, rig.triangles(), SlitChoice::LeastCurvature).unwrap();
//! let closed = unfold_positions(&slit, 0.0);
//! assert_eq!(closed[..straight.positions.len()], straight.positions[..]);
//! let open = unfold_positions(&slit, 1.0);
//! assert_eq!(open.len(), tube.mesh.positions().len() + slit.duplicated_vertices());
//! ```

use super::Deformed;
use crate::curve::frames::Frame;
use crate::mesh::operators;
use crate::mesh::weld::Weld;
use crate::mesh::TriMesh;
use nalgebra::{Point3, Vector3};
use std::f64::consts::{PI, TAU};

/// Candidate slit angles tried by [`SlitChoice::LeastCurvature`].
pub const SLIT_CANDIDATES: usize = 72;

/// How the slit line is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SlitChoice {
    /// The slit at this angle, in degrees, in the first frame's (u, v) plane from u toward v.
    Degrees(f64),
    /// The longitudinal line that crosses the least excess mean curvature.
    LeastCurvature,
}

/// Errors while preparing a slit.
///
/// ```
/// use nalgebra::Point3;
/// use tubemorph::curve::frames::Frame;
/// use tubemorph::deform::unfold::{Slit, SlitChoice, UnfoldError};
/// use tubemorph::mesh::procedural;
/// let tube = procedural::arc_tube(0.5, 4.0, 1.5, 24, 80, false);
/// let frame = tube.frames[0];
/// // The tube's own (bent) axis is not a straightened centerline.
/// let err = Slit::new(tube.mesh.positions(), tube.mesh.triangles(), &tube.axis, &frame, SlitChoice::LeastCurvature);
/// assert!(matches!(err, Err(UnfoldError::NotStraight { .. })));
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UnfoldError {
    /// The centerline is not a straight line: straighten the tube first (`Line()` target).
    #[error("the centerline is not straight (point {point} is {distance:.3e} from the line through its ends, length {length:.3e}); deform onto Line() first")]
    NotStraight {
        point: usize,
        distance: f64,
        length: f64,
    },
    /// The centerline has fewer than two points or zero length.
    #[error("the centerline has {points} points and length {length}; need two distinct points")]
    Degenerate { points: usize, length: f64 },
    /// The slit angle is not a finite number.
    #[error("slit angle {0} degrees is not a finite number")]
    SlitAngle(f64),
    /// No vertex lies on the tube wall between the centerline's ends.
    #[error("no vertex lies around the centerline between its ends")]
    NoWall,
}

/// Cylinder coordinates of one vertex about the straight centerline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CylinderCoords {
    /// Arc length along the line from the first centerline point (may be < 0 or > length on caps).
    pub s: f64,
    /// Angle in radians, (−π, π], in the frame's (u, v) plane from u toward v.
    pub theta: f64,
    /// Distance from the line.
    pub rho: f64,
}

/// A straightened tube prepared for slitting and unrolling: built once, then
/// [`unfold_positions`] per opening.
#[derive(Clone, Debug)]
pub struct Slit {
    /// The straightened positions, `#V`.
    straight: Vec<Point3<f64>>,
    /// Cylinder coordinates per original vertex, `#V`.
    coords: Vec<CylinderCoords>,
    /// The cut triangles, `#F`.
    triangles: Vec<[u32; 3]>,
    /// For each output vertex, its original vertex, `#V_out`.
    source: Vec<u32>,
    /// Original vertex → output vertices (itself first, then its duplicate), `#V`.
    index_map: Vec<Vec<u32>>,
    /// Angle from the line opposite the slit, unwrapped by ±2π where a face joined the other lip, `#V_out`.
    beta: Vec<f64>,
    /// Fraction of the radial push o·R each original vertex gets (1 on the wall, < 1 on caps), `#V`.
    push: Vec<f64>,
    /// Faces that were on the slit, `#F`.
    slit_faces: Vec<bool>,
    /// For each output vertex, its point of the cut surface (copies of one
    /// vertex of the welded input on the same lip share it), `#V_out`.
    welded_output: Vec<u32>,
    origin: Point3<f64>,
    frame: Frame,
    length: f64,
    /// θ* in radians, [0, 2π).
    slit_angle: f64,
    /// Unit direction in the section plane toward the line opposite the slit.
    bottom: Vector3<f64>,
    /// `t × bottom`: the direction of increasing β at the bottom line.
    across: Vector3<f64>,
    mean_radius: f64,
    /// (angle θ in radians, score) for each candidate of the least-curvature search; empty for a given angle.
    scores: Vec<(f64, f64)>,
}

/// Wrap an angle into [−π, π).
fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

impl Slit {
    /// Prepare the slit of one straightened frame.
    ///
    /// `positions`: the straightened vertices, `#V`; `triangles`: `#F`;
    /// `centerline`: the straight centerline samples (the first is s = 0);
    /// `frame`: its frame (all frames of a straight line are equal; pass the first).
    ///
    /// # Errors
    /// [`UnfoldError::NotStraight`] when the centerline bends by more than
    /// 1e-6 of its length, [`UnfoldError::Degenerate`],
    /// [`UnfoldError::SlitAngle`] for a non-finite angle, and
    /// [`UnfoldError::NoWall`] when no vertex lies between the ends.
    ///
    /// # Panics
    /// If a triangle refers to a vertex outside `positions` (a caller bug).
    ///
    /// The slit is cut on the straightened surface welded by exact position
    /// ([`crate::mesh::weld`]): copies of a vertex at a UV seam (which a rig
    /// moves to the same place) are one vertex of the cut, so seams are not
    /// boundaries and only the slit opens the tube. The result is in the
    /// input's numbering: a copy joins the lip its own faces are on, and gets
    /// a duplicate only when its faces are on both.
    #[track_caller]
    pub fn new(
        positions: &[Point3<f64>],
        triangles: &[[u32; 3]],
        centerline: &[Point3<f64>],
        frame: &Frame,
        choice: SlitChoice,
    ) -> Result<Slit, UnfoldError> {
        assert!(
            triangles
                .iter()
                .all(|t| t.iter().all(|&i| (i as usize) < positions.len())),
            "a triangle refers to a vertex outside the {} positions",
            positions.len()
        );
        let weld = Weld::new(
            &TriMesh::from_valid(positions.to_vec(), triangles.to_vec()),
            0.0,
        );
        if weld.is_identity() {
            return Self::new_on_surface(positions, triangles, centerline, frame, choice);
        }
        let welded = Self::new_on_surface(
            &weld.mesh.positions,
            &weld.mesh.triangles,
            centerline,
            frame,
            choice,
        )?;
        Ok(welded.in_input_numbering(&weld))
    }

    /// The welded slit (`self`, cut on `weld.mesh`) in the weld's input numbering.
    fn in_input_numbering(self, weld: &Weld) -> Slit {
        let n_in = weld.input.positions.len();
        // The cut-surface vertex of each input face corner.
        let corner_output = |f: usize, k: usize| -> u32 {
            let i = weld.input.triangles[f][k];
            let w = weld.welded_of[i as usize];
            match weld.face_of[f] {
                Some(g) => {
                    let g = g as usize;
                    let j = (0..3)
                        .find(|&j| weld.mesh.triangles[g][j] == w)
                        .expect("a welded face has the welded vertices of its input faces");
                    self.triangles[g][j]
                }
                None => w,
            }
        };
        // Per input vertex: the cut vertex it is, and the other one if its faces use both.
        let mut primary: Vec<u32> = weld.welded_of.clone();
        let mut seen = vec![(false, false); n_in]; // (uses w itself, uses the duplicate of w)
        let mut other = vec![u32::MAX; n_in];
        for f in 0..weld.input.triangles.len() {
            for k in 0..3 {
                let i = weld.input.triangles[f][k] as usize;
                let o = corner_output(f, k);
                if o == weld.welded_of[i] {
                    seen[i].0 = true;
                } else {
                    seen[i].1 = true;
                    other[i] = o;
                }
            }
        }
        let mut source: Vec<u32> = (0..n_in as u32).collect();
        let mut welded_output: Vec<u32> = Vec::with_capacity(n_in);
        let mut index_map: Vec<Vec<u32>> = (0..n_in as u32).map(|v| vec![v]).collect();
        let mut duplicate = vec![u32::MAX; n_in];
        for i in 0..n_in {
            match seen[i] {
                (false, true) => primary[i] = other[i],
                (true, true) => {}
                _ => other[i] = u32::MAX,
            }
            welded_output.push(primary[i]);
        }
        for i in 0..n_in {
            if seen[i] == (true, true) {
                let k = source.len() as u32;
                source.push(i as u32);
                welded_output.push(other[i]);
                index_map[i].push(k);
                duplicate[i] = k;
            }
        }
        let triangles: Vec<[u32; 3]> = (0..weld.input.triangles.len())
            .map(|f| {
                let t = weld.input.triangles[f];
                [0, 1, 2].map(|k| {
                    let i = t[k];
                    if corner_output(f, k) == primary[i as usize] {
                        i
                    } else {
                        duplicate[i as usize]
                    }
                })
            })
            .collect();
        let slit_faces = weld
            .face_of
            .iter()
            .map(|g| g.is_some_and(|g| self.slit_faces[g as usize]))
            .collect();
        let beta = welded_output
            .iter()
            .map(|&o| self.beta[o as usize])
            .collect();
        Slit {
            straight: weld.input.positions.clone(),
            coords: weld.expand(&self.coords),
            triangles,
            source,
            index_map,
            beta,
            push: weld.expand(&self.push),
            slit_faces,
            welded_output,
            ..self
        }
    }

    /// [`Slit::new`] on a surface used as it is (no welding).
    fn new_on_surface(
        positions: &[Point3<f64>],
        triangles: &[[u32; 3]],
        centerline: &[Point3<f64>],
        frame: &Frame,
        choice: SlitChoice,
    ) -> Result<Slit, UnfoldError> {
        if let SlitChoice::Degrees(d) = choice {
            if !d.is_finite() {
                return Err(UnfoldError::SlitAngle(d));
            }
        }
        let n = centerline.len();
        let length = if n >= 2 {
            (centerline[n - 1] - centerline[0]).norm()
        } else {
            0.0
        };
        if !(n >= 2 && length > 0.0 && length.is_finite()) {
            return Err(UnfoldError::Degenerate { points: n, length });
        }
        let origin = centerline[0];
        let t = (centerline[n - 1] - origin) / length;
        for (i, c) in centerline.iter().enumerate() {
            let d = c - origin;
            let distance = (d - t * d.dot(&t)).norm();
            if distance > 1e-6 * length {
                return Err(UnfoldError::NotStraight {
                    point: i,
                    distance,
                    length,
                });
            }
        }
        // The frame's u, v made exactly orthogonal to the line.
        let frame = Frame::from_tangent_normal(t, frame.u);
        let in_plane = |p: &Point3<f64>| {
            let d = p - origin;
            (d.dot(&t), d.dot(&frame.u), d.dot(&frame.v))
        };
        let axial: Vec<CylinderCoords> = positions
            .iter()
            .map(|p| {
                let (s, x, y) = in_plane(p);
                CylinderCoords {
                    s,
                    theta: y.atan2(x),
                    rho: x.hypot(y),
                }
            })
            .collect();
        let nv = positions.len();
        let mut used = vec![false; nv];
        for tri in triangles {
            for &i in tri {
                used[i as usize] = true;
            }
        }
        let on_wall = |v: usize| used[v] && (0.0..=length).contains(&axial[v].s);
        let mean_radius = median(
            (0..nv)
                .filter(|&v| on_wall(v))
                .map(|v| axial[v].rho)
                .collect(),
        )
        .filter(|r| *r > 0.0)
        .ok_or(UnfoldError::NoWall)?;

        // Caps: each closed end gets a pole, the vertex nearest the axis
        // there; polar coordinates near it are taken about the pole, so that
        // the branch point of the map is a vertex and no face straddles it.
        let boundary = boundary_vertices(nv, triangles);
        let spacing = length / (n - 1) as f64;
        let mut weight = vec![0.0f64; nv];
        let mut offset = vec![(0.0f64, 0.0f64); nv];
        for start in [true, false] {
            let near_end = |s: f64| {
                if start {
                    s <= 2.0 * spacing
                } else {
                    s >= length - 2.0 * spacing
                }
            };
            let half = |s: f64| (s < 0.5 * length) == start;
            if (0..nv).any(|v| boundary[v] && half(axial[v].s)) {
                continue; // an open end
            }
            let r_end = median(
                (0..nv)
                    .filter(|&v| {
                        used[v] && near_end(axial[v].s) && (0.0..=length).contains(&axial[v].s)
                    })
                    .map(|v| axial[v].rho)
                    .collect(),
            )
            .filter(|r| *r > 0.0)
            .unwrap_or(mean_radius);
            let Some(pole) = (0..nv)
                .filter(|&v| used[v] && near_end(axial[v].s) && half(axial[v].s))
                .min_by(|&a, &b| axial[a].rho.total_cmp(&axial[b].rho))
            else {
                continue;
            };
            if axial[pole].rho >= 0.5 * r_end {
                continue; // the axis leaves the end far from any vertex: no pole
            }
            let (_, px, py) = in_plane(&positions[pole]);
            // A coarsely filled cap has faces far larger than the end: the
            // pole's whole fan, and what lies beyond it toward the end,
            // turns about it; the wall before the fan keeps its reach r_end.
            let fan: Vec<usize> = triangles
                .iter()
                .filter(|t| t.contains(&(pole as u32)))
                .flat_map(|t| t.iter().map(|&u| u as usize))
                .collect();
            let fan_reach = fan
                .iter()
                .map(|&u| (positions[u] - positions[pole]).norm())
                .fold(0.0f64, f64::max)
                * 1.5;
            let fan_s = fan.iter().map(|&u| axial[u].s);
            let (fan_lo, fan_hi) = fan_s.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
                (a.min(s), b.max(s))
            });
            let beyond_fan = |s: f64| if start { s <= fan_hi } else { s >= fan_lo };
            for v in 0..nv {
                let reach = if beyond_fan(axial[v].s) {
                    r_end.max(fan_reach)
                } else {
                    r_end
                };
                let w = 1.0 - (positions[v] - positions[pole]).norm() / reach;
                if w > weight[v] {
                    weight[v] = w;
                    offset[v] = (w * px, w * py);
                }
            }
            weight[pole] = 1.0;
            offset[pole] = (px, py);
        }
        let coords: Vec<CylinderCoords> = positions
            .iter()
            .zip(&offset)
            .map(|(p, &(ox, oy))| {
                let (s, x, y) = in_plane(p);
                let (x, y) = (x - ox, y - oy);
                CylinderCoords {
                    s,
                    theta: y.atan2(x),
                    rho: x.hypot(y),
                }
            })
            .collect();
        let push: Vec<f64> = weight.iter().map(|w| 1.0 - w).collect();
        let wall = |v: usize| on_wall(v) && weight[v] == 0.0;

        let (slit_angle, scores) = match choice {
            SlitChoice::Degrees(d) => (d.to_radians().rem_euclid(TAU), Vec::new()),
            SlitChoice::LeastCurvature => {
                least_curvature_angle(positions, triangles, &coords, &wall, mean_radius)
            }
        };
        let theta_bottom = slit_angle + PI;
        let bottom = frame.u * theta_bottom.cos() + frame.v * theta_bottom.sin();
        let across = t.cross(&bottom);
        let beta0: Vec<f64> = coords
            .iter()
            .map(|c| wrap(c.theta - theta_bottom))
            .collect();

        // The cut.
        // A vertex on the axis (a cap's pole) has no angle: its edges cross nothing and it is never duplicated.
        let on_axis: Vec<bool> = coords
            .iter()
            .map(|c| c.rho <= 1e-12 * mean_radius)
            .collect();
        let crosses = |a: u32, b: u32| {
            let (a, b) = (a as usize, b as usize);
            !on_axis[a] && !on_axis[b] && (beta0[a] - beta0[b]).abs() > PI
        };
        let slit_faces: Vec<bool> = triangles
            .iter()
            .map(|&[a, b, c]| crosses(a, b) || crosses(b, c) || crosses(c, a))
            .collect();
        // Each face on the slit joins the lip it reaches past the slit least:
        // the + lip (its − vertices unwrapped by +2π) when its − vertices lie
        // nearer −π than its + vertices lie to +π, else the − lip.
        let joins_plus: Vec<bool> = triangles
            .iter()
            .zip(&slit_faces)
            .map(|(tri, &on)| {
                if !on {
                    return false;
                }
                let (mut max_minus, mut min_plus) = (-PI, PI);
                for &i in tri {
                    let i = i as usize;
                    if on_axis[i] {
                        continue;
                    }
                    if beta0[i] < 0.0 {
                        max_minus = max_minus.max(beta0[i]);
                    } else {
                        min_plus = min_plus.min(beta0[i]);
                    }
                }
                PI + max_minus <= PI - min_plus
            })
            .collect();
        // The unwrapping a face on the slit gives vertex i: ±2π or none.
        let moved = |i: usize, plus: bool| !on_axis[i] && ((beta0[i] < 0.0) == plus);
        // 1: used as it is; 2: used unwrapped.
        let mut role = vec![0u8; nv];
        for ((tri, &on), &plus) in triangles.iter().zip(&slit_faces).zip(&joins_plus) {
            for &i in tri {
                let i = i as usize;
                role[i] |= if on && moved(i, plus) { 2 } else { 1 };
            }
        }
        let unwrapped = |v: usize| beta0[v] - TAU * beta0[v].signum();
        let mut source: Vec<u32> = (0..nv as u32).collect();
        let mut beta = beta0.clone();
        let mut index_map: Vec<Vec<u32>> = (0..nv as u32).map(|v| vec![v]).collect();
        let mut replacement: Vec<u32> = (0..nv as u32).collect();
        for v in 0..nv {
            match role[v] {
                3 => {
                    let k = source.len() as u32;
                    source.push(v as u32);
                    beta.push(unwrapped(v));
                    index_map[v].push(k);
                    replacement[v] = k;
                }
                // Only used unwrapped: the vertex moves to the other lip whole.
                2 => beta[v] = unwrapped(v),
                _ => {}
            }
        }
        let cut: Vec<[u32; 3]> = triangles
            .iter()
            .zip(&slit_faces)
            .zip(&joins_plus)
            .map(|((tri, &on), &plus)| {
                if on {
                    tri.map(|i| {
                        if moved(i as usize, plus) {
                            replacement[i as usize]
                        } else {
                            i
                        }
                    })
                } else {
                    *tri
                }
            })
            .collect();

        Ok(Slit {
            straight: positions.to_vec(),
            coords,
            triangles: cut,
            welded_output: (0..source.len() as u32).collect(),
            source,
            index_map,
            beta,
            push,
            slit_faces,
            origin,
            frame,
            length,
            slit_angle,
            bottom,
            across,
            mean_radius,
            scores,
        })
    }

    /// [`Slit::new`] on a frame deformed onto `Line()`, with the rig's triangles.
    ///
    /// # Errors
    /// As [`Slit::new`]; `NotStraight` if the frame's target was not a line.
    #[track_caller]
    pub fn from_deformed(
        deformed: &Deformed,
        triangles: &[[u32; 3]],
        choice: SlitChoice,
    ) -> Result<Slit, UnfoldError> {
        let frame = deformed.frames.first().ok_or(UnfoldError::Degenerate {
            points: 0,
            length: 0.0,
        })?;
        Slit::new(
            &deformed.positions,
            triangles,
            &deformed.centerline,
            frame,
            choice,
        )
    }

    /// The cut triangles, `#F`, in the input's face order and orientation.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Original vertex → its output vertices: `[v]`, or `[v, duplicate]` on the slit, `#V`.
    pub fn index_map(&self) -> &[Vec<u32>] {
        &self.index_map
    }

    /// For each output vertex, the original vertex it copies, `#V_out`.
    pub fn source_vertices(&self) -> &[u32] {
        &self.source
    }

    /// For each output vertex, the point of the cut surface it is (copies of
    /// one welded vertex on the same lip share one), `#V_out`: the surface
    /// classes for smooth normals ([`crate::mesh::Surface::new`]).
    pub fn welded_output(&self) -> &[u32] {
        &self.welded_output
    }

    /// The output surface of this slit for writing: its triangles and
    /// `#V_out` vertices, the input's `attributes` (`#V` per vertex), each
    /// duplicate copying its original's, and the cut surface's points for
    /// smooth normals ([`Slit::welded_output`]).
    ///
    /// # Panics
    /// If `attributes` do not fit the input (a caller bug).
    #[track_caller]
    pub fn surface(
        &self,
        attributes: &crate::mesh::attributes::Attributes,
    ) -> crate::mesh::Surface {
        crate::mesh::Surface::new(
            self.triangles.clone(),
            self.source.len(),
            attributes.gathered(&self.source),
            Some(self.welded_output.clone()),
        )
    }

    /// Number of input vertices, `#V`.
    pub fn input_vertex_count(&self) -> usize {
        self.straight.len()
    }

    /// Number of output vertices, `#V + duplicated_vertices()`.
    pub fn output_vertex_count(&self) -> usize {
        self.source.len()
    }

    /// Number of vertices duplicated along the slit.
    pub fn duplicated_vertices(&self) -> usize {
        self.source.len() - self.straight.len()
    }

    /// Which faces were on the slit (they use a duplicate or a moved vertex), `#F`.
    pub fn slit_faces(&self) -> &[bool] {
        &self.slit_faces
    }

    /// Cylinder coordinates of each input vertex, `#V`.
    pub fn coordinates(&self) -> &[CylinderCoords] {
        &self.coords
    }

    /// The slit angle θ* in radians, [0, 2π), in the first frame (from u toward v).
    pub fn slit_angle(&self) -> f64 {
        self.slit_angle
    }

    /// The slit angle θ* in degrees, [0, 360).
    pub fn slit_angle_degrees(&self) -> f64 {
        self.slit_angle.to_degrees()
    }

    /// R: the median distance of the wall's vertices from the axis.
    pub fn mean_radius(&self) -> f64 {
        self.mean_radius
    }

    /// The fraction of the radial push o·R each input vertex gets, `#V`: 1 on
    /// the wall (where the relief is kept exactly), less on caps and near
    /// capped ends (ρ′ = ρ + o·R·push).
    pub fn radial_push(&self) -> &[f64] {
        &self.push
    }

    /// The relief of each input vertex, ρ − R, `#V`.
    pub fn relief(&self) -> Vec<f64> {
        self.coords
            .iter()
            .map(|c| c.rho - self.mean_radius)
            .collect()
    }

    /// The unit axis direction (the centerline's tangent, s increasing).
    pub fn axis_direction(&self) -> Vector3<f64> {
        self.frame.t
    }

    /// The first centerline point (s = 0) and the centerline length.
    pub fn axis_span(&self) -> (Point3<f64>, f64) {
        (self.origin, self.length)
    }

    /// The frame the angles are measured in.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The direction a viewer looks along to see the opened surface from the
    /// inside: from the axis toward the line opposite the slit.
    pub fn view_direction(&self) -> Vector3<f64> {
        self.bottom
    }

    /// The direction across the opened sheet at its bottom line (`t × view_direction`):
    /// a good "up" for a camera looking along [`Slit::view_direction`].
    pub fn across_direction(&self) -> Vector3<f64> {
        self.across
    }

    /// The analytic surface the wall is mapped onto at `opening`: a point on
    /// its axis (at s = 0), and its radius `(1 + o)·R`. Its axis is parallel
    /// to [`Slit::axis_direction`]; the wall lies on it within its relief.
    pub fn half_cylinder(&self, opening: f64) -> (Point3<f64>, f64) {
        let o = clamp_opening(opening);
        (
            self.origin - self.bottom * (o * self.mean_radius),
            (1.0 + o) * self.mean_radius,
        )
    }

    /// `(θ in radians, score)` of each candidate tried by the least-curvature
    /// search (∫ |H − H̃| dA over the candidate's band); empty for a given angle.
    pub fn curvature_scores(&self) -> &[(f64, f64)] {
        &self.scores
    }

    /// Faces that self-intersect in `unfolded` (output positions of this
    /// slit) but not in the straightened mesh, given the straightened mesh's
    /// flags (from [`crate::mesh::intersect::self_intersecting_faces`] on the
    /// straightened positions and the input triangles): `(off the slit, on the slit)`.
    ///
    /// # Panics
    /// If `straight_flags.len() != #F` or `unfolded.len() != #V_out` (caller bugs).
    #[track_caller]
    pub fn new_self_intersecting_faces(
        &self,
        straight_flags: &[bool],
        unfolded: &[Point3<f64>],
    ) -> (usize, usize) {
        assert_eq!(
            straight_flags.len(),
            self.triangles.len(),
            "one flag per face"
        );
        assert_eq!(
            unfolded.len(),
            self.source.len(),
            "one position per output vertex"
        );
        let now = crate::mesh::intersect::self_intersecting_faces(unfolded, &self.triangles);
        let (mut off, mut on) = (0, 0);
        for ((&n, &b), &slit) in now.iter().zip(straight_flags).zip(&self.slit_faces) {
            if n && !b {
                if slit {
                    on += 1;
                } else {
                    off += 1;
                }
            }
        }
        (off, on)
    }
}

fn clamp_opening(opening: f64) -> f64 {
    if opening.is_nan() {
        0.0
    } else {
        opening.clamp(0.0, 1.0)
    }
}

/// The cut mesh's positions at `opening` (clamped to [0, 1]; NaN counts as
/// 0), `#V_out` = `#V + duplicated_vertices()`: the input's vertices first,
/// in their order, then the duplicates. `opening = 0` gives the straightened
/// positions exactly (duplicates on their originals); `opening = 1` the
/// wall on the half-cylinder of radius 2R, each vertex off it by its relief.
pub fn unfold_positions(slit: &Slit, opening: f64) -> Vec<Point3<f64>> {
    let o = clamp_opening(opening);
    if o == 0.0 {
        return slit
            .source
            .iter()
            .map(|&v| slit.straight[v as usize])
            .collect();
    }
    let (t, d, e) = (slit.frame.t, slit.bottom, slit.across);
    let r = slit.mean_radius;
    let shift = -d * (o * r);
    let k = o / (1.0 + o);
    slit.source
        .iter()
        .zip(&slit.beta)
        .map(|(&v, &beta)| {
            let v = v as usize;
            let c = &slit.coords[v];
            let beta0 = wrap(beta);
            // The vertex's radial direction, and the same turned by Δ = β′ − β about the axis.
            let w = d * beta0.cos() + e * beta0.sin();
            let (sin, cos) = (-beta * k).sin_cos();
            let turned = w * cos + t.cross(&w) * sin;
            let rho = c.rho + o * r * slit.push[v];
            slit.straight[v] + shift + turned * rho - w * c.rho
        })
        .collect()
}

/// Which vertices lie on a boundary edge (an edge of one face), `#V`.
fn boundary_vertices(n: usize, triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| (0..3).map(move |c| (t[c].min(t[(c + 1) % 3]), t[c].max(t[(c + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    let mut boundary = vec![false; n];
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        if j - i == 1 {
            boundary[edges[i].0 as usize] = true;
            boundary[edges[i].1 as usize] = true;
        }
        i = j;
    }
    boundary
}

/// Signed mean curvature per vertex (cotangent Laplacian, mixed Voronoi
/// areas; positive where the surface is convex along the face normals) and
/// the vertex areas, `#V` each. Boundary vertices get NaN.
fn mean_curvature_and_area(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> (Vec<f64>, Vec<f64>) {
    let n = positions.len();
    let terms = operators::triangle_terms(positions, triangles);
    let area = operators::mass_diagonal(n, triangles, &terms);
    let mut k = vec![Vector3::<f64>::zeros(); n];
    let normals = crate::mesh::vertex_normals(positions, triangles);
    for (tri, term) in triangles.iter().zip(&terms) {
        for c in 0..3 {
            let i = tri[(c + 1) % 3] as usize;
            let j = tri[(c + 2) % 3] as usize;
            let dx = (positions[i] - positions[j]) * term.half_cot[c];
            k[i] += dx;
            k[j] -= dx;
        }
    }
    let boundary = boundary_vertices(n, triangles);
    let h = (0..n)
        .map(|v| {
            if boundary[v] || area[v] <= 0.0 {
                return f64::NAN;
            }
            // K = (1 / 2A) Σ (cot α + cot β)(xᵢ − xⱼ) = 2 H n.
            let kv = k[v] / area[v];
            0.5 * kv.norm() * kv.dot(&normals[v]).signum()
        })
        .collect();
    (h, area)
}

/// The angle θ* whose band crosses the least excess mean curvature, and every candidate's score.
fn least_curvature_angle(
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
    coords: &[CylinderCoords],
    wall: &dyn Fn(usize) -> bool,
    mean_radius: f64,
) -> (f64, Vec<(f64, f64)>) {
    let (h, area) = mean_curvature_and_area(positions, triangles);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::procedural;

    #[test]
    fn wrap_is_half_open() {
        assert_eq!(wrap(PI), -PI);
        assert_eq!(wrap(-PI), -PI);
        assert!((wrap(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    }

    #[test]
    fn straight_cylinder_opens_onto_the_half_cylinder() {
        let tube = procedural::straight_tube(1.0, 10.0, 32, 40, false);
        let line = [Point3::origin(), Point3::new(10.0, 0.0, 0.0)];
        let frame = Frame::from_tangent_normal(Vector3::x(), Vector3::y());
        let slit = Slit::new(
            &tube.positions,
            &tube.triangles,
            &line,
            &frame,
            SlitChoice::Degrees(5.0),
        )
        .unwrap();
        assert!((slit.mean_radius() - 1.0).abs() < 1e-9);
        // One ring vertex per ring lies in each slit face strip's − side: 40 duplicates.
        assert_eq!(slit.duplicated_vertices(), 40);
        let open = unfold_positions(&slit, 1.0);
        let (c, r) = slit.half_cylinder(1.0);
        for p in &open {
            let d = p - c;
            let radial = d - Vector3::x() * d.x;
            assert!((radial.norm() - r).abs() < 1e-9);
        }
    }
}
