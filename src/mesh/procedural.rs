//! Procedural tubes with a known centerline: swept circles (or any radius
//! profile r(s, θ)) along a curve, carried by rotation minimizing frames.
//! Used by tests (ground truth), benchmarks and built-in demo scenes.

use super::TriMesh;
use crate::curve::{frames, polyline};
use nalgebra::{Point3, Vector3};
use std::f64::consts::TAU;

/// A generated tube and the curve it was swept along.
#[derive(Clone, Debug)]
pub struct ProceduralTube {
    pub mesh: TriMesh,
    /// The true centerline, one point per ring, uniformly spaced.
    pub axis: Vec<Point3<f64>>,
    /// Ring frames (RMF) — the analytic cross-section frames.
    pub frames: Vec<frames::Frame>,
    /// Vertices per ring.
    pub around: usize,
    /// Where each vertex sits in the sweep, `#V` (empty for shapes that are not sweeps).
    pub sweep: Vec<SweepCoord>,
}

/// A vertex's place in a swept tube: `x = axis(s) + along·t(s) + a·u(s) + b·v(s)`
/// with `(t, u, v)` the RMF at arc length `s` (clamped to the axis; `along`
/// is non-zero only on domed caps, which reach past the axis ends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepCoord {
    /// Arc length along the axis, in `[0, L]`.
    pub s: f64,
    /// Offset along the tangent (caps past the ends).
    pub along: f64,
    /// Offsets along the frame's `u` and `v`.
    pub a: f64,
    pub b: f64,
    /// True for vertices of a cap (not of the tube wall).
    pub cap: bool,
}

/// How a swept tube ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Caps {
    /// Open ends (boundary loops).
    Open,
    /// One centre vertex per end, fanned to the last ring (a flat cap of long thin triangles).
    Fan,
    /// Flat discs with `rings` concentric rings, as CAD exports and scanners close tubes.
    Flat { rings: usize },
    /// Hemispherical domes with `rings` latitude rings (a snake's head, a rounded hose end).
    Dome { rings: usize },
}

impl ProceduralTube {
    /// The analytic image of every vertex when the axis is mapped onto the
    /// uniformly sampled curve `points` (`#N ≥ 2`, same length as the axis)
    /// carrying frames `frames` (`#N`): each vertex keeps its sweep offsets
    /// in the new frame at the same arc length (linear interpolation between
    /// samples, frames by slerp). `None` when the tube is not a sweep.
    pub fn ideal_on(
        &self,
        points: &[Point3<f64>],
        frames: &[frames::Frame],
    ) -> Option<Vec<Point3<f64>>> {
        if self.sweep.len() != self.mesh.positions.len() || points.len() < 2 {
            return None;
        }
        let n = points.len();
        let length = polyline::length(points);
        let h = length / (n - 1) as f64;
        Some(
            self.sweep
                .iter()
                .map(|c| {
                    let x = (c.s / h).clamp(0.0, (n - 1) as f64);
                    let i = (x.floor() as usize).min(n - 2);
                    let w = x - i as f64;
                    let p = points[i] + (points[i + 1] - points[i]) * w;
                    let f = frames::Frame::slerp(&frames[i], &frames[i + 1], w);
                    p + f.t * c.along + f.u * c.a + f.v * c.b
                })
                .collect(),
        )
    }

    /// Indices of the wall vertices (not on a cap), `#wall`.
    pub fn wall_vertices(&self) -> Vec<usize> {
        (0..self.sweep.len())
            .filter(|&v| !self.sweep[v].cap)
            .collect()
    }
}

/// Sweep a tube along the polyline `axis` (resampled to `rings` uniform
/// points). `radius(s, θ)` gives the radius at arc length fraction `s ∈ [0,1]`
/// and angle `θ` (from the RMF's `u` toward `v`). Vertex `k·around + j` is
/// ring `k`, angle `j`; with `capped`, two cap centres follow (start, end).
/// Faces are oriented outward.
pub fn sweep_tube(
    axis: &[Point3<f64>],
    radius: &dyn Fn(f64, f64) -> f64,
    around: usize,
    rings: usize,
    capped: bool,
) -> ProceduralTube {
    let caps = if capped { Caps::Fan } else { Caps::Open };
    sweep_tube_with_caps(axis, radius, around, rings, caps)
}

