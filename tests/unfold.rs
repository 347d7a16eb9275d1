//! Colon unfolding (issue 6, part 1): straighten, slit open, unroll onto a
//! half-cylinder. Procedural tubes with bumps of known height, and the CT
//! descending colon.

use nalgebra::{Matrix3, Point3, Vector3};
use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;
use tubemorph::curve::Target;
use tubemorph::deform::{Deformed, Rig, RigSettings};
use tubemorph::mesh::{intersect, load_mesh, procedural, topology, TriMesh};
use tubemorph::output::write_mesh;
use tubemorph::unfold::{unfold_positions, Slit, SlitChoice};

/// A tube straightened onto `Line()`, with its slit.
struct Opened {
    mesh: TriMesh,
    straight: Deformed,
    straight_flags: Vec<bool>,
    slit: Slit,
}

fn open(mesh: &TriMesh, choice: SlitChoice) -> Opened {
    let rig = Rig::build(mesh, &RigSettings::default()).expect("rig");
    let line = Target::parse("Line()")
        .unwrap()
        .load_files(Path::new("."))
        .unwrap();
    let straight = rig.deform(&line, &|_| 0.0, 1.0).expect("straighten");
    assert!(!straight.safety.refused());
    let slit = Slit::from_deformed(&straight, rig.triangles(), choice).expect("slit");
    let straight_flags = intersect::self_intersecting_faces(&straight.positions, mesh.triangles());
    Opened {
        mesh: mesh.clone(),
        straight,
        straight_flags,
        slit,
    }
}

/// Peak relief of the bumps on `s_bend_bumpy` (0.15 r) and `straight_bumpy` (0.2 r).
const S_BEND_BUMP: f64 = 0.15;

fn s_bend_capped() -> &'static Opened {
    static CELL: OnceLock<Opened> = OnceLock::new();
    CELL.get_or_init(|| {
        open(
            &procedural::s_bend_bumpy(1.0, 5.0, 32, 200, true).mesh,
            SlitChoice::LeastCurvature,
        )
    })
}

fn arc_open() -> &'static Opened {
    static CELL: OnceLock<Opened> = OnceLock::new();
    CELL.get_or_init(|| {
        open(
            &procedural::arc_tube(0.5, 4.0, 1.5, 24, 120, false).mesh,
            SlitChoice::Degrees(40.0),
        )
    })
}

fn colon() -> &'static Opened {
    static CELL: OnceLock<Opened> = OnceLock::new();
    CELL.get_or_init(|| {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/meshes/colon_descending_capped.obj");
        open(
            &load_mesh(&path).expect("colon").mesh,
            SlitChoice::LeastCurvature,
        )
    })
}

fn all() -> [&'static Opened; 3] {
    [s_bend_capped(), arc_open(), colon()]
}

/// Angular distance in degrees, [0, 180].
fn angle_between(a: f64, b: f64) -> f64 {
    (a - b + 180.0).rem_euclid(360.0) - 180.0
}

#[test]
fn opening_zero_is_the_straightened_mesh() {
    for o in all() {
        let p = unfold_positions(&o.slit, 0.0);
        let n = o.straight.positions.len();
        assert_eq!(p[..n], o.straight.positions[..]);
        for (k, &v) in o.slit.source_vertices().iter().enumerate() {
            assert_eq!(
                p[k], p[v as usize],
                "duplicate {k} of {v} moved at opening 0"
            );
        }
        // A tiny opening moves every vertex a tiny bit: the map is continuous at 0.
        let r = o.slit.mean_radius();
        let q = unfold_positions(&o.slit, 1e-6);
        let worst = p
            .iter()
            .zip(&q)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-4 * r, "opening 1e-6 moved a vertex by {worst}");
    }
}

/// Least-squares circle x² + y² + D x + E y + F = 0 (Kåsa) through 2D points: (centre, radius).
fn fit_circle(points: &[(f64, f64)]) -> ((f64, f64), f64) {
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for &(x, y) in points {
        let row = Vector3::new(x, y, 1.0);
        a += row * row.transpose();
        b -= row * (x * x + y * y);
    }
    let s = a.lu().solve(&b).expect("circle fit");
    let c = (-0.5 * s.x, -0.5 * s.y);
    (c, (c.0 * c.0 + c.1 * c.1 - s.z).sqrt())
}

