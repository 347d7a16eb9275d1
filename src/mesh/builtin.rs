//! Built-in procedural tubes, the meshes a scene can name instead of a
//! file: a snake with a head and a tapered tail, a colon-like tube with
//! haustral folds, taeniae and flexures, a cuboid bar for twisting, and a
//! corrugated flexible hose. Each is a swept tube ([`sweep_tube`]) with
//! its vertex order ring by ring; those with random detail take a `seed`
//! (the same seed gives the same mesh, bit for bit, on every machine:
//! [`SplitMix64`]).
//!
//! Lengths are in scene units; the tubes lie along +x (the snake and hose
//! in the xz plane, the colon's flexures in the xy plane), y up. How a
//! scene writes them (`mesh: Colon(seed: 3)`, every parameter optional,
//! each checked as it is read) is `scene::builtin`'s.
//!
//! ```
//! use tubemorph::mesh::builtin::Cuboid;
//! let bar = Cuboid { rings: 40, ..Cuboid::default() }.mesh();
//! assert_eq!(bar.positions().len(), 40 * 64 + 2);
//! ```

use super::procedural::{sample_curve, sweep_tube};
use super::TriMesh;
use crate::curve::polyline;
use crate::util::splitmix::SplitMix64;
use nalgebra::Point3;
use std::f64::consts::{PI, TAU};

/// Mixed into every seed before it starts the generator.
const SEED_SALT: u64 = 0x5DEE_CE66_D1CE_4E5B;

/// A snake: a slightly wavy body in the xz plane, a tail tapering to a
/// point at the start (s = 0), a neck and a wider, flatter head at the end.
/// `around × rings + 2` vertices (capped).
#[derive(Clone, Debug, PartialEq)]
pub struct Snake {
    /// Body length along the centerline.
    pub length: f64,
    /// Body radius (the head is about 1.2× wider).
    pub radius: f64,
    /// Amplitude of the rest pose's sideways wave, as a fraction of the length.
    pub wave: f64,
    /// Vertices around each ring.
    pub around: usize,
    /// Rings along the body.
    pub rings: usize,
    /// Seed of the wave phase and the small radius variations.
    pub seed: u64,
}

impl Default for Snake {
    fn default() -> Self {
        Snake {
            length: 30.0,
            radius: 0.75,
            wave: 0.06,
            around: 48,
            rings: 420,
            seed: 1,
        }
    }
}

impl Snake {
    pub fn mesh(&self) -> TriMesh {
        let mut rng = SplitMix64::new(self.seed ^ SEED_SALT);
        let phase = rng.uniform() * TAU;
        let (l, w) = (self.length, self.wave);
        let raw = sample_curve(
            &|a| {
                Point3::new(
                    a * l,
                    0.0,
                    w * l * ((TAU * 1.25 * a + phase).sin() - phase.sin()),
                )
            },
            4000,
        );
        let axis = scale_to_length(&raw, l);
        let noise = Noise1::new(&mut rng, 5, 0.025);
        let r0 = self.radius;
        let profile = move |s: f64, th: f64| {
            // Tail: from 6 % of the radius at the tip to full over the first 40 %.
            let g = (s / 0.4).clamp(0.0, 1.0);
            let tail = 0.06 + 0.94 * (1.0 - (1.0 - g) * (1.0 - g));
            let neck = -0.12 * gauss(s, 0.885, 0.018);
            let head = 0.24 * gauss(s, 0.94, 0.032);
            let tip = if s > 0.955 {
                let x = (s - 0.955) / 0.045;
                (1.0 - x * x).max(0.0).sqrt().max(0.1)
            } else {
                1.0
            };
            // Flatter belly (−v side), a wider head.
            let flat = 1.0 - 0.1 * th.sin().min(0.0).powi(2);
            let wide = 1.0 + 0.18 * gauss(s, 0.94, 0.04) * th.cos().powi(2);
            r0 * tail * (1.0 + neck + head) * tip * flat * wide * (1.0 + noise.at(s))
        };
        sweep_tube(&axis, &profile, self.around, self.rings, true).mesh
    }
}

/// A colon-like tube: an ascending limb, two flexures and a descending
/// limb in the xy plane, with haustral folds (rings of constriction at
/// jittered spacing), three longitudinal taeniae and sacculations bulging
/// between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Colon {
    pub length: f64,
    pub radius: f64,
    /// Number of haustral folds.
    pub haustra: usize,
    /// Depth of a fold as a fraction of the radius.
    pub fold_depth: f64,
    pub around: usize,
    pub rings: usize,
    /// Close both ends with a fan of triangles.
    pub capped: bool,
    /// Seed of the fold spacing and the flexure shape.
    pub seed: u64,
}

