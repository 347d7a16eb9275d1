//! Accuracy over the whole tube, shared by `tests/whole_tube.rs` and
//! `examples/accuracy.rs`: procedural sweeps with known ideals deformed onto
//! targets, and the per-vertex error against the analytic image on every
//! wall ring, ends included.
#![allow(dead_code)]

use nalgebra::{Matrix3, Point3, Vector3};
use std::f64::consts::{PI, TAU};
use tubemorph::curve::frames::Frame;
use tubemorph::curve::kabsch::fit_rigid;
use tubemorph::curve::{polyline, Target};
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::new_self_intersecting_faces;
use tubemorph::mesh::procedural::{self, Caps, ProceduralTube};

pub struct Case {
    pub name: &'static str,
    pub tube: ProceduralTube,
    pub radius: f64,
    pub target: &'static str,
    pub twist_deg: f64,
}

fn arc(bend: f64, angle: f64) -> Vec<Point3<f64>> {
    procedural::sample_curve(
        &|a| {
            let p = a * angle;
            Point3::new(bend * p.sin(), bend * (1.0 - p.cos()), 0.0)
        },
        4000,
    )
}

fn helix(hr: f64, pitch: f64, turns: f64) -> Vec<Point3<f64>> {
    procedural::sample_curve(
        &|a| {
            let p = a * turns * TAU;
            Point3::new(hr * p.cos(), hr * p.sin(), pitch * p / TAU)
        },
        8000,
    )
}

fn s_bend(bend: f64) -> Vec<Point3<f64>> {
    let a1 = arc(bend, PI / 2.0);
    let e = *a1.last().unwrap();
    let a2 = procedural::sample_curve(
        &|a| {
            let p = a * PI / 2.0;
            Point3::new(e.x + bend * (1.0 - p.cos()), e.y + bend * p.sin(), 0.0)
        },
        4000,
    );
    let mut v = a1;
    v.extend(a2.into_iter().skip(1));
    v
}

/// Haustral-like ring folds: narrow axisymmetric constrictions `depth` deep every `period` of arc fraction.
fn ring_folds(r: f64, depth: f64, period: f64) -> impl Fn(f64, f64) -> f64 {
    move |s: f64, _th: f64| {
        let x = (s / period).fract() - 0.5;
        r * (1.0 - depth * (-(x * x) / (2.0 * 0.08 * 0.08)).exp())
    }
}

