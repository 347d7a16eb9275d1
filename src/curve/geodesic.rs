//! Shape-space geodesics between two open curves (issue 6): the curve a
//! fraction `t` of the way from curve `a` to curve `b`, by one of two
//! methods.
//!
//! Both take two polylines with the same number of samples `#N` (in the
//! target pipeline both are sampled by us, uniformly in arc length, to the
//! same length `L`) and return `#N` points that start at `a[0]`.
//!
//! # SRVF: the elastic shape space (Srivastava, Klassen, Joshi, Jermyn 2011)
//!
//! Srivastava, Klassen, Joshi, Jermyn 2011, "Shape analysis of elastic
//! curves in Euclidean spaces", IEEE TPAMI 33(7). A curve c: [0, 1] → ℝ³ is
//! represented by its square-root velocity function
//!
//! ```text
//! q(τ) = ċ(τ) / √|ċ(τ)|        (q = 0 where ċ = 0)
//! ```
//!
//! which forgets translation, and in which the elastic metric becomes the
//! flat L² metric. Since ‖q‖² = ∫ |q|² dτ = ∫ |ċ| dτ = length(c), curves
//! scaled to unit length lie on the unit sphere of L², and the geodesic
//! between them is the great-circle arc
//!
//! ```text
//! q̂ = q / ‖q‖,   θ = arccos ⟨q̂a, q̂b⟩,
//! q(t) = (sin((1 − t)θ) q̂a + sin(tθ) q̂b) / sin θ,
//! c(τ) = a(0) + L · ∫₀^τ q(σ) |q(σ)| dσ.
//! ```
//!
//! Discretely, with Δτ = 1/(N − 1), q lives on the `N − 1` edges:
//! qⱼ = ċⱼ / √|ċⱼ| with ċⱼ = (cⱼ₊₁ − cⱼ)/Δτ, ⟨p, q⟩ = Σⱼ pⱼ·qⱼ Δτ, and
//! integrating back is cⱼ₊₁ = cⱼ + L qⱼ|qⱼ| Δτ. This discretisation keeps
//! the *total* length exactly: edge j of the result has length
//! L |qⱼ|² Δτ, so the result's length is L ‖q(t)‖² = L because slerp stays on
//! the unit sphere (measured on 201-sample curves of length 10: relative
//! error ≤ 3e-15 at t = ¼, ½, ¾, before the final rescale, which only
//! removes rounding). What it does **not** keep is the speed: for two
//! arc-length curves |q̂a| = |q̂b| = 1 pointwise, but
//! |q(t)(τ)|² = (s₁² + s₂² + 2 s₁ s₂ cos φ(τ)) / sin²θ with s₁ = sin((1 − t)θ),
//! s₂ = sin(tθ) and φ(τ) the angle between the two tangents at τ, so the
//! path stretches where the tangents agree (φ < θ) and shrinks where they
//! differ (φ > θ), down to a cusp where they are opposite. Measured at
//! t = ½ (edge length / mean edge length): a line to an arc of radius 3
//! (191° of turn), 0.000 to 2.12 without `align` and 0.57 to 1.25 with it;
//! a line to a helix (radius 3, pitch 4), 0.054 to 2.76 and 0.63 to 1.22.
//! [`respace_between`] restores the spacing the two inputs have
//! ((1 − t) hₐ + t h_b per edge: uniform for
//! uniform inputs), which [`crate::curve::target`] applies before placing
//! the curve.
//!
//! With `align`, `b` is first rotated about its start point by the rotation
//! R ∈ SO(3) that maximises ⟨q̂a, R q̂b⟩ (Kabsch/Procrustes on the q's:
//! H = Σⱼ q̂bⱼ q̂aⱼᵀ = U Σ Vᵀ, R = V diag(1, 1, det(V Uᵀ)) Uᵀ). The full
//! elastic shape space also optimises over reparameterisations γ of `b`;
//! we do not: both curves are sampled uniformly in arc length, so sample
//! j of one corresponds to sample j of the other at the same arc-length
//! fraction, which is exactly the correspondence the rig needs (section j
//! of the tube follows sample j of the target).
//!
//! # Bishop: linear interpolation of the rotation-minimizing curvatures
//!
//! Bishop 1975, "There is more than one way to frame a curve". Along a
//! curve with arc length s and rotation-minimizing (Bishop) frame (T, U, V),
//!
//! ```text
//! T′ = k₁ U + k₂ V,   U′ = −k₁ T,   V′ = −k₂ T,
//! ```
//!
//! and (k₁, k₂) with the start point and start frame determine the curve.
//! The path is k(t) = (1 − t) kₐ + t k_b with both curvatures measured from
//! the same start frame, integrated back from `a`'s start point and frame.
//! Discretely, vertex j turns edge tangent Tⱼ₋₁ into Tⱼ by the rotation
//! vector ωⱼ (axis Tⱼ₋₁ × Tⱼ, angle the turning angle); the frame is parallel
//! transported by the same rotation (the discrete Bishop frame of Bergou et
//! al. 2008, "Discrete elastic rods"), and kⱼ = (ωⱼ·Vⱼ₋₁, −ωⱼ·Uⱼ₋₁) / ℓⱼ with
//! ℓⱼ = (hⱼ₋₁ + hⱼ)/2 the dual edge length. Edge lengths are interpolated
//! too, hⱼ(t) = (1 − t) hₐⱼ + t h_bⱼ, so the result's length is
//! (1 − t) Lₐ + t L_b to rounding (measured: ≤ 4e-15 relative) and uniform
//! inputs give a uniform result. Pointwise |k(t)| ≤ max(|kₐ|, |k_b|), so the
//! path never bends tighter than the tighter end at any arc length.
//!
//! With `align`, the one free parameter, the phase of `b`'s start normal
//! about its start tangent, is chosen to best match the curvatures: writing
//! k = k₁ + i k₂, turning the start normal by −β turns `b`'s curvatures
//! into e^{iβ} k_b, and Σⱼ ℓⱼ |kₐⱼ − e^{iβ} k_bⱼ|² is least for
//! β = arg Σⱼ ℓⱼ kₐⱼ conj(k_bⱼ).
//! Without it, `b`'s start normal is `a`'s transported by the minimal
//! rotation between the two first edges.
//!
//! # Which to use
//!
//! SRVF is the geodesic of a real shape space (rotation invariant with
//! `align`, symmetric, blind to translation) and the right choice for
//! shape averages and "halfway between these two shapes". But it controls
//! tangents, not curvature: where the two tangents differ by more than θ it
//! shrinks the curve, and intermediate curves can bend much tighter than
//! either end. Bishop keeps arc length and uniform sampling exactly, and
//! pointwise |k(t)| ≤ max(|kₐ|, |k_b|); but it adds curvature vectors, so
//! where their directions drift apart along the curve (different torsion,
//! e.g. a right- and a left-handed helix) they partly cancel and the
//! intermediate curve straightens. Measured at t = ½ (largest discrete
//! curvature away from the ends, 201 samples over length 10):
//!
//! | ends (κ of each)                            | SRVF, no align | SRVF, align | Bishop, align |
//! |---------------------------------------------|----------------|-------------|---------------|
//! | line (0) → helix r 3, pitch 4 (0.32)        | 17.2           | 0.27        | 0.16          |
//! | wiggle (≤ 1.26) → helix r 2, pitch 3 (0.47) | 39.9           | 5.03        | 0.74          |
//! | helix r 2, pitch ±3 (0.47 both)             | 0.49           | 0.45 – 0.55 | 0.40 – 0.47   |
//!
//! ```
//! use nalgebra::Point3;
//! use tubemorph::curve::geodesic::{bishop_geodesic, srvf_geodesic};
//! use tubemorph::curve::polyline;
//! let line: Vec<Point3<f64>> = (0..101).map(|i| Point3::new(0.1 * i as f64, 0.0, 0.0)).collect();
//! let arc: Vec<Point3<f64>> = (0..101)
//!     .map(|i| {
//!         let a = 0.1 * i as f64 / 4.0;
//!         Point3::new(4.0 * a.sin(), 4.0 * (1.0 - a.cos()), 0.0)
//!     })
//!     .collect();
//! // Halfway, both keep the length: the mean of the two sampled lengths.
//! let want = 0.5 * (polyline::length(&line) + polyline::length(&arc));
//! let mid = srvf_geodesic(&line, &arc, 0.5, true);
//! assert!((polyline::length(&mid) - want).abs() < 1e-12);
//! let mid = bishop_geodesic(&line, &arc, 0.5, true);
//! assert!((polyline::length(&mid) - want).abs() < 1e-12);
//! // Bishop halves the arc's curvature: k = 1/8 along the whole curve.
//! let (k, _) = polyline::curvature(&mid);
//! assert!(k[1..100].iter().all(|k| (k - 0.125).abs() < 1e-4));
//! ```

