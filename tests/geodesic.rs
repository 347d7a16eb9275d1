//! Shape-space geodesic targets (issue 6, part 2): `Geodesic(from, to, t)`
//! by SRVF or Bishop curvatures, on their own and driving a rig.

use nalgebra::{Point3, Rotation3, Vector3};
use std::path::Path;
use std::sync::OnceLock;
use tubemorph::curve::frames::{rotation_minimizing_frames, Frame};
use tubemorph::curve::geodesic::{bishop_geodesic, srvf_geodesic, srvf_path};
use tubemorph::curve::kabsch::fit_rigid;
use tubemorph::curve::polyline;
use tubemorph::curve::target::{place, GeodesicMethod, ResolvedTarget};
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::procedural::{self, ProceduralTube};
use tubemorph::skeleton::SkeletonSettings;

const METHODS: [&str; 2] = ["Srvf", "Bishop"];

fn target(text: &str) -> ResolvedTarget {
    Target::parse(text)
        .unwrap_or_else(|e| panic!("{e}"))
        .load_files(Path::new("."))
        .unwrap()
}

fn geodesic(from: &str, to: &str, t: f64, method: &str, align: bool) -> ResolvedTarget {
    target(&format!(
        "Geodesic(from: {from}, to: {to}, t: {t}, method: {method}, align: {align})"
    ))
}

fn no_twist(_: f64) -> f64 {
    0.0
}