/// The cases: procedural sweeps with flat caps, domed caps, open ends, ring
/// folds and tight bends, straightened, bent and twisted.
pub fn cases() -> Vec<Case> {
    let r = 1.0;
    let c = |r: f64| move |_: f64, _: f64| r;
    let mut v = Vec::new();
    let mut add = |name, tube, target, twist_deg| {
        v.push(Case {
            name,
            tube,
            radius: r,
            target,
            twist_deg,
        })
    };
    add(
        "arc_flat_line",
        procedural::sweep_tube_with_caps(&arc(5.0, 2.2), &c(r), 48, 300, Caps::Flat { rings: 6 }),
        "Line()",
        0.0,
    );
    add(
        "arc_dome_line",
        procedural::sweep_tube_with_caps(&arc(5.0, 2.2), &c(r), 48, 300, Caps::Dome { rings: 8 }),
        "Line()",
        0.0,
    );
    add(
        "arc_open_line",
        procedural::sweep_tube_with_caps(&arc(5.0, 2.2), &c(r), 48, 300, Caps::Open),
        "Line()",
        0.0,
    );
    add(
        "arc_fan_line",
        procedural::sweep_tube_with_caps(&arc(5.0, 2.2), &c(r), 48, 300, Caps::Fan),
        "Line()",
        0.0,
    );
    add(
        "coil_dome_line",
        procedural::sweep_tube_with_caps(
            &helix(3.0, 3.0, 2.0),
            &c(r),
            40,
            500,
            Caps::Dome { rings: 8 },
        ),
        "Line()",
        0.0,
    );
    add(
        "coil_flat_line",
        procedural::sweep_tube_with_caps(
            &helix(3.0, 3.0, 2.0),
            &c(r),
            40,
            500,
            Caps::Flat { rings: 5 },
        ),
        "Line()",
        0.0,
    );
    add(
        "sbend_folds_line",
        procedural::sweep_tube_with_caps(
            &s_bend(5.0),
            &ring_folds(r, 0.1, 1.0 / 12.0),
            48,
            480,
            Caps::Open,
        ),
        "Line()",
        0.0,
    );
    add(
        "sbend_folds_flat_line",
        procedural::sweep_tube_with_caps(
            &s_bend(5.0),
            &ring_folds(r, 0.1, 1.0 / 12.0),
            48,
            480,
            Caps::Flat { rings: 5 },
        ),
        "Line()",
        0.0,
    );
    add(
        "tight_arc_dome_line",
        procedural::sweep_tube_with_caps(&arc(1.6, 2.5), &c(r), 48, 240, Caps::Dome { rings: 8 }),
        "Line()",
        0.0,
    );
    let straight = [Point3::origin(), Point3::new(20.0, 0.0, 0.0)];
    add(
        "straight_dome_helix",
        procedural::sweep_tube_with_caps(&straight, &c(r), 40, 300, Caps::Dome { rings: 8 }),
        "Helix(radius: 3.0, pitch: 4.0)",
        0.0,
    );
    add(
        "straight_flat_sine",
        procedural::sweep_tube_with_caps(&straight, &c(r), 40, 300, Caps::Flat { rings: 5 }),
        "Sine(amplitude: 2.0, wavelength: 10.0)",
        0.0,
    );
    add(
        "straight_open_arc",
        procedural::sweep_tube_with_caps(&straight, &c(r), 40, 300, Caps::Open),
        "Arc(radius: 4.0)",
        0.0,
    );
    add(
        "straight_flat_twist",
        procedural::sweep_tube_with_caps(
            &straight,
            &|s, th| 1.0 + 0.2 * (2.0 * th).cos() * (1.0 + s),
            48,
            300,
            Caps::Flat { rings: 5 },
        ),
        "Line()",
        360.0,
    );
    add(
        "arc_dome_source",
        procedural::sweep_tube_with_caps(&arc(5.0, 2.2), &c(r), 48, 300, Caps::Dome { rings: 8 }),
        "Source",
        0.0,
    );
    add(
        "coil_dome_helix_back",
        procedural::sweep_tube_with_caps(
            &helix(3.0, 3.0, 2.0),
            &c(r),
            40,
            500,
            Caps::Dome { rings: 8 },
        ),
        "Helix(radius: 3.0, pitch: 3.0)",
        0.0,
    );
    add(
        "elliptic_arc_flat_line",
        procedural::sweep_tube_with_caps(
            &arc(6.0, 2.0),
            &|_, th: f64| {
                let (a, b) = (1.3, 0.8);
                a * b / ((b * th.cos()).powi(2) + (a * th.sin()).powi(2)).sqrt()
            },
            48,
            300,
            Caps::Flat { rings: 5 },
        ),
        "Line()",
        0.0,
    );
    add(
        "snake_taper_coil_line",
        procedural::sweep_tube_with_caps(
            &helix(3.5, 3.0, 1.5),
            &|s, _| {
                // A head bulge near the start, a tail tapering to a tenth.
                let head = 0.25 * (-((s - 0.05) / 0.04).powi(2)).exp();
                (1.0 + head) * (1.0 - 0.9 * ((s - 0.6) / 0.4).clamp(0.0, 1.0).powf(1.5))
            },
            40,
            480,
            Caps::Dome { rings: 6 },
        ),
        "Line()",
        0.0,
    );
    add(
        "coarse_arc_flat_line",
        procedural::sweep_tube_with_caps(&arc(5.0, 2.0), &c(r), 12, 45, Caps::Flat { rings: 2 }),
        "Line()",
        0.0,
    );
    add(
        "sbend_sine_folds_dome_line",
        procedural::sweep_tube_with_caps(
            &s_bend(4.0),
            &|s, _| 1.0 + 0.1 * (TAU * 14.0 * s).sin(),
            48,
            560,
            Caps::Dome { rings: 8 },
        ),
        "Line()",
        0.0,
    );
    let mut jittered =
        procedural::sweep_tube_with_caps(&s_bend(5.0), &c(r), 40, 300, Caps::Flat { rings: 4 });
    // Scanner-like noise: every vertex moved by up to 2% of the radius (seeded).
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    for p in jittered.mesh.positions_mut() {
        for k in 0..3 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            p[k] += 0.02 * r * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
        }
    }
    add("jittered_sbend_flat_line", jittered, "Line()", 0.0);
    v
}