#[test]
fn opening_one_lies_on_a_half_cylinder_within_the_relief() {
    for (o, relief) in [(s_bend_capped(), S_BEND_BUMP), (arc_open(), 0.0)] {
        let slit = &o.slit;
        let r = slit.mean_radius();
        let p = unfold_positions(slit, 1.0);
        let (origin, length) = slit.axis_span();
        let t = slit.axis_direction();
        let (d, e) = (slit.view_direction(), slit.across_direction());
        // The wall: away from the ends by one radius (caps excluded).
        let wall: Vec<usize> = (0..p.len())
            .filter(|&k| {
                let s = slit.coordinates()[slit.source_vertices()[k] as usize].s;
                s > r && s < length - r
            })
            .collect();
        // Fit a circle to the wall's cross-section coordinates, independently of the map.
        let xy: Vec<(f64, f64)> = wall
            .iter()
            .map(|&k| {
                let q = p[k] - origin;
                (q.dot(&d), q.dot(&e))
            })
            .collect();
        let ((cx, cy), fitted) = fit_circle(&xy);
        assert!(
            (fitted - 2.0 * r).abs() < (relief + 0.01) * r,
            "fitted radius {fitted}, expected 2R = {}",
            2.0 * r
        );
        let mut worst: f64 = 0.0;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in &xy {
            let dev = ((x - cx).hypot(y - cy) - fitted).abs();
            worst = worst.max(dev);
            let a = (y - cy).atan2(x - cx);
            lo = lo.min(a);
            hi = hi.max(a);
        }
        eprintln!(
            "half-cylinder fit: R {r:.4}, fitted radius {fitted:.4} (2R {:.4}), worst deviation {worst:.4} = {:.3} R, bump relief {relief} R",
            2.0 * r,
            worst / r
        );
        // Within the bump relief (plus the fit's own error and the tessellation of a 32-gon).
        let tol = (relief + 0.02) * r;
        assert!(
            worst < tol,
            "deviation {worst} from the fitted half-cylinder > {tol}"
        );
        // It is a half circle: π wide, centred on the bottom line.
        let span = (hi - lo).to_degrees();
        assert!(span > 170.0 && span < 200.0, "angular span {span}°");
        assert!(
            (0.5 * (lo + hi)).to_degrees().abs() < 10.0,
            "not centred on the view direction"
        );
        // Exactly: each wall vertex lies off the analytic half-cylinder by its relief.
        let (axis, radius) = slit.half_cylinder(1.0);
        let rel = slit.relief();
        for (k, q) in p.iter().enumerate() {
            let v = slit.source_vertices()[k] as usize;
            if slit.radial_push()[v] < 1.0 {
                continue;
            }
            let x = q - axis;
            let dev = ((x - t * x.dot(&t)).norm() - radius).abs();
            assert!((dev - rel[v].abs()).abs() < 1e-9 * r, "vertex {k}");
        }
    }
}

#[test]
fn the_opened_sheet_faces_the_viewer() {
    // Seen along view_direction, the surface's normals (outward on the tube)
    // point away from the viewer: the viewer sees the inner side.
    for o in [s_bend_capped(), arc_open()] {
        let p = unfold_positions(&o.slit, 1.0);
        let normals = tubemorph::mesh::vertex_normals(&p, o.slit.triangles());
        let d = o.slit.view_direction();
        let away = normals.iter().filter(|n| n.dot(&d) > 0.0).count();
        assert!(
            away as f64 > 0.9 * normals.len() as f64,
            "{away} of {} normals face away from the viewer",
            normals.len()
        );
    }
}