fn max_dist(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

fn rms(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    let s: f64 = a.iter().zip(b).map(|(p, q)| (p - q).norm_squared()).sum();
    (s / a.len() as f64).sqrt()
}

/// RMS distance after the best rigid motion of `a` onto `b`.
fn aligned_rms(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    let m = fit_rigid(a, b).unwrap();
    let moved: Vec<Point3<f64>> = a.iter().map(|p| m.apply(p)).collect();
    rms(&moved, b)
}

/// Canonical samples, placed at a fixed start frame (so that curves whose
/// canonical start frames differ, like Sine and Spline, compare as placed).
fn placed(t: &ResolvedTarget, length: f64, n: usize) -> Vec<Point3<f64>> {
    let c = t.canonical(length, n, None).expect("samples");
    assert_eq!(c.points.len(), n);
    place(
        &c,
        Point3::new(1.0, 2.0, 3.0),
        Vector3::new(0.0, 0.6, 0.8),
        Vector3::new(1.0, 0.0, 0.0),
    )
}

const CURVES: [&str; 6] = [
    "Line()",
    "Arc(radius: 3.0)",
    "Helix(radius: 2.0, pitch: 3.0)",
    "Sine(amplitude: 1.0, wavelength: 6.0)",
    "Spline(points: [(0,0,0), (2,1,0), (4,-1,1), (6,0,0)])",
    "Geodesic(from: Arc(radius: 2.0), to: Helix(radius: 3.0, pitch: 4.0), t: 0.3)",
];

#[test]
fn parses_the_examples() {
    let t = Target::parse("Geodesic(from: Source, to: Helix(radius: 3.0, pitch: 4.0), t: 0.5)")
        .unwrap();
    assert_eq!(
        t,
        Target::Geodesic {
            from: Box::new(Target::Source),
            to: Box::new(Target::Helix {
                radius: 3.0,
                pitch: 4.0
            }),
            t: 0.5,
            method: GeodesicMethod::Srvf,
            align: true,
        }
    );
    let t = Target::parse(
        "Geodesic(from: Line(), to: Arc(radius: 2.0), t: 0.25, method: Bishop, align: false)",
    )
    .unwrap();
    assert!(matches!(
        t,
        Target::Geodesic {
            method: GeodesicMethod::Bishop,
            align: false,
            ..
        }
    ));
    // Nested, and both ends may be Source.
    assert!(Target::parse(
        "Geodesic(from: Geodesic(from: Source, to: Line(), t: 0.5), to: Sine(amplitude: 1.0, wavelength: 6.0), t: 1.0)"
    )
    .is_ok());
    assert!(Target::parse("Geodesic(from: Source, to: Source, t: 0.0)").is_ok());
    // The JSON form (scene reports) round-trips through serde.
    let json = serde_json::to_string(&t).unwrap();
    assert!(json.contains("Bishop"), "{json}");
}

#[test]
fn rejects_bad_geodesics_with_a_clear_message() {
    for bad in ["1.5", "-0.1", "1.0000001"] {
        let e = Target::parse(&format!("Geodesic(from: Source, to: Line(), t: {bad})"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("t must be a number in [0, 1]"), "{e}");
        assert!(e.contains(bad), "{e}");
    }
    let e = Target::parse("Geodesic(from: Source, to: Arc(radius: -2.0), t: 0.5)")
        .unwrap_err()
        .to_string();
    assert!(e.contains("Geodesic 'to'") && e.contains("radius"), "{e}");
    let e = Target::parse("Geodesic(from: Helx(radius: 1.0), to: Line(), t: 0.5)")
        .unwrap_err()
        .to_string();
    assert!(e.contains("Helx"), "{e}");
    assert!(Target::parse("Geodesic(from: Source, to: Line(), t: 0.5, bogus: 1)").is_err());
    assert!(Target::parse("Geodesic(from: Source, to: Line(), t: 0.5, method: Linear)").is_err());
    assert!(Target::parse("Geodesic(from: Source, to: Line())").is_err());
}

#[test]
fn geodesic_ends_reproduce_the_two_curves() {
    let (length, n) = (10.0, 201);
    for from in CURVES {
        for to in CURVES {
            let a = placed(&target(from), length, n);
            let b = placed(&target(to), length, n);
            for method in METHODS {
                for align in [false, true] {
                    let p0 = placed(&geodesic(from, to, 0.0, method, align), length, n);
                    assert!(max_dist(&p0, &a) < 1e-9 * length, "{from} {to} {method}");
                    let p1 = placed(&geodesic(from, to, 1.0, method, align), length, n);
                    let d = max_dist(&p1, &b);
                    assert!(d < 1e-9 * length, "{from} → {to} {method} {align}: {d}");
                }
            }
        }
    }
}

/// What the SRVF path's spacing (respaced, then scaled to the exact
/// length) is held to, without and with `align`.
enum Spacing {
    /// Every edge within this fraction of the interpolated spacing.
    Within([f64; 2]),
    /// A near-cusp: see `length_and_spacing_are_kept_along_the_path`.
    NearCusp,
}

#[test]
fn length_and_spacing_are_kept_along_the_path() {
    let (length, n) = (10.0, 201);
    let h = length / (n - 1) as f64;
    // At t = ½ the SRVF path has zero speed wherever the two tangents are
    // opposite, and the chords across such a near-cusp fall short of h: an
    // arc of 286° against a sine has them whatever the rotation (measured at
    // t = ½: one chord 59 % short without align, 89 % with). What the path
    // must still satisfy there: the near-cusp is local (at most 2 edges per t
    // off by more than 1 %), no chord collapses (the rig refuses chords under
    // 1 % of the spacing), and no edge is longer than the spacing by more
    // than the final rescale to the exact length gives back for the short
    // ones (the respaced samples lie on the path at the interpolated arc
    // lengths, so only chords across bends differ, and only by falling short).
    for (from, to, srvf) in [
        (
            "Line()",
            "Helix(radius: 3.0, pitch: 4.0)",
            Spacing::Within([2e-2, 2e-4]),
        ),
        (
            "Arc(radius: 2.0)",
            "Sine(amplitude: 1.0, wavelength: 6.0)",
            Spacing::NearCusp,
        ),
        (
            "Helix(radius: 2.0, pitch: 3.0)",
            "Helix(radius: 2.0, pitch: -3.0)",
            Spacing::Within([5e-4, 5e-4]),
        ),
    ] {
        let ends = |c: &str| {
            let p = target(c).canonical(length, n, None).unwrap().points;
            let l = polyline::length(&p);
            // Sampled at exact arc length: the chords fall short by O((hκ)²).
            assert!((l - length).abs() < 1e-4 * length);
            let edges: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
            (l, edges)
        };
        let ((la, ea), (lb, eb)) = (ends(from), ends(to));
        for method in METHODS {
            for align in [false, true] {
                let what = format!("{from} → {to} {method} align={align}");
                let mut worst: f64 = 0.0;
                for t in [0.1, 0.25, 0.5, 0.75, 0.9] {
                    let c = geodesic(from, to, t, method, align)
                        .canonical(length, n, None)
                        .unwrap();
                    let l = polyline::length(&c.points);
                    let want = (1.0 - t) * la + t * lb;
                    assert!((l - want).abs() < 1e-12 * length, "{method}: {l} vs {want}");
                    // Edge j against the ends' edges interpolated (within 1.2e-4 of h).
                    let (mut off, mut longest, mut lost) = (0, f64::NEG_INFINITY, 0.0);
                    for (j, w) in c.points.windows(2).enumerate() {
                        let hj = (1.0 - t) * ea[j] + t * eb[j];
                        assert!((hj - h).abs() < 2e-4 * h);
                        let e = ((w[1] - w[0]).norm() - hj) / hj;
                        worst = worst.max(e.abs());
                        longest = longest.max(e);
                        lost += (-e).max(0.0) * hj;
                        off += usize::from(e.abs() > 1e-2);
                        assert!(e > -0.99, "{what} t={t}: edge {j} collapses ({e:.3})");
                    }
                    if let Spacing::NearCusp = srvf {
                        if method == "Srvf" {
                            eprintln!(
                                "{what} t={t}: {off} edges off by > 1 %, longest +{longest:.1e}, \
                                 chords short by {:.1e} of the length",
                                lost / want
                            );
                        }
                        assert!(off <= 2, "{what} t={t}: {off} edges off by more than 1 %");
                        // The chords' shortfall, given back by the rescale (+ the ends' own
                        // chord error, 1e-4 relative at most).
                        let give_back = lost / (want - lost) + 1e-4;
                        assert!(
                            longest <= give_back,
                            "{what} t={t}: an edge is {longest:.2e} too long (rescale {give_back:.2e})"
                        );
                    }
                }
                eprintln!("{what}: spacing within {worst:.1e}");
                let tol = match (method, &srvf) {
                    ("Bishop", _) => 1e-9,
                    (_, Spacing::Within(tol)) => tol[usize::from(align)],
                    // Bounded above by the collapse check: the near-cusp edge.
                    (_, Spacing::NearCusp) => 0.99,
                };
                assert!(worst < tol, "{what}: {worst}");
            }
        }
    }
}

#[test]
fn midpoint_with_a_rotated_copy_is_the_same_shape() {
    let helix = placed(&target("Helix(radius: 2.0, pitch: 3.0)"), 10.0, 201);
    let wiggle = placed(
        &target("Spline(points: [(0,0,0), (2,1,0), (4,-1,1), (6,0,0)])"),
        10.0,
        201,
    );
    let r = Rotation3::from_scaled_axis(Vector3::new(0.3, 1.2, -0.8));
    for a in [helix, wiggle] {
        let b: Vec<Point3<f64>> = a
            .iter()
            .map(|p| Point3::new(5.0, -1.0, 2.0) + r * (p - a[0]))
            .collect();
        let s = srvf_path(&a, &b, 0.5, true);
        assert!(aligned_rms(&s.points, &a) < 1e-9, "srvf");
        assert!(
            max_dist(&s.points, &a) < 1e-9,
            "srvf: starts at a[0], in a's pose"
        );
        let k = bishop_geodesic(&a, &b, 0.5, true);
        assert!(aligned_rms(&k, &a) < 1e-9, "bishop");
        // Without alignment SRVF averages the two poses: not the same shape.
        assert!(aligned_rms(&srvf_geodesic(&a, &b, 0.5, false), &a) > 1e-2);
    }
    // The same through the Target: a spline and its rotated copy.
    let pts = [
        (0.0, 0.0, 0.0),
        (2.0, 1.0, 0.0),
        (4.0, -1.0, 1.0),
        (6.0, 0.0, 0.0),
    ];
    let rotated: Vec<String> = pts
        .iter()
        .map(|&(x, y, z)| {
            let p = r * Vector3::new(x, y, z);
            format!("({}, {}, {})", p.x, p.y, p.z)
        })
        .collect();
    let spline = format!("Spline(points: [{}])", {
        let s: Vec<String> = pts
            .iter()
            .map(|p| format!("({}, {}, {})", p.0, p.1, p.2))
            .collect();
        s.join(", ")
    });
    let copy = format!("Spline(points: [{}])", rotated.join(", "));
    let a = placed(&target(&spline), 10.0, 201);
    for method in METHODS {
        let mid = placed(&geodesic(&spline, &copy, 0.5, method, true), 10.0, 201);
        let d = aligned_rms(&mid, &a);
        assert!(d < 1e-6, "{method}: {d}");
    }
}

#[test]
fn source_ends_need_the_source_curve() {
    assert!(
        target("Source").canonical(5.0, 50, None).err()
            == Some(tubemorph::curve::target::CurveError::NoSource)
    );
    let g = geodesic("Source", "Line()", 0.5, "Srvf", true);
    assert!(g.uses_source());
    assert!(
        g.canonical(5.0, 50, None).err() == Some(tubemorph::curve::target::CurveError::NoSource)
    );
    assert!(!geodesic("Arc(radius: 1.0)", "Line()", 0.5, "Srvf", true).uses_source());
}

fn helix_tube() -> &'static (ProceduralTube, Rig) {
    static RIG: OnceLock<(ProceduralTube, Rig)> = OnceLock::new();
    RIG.get_or_init(|| {
        let tube = procedural::helix_tube(0.5, 3.0, 4.0, 1.25, 32, 500, false);
        let settings = RigSettings {
            skeleton: SkeletonSettings {
                sections: Some(300),
                ..Default::default()
            },
            ..Default::default()
        };
        let rig = Rig::build(&tube.mesh, &settings).expect("rig");
        (tube, rig)
    })
}

#[test]
fn rig_geodesic_from_source_to_line() {
    let (tube, rig) = helix_tube();
    let input = tube.mesh.positions();
    let diag = tube.mesh.diagonal();
    let line = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    let source_len = rig.skeleton.length();
    for method in METHODS {
        for align in [false, true] {
            let mut previous = f64::NAN;
            for t in [0.0, 0.5, 1.0] {
                let g = geodesic("Source", "Line()", t, method, align);
                let out = rig.deform(&g, &no_twist, 1.0).unwrap();
                let s = &out.safety;
                eprintln!(
                    "{method} align={align} t={t}: worst κ·r·cos θ {:.3}",
                    s.worst_rcc
                );
                assert!(s.worst_rcc.is_finite(), "{method} t={t}");
                if method == "Srvf" && !align && t == 0.5 {
                    // Known: without alignment the SRVF path squeezes the stretch where
                    // the helix runs against the line into a near-cusp (κ·r·cos θ 3.7).
                    assert!(s.refused());
                    continue;
                }
                assert!(!s.refused(), "{method} {align} t={t}: {}", s.describe());
                let len = polyline::length(&out.centerline);
                assert!(
                    (len - source_len).abs() < 1e-9 * source_len,
                    "{method} t={t}"
                );
                if t == 0.0 {
                    let d = rms(&out.positions, input);
                    eprintln!(
                        "{method} align={align} t=0: RMS to the input {d:.1e} (diag {diag:.1})"
                    );
                    assert!(
                        d < 1e-9 * diag,
                        "{method} {align}: t = 0 moved the input by {d}"
                    );
                    let c = max_dist(&out.centerline, &rig.skeleton.centerline);
                    assert!(c < 1e-9 * diag, "{c}");
                } else if t == 1.0 {
                    let d = max_dist(&out.positions, &line.positions);
                    eprintln!("{method} align={align} t=1: max distance to Line() {d:.1e}");
                    assert!(d < 1e-9 * diag, "{method} {align}: t = 1 vs Line(): {d}");
                } else {
                    // Halfway: far from both ends.
                    assert!(rms(&out.positions, input) > 0.05 * diag);
                    assert!(rms(&out.positions, &line.positions) > 0.05 * diag);
                }
                // The tube unwinds: its end-to-end distance grows monotonically along the path.
                let n = out.centerline.len();
                let reach = (out.centerline[n - 1] - out.centerline[0]).norm();
                assert!(previous.is_nan() || reach > previous, "{method} t={t}");
                previous = reach;
            }
        }
    }
}

#[test]
fn rig_frames_along_the_path_are_rotation_minimizing() {
    let (_, rig) = helix_tube();
    for method in METHODS {
        for t in [0.25, 0.5, 0.75] {
            let g = geodesic("Source", "Helix(radius: 2.0, pitch: -3.0)", t, method, true);
            let (points, frames) = rig.target_skeleton(&g, &no_twist, 1.0).unwrap();
            let tangents = polyline::tangents(&points);
            let rmf = rotation_minimizing_frames(&points, &tangents, rig.skeleton.frames[0].u);
            assert_eq!(
                frames, rmf,
                "the rig's frames are the double reflection RMF"
            );
            // The first frame is the source's: the tube's start stays put.
            let f0 = rig.skeleton.frames[0];
            assert!((frames[0].u - f0.u).norm() < 1e-9 && (frames[0].t - f0.t).norm() < 1e-9);
            let mut twist = 0.0;
            for (i, f) in frames.iter().enumerate() {
                assert!((f.t - tangents[i]).norm() < 1e-12);
                assert!((f.u.norm() - 1.0).abs() < 1e-12 && f.u.dot(&f.t).abs() < 1e-12);
                assert!((f.v - f.t.cross(&f.u)).norm() < 1e-12);
                if i > 0 {
                    twist += step_twist(&frames[i - 1], f).abs();
                }
            }
            // No spin about the tangent: summed over the whole curve, the frames
            // turn about it by less than 2 mrad (measured ≤ 7e-4) more than the minimal
            // rotations between consecutive tangents do.
            eprintln!("{method} t={t}: total twist {twist:.1e} rad");
            assert!(twist < 2e-3, "{method} t={t}: total twist {twist}");
        }
    }
}

/// Angle about `b.t` between `b.u` and `a.u` carried by the minimal rotation from `a.t` to `b.t`.
fn step_twist(a: &Frame, b: &Frame) -> f64 {
    let carried = Rotation3::rotation_between(&a.t, &b.t).unwrap_or_else(Rotation3::identity) * a.u;
    b.t.dot(&carried.cross(&b.u)).atan2(carried.dot(&b.u))
}

#[test]
fn rig_geodesic_with_stretch_and_to_another_curve() {
    let (_, rig) = helix_tube();
    let length = rig.skeleton.length();
    for method in METHODS {
        let g = geodesic("Source", "Arc(radius: 6.0)", 0.5, method, true);
        let (points, _) = rig.target_skeleton(&g, &no_twist, 1.3).unwrap();
        let l = polyline::length(&points);
        let (arc, _) = rig
            .target_skeleton(&target("Arc(radius: 6.0)"), &no_twist, 1.3)
            .unwrap();
        // Halfway between the stretched source and the arc's samples (which fall
        // short of 1.3 × length by their chord error, 7.5e-6 relative here).
        let want = 0.5 * (1.3 * length + polyline::length(&arc));
        assert!((l - want).abs() < 1e-9 * length, "{method}: {l} vs {want}");
        assert!((points[0] - rig.skeleton.centerline[0]).norm() < 1e-12);
        // Geodesic between two fixed targets ignores the source.
        let g = geodesic("Line()", "Arc(radius: 6.0)", 1.0, method, false);
        let (p, _) = rig.target_skeleton(&g, &no_twist, 1.0).unwrap();
        let (q, _) = rig
            .target_skeleton(&target("Arc(radius: 6.0)"), &no_twist, 1.0)
            .unwrap();
        assert!(max_dist(&p, &q) < 1e-9 * length);
    }
}

/// Largest discrete curvature away from the two samples at either end.
fn peak_curvature(points: &[Point3<f64>]) -> f64 {
    let (k, _) = polyline::curvature(points);
    k[2..k.len() - 2].iter().copied().fold(0.0, f64::max)
}

/// The README's figures (Geodesic targets): line → helix (radius 3, pitch 4)
/// at t = ½, 201 samples over length 10: peak curvature 5.4 by SRVF without
/// `align`, 0.27 with it, the ends 0 and 0.32; Bishop never tighter than the
/// tighter end. (Both ends start in the same frame here; the module docs'
/// 17.2, with the helix starting at right angles to the line, is
/// `curve::geodesic::tests::peak_curvatures_of_the_docs_table`.)
#[test]
fn srvf_without_align_bends_far_tighter_than_either_end() {
    let (length, n) = (10.0, 201);
    let (line, helix) = ("Line()", "Helix(radius: 3.0, pitch: 4.0)");
    let peak = |t: &ResolvedTarget| peak_curvature(&t.canonical(length, n, None).unwrap().points);
    let (k_line, k_helix) = (peak(&target(line)), peak(&target(helix)));
    // κ of a helix: r / (r² + c²), c = pitch / 2π.
    let c = 4.0 / std::f64::consts::TAU;
    let exact = 3.0 / (9.0 + c * c);
    assert!(k_line < 1e-9, "{k_line}");
    assert!(
        (k_helix - exact).abs() < 1e-3 * exact,
        "{k_helix} vs {exact}"
    );
    assert!(
        (k_helix - 0.32).abs() < 0.005,
        "README: 0.32, got {k_helix}"
    );
    let srvf = peak(&geodesic(line, helix, 0.5, "Srvf", false));
    let aligned = peak(&geodesic(line, helix, 0.5, "Srvf", true));
    let bishop = peak(&geodesic(line, helix, 0.5, "Bishop", true));
    eprintln!("peak κ at t = ½: SRVF {srvf:.2}, aligned {aligned:.3}, Bishop {bishop:.3}; ends {k_line:.2} {k_helix:.3}");
    assert!(srvf >= 4.0, "README: 5.4 without align, got {srvf}");
    assert!(srvf <= 7.0, "README: 5.4 without align, got {srvf}");
    assert!(aligned <= 0.3, "README: 0.27 with align, got {aligned}");
    assert!(aligned >= 0.2, "README: 0.27 with align, got {aligned}");
    assert!(
        bishop <= k_helix * (1.0 + 1e-3),
        "Bishop {bishop} vs the helix {k_helix}"
    );
}