fn volume(p: &[Point3<f64>], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| p[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum::<f64>()
        .abs()
}

fn area(p: &[Point3<f64>], t: &[[u32; 3]]) -> f64 {
    t.iter()
        .map(|f| {
            let [a, b, c] = f.map(|i| p[i as usize]);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum()
}

/// What one case measured (errors in % of the tube radius).
#[derive(Clone, Debug)]
pub struct Measure {
    /// Per-vertex error over every wall vertex, after the best rigid fit: RMS and max.
    pub rms: f64,
    pub max: f64,
    /// Max within 1.5 r of either end, RMS elsewhere.
    pub ends_max: f64,
    pub middle_rms: f64,
    /// Line targets: largest distance of a ring centroid from the end-to-end line (NaN otherwise).
    pub straightness: f64,
    /// Output over input volume and area.
    pub volume: f64,
    pub area: f64,
    pub new_crossing_faces: usize,
    pub refused: bool,
    pub rig_ms: f64,
}

/// Deform a case and measure it against its analytic ideal.
///
/// The ideal: every vertex keeps its analytic sweep offsets on the target
/// curve tubemorph sampled (whose shape the target tests check), at its true
/// arc length from where the true axis starts on tubemorph's centerline, in
/// tubemorph's target frames turned about the tangent onto the analytic
/// source frame (the roll at the start is a convention, not accuracy).
pub fn measure(case: &Case, sections: Option<usize>) -> Result<Measure, String> {
    let tube = &case.tube;
    let t0 = std::time::Instant::now();
    let mut settings = RigSettings::default();
    settings.skeleton.sections = sections;
    let rig = Rig::build(&tube.mesh, &settings).map_err(|e| e.to_string())?;
    let rig_ms = t0.elapsed().as_secs_f64() * 1e3;
    let target = Target::parse(case.target)
        .map_err(|e| e.to_string())?
        .load_files(std::path::Path::new("."))?;
    let twist = case.twist_deg.to_radians();
    let mut out = rig
        .deform(&target, &|a| twist * a, 1.0)
        .map_err(|e| e.to_string())?;
    rig.audit(&mut out, tubemorph::mesh::intersect::Threads::All);
    let sk = &rig.skeleton;
    let (points, frames): (Vec<Point3<f64>>, Vec<Frame>) = if case.target == "Source" {
        (tube.axis.clone(), tube.frames.clone())
    } else {
        let arc = polyline::arc_lengths(&sk.centerline);
        let nearest = |p: &Point3<f64>| {
            (0..sk.centerline.len())
                .min_by(|&a, &b| {
                    (sk.centerline[a] - p)
                        .norm()
                        .total_cmp(&(sk.centerline[b] - p).norm())
                })
                .unwrap()
        };
        let offset = arc[nearest(&tube.axis[0])];
        let f0 = sk.frames[0];
        let u = tube.frames[0].u - f0.t * f0.t.dot(&tube.frames[0].u);
        let phi = u.dot(&f0.v).atan2(u.dot(&f0.u));
        let roll = Matrix3::new(
            1.0,
            0.0,
            0.0,
            0.0,
            phi.cos(),
            -phi.sin(),
            0.0,
            phi.sin(),
            phi.cos(),
        );
        let m = 4001;
        let true_len = polyline::length(&tube.axis);
        let n = out.centerline.len();
        let h_out = polyline::length(&out.centerline) / (n - 1) as f64;
        (0..m)
            .map(|k| {
                let s = offset + true_len * k as f64 / (m - 1) as f64;
                let x = (s / h_out).clamp(0.0, (n - 1) as f64);
                let i = (x.floor() as usize).min(n - 2);
                let w = x - i as f64;
                let p = out.centerline[i] + (out.centerline[i + 1] - out.centerline[i]) * w;
                let f = Frame::slerp(&out.frames[i], &out.frames[i + 1], w).matrix() * roll;
                (
                    p,
                    Frame {
                        t: f.column(0).into(),
                        u: f.column(1).into(),
                        v: f.column(2).into(),
                    },
                )
            })
            .unzip()
    };
    let ideal = tube.ideal_on(&points, &frames).ok_or("not a sweep")?;
    let wall = tube.wall_vertices();
    let pa: Vec<Point3<f64>> = wall.iter().map(|&i| out.positions[i]).collect();
    let pb: Vec<Point3<f64>> = wall.iter().map(|&i| ideal[i]).collect();
    let fit = fit_rigid(&pa, &pb).ok_or("no rigid fit")?;
    let err: Vec<f64> = (0..ideal.len())
        .map(|i| (fit.apply(&out.positions[i]) - ideal[i]).norm() / case.radius * 100.0)
        .collect();
    let len = polyline::length(&tube.axis);
    let near_end = |i: usize| {
        let s = tube.sweep[i].s;
        s < 1.5 * case.radius || s > len - 1.5 * case.radius
    };
    let rms_of = |v: &[usize]| {
        (v.iter().map(|&i| err[i] * err[i]).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    let max_of = |v: &[usize]| v.iter().map(|&i| err[i]).fold(0.0, f64::max);
    let ends: Vec<usize> = wall.iter().copied().filter(|&i| near_end(i)).collect();
    let middle: Vec<usize> = wall.iter().copied().filter(|&i| !near_end(i)).collect();
    let straightness = if case.target.starts_with("Line") {
        let rings = tube.axis.len();
        let cent: Vec<Point3<f64>> = (0..rings)
            .map(|k| {
                let s: Vector3<f64> = (0..tube.around)
                    .map(|j| out.positions[k * tube.around + j].coords)
                    .sum();
                Point3::from(s / tube.around as f64)
            })
            .collect();
        let (a, b) = (cent[0], cent[rings - 1]);
        let d = (b - a).normalize();
        cent.iter()
            .map(|p| {
                let q = p - a;
                (q - d * d.dot(&q)).norm()
            })
            .fold(0.0, f64::max)
            / case.radius
            * 100.0
    } else {
        f64::NAN
    };
    let t = tube.mesh.triangles();
    Ok(Measure {
        rms: rms_of(&wall),
        max: max_of(&wall),
        ends_max: max_of(&ends),
        middle_rms: rms_of(&middle),
        straightness,
        volume: volume(&out.positions, t) / volume(tube.mesh.positions(), t),
        area: area(&out.positions, t) / area(tube.mesh.positions(), t),
        new_crossing_faces: new_self_intersecting_faces(tube.mesh.positions(), &out.positions, t),
        refused: out.safety.refused(),
        rig_ms,
    })
}