/// [`sweep_tube`] with a choice of ends. Vertex `k·around + j` is wall ring
/// `k`, angle `j`; cap vertices follow (start cap, then end cap; each from
/// the ring next to the wall inward to its centre or pole). Every vertex's
/// [`SweepCoord`] is recorded, so [`ProceduralTube::ideal_on`] gives the
/// analytic deformation.
pub fn sweep_tube_with_caps(
    axis: &[Point3<f64>],
    radius: &dyn Fn(f64, f64) -> f64,
    around: usize,
    rings: usize,
    caps: Caps,
) -> ProceduralTube {
    let axis = polyline::resample_uniform(axis, rings);
    let t = polyline::tangents(&axis);
    let u0 = frames::any_perpendicular(&t[0]);
    let fr = frames::rotation_minimizing_frames(&axis, &t, u0);
    let length = polyline::length(&axis);
    let h = length / (rings - 1) as f64;
    let mut positions = Vec::with_capacity(rings * around + 2);
    let mut sweep = Vec::with_capacity(rings * around + 2);
    for (k, (c, f)) in axis.iter().zip(&fr).enumerate() {
        let s = k as f64 / (rings - 1) as f64;
        for j in 0..around {
            let th = TAU * j as f64 / around as f64;
            let r = radius(s, th);
            let (a, b) = (r * th.cos(), r * th.sin());
            positions.push(c + f.u * a + f.v * b);
            sweep.push(SweepCoord {
                s: h * k as f64,
                along: 0.0,
                a,
                b,
                cap: false,
            });
        }
    }
    let idx = |k: usize, j: usize| (k * around + j % around) as u32;
    let mut triangles = Vec::with_capacity(2 * rings * around);
    for k in 0..rings - 1 {
        for j in 0..around {
            triangles.push([idx(k, j), idx(k, j + 1), idx(k + 1, j)]);
            triangles.push([idx(k + 1, j), idx(k, j + 1), idx(k + 1, j + 1)]);
        }
    }
    if caps == Caps::Fan {
        // One centre vertex per end (kept in this exact order: scenes and goldens depend on it).
        let c0 = positions.len() as u32;
        positions.push(axis[0]);
        let c1 = positions.len() as u32;
        positions.push(axis[rings - 1]);
        for k in [0, rings - 1] {
            sweep.push(SweepCoord {
                s: h * k as f64,
                along: 0.0,
                a: 0.0,
                b: 0.0,
                cap: true,
            });
        }
        for j in 0..around {
            triangles.push([c0, idx(0, j + 1), idx(0, j)]);
            triangles.push([c1, idx(rings - 1, j), idx(rings - 1, j + 1)]);
        }
    }
    let mut mesh = TriMesh::from_valid(positions, triangles);
    for end in [0usize, 1] {
        let (ring, s_frac, dir) = if end == 0 {
            (0, 0.0, -1.0)
        } else {
            (rings - 1, 1.0, 1.0)
        };
        let (c, f) = (axis[ring], fr[ring]);
        // Cap rings from the wall inward: (scale of the wall radius, offset along t).
        let layers: Vec<(f64, f64)> = match caps {
            Caps::Open | Caps::Fan => continue,
            Caps::Flat { rings: m } => (1..m.max(1))
                .map(|q| (1.0 - q as f64 / m as f64, 0.0))
                .collect(),
            Caps::Dome { rings: m } => (1..m.max(1))
                .map(|q| {
                    let phi = std::f64::consts::FRAC_PI_2 * q as f64 / m as f64;
                    (phi.cos(), phi.sin())
                })
                .collect(),
        };
        let dome_height = match caps {
            Caps::Dome { .. } => {
                (0..around)
                    .map(|j| radius(s_frac, TAU * j as f64 / around as f64))
                    .sum::<f64>()
                    / around as f64
            }
            _ => 0.0,
        };
        let mut previous: Vec<u32> = (0..around).map(|j| idx(ring, j)).collect();
        for &(scale, lift) in &layers {
            let first = mesh.positions.len() as u32;
            for j in 0..around {
                let th = TAU * j as f64 / around as f64;
                let r = radius(s_frac, th) * scale;
                let (a, b) = (r * th.cos(), r * th.sin());
                let along = dir * lift * dome_height;
                mesh.positions.push(c + f.t * along + f.u * a + f.v * b);
                sweep.push(SweepCoord {
                    s: h * ring as f64,
                    along,
                    a,
                    b,
                    cap: true,
                });
            }
            let current: Vec<u32> = (0..around as u32).map(|j| first + j).collect();
            for j in 0..around {
                let (o0, o1) = (previous[j], previous[(j + 1) % around]);
                let (i0, i1) = (current[j], current[(j + 1) % around]);
                if end == 0 {
                    mesh.triangles.push([o0, i0, o1]);
                    mesh.triangles.push([o1, i0, i1]);
                } else {
                    mesh.triangles.push([o0, o1, i0]);
                    mesh.triangles.push([o1, i1, i0]);
                }
            }
            previous = current;
        }
        let along = dir * dome_height;
        let pole = mesh.positions.len() as u32;
        mesh.positions.push(c + f.t * along);
        sweep.push(SweepCoord {
            s: h * ring as f64,
            along,
            a: 0.0,
            b: 0.0,
            cap: true,
        });
        for j in 0..around {
            let (o0, o1) = (previous[j], previous[(j + 1) % around]);
            if end == 0 {
                mesh.triangles.push([pole, o1, o0]);
            } else {
                mesh.triangles.push([pole, o0, o1]);
            }
        }
    }
    ProceduralTube {
        mesh,
        axis,
        frames: fr,
        around,
        sweep,
    }
}