#[test]
fn index_map_is_exact() {
    for o in all() {
        let slit = &o.slit;
        let n = o.mesh.positions().len();
        let map = slit.index_map();
        let source = slit.source_vertices();
        let n_out = slit.output_vertex_count();
        assert_eq!(map.len(), n);
        assert_eq!(source.len(), n_out);
        assert_eq!(n_out, n + slit.duplicated_vertices());
        assert!(slit.duplicated_vertices() > 0);
        let mut seen = vec![0; n_out];
        for (v, outs) in map.iter().enumerate() {
            assert!(outs.len() == 1 || outs.len() == 2, "vertex {v}: {outs:?}");
            assert_eq!(outs[0] as usize, v, "original {v} must map to itself first");
            if let Some(&dup) = outs.get(1) {
                assert!(dup as usize >= n, "duplicates come after the originals");
            }
            for &k in outs {
                seen[k as usize] += 1;
                assert_eq!(source[k as usize] as usize, v);
            }
        }
        assert!(
            seen.iter().all(|&c| c == 1),
            "each output vertex appears once"
        );
        // Duplicates in the order of their originals.
        assert!(source[n..].windows(2).all(|w| w[0] < w[1]));
        // Same faces, same order, valid indices, each corner a copy of the input's corner.
        assert_eq!(slit.triangles().len(), o.mesh.triangles().len());
        let mut used = vec![false; n_out];
        for (cut, orig) in slit.triangles().iter().zip(o.mesh.triangles()) {
            for c in 0..3 {
                assert!((cut[c] as usize) < n_out);
                assert_eq!(source[cut[c] as usize], orig[c]);
                used[cut[c] as usize] = true;
            }
        }
        assert!(used.iter().all(|&u| u), "no output vertex is left unused");
        // The lips separate at opening 1: each duplicate moves away from its original.
        let r = slit.mean_radius();
        let p = unfold_positions(slit, 1.0);
        let mut gaps: Vec<f64> = (n..n_out)
            .map(|k| (p[k] - p[source[k] as usize]).norm())
            .collect();
        gaps.sort_by(f64::total_cmp);
        assert!(
            gaps[gaps.len() / 2] > 3.0 * r,
            "median lip gap {}",
            gaps[gaps.len() / 2]
        );
        assert!(gaps[0] > 0.0);
    }
}

#[test]
fn the_cut_is_one_slit() {
    // Cutting a closed tube along one line leaves one boundary loop; an open
    // tube's two end loops are joined by the two lips into one.
    for o in all() {
        let before = topology::boundary_loops(&o.mesh).len();
        let cut =
            TriMesh::new(unfold_positions(&o.slit, 0.0), o.slit.triangles().to_vec()).unwrap();
        assert!(before == 0 || before == 2);
        assert_eq!(
            topology::boundary_loops(&cut).len(),
            1,
            "{before} loops before"
        );
        assert_eq!(topology::connected_components(&cut).count(), 1);
    }
}

#[test]
fn no_new_self_intersections_while_opening() {
    for o in all() {
        for opening in [0.0, 0.25, 0.5, 0.75, 1.0] {
            let p = unfold_positions(&o.slit, opening);
            let (off, on) = o.slit.new_self_intersecting_faces(&o.straight_flags, &p);
            assert_eq!(
                (off, on),
                (0, 0),
                "opening {opening}: new self-intersecting faces (off, on the slit)"
            );
        }
    }
}

