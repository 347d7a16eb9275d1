//! The command-line contract, run on the real binary in a temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tubemorph::mesh::{load_mesh, procedural};
use tubemorph::output::write_mesh;

fn tubemorph(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run tubemorph")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn temp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// A bumpy bent tube written as OBJ into `dir`.
fn write_tube(dir: &Path) -> PathBuf {
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 32, 200, true);
    let path = dir.join("tube.obj");
    write_mesh(&path, &tube.mesh, tube.mesh.positions()).unwrap();
    path
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn skeleton_writes_glb_and_report_with_the_contract_keys() {
    let dir = temp();
    let mesh = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes/snake_coiled.obj");
    let o = tubemorph(
        &[
            "skeleton",
            mesh.to_str().unwrap(),
            "--out",
            "skel.glb",
            "--sections",
            "120",
            "--report",
            "r.json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = report(&dir.path().join("r.json"));
    for key in [
        "vertices",
        "faces",
        "components",
        "boundary_loops",
        "sections",
        "violating_sections_before",
        "violating_sections_after",
        "smoothing_iterations",
        "interpolated_sections",
        "timings_ms",
    ] {
        assert!(r.get(key).is_some(), "missing {key}");
    }
    assert!(r["timings_ms"].get("total").is_some());
    assert_eq!(r["sections"], 120);
    assert_eq!(r["vertices"], 3730);
    // The glTF: the mesh, the centerline, then one node per section in order.
    let (doc, _, _) = gltf::import(dir.path().join("skel.glb")).unwrap();
    let names: Vec<String> = doc
        .nodes()
        .map(|n| n.name().unwrap_or("").to_string())
        .collect();
    assert_eq!(names.len(), 2 + 120);
    assert_eq!(names[1], "centerline");
    assert_eq!(names[2], "section_0000");
    assert_eq!(names[121], "section_0119");
}

#[test]
fn deform_keeps_vertex_order_and_faces() {
    let dir = temp();
    let mesh = write_tube(dir.path());
    let input = load_mesh(&mesh).unwrap().mesh;
    for out in ["line.obj", "line.ply", "line.glb"] {
        let o = tubemorph(
            &[
                "deform", "tube.obj", "--target", "Line()", "--out", out, "--report", "r.json",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let output = load_mesh(&dir.path().join(out)).unwrap().mesh;
        assert_eq!(output.positions().len(), input.positions().len(), "{out}");
        assert_eq!(output.triangles(), input.triangles(), "{out}");
    }
    let r = report(&dir.path().join("r.json"));
    for key in [
        "fixed_vertices",
        "regions",
        "rigid_vertices",
        "refused",
        "worst_rcc",
        "new_self_intersecting_faces",
    ] {
        assert!(r.get(key).is_some(), "missing {key}");
    }
    assert_eq!(r["refused"], false);
    assert_eq!(r["new_self_intersecting_faces"], 0);
    assert!(r["timings_ms"].get("rig").is_some() && r["timings_ms"].get("frame").is_some());
}

#[test]
fn source_target_reproduces_the_input() {
    let dir = temp();
    let mesh = write_tube(dir.path());
    let o = tubemorph(
        &[
            "deform", "tube.obj", "--target", "Source", "--out", "same.obj",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let a = load_mesh(&mesh).unwrap().mesh;
    let b = load_mesh(&dir.path().join("same.obj")).unwrap().mesh;
    let worst = a
        .positions()
        .iter()
        .zip(b.positions())
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9 * a.diagonal(), "{worst}");
}

#[test]
fn a_folding_target_is_refused_with_status_3_and_nothing_written() {
    let dir = temp();
    write_tube(dir.path());
    let o = tubemorph(
        &[
            "deform",
            "tube.obj",
            "--target",
            "Arc(radius: 0.5)",
            "--out",
            "folded.obj",
            "--report",
            "r.json",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("tube.obj") && err.contains("s ∈ ["), "{err}");
    assert!(!dir.path().join("folded.obj").exists());
    assert_eq!(report(&dir.path().join("r.json"))["refused"], true);
    // --allow-folding writes it anyway.
    let o = tubemorph(
        &[
            "deform",
            "tube.obj",
            "--target",
            "Arc(radius: 0.5)",
            "--out",
            "folded.obj",
            "--allow-folding",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(dir.path().join("folded.obj").exists());
}

#[test]
fn bad_targets_and_options_are_one_line_errors() {
    let dir = temp();
    write_tube(dir.path());
    for (args, needle) in [
        (
            vec![
                "deform",
                "tube.obj",
                "--target",
                "Helx(radius: 1.0)",
                "--out",
                "x.obj",
            ],
            "Helx",
        ),
        (
            vec![
                "deform",
                "tube.obj",
                "--target",
                "Arc(radius: -2.0)",
                "--out",
                "x.obj",
            ],
            "radius",
        ),
        (
            vec![
                "deform",
                "tube.obj",
                "--target",
                "Line()",
                "--out",
                "x.obj",
                "--stretch",
                "0",
            ],
            "stretch",
        ),
        (
            vec!["deform", "tube.obj", "--target", "Line()", "--out", "x.xyz"],
            "x.xyz",
        ),
        (
            vec![
                "deform",
                "missing.obj",
                "--target",
                "Line()",
                "--out",
                "x.obj",
            ],
            "missing.obj",
        ),
        (
            vec!["skeleton", "tube.obj", "--out", "s.glb", "--sections", "2"],
            "sections",
        ),
    ] {
        let o = tubemorph(&args, dir.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn every_bad_fixture_fails_cleanly_naming_the_file() {
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let dir = temp();
    for entry in std::fs::read_dir(&bad).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        for cmd in [
            vec!["skeleton", path.to_str().unwrap(), "--out", "s.glb"],
            vec![
                "deform",
                path.to_str().unwrap(),
                "--target",
                "Line()",
                "--out",
                "d.obj",
            ],
        ] {
            let o = tubemorph(&cmd, dir.path());
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{name}: {err}");
            assert!(err.contains(&name), "{name}: {err}");
            assert!(!err.contains("panicked"), "{name}: {err}");
            assert!(!dir.path().join("s.glb").exists() && !dir.path().join("d.obj").exists());
        }
    }
}

#[test]
fn not_a_tube_is_a_clear_error() {
    // Two triangles: no inside, no tube.
    let dir = temp();
    std::fs::write(
        dir.path().join("flat.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    )
    .unwrap();
    let o = tubemorph(&["skeleton", "flat.obj", "--out", "s.glb"], dir.path());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("flat.obj") && err.contains("tube"), "{err}");
    assert!(!err.contains("panicked"));
}