/// Dense samples of a curve given as a function of `a ∈ [0, 1]`.
pub fn sample_curve(f: &dyn Fn(f64) -> Point3<f64>, samples: usize) -> Vec<Point3<f64>> {
    (0..samples)
        .map(|i| f(i as f64 / (samples - 1) as f64))
        .collect()
}

/// A straight circular tube along +x from the origin.
pub fn straight_tube(
    radius: f64,
    length: f64,
    around: usize,
    rings: usize,
    capped: bool,
) -> TriMesh {
    let axis = [Point3::origin(), Point3::new(length, 0.0, 0.0)];
    sweep_tube(&axis, &|_, _| radius, around, rings, capped).mesh
}

/// A circular tube bent along a circular arc of `bend_radius` through `angle` radians in the xy plane.
pub fn arc_tube(
    radius: f64,
    bend_radius: f64,
    angle: f64,
    around: usize,
    rings: usize,
    capped: bool,
) -> ProceduralTube {
    let axis = arc_axis(bend_radius, angle, 4000);
    sweep_tube(&axis, &|_, _| radius, around, rings, capped)
}

/// `samples` points of a circular arc of `bend_radius` through `angle`
/// radians, from the origin heading +x and bending toward +y.
fn arc_axis(bend_radius: f64, angle: f64, samples: usize) -> Vec<Point3<f64>> {
    sample_curve(
        &|a| {
            let phi = a * angle;
            Point3::new(
                bend_radius * phi.sin(),
                bend_radius * (1.0 - phi.cos()),
                0.0,
            )
        },
        samples,
    )
}

