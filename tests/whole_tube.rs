//! Accuracy over the whole tube (ends and ring folds included), and no
//! silent folds: every new self-intersection on the bundled real meshes is
//! either absent or refused, skeleton sections do not cross, degenerate
//! targets are errors, and the identity is never refused.

// `!(x <= bound)` also fails on NaN, which is the point.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

#[path = "support/accuracy.rs"]
mod accuracy;

use nalgebra::{Point3, Vector3};
use std::path::{Path, PathBuf};
use std::process::Command;
use tubemorph::curve::target::ResolvedTarget;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::new_self_intersecting_faces;
use tubemorph::mesh::load_mesh;
use tubemorph::skeleton::CrossSection;

fn mesh_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/meshes")
        .join(name)
}

fn target(text: &str) -> ResolvedTarget {
    Target::parse(text)
        .unwrap()
        .load_files(Path::new("."))
        .unwrap()
}

/// Whether every edge has two faces (only then is a volume defined).
fn closed(triangles: &[[u32; 3]]) -> bool {
    let mut edges = std::collections::HashMap::new();
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    edges.values().all(|&n| n == 2)
}

/// Every wall vertex, the rings within 1.5 r of the caps included, lands
/// within 3% of the radius of the analytic ideal (RMS) and 10% at worst;
/// ring-folded tubes within 5% and 15%. Nothing folds, nothing is refused,
/// straightened tubes are straight and volumes are kept.
#[test]
fn procedural_sweeps_follow_their_ideals_over_the_whole_tube() {
    let mut failures = Vec::new();
    for case in accuracy::cases() {
        let m = accuracy::measure(&case, None).unwrap_or_else(|e| panic!("{}: {e}", case.name));
        let folds = case.name.contains("folds");
        let (rms_max, max_max) = if folds { (5.0, 15.0) } else { (3.0, 10.0) };
        let mut why = Vec::new();
        if !(m.rms <= rms_max) {
            why.push(format!("RMS {:.2}% r > {rms_max}", m.rms));
        }
        if !(m.max <= max_max) {
            why.push(format!("max {:.2}% r > {max_max}", m.max));
        }
        if m.new_crossing_faces != 0 || m.refused {
            why.push(format!(
                "{} new crossing faces, refused {}",
                m.new_crossing_faces, m.refused
            ));
        }
        if m.straightness.is_finite() && !(m.straightness <= 5.0) {
            why.push(format!("{:.2}% r off straight", m.straightness));
        }
        if closed(case.tube.mesh.triangles()) && !((m.volume - 1.0).abs() <= 0.05) {
            why.push(format!("volume ratio {:.3}", m.volume));
        }
        if !why.is_empty() {
            failures.push(format!("{}: {}", case.name, why.join(", ")));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Whether the planar polygon `b` (closed) pierces the region enclosed by the
/// planar polygon `a`: an edge of `b` crosses `a`'s plane at a point inside
/// `a` (even–odd rule in `a`'s plane).
fn edge_pierces(a: &CrossSection, b: &CrossSection) -> bool {
    let n = a.normal.normalize();
    let e1 = n
        .cross(&if n.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        })
        .normalize();
    let e2 = n.cross(&e1);
    let flat = |p: &Point3<f64>| {
        let d = p - a.center;
        (d.dot(&e1), d.dot(&e2))
    };
    let poly: Vec<(f64, f64)> = a.loop_points.iter().map(flat).collect();
    let inside = |(x, y): (f64, f64)| {
        let mut odd = false;
        for k in 0..poly.len() {
            let (x0, y0) = poly[k];
            let (x1, y1) = poly[(k + 1) % poly.len()];
            if (y0 > y) != (y1 > y) && x < x0 + (y - y0) / (y1 - y0) * (x1 - x0) {
                odd = !odd;
            }
        }
        odd
    };
    let m = b.loop_points.len();
    (0..m).any(|k| {
        let p = b.loop_points[k];
        let q = b.loop_points[(k + 1) % m];
        let (dp, dq) = ((p - a.center).dot(&n), (q - a.center).dot(&n));
        if dp * dq >= 0.0 {
            return false;
        }
        let x = p + (q - p) * (dp / (dp - dq));
        inside(flat(&x))
    })
}

/// Two sections' regions intersect exactly when the boundary of one pierces
/// the other (their cuts of the common line overlap).
fn sections_cross(a: &CrossSection, b: &CrossSection) -> bool {
    a.loop_points.len() >= 3
        && b.loop_points.len() >= 3
        && (edge_pierces(a, b) || edge_pierces(b, a))
}

/// The meshes whose straightening and helix make no new crossing face, and
/// whose skeleton has no crossing sections: a regression list. The others
/// (a sac on the aneurysm, the HuBMAP appendix and wide haustra, the
/// transverse colon's flexures) cannot be swept by non-crossing planes
/// everywhere; there, whatever crosses must be refused.
const CLEAN: &[&str] = &[
    "aorta_segment.stl",
    "bellows_accordion.stl",
    "colon_descending_capped.obj",
    "colon_full.obj",
    "colon_sigmoid_rectum.obj",
    "ileum_coiled_open.obj",
    "snake_coiled.obj",
    "tentacle_notched.stl",
    "trunk_tapered.stl",
    "worm_celegans.stl",
];

#[test]
fn real_meshes_fold_nowhere_silently() {
    let mut failures = Vec::new();
    let mut names: Vec<String> = std::fs::read_dir(mesh_path(""))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".md"))
        .collect();
    names.sort();
    assert_eq!(names.len(), 13);
    for name in &names {
        let loaded = load_mesh(&mesh_path(name)).unwrap();
        let mesh = &loaded.mesh;
        let rig =
            Rig::build(mesh, &RigSettings::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
        let sk = &rig.skeleton;
        let clean = CLEAN.contains(&name.as_str());

        // Sections up to 8 apart, counted here independently of the skeleton's own test.
        let n = sk.sections.len();
        let mut crossing = 0usize;
        for i in 0..n {
            for j in i + 1..(i + 9).min(n) {
                if sections_cross(&sk.sections[i], &sk.sections[j]) {
                    crossing += 1;
                }
            }
        }
        // Two exact tests of near-touching loops may disagree on a few
        // borderline pairs: 3% + 2.
        let reported = sk.stats.crossing_section_pairs;
        if crossing.abs_diff(reported) > 2 + 3 * reported / 100 {
            failures.push(format!(
                "{name}: {crossing} crossing section pairs, the skeleton reports {reported}"
            ));
        }
        if clean && crossing > 0 {
            failures.push(format!("{name}: {crossing} crossing section pairs"));
        }

        let r = sk.stats.typical_radius;
        let helix = format!("Helix(radius: {}, pitch: {})", 3.0 * r, 4.0 * r);
        for text in ["Line()", helix.as_str()] {
            let mut out = rig.deform(&target(text), &|_| 0.0, 1.0).unwrap();
            rig.audit(&mut out, tubemorph::mesh::intersect::Threads::All);
            let counted =
                new_self_intersecting_faces(mesh.positions(), &out.positions, mesh.triangles());
            let refused = out.safety.refused();
            if counted > 0 && !refused {
                failures.push(format!(
                    "{name} {text}: {counted} new crossing faces, not refused"
                ));
            }
            if clean && text == "Line()" && (counted > 0 || refused) {
                failures.push(format!(
                    "{name} {text}: {counted} new crossing faces, refused {refused}"
                ));
            }
            if out
                .positions
                .iter()
                .any(|p| !p.coords.iter().all(|c| c.is_finite()))
                && !refused
            {
                failures.push(format!("{name} {text}: non-finite positions, not refused"));
            }
        }

        // The identity never folds anything, whatever the skeleton.
        let same = rig.deform(&target("Source"), &|_| 0.0, 1.0).unwrap();
        if same.safety.refused() {
            failures.push(format!("{name} Source: refused"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn tubemorph(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn degenerate_targets_are_errors_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = mesh_path("trunk_tapered.stl");
    let mesh = mesh.to_str().unwrap();
    for t in [
        "Arc(radius: 1e-300)",
        "Spline(points: [(0,0,0), (1e308,0,0), (1e308,1e308,0), (0,1e308,1e308)])",
        "Helix(radius: 1e-300, pitch: 1e-300)",
    ] {
        let out = tubemorph(
            &["deform", mesh, "--target", t, "--out", "x.obj"],
            dir.path(),
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{t}: {err}");
        // One line for the error (an STL's weld note may come before it).
        let errors: Vec<&str> = err.lines().filter(|l| !l.contains("welded")).collect();
        assert_eq!(errors.len(), 1, "{t}: {err}");
        assert!(!dir.path().join("x.obj").exists(), "{t}: output written");
    }
}

#[test]
fn the_identity_is_accepted_on_hard_colons() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["colon_transverse_open.obj", "ileum_coiled_open.obj"] {
        let mesh = mesh_path(name);
        let out = tubemorph(
            &[
                "deform",
                mesh.to_str().unwrap(),
                "--target",
                "Source",
                "--out",
                "same.obj",
            ],
            dir.path(),
        );
        assert_eq!(
            out.status.code(),
            Some(0),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A fold is exit 3 and one line saying where along the tube; with
/// `--allow-folding` it is written and flagged in the report.
#[test]
fn a_folding_straightening_is_refused_with_where() {
    let dir = tempfile::tempdir().unwrap();
    let mesh = mesh_path("aneurysm_vessel.off");
    let mesh = mesh.to_str().unwrap();
    let out = tubemorph(
        &["deform", mesh, "--target", "Line()", "--out", "x.obj"],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("s ∈ ["), "says where: {err}");
    assert!(!dir.path().join("x.obj").exists());

    let out = tubemorph(
        &[
            "deform",
            mesh,
            "--target",
            "Line()",
            "--out",
            "x.obj",
            "--allow-folding",
            "--report",
            "r.json",
        ],
        dir.path(),
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    assert_eq!(report["flagged"], serde_json::Value::Bool(true), "{report}");
    assert!(dir.path().join("x.obj").exists());
}
