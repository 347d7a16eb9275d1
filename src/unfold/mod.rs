//! Stage 3b, after `deform`: colon unfolding (paper §6.4). A straightened tube is slit open
//! along one longitudinal line and its cylinder is mapped onto a
//! half-cylinder, so that the whole inner surface faces one viewer.
//!
//! Takes one straightened frame — positions `#V`, triangles `#F`, the
//! straight centerline and its (single) frame, as [`Rig::deform`](crate::deform::Rig::deform)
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
//! use tubemorph::unfold::{unfold_positions, Slit, SlitChoice};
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

mod axis;
mod curvature;
mod cut;
mod index_map;
mod poles;
mod slit;
mod unroll;

pub use unroll::unfold_positions;

use crate::curve::frames::Frame;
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
/// use tubemorph::unfold::{Slit, SlitChoice, UnfoldError};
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