/// A radius profile r(s, θ) = radius · (1 + height · Σ exp(−(Δs/ws)² − (Δθ/wθ)²))
/// with Gaussian bumps at `(s₀, θ₀)`.
fn gaussian_bumps(
    radius: f64,
    bumps: &'static [(f64, f64)],
    height: f64,
    ws: f64,
    wt: f64,
) -> impl Fn(f64, f64) -> f64 {
    move |s: f64, th: f64| {
        let mut r = radius;
        for &(s0, th0) in bumps {
            let ds = (s - s0) / ws;
            let dt =
                ((th - th0 + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI) / wt;
            r += height * radius * (-(ds * ds + dt * dt)).exp();
        }
        r
    }
}

/// A circular tube along a helix of `helix_radius` and `pitch` (rise per turn) for `turns` turns.
pub fn helix_tube(
    radius: f64,
    helix_radius: f64,
    pitch: f64,
    turns: f64,
    around: usize,
    rings: usize,
    capped: bool,
) -> ProceduralTube {
    let axis = sample_curve(
        &|a| {
            let phi = a * turns * TAU;
            Point3::new(
                helix_radius * phi.cos(),
                helix_radius * phi.sin(),
                pitch * phi / TAU,
            )
        },
        8000,
    );
    sweep_tube(&axis, &|_, _| radius, around, rings, capped)
}

/// An S-bend (two opposite arcs) with Gaussian bumps on the wall.
pub fn s_bend_bumpy(
    radius: f64,
    bend_radius: f64,
    around: usize,
    rings: usize,
    capped: bool,
) -> ProceduralTube {
    let angle = std::f64::consts::FRAC_PI_2;
    let arc1 = arc_axis(bend_radius, angle, 2000);
    let end1 = *arc1.last().unwrap();
    let arc2 = sample_curve(
        &|a| {
            let phi = a * angle;
            end1 + Vector3::new(
                bend_radius * (1.0 - phi.cos()),
                bend_radius * phi.sin(),
                0.0,
            )
        },
        2000,
    );
    let mut axis = arc1;
    axis.extend(arc2.into_iter().skip(1));
    let bumps = gaussian_bumps(
        radius,
        &[(0.2, 0.5), (0.45, 2.5), (0.7, 4.0), (0.85, 1.2)],
        0.15,
        0.04,
        0.35,
    );
    sweep_tube(&axis, &bumps, around, rings, capped)
}

/// A straight tube with Gaussian bumps, for twist tests.
pub fn straight_bumpy(
    radius: f64,
    length: f64,
    around: usize,
    rings: usize,
    capped: bool,
) -> ProceduralTube {
    let axis = [Point3::origin(), Point3::new(length, 0.0, 0.0)];
    let bumps = gaussian_bumps(
        radius,
        &[(0.15, 0.0), (0.5, 2.0), (0.95, 0.0)],
        0.2,
        0.03,
        0.3,
    );
    sweep_tube(&axis, &bumps, around, rings, capped)
}

/// A mitred elbow: two straight legs of length `leg` meeting at a right
/// angle, joined on the bisecting plane (like a pipe elbow made of two cut
/// pipes). The surface is clean, but the medial axis has a sharp corner, so
/// the orthogonal sections of the initial centerline intersect there.
/// Returns the true axis as the corner polyline.
pub fn mitred_elbow(radius: f64, leg: f64, around: usize, rings_per_leg: usize) -> ProceduralTube {
    let mut positions = Vec::new();
    let ring = |positions: &mut Vec<Point3<f64>>, f: &dyn Fn(f64, f64) -> Point3<f64>| {
        for j in 0..around {
            let th = TAU * j as f64 / around as f64;
            positions.push(f(th.cos() * radius, th.sin() * radius));
        }
    };
    // Leg 1 along +x from x = −leg to the mitre plane x + y = 0.
    for k in 0..rings_per_leg {
        let a = k as f64 / (rings_per_leg - 1) as f64;
        ring(&mut positions, &|c, s| {
            Point3::new(-leg * (1.0 - a) - a * c, c, s)
        });
    }
    // Leg 2 along +y from the mitre plane to y = leg (skip the shared ring).
    for k in 1..rings_per_leg {
        let b = k as f64 / (rings_per_leg - 1) as f64;
        ring(&mut positions, &|c, s| {
            Point3::new(-c, c * (1.0 - b) + b * leg, s)
        });
    }
    let rings = 2 * rings_per_leg - 1;
    let idx = |k: usize, j: usize| (k * around + j % around) as u32;
    let mut triangles = Vec::new();
    for k in 0..rings - 1 {
        for j in 0..around {
            triangles.push([idx(k, j), idx(k, j + 1), idx(k + 1, j)]);
            triangles.push([idx(k + 1, j), idx(k, j + 1), idx(k + 1, j + 1)]);
        }
    }
    let c0 = positions.len() as u32;
    positions.push(Point3::new(-leg, 0.0, 0.0));
    let c1 = positions.len() as u32;
    positions.push(Point3::new(0.0, leg, 0.0));
    for j in 0..around {
        triangles.push([c0, idx(0, j + 1), idx(0, j)]);
        triangles.push([c1, idx(rings - 1, j), idx(rings - 1, j + 1)]);
    }
    let axis = vec![
        Point3::new(-leg, 0.0, 0.0),
        Point3::origin(),
        Point3::new(0.0, leg, 0.0),
    ];
    ProceduralTube {
        mesh: TriMesh::from_valid(positions, triangles),
        frames: Vec::new(),
        axis,
        around,
        sweep: Vec::new(),
    }
}