use super::frames::{any_perpendicular, Frame};
use super::kabsch::best_rotation;
use super::polyline;
use nalgebra::{Point3, Rotation3, Vector3};

/// A point on a geodesic path, and how `b` was turned to get there.
#[derive(Clone, Debug)]
pub struct GeodesicPath {
    /// The curve at `t`, `#N`, starting at `a[0]`.
    pub points: Vec<Point3<f64>>,
    /// The rotation the path applies to `b` (about `b[0]`, then moved to
    /// `a[0]`): at `t = 1` the path is `a[0] + to_rotation · (b − b[0])`.
    /// The identity for SRVF without `align`.
    pub to_rotation: Rotation3<f64>,
}

/// Square-root velocity function of a polyline parameterised by τ ∈ [0, 1]
/// with equal steps: qⱼ = ċⱼ / √|ċⱼ| on each edge, `#N − 1`.
/// ‖q‖² = Σⱼ |qⱼ|² Δτ is the polyline's length.
pub fn srvf(points: &[Point3<f64>]) -> Vec<Vector3<f64>> {
    let dtau = 1.0 / (points.len().max(2) - 1) as f64;
    points
        .windows(2)
        .map(|w| {
            let cdot = (w[1] - w[0]) / dtau;
            let speed = cdot.norm();
            if speed > 0.0 {
                cdot / speed.sqrt()
            } else {
                Vector3::zeros()
            }
        })
        .collect()
}

pub(crate) fn inner(p: &[Vector3<f64>], q: &[Vector3<f64>]) -> f64 {
    let dtau = 1.0 / p.len() as f64;
    p.iter().zip(q).map(|(a, b)| a.dot(b)).sum::<f64>() * dtau
}

pub(crate) fn l2_norm(q: &[Vector3<f64>]) -> f64 {
    inner(q, q).sqrt()
}