#[test]
fn least_curvature_slit_avoids_a_ridge_of_bumps() {
    // A bent tube with a longitudinal row of bumps at 70° and a second, lower
    // one at 200°: the slit must keep away from both.
    let axis = procedural::sample_curve(
        &|a| {
            let phi = a * 1.2;
            Point3::new(6.0 * phi.sin(), 6.0 * (1.0 - phi.cos()), 0.0)
        },
        2000,
    );
    let ridge = |s: f64, th: f64, th0: f64, height: f64| {
        let dt = (th - th0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        let row = (s * 12.0 * std::f64::consts::TAU).cos().max(0.0).powi(2);
        height * row * (-(dt / 0.25).powi(2)).exp()
    };
    let radius = move |s: f64, th: f64| {
        1.0 + ridge(s, th, 70f64.to_radians(), 0.25) + ridge(s, th, 200f64.to_radians(), 0.12)
    };
    let tube = procedural::sweep_tube(&axis, &radius, 48, 240, false);
    let o = open(&tube.mesh, SlitChoice::LeastCurvature);
    // Where the ridges are in the slit's frame: the angle of the highest vertex of each.
    let c = o.slit.coordinates();
    let around = 48;
    let peak_angle = |th0: f64| {
        (0..c.len())
            .filter(|&v| {
                let th = std::f64::consts::TAU * (v % around) as f64 / around as f64;
                angle_between(th.to_degrees(), th0).abs() < 20.0
            })
            .max_by(|&a, &b| c[a].rho.total_cmp(&c[b].rho))
            .map(|v| c[v].theta.to_degrees())
            .unwrap()
    };
    let (high, low) = (peak_angle(70.0), peak_angle(200.0));
    let slit = o.slit.slit_angle_degrees();
    assert!(
        angle_between(slit, high).abs() > 45.0 && angle_between(slit, low).abs() > 30.0,
        "slit at {slit:.1}° too near the ridges at {high:.1}° and {low:.1}°"
    );
    // The scores say the same: the ridges' own lines cost more.
    let score_at = |deg: f64| {
        o.slit
            .curvature_scores()
            .iter()
            .min_by(|a, b| {
                angle_between(a.0.to_degrees(), deg)
                    .abs()
                    .total_cmp(&angle_between(b.0.to_degrees(), deg).abs())
            })
            .unwrap()
            .1
    };
    let best = score_at(slit);
    eprintln!(
        "ridges at {high:.1}° and {low:.1}°, slit at {slit:.1}°; scores {:.4} / {:.4} / best {best:.4}",
        score_at(high),
        score_at(low)
    );
    assert!(score_at(high) > 3.0 * best && score_at(low) > 1.5 * best);
    // A given angle is used as given.
    let given = Slit::from_deformed(
        &o.straight,
        tube.mesh.triangles(),
        SlitChoice::Degrees(high),
    )
    .unwrap();
    assert!(angle_between(given.slit_angle_degrees(), high).abs() < 1e-9);
    assert!(given.curvature_scores().is_empty());
}

#[test]
fn slit_errors_name_the_problem() {
    let tube = procedural::arc_tube(0.5, 4.0, 1.5, 24, 80, false);
    let frame = tube.frames[0];
    let bent = Slit::new(
        tube.mesh.positions(),
        tube.mesh.triangles(),
        &tube.axis,
        &frame,
        SlitChoice::LeastCurvature,
    );
    assert!(bent.unwrap_err().to_string().contains("not straight"));
    let line = [tube.axis[0], tube.axis[0] + tube.frames[0].t * 6.0];
    let nan = Slit::new(
        tube.mesh.positions(),
        tube.mesh.triangles(),
        &line,
        &frame,
        SlitChoice::Degrees(f64::NAN),
    );
    assert!(nan.unwrap_err().to_string().contains("slit angle"));
    let point = Slit::new(
        tube.mesh.positions(),
        tube.mesh.triangles(),
        &line[..1],
        &frame,
        SlitChoice::LeastCurvature,
    );
    assert!(point.is_err());
}

#[test]
fn colon_descending_opens_cleanly() {
    let o = colon();
    let slit = &o.slit;
    let n = o.mesh.positions().len();
    // Few duplicates: one strip along the colon (≈ 200 sections' worth).
    // The README's table: 256 duplicated vertices, the slit at 200° (one of
    // 72 candidates, 5° apart).
    let dups = slit.duplicated_vertices();
    let angle = slit.slit_angle_degrees();
    eprintln!("colon_descending_capped: {dups} duplicated, slit at {angle:.1}°");
    assert!(dups > 100 && dups < n / 20, "{dups} duplicates");
    assert!((0.0..360.0).contains(&angle));
    assert!(
        (246..=266).contains(&dups),
        "README: 256 duplicated, got {dups}"
    );
    assert!(
        angle_between(angle, 200.0).abs() < 2.5,
        "README: slit at 200°, got {angle}°"
    );
    let r = slit.mean_radius();
    assert!(r > 5.0 && r < 15.0, "mean radius {r} mm");
    let p = unfold_positions(slit, 1.0);
    let (axis, radius) = slit.half_cylinder(1.0);
    assert!((radius - 2.0 * r).abs() < 1e-12 * r);
    let t = slit.axis_direction();
    let rel = slit.relief();
    let (mut wall, mut beyond) = (0, 0.0f64);
    for (k, q) in p.iter().enumerate() {
        let v = slit.source_vertices()[k] as usize;
        if slit.radial_push()[v] < 1.0 {
            continue;
        }
        wall += 1;
        let x = q - axis;
        let dev = ((x - t * x.dot(&t)).norm() - radius).abs();
        beyond = beyond.max(dev - rel[v].abs());
    }
    // README: the deviation from the half-cylinder beyond the relief is 1e-13.
    eprintln!(
        "deviation beyond the relief {:.1e} of the radius",
        beyond / r
    );
    assert!(
        beyond <= 1e-12 * r,
        "deviation beyond the relief {beyond:.2e}"
    );
    assert!(wall > 9 * n / 10);
}

fn tubemorph(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run tubemorph")
}

#[test]
fn cli_unfold_writes_mesh_index_map_report_and_render() {
    let dir = tempfile::tempdir().unwrap();
    let mesh =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes/colon_descending_capped.obj");
    let out = tubemorph(
        &[
            "unfold",
            mesh.to_str().unwrap(),
            "--out",
            "open.obj",
            "--index-map",
            "map.json",
            "--report",
            "r.json",
            "--render",
            "open.png",
            "--render-width",
            "800",
        ],
        dir.path(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    let n_in = r["vertices_in"].as_u64().unwrap() as usize;
    let n_out = r["vertices_out"].as_u64().unwrap() as usize;
    let dups = r["duplicated_vertices"].as_u64().unwrap() as usize;
    assert_eq!(n_in, 9173);
    assert_eq!(n_out, n_in + dups);
    assert_eq!(r["new_self_intersecting_faces"], 0);
    assert_eq!(r["new_self_intersecting_slit_faces"], 0);
    assert_eq!(r["opening"], 1.0);
    let slit_angle = r["slit_angle_degrees"].as_f64().unwrap();
    assert!((0.0..360.0).contains(&slit_angle));
    assert!(
        r["half_cylinder_deviation"]["max_excess_over_relief"]
            .as_f64()
            .unwrap()
            < 1e-9
    );
    for key in ["rig", "straighten", "slit", "unfold", "render", "total"] {
        assert!(r["timings_ms"][key].is_number(), "timing {key}");
    }
    // The mesh has the map's vertex count, the input's faces.
    let written = load_mesh(&dir.path().join("open.obj")).unwrap().mesh;
    assert_eq!(written.positions().len(), n_out);
    assert_eq!(written.triangles().len(), 18342);
    let map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("map.json")).unwrap())
            .unwrap();
    let entries = map["index_map"].as_array().unwrap();
    assert_eq!(entries.len(), n_in);
    let mut count = 0;
    for (v, e) in entries.iter().enumerate() {
        let e = e.as_array().unwrap();
        assert_eq!(e[0].as_u64().unwrap() as usize, v);
        count += e.len();
    }
    assert_eq!(count, n_out);
    assert_eq!(map["duplicates"].as_array().unwrap().len(), dups);
    // The render shows a sheet: a good part of the frame is covered.
    let png = image::open(dir.path().join("open.png")).unwrap().to_rgba8();
    assert_eq!(png.width(), 800);
    let bg = *png.get_pixel(0, 0);
    let covered = png.pixels().filter(|p| **p != bg).count();
    assert!(covered as f64 > 0.5 * (png.width() * png.height()) as f64);
}

#[test]
fn cli_unfold_at_opening_zero_keeps_the_straightened_positions_for_duplicates() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 32, 160, true);
    write_mesh(
        &dir.path().join("tube.obj"),
        &tube.mesh,
        tube.mesh.positions(),
    )
    .unwrap();
    let out = tubemorph(
        &[
            "unfold",
            "tube.obj",
            "--out",
            "o.ply",
            "--opening",
            "0",
            "--slit-angle",
            "-30",
            "--index-map",
            "m.json",
            "--report",
            "r.json",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let written = load_mesh(&dir.path().join("o.ply")).unwrap().mesh;
    let map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("m.json")).unwrap()).unwrap();
    for pair in map["duplicates"].as_array().unwrap() {
        let (v, d) = (pair[0].as_u64().unwrap(), pair[1].as_u64().unwrap());
        assert_eq!(
            written.positions()[v as usize],
            written.positions()[d as usize]
        );
    }
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    assert!((r["slit_angle_degrees"].as_f64().unwrap() - 330.0).abs() < 1e-6);
    assert_eq!(r["slit_choice"], "angle");
}

#[test]
fn cli_unfold_rejects_bad_arguments_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::straight_tube(1.0, 8.0, 16, 40, false);
    write_mesh(&dir.path().join("tube.obj"), &tube, tube.positions()).unwrap();
    for (args, needle) in [
        (vec!["--opening", "1.5"], "--opening"),
        (vec!["--render", "x.exr"], "PNG"),
    ] {
        let mut all = vec!["unfold", "tube.obj", "--out", "o.obj"];
        all.extend(args);
        let out = tubemorph(&all, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(needle), "{stderr}");
        assert!(!stderr.contains("panicked at"));
        assert!(!dir.path().join("o.obj").exists());
    }
    let out = tubemorph(&["unfold", "missing.obj", "--out", "o.obj"], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr.contains("missing.obj"), "{stderr}");
}
