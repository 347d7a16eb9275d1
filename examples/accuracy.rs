//! Accuracy over the whole tube: procedural sweeps with known ideals (flat
//! caps, domed caps, open ends, ring folds, tight bends) deformed onto
//! targets, with the per-vertex error against the analytic image measured
//! on every wall ring, ends included.
//!
//! `cargo run --release --example accuracy [-- NAME_FILTER] [--profile]`

use nalgebra::{Matrix3, Point3};
use std::f64::consts::{PI, TAU};
use tubemorph::curve::frames::Frame;
use tubemorph::curve::Target;
use tubemorph::deform::kabsch::fit_rigid;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::new_self_intersecting_faces;
use tubemorph::mesh::procedural::{self, Caps, ProceduralTube};

struct Case {
    name: &'static str,
    tube: ProceduralTube,
    radius: f64,
    target: &'static str,
    twist_deg: f64,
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

fn cases() -> Vec<Case> {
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

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let profile = args.iter().any(|a| a == "--profile");
    // A name filter: a substring, or `=NAME` for exactly one case.
    let filter = args.iter().find(|a| !a.starts_with("--")).cloned();
    println!(
        "{:<26} {:>7} {:>7} {:>7} {:>7} {:>8} {:>6} {:>6} {:>6} {:>5} {:>6}",
        "case", "rms%", "max%", "ends%", "mid%", "straight", "vol", "area", "newX", "ref", "rig_ms"
    );
    for case in cases() {
        if let Some(f) = &filter {
            let keep = match f.strip_prefix('=') {
                Some(exact) => case.name == exact,
                None => case.name.contains(f.as_str()),
            };
            if !keep {
                continue;
            }
        }
        let tube = &case.tube;
        let t0 = std::time::Instant::now();
        let mut settings = RigSettings::default();
        settings.skeleton.sections = std::env::var("TM_SECTIONS")
            .ok()
            .and_then(|s| s.parse().ok());
        let rig = match Rig::build(&tube.mesh, &settings) {
            Ok(r) => r,
            Err(e) => {
                println!("{:<26} rig failed: {e}", case.name);
                continue;
            }
        };
        let rig_ms = t0.elapsed().as_secs_f64() * 1e3;
        let target = Target::parse(case.target)
            .unwrap()
            .load_files(std::path::Path::new("."))
            .unwrap();
        let twist = case.twist_deg.to_radians();
        let out = match rig.deform(&target, &|a| twist * a, 1.0) {
            Ok(o) => o,
            Err(e) => {
                println!("{:<26} deform failed: {e}", case.name);
                continue;
            }
        };
        // The ideal: the analytic target of the true length, sampled finely, placed
        // where tubemorph placed its own (start point, start frame, first bend
        // direction: conventions, not accuracy), carrying the analytic source
        // frames' offsets; the twist turns frames about the tangent.
        let sk = &rig.skeleton;
        // The ideal: every vertex keeps its analytic sweep offsets on the
        // target curve tubemorph sampled (its shape is checked separately),
        // at its true arc length from where the true axis starts on
        // tubemorph's centerline, in tubemorph's target frames turned about
        // the tangent to the analytic source frame.
        let (points, frames): (Vec<Point3<f64>>, Vec<Frame>) = if case.target == "Source" {
            (tube.axis.clone(), tube.frames.clone())
        } else {
            let arc = tubemorph::curve::polyline::arc_lengths(&sk.centerline);
            let start = (0..sk.centerline.len())
                .min_by(|&a, &b| {
                    (sk.centerline[a] - tube.axis[0])
                        .norm()
                        .total_cmp(&(sk.centerline[b] - tube.axis[0]).norm())
                })
                .unwrap();
            let offset = arc[start];
            let f0 = sk.frames[0];
            let u = tube.frames[0].u - f0.t * f0.t.dot(&tube.frames[0].u);
            let phi = u.dot(&f0.v).atan2(u.dot(&f0.u));
            let roll: Matrix3<f64> = Matrix3::new(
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
            // Resample the target from the true start on, finely.
            let m = 4001;
            let true_len = tubemorph::curve::polyline::length(&tube.axis);
            let oarc = tubemorph::curve::polyline::arc_lengths(&out.centerline);
            let h_out = oarc[oarc.len() - 1] / (out.centerline.len() - 1) as f64;
            let mut pts = Vec::with_capacity(m);
            let mut frs = Vec::with_capacity(m);
            for k in 0..m {
                let s = offset + true_len * k as f64 / (m - 1) as f64;
                let x = (s / h_out).clamp(0.0, (out.centerline.len() - 1) as f64);
                let i = (x.floor() as usize).min(out.centerline.len() - 2);
                let w = x - i as f64;
                pts.push(out.centerline[i] + (out.centerline[i + 1] - out.centerline[i]) * w);
                let f = Frame::slerp(&out.frames[i], &out.frames[i + 1], w);
                let mm = f.matrix() * roll;
                frs.push(Frame {
                    t: mm.column(0).into(),
                    u: mm.column(1).into(),
                    v: mm.column(2).into(),
                });
            }
            (pts, frs)
        };
        let _ = twist;
        let ideal = tube.ideal_on(&points, &frames).unwrap();
        let wall = tube.wall_vertices();
        // Aligned on the wall (caps excluded, as the error is measured).
        let pa: Vec<Point3<f64>> = wall.iter().map(|&i| out.positions[i]).collect();
        let pb: Vec<Point3<f64>> = wall.iter().map(|&i| ideal[i]).collect();
        let fit = fit_rigid(&pa, &pb).unwrap();
        let err: Vec<f64> = (0..ideal.len())
            .map(|i| (fit.apply(&out.positions[i]) - ideal[i]).norm() / case.radius)
            .collect();
        if args.iter().any(|a| a == "--dirs") {
            // Error components on a middle ring: along the line, radial, circumferential.
            let k = tube.axis.len() / 2;
            let rot = fit.rotation;
            let line_dir = (ideal[(tube.axis.len() - 1) * tube.around] - ideal[0]).normalize();
            let c: nalgebra::Vector3<f64> = (0..tube.around)
                .map(|j| ideal[k * tube.around + j].coords)
                .sum::<nalgebra::Vector3<f64>>()
                / tube.around as f64;
            let mut acc = [0.0f64; 3];
            for j in 0..tube.around {
                let v = k * tube.around + j;
                let e = fit.apply(&out.positions[v]) - ideal[v];
                let radial =
                    (ideal[v].coords - c) - line_dir * line_dir.dot(&(ideal[v].coords - c));
                let radial = radial.normalize();
                let circ = line_dir.cross(&radial);
                acc[0] += e.dot(&line_dir).powi(2);
                if j % 6 == 0 {
                    print!("{:.1} ", e.dot(&line_dir) * 100.0);
                }
                acc[1] += e.dot(&radial).powi(2);
                acc[2] += e.dot(&circ).powi(2);
            }
            let _ = rot;
            println!(
                "  middle ring error rms (along, radial, around) %r: {:.2} {:.2} {:.2}",
                (acc[0] / tube.around as f64).sqrt() * 100.0 / case.radius,
                (acc[1] / tube.around as f64).sqrt() * 100.0 / case.radius,
                (acc[2] / tube.around as f64).sqrt() * 100.0 / case.radius
            );
        }
        let len = sk.length();
        let stat = |which: &mut dyn Iterator<Item = usize>| {
            let (mut s2, mut mx, mut n) = (0.0, 0.0f64, 0usize);
            for i in which {
                s2 += err[i] * err[i];
                mx = mx.max(err[i]);
                n += 1;
            }
            ((s2 / n.max(1) as f64).sqrt() * 100.0, mx * 100.0)
        };
        let (rms, max) = stat(&mut wall.iter().copied());
        let near_end = |i: usize| {
            let s = tube.sweep[i].s;
            s < 1.5 * case.radius || s > len - 1.5 * case.radius
        };
        let (_, ends) = stat(&mut wall.iter().copied().filter(|&i| near_end(i)));
        let (mid, _) = stat(&mut wall.iter().copied().filter(|&i| !near_end(i)));
        // Straightness (Line targets): ring centroids' distance from the end-to-end line.
        let straight = if case.target.starts_with("Line") {
            let rings = tube.axis.len();
            let cent: Vec<Point3<f64>> = (0..rings)
                .map(|k| {
                    let s = (0..tube.around)
                        .map(|j| out.positions[k * tube.around + j].coords)
                        .sum::<nalgebra::Vector3<f64>>();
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
        let t = &tube.mesh.triangles;
        let vol = volume(&out.positions, t) / volume(&tube.mesh.positions, t);
        let ar = area(&out.positions, t) / area(&tube.mesh.positions, t);
        let new_x = new_self_intersecting_faces(&tube.mesh.positions, &out.positions, t);
        println!(
            "{:<26} {:>7.2} {:>7.2} {:>7.2} {:>7.2} {:>8.2} {:>6.3} {:>6.3} {:>6} {:>5} {:>6.0}",
            case.name,
            rms,
            max,
            ends,
            mid,
            straight,
            vol,
            ar,
            new_x,
            if out.safety.refused() { "yes" } else { "no" },
            rig_ms
        );
        if args.iter().any(|a| a == "--skel") {
            // Skeleton centerline against the true axis: distance and tangent angle, per r/2 of arc.
            let axis = &tube.axis;
            let dense = tubemorph::curve::polyline::resample_uniform(axis, 20000);
            let idx = tubemorph::mesh::spatial::PointIndex::new(&dense);
            let n = sk.centerline.len();
            let step = ((0.5 * case.radius / sk.spacing).round() as usize).max(1);
            let mut line = Vec::new();
            for i in (0..n).step_by(step).chain(std::iter::once(n - 1)) {
                let (j, d) = idx.nearest(&sk.centerline[i]).unwrap();
                let jt =
                    (dense[(j + 1).min(dense.len() - 1)] - dense[j.saturating_sub(1)]).normalize();
                let ang = sk.tangents[i].dot(&jt).clamp(-1.0, 1.0).acos().to_degrees();
                line.push(format!("{:.0}/{:.1}", d / case.radius * 100.0, ang));
            }
            println!("  centerline off-axis %r / tangent deg: {}", line.join(" "));
            // Roll of tubemorph's RMF against the analytic RMF at the nearest axis point.
            let afr = &tube.frames;
            let aidx = tubemorph::mesh::spatial::PointIndex::new(axis);
            let roll_at = |i: usize| {
                let (j, _) = aidx.nearest(&sk.centerline[i]).unwrap();
                let f = sk.frames[i];
                let u = afr[j].u - f.t * f.t.dot(&afr[j].u);
                u.dot(&f.v).atan2(u.dot(&f.u)).to_degrees()
            };
            let r0 = roll_at(n / 2);
            let rolls: Vec<String> = (0..n)
                .step_by(step * 4)
                .map(|i| format!("{:.1}", roll_at(i) - r0))
                .collect();
            println!(
                "  roll deg vs analytic RMF (rel. middle): {}",
                rolls.join(" ")
            );
            println!(
                "  length {:.4} vs true {:.4}",
                sk.length(),
                tubemorph::curve::polyline::length(axis)
            );
        }
        if profile {
            // Error by arc length along the tube (bins of r/2), max and rms.
            let bins = ((len / (0.5 * case.radius)).ceil() as usize).max(1);
            let mut acc = vec![(0.0f64, 0.0f64, 0usize); bins];
            for &i in &wall {
                let b = ((tube.sweep[i].s / len) * bins as f64).min(bins as f64 - 1.0) as usize;
                acc[b].0 += err[i] * err[i];
                acc[b].1 = acc[b].1.max(err[i]);
                acc[b].2 += 1;
            }
            let line: Vec<String> = acc
                .iter()
                .map(|(s2, mx, n)| {
                    format!(
                        "{:.0}/{:.0}",
                        (s2 / (*n).max(1) as f64).sqrt() * 100.0,
                        mx * 100.0
                    )
                })
                .collect();
            println!("  profile rms/max % per r/2: {}", line.join(" "));
            let dev: Vec<String> = sk
                .stats
                .timings_ms
                .iter()
                .map(|(k, v)| format!("{k} {v:.0}"))
                .collect();
            println!(
                "  sections {} interpolated {} fixed {}/{} regions {} | {}",
                sk.sections.len(),
                sk.stats.interpolated_sections,
                rig.stats.fixed_vertices,
                tube.mesh.positions.len(),
                rig.stats.regions,
                dev.join(", ")
            );
        }
    }
}