/// The SRVF geodesic between `a` and `b` at `t`, with the rotation applied to `b`.
///
/// `a`, `b`: `#N` samples each (same N ≥ 2), ideally uniform in arc length
/// and of the same length. `t ∈ [0, 1]` (0 gives `a`, 1 gives `b` rotated
/// by `to_rotation` and moved to start at `a[0]`; values outside
/// extrapolate along the great circle). The result is the unit-length
/// curve of q(t) scaled to (1 − t) Lₐ + t L_b (its length to rounding, see
/// the module docs) and starts at `a[0]`; its edge lengths are not uniform,
/// see [`respace_between`].
///
/// A curve of zero length has no SRVF direction: then the points are
/// interpolated linearly.
///
/// # Panics
/// If `a` and `b` differ in length or have fewer than 2 points (a programmer error).
#[track_caller]
pub fn srvf_path(a: &[Point3<f64>], b: &[Point3<f64>], t: f64, align: bool) -> GeodesicPath {
    assert!(a.len() >= 2, "a geodesic needs at least 2 samples");
    assert_eq!(
        a.len(),
        b.len(),
        "both curves need the same number of samples"
    );
    let (qa, qb) = (srvf(a), srvf(b));
    let (na, nb) = (l2_norm(&qa), l2_norm(&qb));
    let length = (1.0 - t) * na * na + t * nb * nb;
    if !(na > 0.0 && nb > 0.0) {
        let points = a
            .iter()
            .zip(b)
            .map(|(p, q)| a[0] + ((p - a[0]) * (1.0 - t) + (q - b[0]) * t))
            .collect();
        return GeodesicPath {
            points,
            to_rotation: Rotation3::identity(),
        };
    }
    let qa: Vec<Vector3<f64>> = qa.iter().map(|q| q / na).collect();
    let mut qb: Vec<Vector3<f64>> = qb.iter().map(|q| q / nb).collect();
    let to_rotation = if align {
        let r = best_rotation(&qb, &qa);
        for q in &mut qb {
            *q = r * *q;
        }
        r
    } else {
        Rotation3::identity()
    };
    let cos = inner(&qa, &qb).clamp(-1.0, 1.0);
    // sin θ from the component of q̂b orthogonal to q̂a: accurate for small θ.
    let ortho: Vec<Vector3<f64>> = qa.iter().zip(&qb).map(|(a, b)| b - a * cos).collect();
    let sin = l2_norm(&ortho);
    let theta = sin.atan2(cos);
    let q: Vec<Vector3<f64>> = if sin == 0.0 && cos > 0.0 {
        // Same shape: q̂a = q̂b.
        qa.iter()
            .zip(&qb)
            .map(|(a, b)| a * (1.0 - t) + b * t)
            .collect()
    } else if sin < 1e-9 && cos < 0.0 {
        // Antipodal (b runs along −a everywhere): every great circle is a
        // geodesic; take the one through a deterministic direction ⊥ q̂a.
        let dir = [Vector3::x(), Vector3::y(), Vector3::z()]
            .iter()
            .find_map(|e| {
                let c = inner(&qa, &vec![*e; qa.len()]);
                let p: Vec<Vector3<f64>> = qa.iter().map(|a| e - a * c).collect();
                let n = l2_norm(&p);
                (n > 1e-6).then(|| p.iter().map(|v| v / n).collect::<Vec<_>>())
            })
            .unwrap_or_else(|| vec![Vector3::zeros(); qa.len()]);
        let (s, c) = (t * std::f64::consts::PI).sin_cos();
        qa.iter().zip(&dir).map(|(a, d)| a * c + d * s).collect()
    } else {
        let wa = ((1.0 - t) * theta).sin() / sin;
        let wb = (t * theta).sin() / sin;
        qa.iter().zip(&qb).map(|(a, b)| a * wa + b * wb).collect()
    };
    GeodesicPath {
        points: integrate_srvf(a[0], &q, length),
        to_rotation,
    }
}

/// Integrate a discrete SRVF back: c₀ = `start`, cⱼ₊₁ = cⱼ + qⱼ|qⱼ| Δτ,
/// scaled about `start` to total length `length`. `#q + 1` points.
fn integrate_srvf(start: Point3<f64>, q: &[Vector3<f64>], length: f64) -> Vec<Point3<f64>> {
    let dtau = 1.0 / q.len() as f64;
    let steps: Vec<Vector3<f64>> = q.iter().map(|q| q * (q.norm() * dtau)).collect();
    let raw: f64 = steps.iter().map(|s| s.norm()).sum();
    let scale = if raw > 0.0 { length / raw } else { 0.0 };
    let mut out = Vec::with_capacity(q.len() + 1);
    let mut p = start;
    out.push(p);
    for s in steps {
        p += s * scale;
        out.push(p);
    }
    out
}

/// The SRVF geodesic between `a` and `b` at `t`: [`srvf_path`]'s points.
///
/// # Panics
/// If `a` and `b` differ in length or have fewer than 2 points.
#[track_caller]
pub fn srvf_geodesic(
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    t: f64,
    align: bool,
) -> Vec<Point3<f64>> {
    srvf_path(a, b, t, align).points
}

/// Move the samples of `path` along it so that the arc length along `path`
/// from its start to sample j is proportional to (1 − t) sₐⱼ + t s_bⱼ, the
/// interpolated arc lengths of `a` and `b` (uniform spacing when both are
/// uniform). Ends are kept; the points stay on the polyline `path`, so the
/// result is shorter where chords cut its corners: measured at t = ½ on 201
/// samples, 5e-6 relative for a line to a helix with `align` (3.6e-4
/// without), 2.6e-3 for a wiggle to a helix without `align`, where the raw
/// path nearly has a cusp. Across a near-cusp one chord can fall far short
/// of the others (an arc of 286° to a sine: 59 % short without `align`,
/// 89 % with), so such paths stay unevenly sampled there.
/// [`crate::curve::target`] scales the result back to the exact length.
///
/// # Panics
/// If `path`, `a` and `b` differ in length (a programmer error).
#[track_caller]
pub fn respace_between(
    path: &[Point3<f64>],
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    t: f64,
) -> Vec<Point3<f64>> {
    assert!(
        path.len() == a.len() && a.len() == b.len(),
        "path and curves need the same number of samples"
    );
    let (sa, sb) = (polyline::arc_lengths(a), polyline::arc_lengths(b));
    let target: Vec<f64> = sa
        .iter()
        .zip(&sb)
        .map(|(x, y)| (1.0 - t) * x + t * y)
        .collect();
    let arc = polyline::arc_lengths(path);
    let (total, goal) = (*arc.last().unwrap_or(&0.0), *target.last().unwrap_or(&0.0));
    if !(total > 0.0 && goal > 0.0) {
        return path.to_vec();
    }
    let n = path.len();
    target
        .iter()
        .enumerate()
        .map(|(j, s)| {
            if j == 0 {
                path[0]
            } else if j == n - 1 {
                path[n - 1]
            } else {
                polyline::point_at(path, &arc, s * total / goal)
            }
        })
        .collect()
}

/// Bishop (rotation minimizing) curvatures of a polyline.
#[derive(Clone, Debug)]
pub struct BishopCurvatures {
    /// The frame of the first edge: `t` along it, `u` the given start normal.
    pub start: Frame,
    /// Edge lengths hⱼ, `#N − 1`.
    pub edge_lengths: Vec<f64>,
    /// k₁ at each vertex (turning toward the frame's `u`, per unit arc
    /// length of the dual edge), `#N`, 0 at both ends.
    pub k1: Vec<f64>,
    /// k₂ at each vertex (turning toward the frame's `v`), `#N`, 0 at both ends.
    pub k2: Vec<f64>,
}