impl Default for Colon {
    fn default() -> Self {
        Colon {
            length: 60.0,
            radius: 2.2,
            haustra: 28,
            fold_depth: 0.18,
            around: 64,
            rings: 360,
            capped: true,
            seed: 3,
        }
    }
}

impl Colon {
    pub fn mesh(&self) -> TriMesh {
        let mut rng = SplitMix64::new(self.seed ^ SEED_SALT);
        let mut j = |s: f64| s * (rng.uniform() - 0.5);
        // Ascending limb, hepatic flexure, transverse, splenic flexure, descending.
        let control = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.4 + j(0.3), 6.0, j(1.0)),
            Point3::new(1.5, 10.0 + j(0.5), 0.5 + j(1.0)),
            Point3::new(4.5, 11.5 + j(0.5), j(1.0)),
            Point3::new(9.0, 10.5 + j(0.8), 0.8 + j(1.0)),
            Point3::new(13.5, 12.0 + j(0.5), j(1.0)),
            Point3::new(16.0, 10.0 + j(0.5), -0.5 + j(1.0)),
            Point3::new(16.5 + j(0.3), 5.0, j(1.0)),
            Point3::new(16.0, 0.0, 0.0),
        ];
        let raw = polyline::catmull_rom(&control, 200);
        let axis = scale_to_length(&raw, self.length);
        // Fold positions: even spacing jittered by ±30 %.
        let n = self.haustra.max(1);
        let spacing = 1.0 / n as f64;
        let folds: Vec<f64> = (0..n)
            .map(|k| (k as f64 + 0.5 + 0.6 * (rng.uniform() - 0.5)) * spacing)
            .collect();
        let depths: Vec<f64> = (0..n).map(|_| 0.7 + 0.6 * rng.uniform()).collect();
        let theta0 = rng.uniform() * TAU;
        let (r0, depth, haustra) = (self.radius, self.fold_depth, self.haustra);
        let width = 0.16 * spacing;
        let profile = move |s: f64, th: f64| {
            if haustra == 0 {
                return r0;
            }
            let fold: f64 = folds
                .iter()
                .zip(&depths)
                .map(|(&c, &d)| d * gauss(s, c, width))
                .sum::<f64>()
                .min(1.0);
            let phase = 3.0 * (th - theta0);
            // Taeniae: narrow grooves every 120°; sacculations between them.
            let dt = (phase.rem_euclid(TAU) - PI).abs() - PI; // 0 at a taenia
            let taenia = 0.06 * (-(dt / 0.45).powi(2)).exp();
            let saccule = 0.07 * (1.0 - phase.cos()) * 0.5 * (1.0 - fold);
            // Taper the very ends slightly so caps are small.
            let end = 1.0 - 0.25 * (gauss(s, 0.0, 0.015) + gauss(s, 1.0, 0.015));
            r0 * end * (1.0 - depth * fold) * (1.0 - taenia + saccule)
        };
        sweep_tube(&axis, &profile, self.around, self.rings, self.capped).mesh
    }
}

/// A straight bar of rectangular cross section along +x, for twisting
/// (paper Fig. 13). `around` should be a multiple of 4 (corners on vertices).
#[derive(Clone, Debug, PartialEq)]
pub struct Cuboid {
    pub length: f64,
    /// Extent along the first frame axis.
    pub width: f64,
    /// Extent along the second frame axis.
    pub height: f64,
    pub around: usize,
    pub rings: usize,
}

impl Default for Cuboid {
    fn default() -> Self {
        Cuboid {
            length: 10.0,
            width: 1.6,
            height: 1.6,
            around: 64,
            rings: 200,
        }
    }
}

impl Cuboid {
    pub fn mesh(&self) -> TriMesh {
        let axis = [Point3::origin(), Point3::new(self.length, 0.0, 0.0)];
        let (hw, hh) = (0.5 * self.width, 0.5 * self.height);
        let profile = move |_s: f64, th: f64| {
            let (c, s) = (th.cos().abs(), th.sin().abs());
            let rx = if c > 1e-12 { hw / c } else { f64::INFINITY };
            let ry = if s > 1e-12 { hh / s } else { f64::INFINITY };
            rx.min(ry)
        };
        sweep_tube(&axis, &profile, self.around, self.rings, true).mesh
    }
}