/// Unit edge tangents and edge lengths; a zero-length edge takes its neighbour's tangent.
fn edge_tangents(points: &[Point3<f64>]) -> (Vec<Vector3<f64>>, Vec<f64>) {
    let h: Vec<f64> = points.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let mut t: Vec<Option<Vector3<f64>>> = points
        .windows(2)
        .zip(&h)
        .map(|(w, &l)| (l > 0.0).then(|| (w[1] - w[0]) / l))
        .collect();
    let first = t.iter().flatten().next().copied().unwrap_or(Vector3::x());
    let mut last = first;
    for x in &mut t {
        last = x.unwrap_or(last);
        *x = Some(last);
    }
    (t.into_iter().flatten().collect(), h)
}

/// The rotation vector ω (axis · angle) of the minimal rotation taking unit `a` to unit `b`;
/// for opposite vectors, a half turn about `fallback_axis` (a unit vector ⊥ `a`).
fn turning_vector(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    fallback_axis: &Vector3<f64>,
) -> Vector3<f64> {
    let axis = a.cross(b);
    let s = axis.norm();
    let c = a.dot(b);
    if s > 1e-300 {
        axis * (s.atan2(c) / s)
    } else if c < 0.0 {
        fallback_axis * std::f64::consts::PI
    } else {
        Vector3::zeros()
    }
}

fn rotate_frame(f: &Frame, omega: &Vector3<f64>, new_t: Option<Vector3<f64>>) -> Frame {
    let r = Rotation3::from_scaled_axis(*omega);
    let t = new_t.unwrap_or(r * f.t);
    Frame::from_tangent_normal(t, r * f.u)
}

/// Bishop curvatures of `points` (`#N ≥ 2`) with respect to the discrete
/// rotation minimizing frame of its edges that starts with normal `u0`
/// (projected orthogonal to the first edge; any perpendicular if parallel).
///
/// # Panics
/// If `points` has fewer than 2 entries (a programmer error).
#[track_caller]
pub fn bishop_curvatures(points: &[Point3<f64>], u0: Vector3<f64>) -> BishopCurvatures {
    assert!(
        points.len() >= 2,
        "Bishop curvatures need at least 2 samples"
    );
    let n = points.len();
    let (t, h) = edge_tangents(points);
    let mut f = Frame::from_tangent_normal(t[0], orthogonal_or_any(&t[0], u0));
    let start = f;
    let (mut k1, mut k2) = (vec![0.0; n], vec![0.0; n]);
    for j in 1..n - 1 {
        let omega = turning_vector(&t[j - 1], &t[j], &f.u);
        let l = 0.5 * (h[j - 1] + h[j]);
        if l > 0.0 {
            k1[j] = omega.dot(&f.v) / l;
            k2[j] = -omega.dot(&f.u) / l;
        }
        f = rotate_frame(&f, &omega, Some(t[j]));
    }
    BishopCurvatures {
        start,
        edge_lengths: h,
        k1,
        k2,
    }
}

/// Integrate Bishop curvatures back into a polyline: from `start` with
/// first edge frame `frame`, vertex j turns the frame by
/// ω = ℓⱼ (k₁ⱼ V − k₂ⱼ U) (ℓⱼ the dual edge length) and edge j is
/// hⱼ Tⱼ. Returns the `#N` points and the `#N − 1` edge frames (the
/// discrete rotation minimizing frame of the result). Its length is Σ hⱼ.
///
/// # Panics
/// If `k1`, `k2` (`#N`) and `edge_lengths` (`#N − 1`) do not match (a programmer error).
#[track_caller]
pub fn integrate_bishop(
    start: Point3<f64>,
    frame: Frame,
    k1: &[f64],
    k2: &[f64],
    edge_lengths: &[f64],
) -> (Vec<Point3<f64>>, Vec<Frame>) {
    let n = k1.len();
    assert!(
        n >= 2 && k2.len() == n && edge_lengths.len() == n - 1,
        "one curvature pair per vertex and one length per edge"
    );
    let mut points = Vec::with_capacity(n);
    let mut frames = Vec::with_capacity(n - 1);
    let mut f = frame;
    let mut p = start;
    points.push(p);
    for j in 0..n - 1 {
        if j > 0 {
            let l = 0.5 * (edge_lengths[j - 1] + edge_lengths[j]);
            let omega = (f.v * k1[j] - f.u * k2[j]) * l;
            f = rotate_frame(&f, &omega, None);
        }
        frames.push(f);
        p += f.t * edge_lengths[j];
        points.push(p);
    }
    (points, frames)
}

/// The Bishop-curvature path between `a` and `b` at `t`, with the rotation applied to `b`.
///
/// `a`, `b`: `#N` samples each (same N ≥ 2). Curvatures and edge lengths
/// are interpolated linearly, (1 − t) kₐ + t k_b, and integrated from
/// `a[0]` and `a`'s first edge frame: the result's length is
/// (1 − t) Lₐ + t L_b exactly (to rounding), for any `t` (values outside
/// [0, 1] extrapolate; `t = 1` gives `b` rigidly moved by `to_rotation`).
/// `align` picks `b`'s start normal phase that best matches the curvatures
/// (see the module docs); the choice of `a`'s start normal does not change
/// the result.
///
/// # Panics
/// If `a` and `b` differ in length or have fewer than 2 points (a programmer error).
#[track_caller]
pub fn bishop_path(a: &[Point3<f64>], b: &[Point3<f64>], t: f64, align: bool) -> GeodesicPath {
    assert!(a.len() >= 2, "a geodesic needs at least 2 samples");
    assert_eq!(
        a.len(),
        b.len(),
        "both curves need the same number of samples"
    );
    let (ta, _) = edge_tangents(&a[..2]);
    let ka = bishop_curvatures(a, any_perpendicular(&ta[0]));
    let fa = ka.start;
    let (tb, _) = edge_tangents(&b[..2]);
    // b's start normal: a's, carried by the minimal rotation between the first edges.
    let carry = Rotation3::from_scaled_axis(turning_vector(&fa.t, &tb[0], &fa.u));
    let mut kb = bishop_curvatures(b, carry * fa.u);
    if align {
        // S = Σ ℓ kₐ conj(k_b); rotating k_b by arg S maximises Re Σ ℓ conj(kₐ) k_b.
        let (mut re, mut im) = (0.0, 0.0);
        for j in 1..a.len() - 1 {
            let l = 0.5
                * (ka.edge_lengths[j - 1]
                    + ka.edge_lengths[j]
                    + kb.edge_lengths[j - 1]
                    + kb.edge_lengths[j]);
            let (x1, x2, y1, y2) = (ka.k1[j], ka.k2[j], kb.k1[j], kb.k2[j]);
            re += l * (x1 * y1 + x2 * y2);
            im += l * (x2 * y1 - x1 * y2);
        }
        let gamma = if re != 0.0 || im != 0.0 {
            im.atan2(re)
        } else {
            0.0
        };
        let (s, c) = gamma.sin_cos();
        for j in 0..a.len() {
            let (y1, y2) = (kb.k1[j], kb.k2[j]);
            kb.k1[j] = c * y1 - s * y2;
            kb.k2[j] = s * y1 + c * y2;
        }
        // k ↦ e^{iγ} k is what b's curvatures become when its start normal turns by −γ.
        kb.start = kb.start.twisted(-gamma);
    }
    let to_rotation = Rotation3::from_matrix_unchecked(fa.matrix() * kb.start.matrix().transpose());
    let lerp = |x: &[f64], y: &[f64]| -> Vec<f64> {
        x.iter()
            .zip(y)
            .map(|(x, y)| (1.0 - t) * x + t * y)
            .collect()
    };
    let k1 = lerp(&ka.k1, &kb.k1);
    let k2 = lerp(&ka.k2, &kb.k2);
    let h = lerp(&ka.edge_lengths, &kb.edge_lengths);
    let (points, _) = integrate_bishop(a[0], fa, &k1, &k2, &h);
    GeodesicPath {
        points,
        to_rotation,
    }
}

/// The Bishop-curvature path between `a` and `b` at `t`: [`bishop_path`]'s points.
///
/// # Panics
/// If `a` and `b` differ in length or have fewer than 2 points.
#[track_caller]
pub fn bishop_geodesic(
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    t: f64,
    align: bool,
) -> Vec<Point3<f64>> {
    bishop_path(a, b, t, align).points
}

fn orthogonal_or_any(t: &Vector3<f64>, n: Vector3<f64>) -> Vector3<f64> {
    let p = n - t * t.dot(&n);
    if p.norm() > 1e-9 {
        p.normalize()
    } else {
        any_perpendicular(t)
    }
}