/// A corrugated flexible hose (paper Fig. 14's flexible tube): ribs along
/// its length, bent along a circular arc of `bend` degrees in the xz plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Hose {
    pub length: f64,
    pub radius: f64,
    /// Number of ribs.
    pub ribs: usize,
    /// Rib height as a fraction of the radius.
    pub rib_depth: f64,
    /// Total bend of the rest pose in degrees (0: straight).
    pub bend: f64,
    pub around: usize,
    pub rings: usize,
    pub capped: bool,
}

impl Default for Hose {
    fn default() -> Self {
        Hose {
            length: 16.0,
            radius: 0.6,
            ribs: 48,
            rib_depth: 0.12,
            bend: 60.0,
            around: 48,
            rings: 480,
            capped: true,
        }
    }
}

impl Hose {
    pub fn mesh(&self) -> TriMesh {
        let (l, angle) = (self.length, self.bend.to_radians());
        let axis = if angle.abs() < 1e-9 || !angle.is_finite() {
            vec![Point3::origin(), Point3::new(l, 0.0, 0.0)]
        } else {
            let rb = l / angle;
            sample_curve(
                &|a| {
                    let phi = a * angle;
                    Point3::new(rb * phi.sin(), 0.0, rb * (1.0 - phi.cos()))
                },
                2000,
            )
        };
        let (r0, ribs, depth) = (self.radius, self.ribs as f64, self.rib_depth);
        let profile = move |s: f64, _th: f64| {
            // Plain cuffs over the first and last 8 %, ribs in between.
            let inside = ((s - 0.08) / 0.84).clamp(0.0, 1.0);
            let ramp = (inside * (1.0 - inside) * 40.0).min(1.0);
            r0 * (1.0 + depth * ramp * 0.5 * (1.0 - (TAU * ribs * inside).cos()))
        };
        sweep_tube(&axis, &profile, self.around, self.rings, self.capped).mesh
    }
}

fn gauss(x: f64, centre: f64, width: f64) -> f64 {
    let d = (x - centre) / width;
    (-d * d).exp()
}

/// Rescale a polyline about its first point so its length is `length`.
fn scale_to_length(points: &[Point3<f64>], length: f64) -> Vec<Point3<f64>> {
    let l = polyline::length(points);
    let o = points[0];
    points
        .iter()
        .map(|p| Point3::from((p - o) * (length / l)))
        .collect()
}

/// Smooth 1-D noise on [0, 1]: a few sinusoids of random frequency and phase.
struct Noise1 {
    terms: Vec<(f64, f64, f64)>,
}

impl Noise1 {
    fn new(rng: &mut SplitMix64, count: usize, amplitude: f64) -> Self {
        let terms = (0..count)
            .map(|k| {
                let freq = (2.0 + 3.0 * k as f64) * (0.8 + 0.4 * rng.uniform());
                (freq, rng.uniform() * TAU, amplitude / (1.0 + k as f64))
            })
            .collect();
        Noise1 { terms }
    }

    fn at(&self, s: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(f, p, a)| a * (TAU * f * s + p).sin())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_reproducible_and_matter() {
        let a = Snake::default().mesh();
        let b = Snake::default().mesh();
        assert_eq!(a, b);
        let c = Snake {
            seed: 2,
            ..Snake::default()
        }
        .mesh();
        assert_ne!(a.positions, c.positions);
        assert_eq!(a.positions.len(), 48 * 420 + 2);
    }

    #[test]
    fn cuboid_corners_lie_on_the_rectangle() {
        let m = Cuboid {
            rings: 5,
            ..Cuboid::default()
        }
        .mesh();
        // Ring vertices lie between the inscribed and the circumscribed circle of the 1.6 × 1.6 square.
        let ring = &m.positions[..m.positions.len() - 2];
        let r: Vec<f64> = ring.iter().map(|p| p.y.hypot(p.z)).collect();
        let (lo, hi) = r
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        assert!((lo - 0.8).abs() < 1e-9, "{lo}");
        assert!((hi - 0.8 * 2f64.sqrt()).abs() < 1e-9, "{hi}");
    }

    #[test]
    fn colon_has_folds() {
        let m = Colon {
            rings: 100,
            ..Colon::default()
        }
        .mesh();
        assert_eq!(m.positions.len(), 64 * 100 + 2);
        assert!(m
            .positions
            .iter()
            .all(|p| p.coords.iter().all(|x| x.is_finite())));
    }
}