/// The curve part way from `a` to `b` (same start, same start tangent, same
/// number of points) in the space of curve shapes: both curves are written
/// as their rotation minimizing frames' turning from point to point (the
/// discrete Bishop curvatures, Bishop 1975, "There is more than one way to
/// frame a curve") and segment lengths; those are blended by `w` and
/// integrated again from the common start frame (`u0` its normal).
/// Curvature never exceeds the larger of the two ends', arc length
/// interpolates linearly, and `w = 0` / `w = 1` give `a` / `b` up to rounding.
///
/// This is the `Morph` target's blend. It differs from [`bishop_path`]
/// (the `Geodesic(method: Bishop)` interpolation of the Bishop curvatures
/// over arc length): it blends each step's frame turning and segment
/// direction directly, so it needs no curvature estimate and keeps a
/// kinked polyline's kinks, and it never aligns the ends.
///
/// # Panics
/// If `a` and `b` differ in length (a caller bug).
#[track_caller]
pub fn morph_curves(
    a: &[Point3<f64>],
    b: &[Point3<f64>],
    w: f64,
    u0: Vector3<f64>,
) -> Vec<Point3<f64>> {
    assert_eq!(a.len(), b.len(), "morph ends differ in point count");
    let n = a.len();
    if n < 2 {
        return a.to_vec();
    }
    let frames = |p: &[Point3<f64>]| -> Vec<nalgebra::UnitQuaternion<f64>> {
        super::frames::rotation_minimizing_frames(p, &polyline::tangents(p), u0)
            .iter()
            .map(|f| {
                nalgebra::UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                    f.matrix(),
                ))
            })
            .collect()
    };
    let (fa, fb) = (frames(a), frames(b));
    let mut out = Vec::with_capacity(n);
    out.push(a[0]);
    // The start frames agree up to the tangent estimate at the first point; blend them too.
    let mut f = fa[0].try_slerp(&fb[0], w, 1e-12).unwrap_or(fa[0]);
    for i in 0..n - 1 {
        // Turning of the frame and direction of the segment, in the local frame.
        let turn_a = (fa[i].inverse() * fa[i + 1]).scaled_axis();
        let turn_b = (fb[i].inverse() * fb[i + 1]).scaled_axis();
        let (da, db) = (a[i + 1] - a[i], b[i + 1] - b[i]);
        let (la, lb) = (da.norm(), db.norm());
        let local_a = fa[i].inverse() * da;
        let local_b = fb[i].inverse() * db;
        let local = match (
            nalgebra::Unit::try_new(local_a, 1e-300),
            nalgebra::Unit::try_new(local_b, 1e-300),
        ) {
            (Some(ua), Some(ub)) => ua.try_slerp(&ub, w, 1e-9).map_or_else(
                || (local_a / la).lerp(&(local_b / lb), w),
                |u| u.into_inner(),
            ),
            (Some(u), None) | (None, Some(u)) => u.into_inner(),
            (None, None) => Vector3::x(),
        };
        let p = out[i] + f * local * (la + (lb - la) * w);
        out.push(p);
        f *= nalgebra::UnitQuaternion::from_scaled_axis(turn_a.lerp(&turn_b, w));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::frames::rotation_minimizing_frames;
    use nalgebra::Matrix3;
    use std::f64::consts::TAU;

    const N: usize = 201;
    const L: f64 = 10.0;

    /// `f` on [0, 1], resampled uniformly in arc length and scaled to length `L`.
    fn sample(f: impl Fn(f64) -> Point3<f64>) -> Vec<Point3<f64>> {
        let dense: Vec<Point3<f64>> = (0..=8000).map(|k| f(k as f64 / 8000.0)).collect();
        let pts = polyline::resample_uniform(&dense, N);
        let s = L / polyline::length(&pts);
        pts.iter().map(|p| Point3::from((p - pts[0]) * s)).collect()
    }

    fn line() -> Vec<Point3<f64>> {
        (0..N)
            .map(|i| Point3::new(L * i as f64 / (N - 1) as f64, 0.0, 0.0))
            .collect()
    }

    fn arc(r: f64) -> Vec<Point3<f64>> {
        sample(|u| {
            let a = L * u / r;
            Point3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0)
        })
    }

    fn helix(r: f64, pitch: f64) -> Vec<Point3<f64>> {
        let c = pitch / TAU;
        let w = (r * r + c * c).sqrt();
        sample(|u| {
            let a = L * u / w;
            Point3::new(r * a.cos() - r, r * a.sin(), c * a)
        })
    }

    fn wiggle() -> Vec<Point3<f64>> {
        sample(|u| Point3::new(3.0 * u, (5.0 * u).sin(), 0.5 * (3.0 * u).cos()))
    }

    type Pair = (&'static str, Vec<Point3<f64>>, Vec<Point3<f64>>);

    /// Pairs of curves of length `L` starting at the origin.
    fn pairs() -> Vec<Pair> {
        vec![
            ("line-helix", line(), helix(3.0, 4.0)),
            ("wiggle-arc", wiggle(), arc(2.5)),
            ("arc-wiggle", arc(3.0), wiggle()),
            ("helix-helix", helix(2.0, 3.0), helix(2.0, -3.0)),
        ]
    }

    fn max_dist(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max)
    }

    fn moved(b: &[Point3<f64>], r: &Rotation3<f64>, start: Point3<f64>) -> Vec<Point3<f64>> {
        b.iter().map(|p| start + r * (p - b[0])).collect()
    }

    /// RMS distance after the best rigid motion of `a` onto `b` (Kabsch with centroids).
    fn aligned_rms(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
        let ca = a.iter().map(|p| p.coords).sum::<Vector3<f64>>() / a.len() as f64;
        let cb = b.iter().map(|p| p.coords).sum::<Vector3<f64>>() / b.len() as f64;
        let pa: Vec<Vector3<f64>> = a.iter().map(|p| p.coords - ca).collect();
        let pb: Vec<Vector3<f64>> = b.iter().map(|p| p.coords - cb).collect();
        let r = best_rotation(&pa, &pb);
        let s: f64 = pa
            .iter()
            .zip(&pb)
            .map(|(x, y)| (r * x - y).norm_squared())
            .sum();
        (s / a.len() as f64).sqrt()
    }

    fn a_rotation() -> Rotation3<f64> {
        Rotation3::from_scaled_axis(Vector3::new(0.4, -1.1, 0.7))
    }

    #[test]
    fn srvf_norm_squared_is_the_length() {
        let h = helix(2.0, 3.0);
        let q = srvf(&h);
        assert_eq!(q.len(), N - 1);
        assert!((l2_norm(&q).powi(2) - polyline::length(&h)).abs() < 1e-12 * L);
        // Arc-length sampled: |q| is constant, √(L) in τ ∈ [0, 1].
        for v in &q {
            assert!((v.norm() - L.sqrt()).abs() < 1e-9);
        }
    }

    #[test]
    fn ends_reproduce_both_curves() {
        for (name, a, b) in pairs() {
            for align in [false, true] {
                for path in [
                    srvf_path(&a, &b, 0.0, align),
                    bishop_path(&a, &b, 0.0, align),
                ] {
                    assert!(max_dist(&path.points, &a) < 1e-12 * L, "{name} {align}");
                }
                let s = srvf_path(&a, &b, 1.0, align);
                let want = moved(&b, &s.to_rotation, a[0]);
                assert!(
                    max_dist(&s.points, &want) < 1e-12 * L,
                    "srvf {name} {align}"
                );
                let k = bishop_path(&a, &b, 1.0, align);
                let want = moved(&b, &k.to_rotation, a[0]);
                assert!(
                    max_dist(&k.points, &want) < 1e-11 * L,
                    "bishop {name} {align}"
                );
            }
            // Without alignment SRVF reproduces b itself.
            assert!(max_dist(&srvf_geodesic(&a, &b, 1.0, false), &b) < 1e-12 * L);
        }
    }

    #[test]
    fn srvf_path_lies_on_the_great_circle() {
        // The SRVF of the result is q(t): its angles to q̂a and q̂b are tθ and (1 − t)θ.
        let unit = |p: &[Point3<f64>]| {
            let q = srvf(p);
            let n = l2_norm(&q);
            q.iter().map(|v| v / n).collect::<Vec<_>>()
        };
        let angle = |p: &[Vector3<f64>], q: &[Vector3<f64>]| inner(p, q).clamp(-1.0, 1.0).acos();
        for (name, a, b) in pairs() {
            let (qa, qb) = (unit(&a), unit(&b));
            let theta = angle(&qa, &qb);
            for t in [0.25, 0.5, 0.8] {
                let qt = unit(&srvf_geodesic(&a, &b, t, false));
                assert!((angle(&qa, &qt) - t * theta).abs() < 1e-7, "{name} {t}");
                assert!(
                    (angle(&qt, &qb) - (1.0 - t) * theta).abs() < 1e-7,
                    "{name} {t}"
                );
            }
        }
    }

    #[test]
    fn length_is_kept_along_the_path() {
        for (name, a, b) in pairs() {
            let want = |t: f64| (1.0 - t) * polyline::length(&a) + t * polyline::length(&b);
            for align in [false, true] {
                for t in [0.1, 0.25, 0.5, 0.75, 0.9] {
                    let s = srvf_geodesic(&a, &b, t, align);
                    assert!((polyline::length(&s) - want(t)).abs() < 1e-12 * L, "{name}");
                    let k = bishop_geodesic(&a, &b, t, align);
                    assert!((polyline::length(&k) - want(t)).abs() < 1e-12 * L, "{name}");
                    // Bishop keeps every (interpolated) edge length: uniform inputs give uniform output.
                    let (ha, hb) = (edge_tangents(&a).1, edge_tangents(&b).1);
                    for (j, w) in k.windows(2).enumerate() {
                        let h = (1.0 - t) * ha[j] + t * hb[j];
                        assert!(((w[1] - w[0]).norm() - h).abs() < 1e-9 * h, "{name}");
                    }
                    // Respacing SRVF restores near-uniform edges, losing little length.
                    let r = respace_between(&s, &a, &b, t);
                    assert!((polyline::length(&r) - want(t)).abs() < 3e-3 * L, "{name}");
                }
            }
        }
    }

    #[test]
    fn respaced_srvf_is_uniform_for_uniform_ends() {
        let (a, b) = (line(), helix(3.0, 4.0));
        let s = srvf_geodesic(&a, &b, 0.5, true);
        let r = respace_between(&s, &a, &b, 0.5);
        let h: Vec<f64> = r.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let mean = h.iter().sum::<f64>() / h.len() as f64;
        for x in h {
            assert!((x / mean - 1.0).abs() < 1e-3, "{x} vs {mean}");
        }
        assert_eq!(r[0], s[0]);
        assert_eq!(r[N - 1], s[N - 1]);
    }

    #[test]
    fn midpoint_with_a_rotated_copy_is_the_curve_itself() {
        let r = a_rotation();
        for (name, a, _) in pairs() {
            let b = moved(&a, &r, Point3::new(1.0, -2.0, 3.0));
            for t in [0.5, 0.3] {
                let s = srvf_path(&a, &b, t, true);
                assert!(max_dist(&s.points, &a) < 1e-9 * L, "srvf {name}");
                // Kabsch on the q's finds the inverse rotation (not unique for a line).
                if name != "line-helix" {
                    let err = ((s.to_rotation * r).matrix() - Matrix3::identity()).norm();
                    assert!(err < 1e-9, "{name} {err}");
                }
                let k = bishop_geodesic(&a, &b, t, true);
                assert!(aligned_rms(&k, &a) < 1e-9 * L, "bishop {name}");
                assert!(max_dist(&k, &a) < 1e-9 * L, "bishop {name}");
            }
            // Without alignment SRVF does not see through the rotation.
            if name != "line-helix" {
                let s = srvf_geodesic(&a, &b, 0.5, false);
                assert!(aligned_rms(&s, &a) > 1e-3 * L, "{name}");
            }
        }
    }

    #[test]
    fn geodesics_are_symmetric() {
        // Walking from b to a by 1 − t gives the same shape as from a to b by t.
        for (name, a, b) in pairs() {
            for align in [false, true] {
                let ab = srvf_geodesic(&a, &b, 0.3, align);
                let ba = srvf_geodesic(&b, &a, 0.7, align);
                assert!(aligned_rms(&ab, &ba) < 1e-9 * L, "srvf {name} {align}");
                let ab = bishop_geodesic(&a, &b, 0.3, align);
                let ba = bishop_geodesic(&b, &a, 0.7, align);
                assert!(aligned_rms(&ab, &ba) < 1e-9 * L, "bishop {name} {align}");
            }
        }
    }

    #[test]
    fn bishop_curvatures_round_trip_and_match_a_helix() {
        let (r, pitch) = (2.0, 3.0);
        let h = helix(r, pitch);
        let k = bishop_curvatures(&h, Vector3::z());
        let (p, frames) = integrate_bishop(h[0], k.start, &k.k1, &k.k2, &k.edge_lengths);
        assert!(max_dist(&p, &h) < 1e-11 * L);
        assert_eq!(frames.len(), N - 1);
        // |k| is the helix curvature r / (r² + c²).
        let c = pitch / TAU;
        let kappa = r / (r * r + c * c);
        for j in 2..N - 2 {
            let m = k.k1[j].hypot(k.k2[j]);
            assert!((m - kappa).abs() < 1e-3 * kappa, "{m} vs {kappa}");
        }
        assert_eq!(
            (k.k1[0], k.k2[0], k.k1[N - 1], k.k2[N - 1]),
            (0.0, 0.0, 0.0, 0.0)
        );
    }

    #[test]
    fn bishop_frames_are_the_double_reflection_rmf() {
        // The frames the Bishop path integrates with are rotation minimizing:
        // they agree with the double reflection RMF of the resulting points.
        let (a, b) = (wiggle(), helix(3.0, 4.0));
        let k = bishop_curvatures(&a, Vector3::y());
        let carry = Rotation3::from_scaled_axis(turning_vector(
            &k.start.t,
            &edge_tangents(&b[..2]).0[0],
            &k.start.u,
        ));
        let kb = bishop_curvatures(&b, carry * k.start.u);
        let lerp = |x: &[f64], y: &[f64]| -> Vec<f64> {
            x.iter().zip(y).map(|(x, y)| 0.5 * (x + y)).collect()
        };
        let (p, edge_frames) = integrate_bishop(
            a[0],
            k.start,
            &lerp(&k.k1, &kb.k1),
            &lerp(&k.k2, &kb.k2),
            &lerp(&k.edge_lengths, &kb.edge_lengths),
        );
        assert!(max_dist(&p, &bishop_geodesic(&a, &b, 0.5, false)) < 1e-12 * L);
        let tangents = polyline::tangents(&p);
        let rmf = rotation_minimizing_frames(&p, &tangents, edge_frames[0].u);
        // Edge frame j sits between vertex frames j and j + 1 (the last
        // vertex tangent is one-sided, so leave out the end edges). The two
        // discretisations of the same RMF differ by O(h²): 3e-4 here, 7e-5
        // with twice the samples.
        let worst = (1..N - 3)
            .map(|j| (Frame::slerp(&rmf[j], &rmf[j + 1], 0.5).u - edge_frames[j].u).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3, "worst normal difference {worst}");
    }

    #[test]
    fn bishop_never_bends_tighter_than_the_tighter_end() {
        for (name, a, b) in pairs() {
            let ka = bishop_curvatures(&a, Vector3::y());
            let kb = bishop_curvatures(&b, Vector3::y());
            for t in [0.25, 0.5, 0.75] {
                let p = bishop_geodesic(&a, &b, t, true);
                let kp = bishop_curvatures(&p, Vector3::y());
                for j in 1..N - 1 {
                    let m = |k: &BishopCurvatures| k.k1[j].hypot(k.k2[j]);
                    assert!(
                        m(&kp) <= m(&ka).max(m(&kb)) * (1.0 + 1e-9) + 1e-12,
                        "{name}"
                    );
                }
            }
        }
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let a = line();
        let dot = vec![Point3::origin(); N];
        assert_eq!(srvf_geodesic(&a, &dot, 0.0, true).len(), N);
        assert_eq!(bishop_geodesic(&a, &dot, 0.5, true).len(), N);
        // b runs back along a: antipodal SRVFs.
        let back: Vec<Point3<f64>> = a.iter().map(|p| Point3::new(-p.x, 0.0, 0.0)).collect();
        let s = srvf_geodesic(&a, &back, 0.5, false);
        assert!(s.iter().all(|p| p.coords.iter().all(|x| x.is_finite())));
        let e = srvf_geodesic(&a, &back, 1.0, false);
        assert!(max_dist(&e, &back) < 1e-9 * L);
    }

    /// The module docs' table of peak curvatures at t = ½ (largest discrete
    /// curvature away from the ends, of the respaced path), each within 5 %
    /// of the figure quoted (for a range, both ends of it). The README quotes
    /// the same path through `Geodesic` targets, where both curves start in
    /// the same frame: `tests/geodesic.rs`,
    /// `srvf_without_align_bends_far_tighter_than_either_end`.
    #[test]
    fn peak_curvatures_of_the_docs_table() {
        // (case, ends, SRVF without align, SRVF with align, Bishop with align); one
        // figure is the peak, two are the (lowest, highest) curvature along the path.
        #[allow(clippy::type_complexity)]
        let table: [(&str, Vec<Point3<f64>>, Vec<Point3<f64>>, [&[f64]; 5]); 3] = [
            (
                "line-helix",
                line(),
                helix(3.0, 4.0),
                [&[0.0], &[0.32], &[17.2], &[0.27], &[0.16]],
            ),
            (
                "wiggle-helix",
                wiggle(),
                helix(2.0, 3.0),
                [&[1.26], &[0.47], &[39.9], &[5.03], &[0.74]],
            ),
            (
                "helix+-",
                helix(2.0, 3.0),
                helix(2.0, -3.0),
                [&[0.47], &[0.47], &[0.49], &[0.45, 0.55], &[0.40, 0.47]],
            ),
        ];
        let kappa = |c: &[Point3<f64>]| {
            let k = polyline::curvature(c).0;
            let k = &k[2..k.len() - 2];
            let lo = k.iter().copied().fold(f64::MAX, f64::min);
            (lo, k.iter().copied().fold(0.0, f64::max))
        };
        let t = 0.5;
        let mut failures = Vec::new();
        for (name, a, b, figures) in &table {
            let srvf = |align| kappa(&respace_between(&srvf_geodesic(a, b, t, align), a, b, t));
            let measured = [
                kappa(a),
                kappa(b),
                srvf(false),
                srvf(true),
                kappa(&bishop_geodesic(a, b, t, true)),
            ];
            for (column, (&(lo, hi), want)) in measured.iter().zip(figures).enumerate() {
                let got: &[f64] = if want.len() == 2 { &[lo, hi] } else { &[hi] };
                let near = |g: f64, w: f64| (g - w).abs() <= 0.05 * w + 1e-9;
                eprintln!("{name} column {column}: {got:.3?} (docs {want:?})");
                if !got.iter().zip(want.iter()).all(|(&g, &w)| near(g, w)) {
                    failures.push(format!("{name} column {column}: {got:.3?}, docs {want:?}"));
                }
            }
        }
        assert!(failures.is_empty(), "{failures:#?}");
    }

    /// The figures quoted in the module docs:
    /// `cargo test --release --lib geodesic -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn measure_reported_figures() {
        let cases = [
            ("line-arc3", line(), arc(3.0)),
            ("line-helix", line(), helix(3.0, 4.0)),
            ("wiggle-helix", wiggle(), helix(2.0, 3.0)),
            ("helix+-", helix(2.0, 3.0), helix(2.0, -3.0)),
        ];
        let kappa = |c: &[Point3<f64>]| {
            let k = polyline::curvature(c).0;
            let k = &k[2..k.len() - 2];
            let lo = k.iter().copied().fold(f64::MAX, f64::min);
            (lo, k.iter().copied().fold(0.0, f64::max))
        };
        for (name, a, b) in &cases {
            for align in [false, true] {
                for t in [0.25, 0.5, 0.75] {
                    let want = (1.0 - t) * polyline::length(a) + t * polyline::length(b);
                    let s = srvf_geodesic(a, b, t, align);
                    let h: Vec<f64> = s.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
                    let mean = polyline::length(&s) / h.len() as f64;
                    let (lo, hi) = h
                        .iter()
                        .fold((f64::MAX, 0.0f64), |(l, u), &x| (l.min(x), u.max(x)));
                    let r = respace_between(&s, a, b, t);
                    let k = bishop_geodesic(a, b, t, align);
                    println!(
                        "{name} align={align} t={t}: SRVF length {:.1e}, edges {:.3}..{:.3} of mean, \
                         respaced loss {:.1e}, κ {:.3?}; Bishop length {:.1e}, κ {:.3?}; ends κ {:.3?} {:.3?}",
                        (polyline::length(&s) - want).abs() / want,
                        lo / mean,
                        hi / mean,
                        (want - polyline::length(&r)) / want,
                        kappa(&r),
                        (polyline::length(&k) - want).abs() / want,
                        kappa(&k),
                        kappa(a),
                        kappa(b),
                    );
                }
            }
        }
    }
}
