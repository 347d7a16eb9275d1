//! Issue 16: `report.html` beside `report.json`, its plots counted point by
//! point, refused frames marked, nothing fetched; the shape-space distances
//! checked against an SRVF distance computed here, independently, on the
//! polylines of `centerlines.json`.
//!
//! Run with `cargo test --release --test report_html`.

use nalgebra::{Matrix3, Vector3};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenes")
}

fn render(scene: &Path, out: &Path) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args(["render", scene.to_str().unwrap(), "--out"])
        .arg(out)
        .arg("--quiet")
        .output()
        .expect("the tubemorph binary runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    o
}

fn json(p: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// `data-frame` of every `<circle>` whose classes include all of `classes`.
fn points(html: &str, classes: &[&str]) -> Vec<usize> {
    html.split("<circle class=\"")
        .skip(1)
        .filter(|c| {
            let cls: Vec<&str> = c[..c.find('"').unwrap()].split(' ').collect();
            classes.iter().all(|k| cls.contains(k))
        })
        .map(|c| {
            let at = c.find("data-frame=\"").unwrap() + 12;
            c[at..at + c[at..].find('"').unwrap()].parse().unwrap()
        })
        .collect()
}

fn frames_list(v: &Value) -> Vec<usize> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect()
}

/// The page holds one point per frame in each per-frame plot, exactly the
/// refused frames carry `refused`, and it references nothing on the network.
fn check_page(out: &Path, frames: usize, refused: &[usize], series: &[&str]) -> String {
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    for s in series {
        let all = points(&html, &[s]);
        assert_eq!(all, (1..=frames).collect::<Vec<_>>(), "{s}");
        assert_eq!(points(&html, &[s, "refused"]), refused, "{s}");
    }
    for bad in ["http://", "https://", "//cdn", "@import", "<link"] {
        assert!(!html.contains(bad), "{bad}");
    }
    html
}

/// The elastic distance as the issue defines it, written out again: unit
/// L² SRVFs on τ = j/(N − 1), the best rotation by SVD, the great-circle angle.
fn srvf_distance(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let q = |c: &[Vector3<f64>]| -> Vec<Vector3<f64>> {
        let h = 1.0 / (c.len() - 1) as f64;
        let q: Vec<Vector3<f64>> = c
            .windows(2)
            .map(|w| {
                let v = (w[1] - w[0]) / h;
                v / v.norm().sqrt()
            })
            .collect();
        let norm = (q.iter().map(|v| v.norm_squared()).sum::<f64>() * h).sqrt();
        q.iter().map(|v| v / norm).collect()
    };
    let (qa, qb) = (q(a), q(b));
    let h = 1.0 / qa.len() as f64;
    let m: Matrix3<f64> = qb.iter().zip(&qa).map(|(p, x)| p * x.transpose()).sum();
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (vt.transpose() * u.transpose()).determinant().signum();
    let r = vt.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let cos: f64 = qa
        .iter()
        .zip(&qb)
        .map(|(x, p)| x.dot(&(r * p)))
        .sum::<f64>()
        * h;
    cos.clamp(-1.0, 1.0).acos()
}

fn centerlines(out: &Path) -> Vec<Vec<Vector3<f64>>> {
    json(&out.join("centerlines.json"))["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            f["centerline"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| {
                    Vector3::new(
                        p[0].as_f64().unwrap(),
                        p[1].as_f64().unwrap(),
                        p[2].as_f64().unwrap(),
                    )
                })
                .collect()
        })
        .collect()
}

#[test]
fn a_path_with_refused_frames_gets_a_page_and_a_shape_space() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fold_path");
    let o = render(&scenes_dir().join("fold_path.ron"), &out);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report = json(&out.join("report.json"));
    let refused = frames_list(&report["refused_frames"]);
    assert_eq!(refused, [5, 6, 7]);
    assert_eq!(frames_list(&report["keyframes"]), [1, 4, 7]);
    let html = check_page(
        &out,
        7,
        &refused,
        &["margin", "worst-at", "faces", "shape", "shape-dist"],
    );
    // The refusal threshold, the Path's t and the twist as tracks, the
    // three timing stages, the keyframes and ends labelled.
    assert!(html.contains("class=\"threshold\""));
    for track in ["path_t", "twist_degrees"] {
        let pts = points(&html, &["param"]);
        assert!(!pts.is_empty());
        assert!(html.contains(&format!("data-track=\"{track}\"")), "{track}");
    }
    // The timings are on their own page; report.html links to it.
    assert!(html.contains("href=\"timings.html\""));
    assert!(points(&html, &["timing"]).is_empty());
    let timings = std::fs::read_to_string(out.join("timings.html")).unwrap();
    for stage in ["deform", "render", "write"] {
        assert_eq!(points(&timings, &["timing", stage]).len(), 7, "{stage}");
    }
    let labels = html.matches("<text class=\"label\"").count();
    assert_eq!(labels, 3, "frames 1, 4 and 7");
    // Written frames have their PNG, refused ones none.
    assert!(out.join("frames/fold_path.0004.png").is_file());
    assert!(!out.join("frames/fold_path.0005.png").exists());

    // The distances are the SRVF distances of the polylines in centerlines.json.
    let ss = &report["shape_space"];
    let c = centerlines(&out);
    assert_eq!(c.len(), 7);
    let d = ss["distances"].as_array().unwrap();
    let path_length = ss["path_length"].as_f64().unwrap();
    assert!(path_length > 0.5, "{path_length}");
    let mut sum = 0.0;
    for i in 0..7 {
        for j in 0..7 {
            let want = if i == j {
                0.0
            } else {
                srvf_distance(&c[i], &c[j])
            };
            let got = d[i][j].as_f64().unwrap();
            assert!(
                (got - want).abs() < 1e-6 * path_length,
                "{i} {j}: {got} vs {want}"
            );
        }
        if i > 0 {
            sum += d[i - 1][i].as_f64().unwrap();
        }
        assert_eq!(ss["from_start"][i], d[0][i]);
    }
    assert!((sum - path_length).abs() < 1e-12);
    // An SRVF Path walks geodesic pieces: each piece's frames are evenly
    // spaced along it (the point at t lies at t·d), so from the start, frames
    // 2 and 3 lie at 1/3 and 2/3 of the way to frame 4 (the first corner).
    let d04 = d[0][3].as_f64().unwrap();
    for (k, frac) in [(1, 1.0 / 3.0), (2, 2.0 / 3.0)] {
        let got = d[0][k].as_f64().unwrap();
        assert!(
            (got - frac * d04).abs() < 0.02 * d04,
            "frame {}: {got} vs {}",
            k + 1,
            frac * d04
        );
    }
    assert_eq!(ss["embedding"].as_array().unwrap().len(), 7);
}

#[test]
fn a_plain_target_gets_a_page_without_shape_space_unless_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fold");
    let o = render(&scenes_dir().join("fold.ron"), &out);
    assert_eq!(o.status.code(), Some(3));
    let html = check_page(&out, 4, &[3, 4], &["margin", "worst-at", "faces"]);
    assert!(points(&html, &["shape"]).is_empty());
    assert!(!out.join("centerlines.json").exists());
    assert!(json(&out.join("report.json")).get("shape_space").is_none());

    // outputs: (shape_space: true) turns it on for any target.
    let text = std::fs::read_to_string(scenes_dir().join("fold.ron"))
        .unwrap()
        .replace(
            "outputs: (images: false)",
            "outputs: (images: false, shape_space: true)",
        );
    let scene = dir.path().join("fold_shapes.ron");
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("fold_shapes");
    assert_eq!(render(&scene, &out).status.code(), Some(3));
    check_page(&out, 4, &[3, 4], &["margin", "shape", "shape-dist"]);
    let report = json(&out.join("report.json"));
    let d = &report["shape_space"]["distances"];
    // Frames 3 and 4 share a target (Step keys); arcs of other radii differ.
    assert!(d[2][3].as_f64().unwrap().abs() < 1e-9);
    assert!(d[0][2].as_f64().unwrap() > 0.1);
    assert_eq!(centerlines(&out).len(), 4);
}

#[test]
fn a_shard_writes_no_page_and_a_clean_render_removes_a_stale_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fold_path");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("report.html"), "stale").unwrap();
    std::fs::write(out.join("centerlines.json"), "stale").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args([
            "render",
            scenes_dir().join("fold_path.ron").to_str().unwrap(),
            "--frames",
            "1..3",
            "--out",
        ])
        .arg(&out)
        .args(["--quiet", "--no-images"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("report.0001-0003.json").is_file());
    // A shard leaves the full render's page alone (it may be another shard's folder).
    assert_eq!(
        std::fs::read_to_string(out.join("report.html")).unwrap(),
        "stale"
    );
    assert_eq!(
        render(&scenes_dir().join("fold_path.ron"), &out)
            .status
            .code(),
        Some(3)
    );
    check_page(&out, 7, &[5, 6, 7], &["margin"]);
    assert_ne!(
        std::fs::read_to_string(out.join("centerlines.json")).unwrap(),
        "stale"
    );
}

#[test]
fn check_html_marks_exactly_the_frames_that_differ() {
    let dir = tempfile::tempdir().unwrap();
    let scene = |twist: &str| {
        format!(
            "Scene(mesh: Cuboid(length: 8.0, around: 16, rings: 40), skeleton: (sections: 40), frames: 6, \
             target: Arc(radius: 12.0), twist: {twist}, image: (width: 64, height: 36, samples: 1), \
             outputs: (morph: false, pc2: false, exr: false))"
        )
    };
    let (a, b) = (
        dir.path().join("golden.ron"),
        dir.path().join("changed.ron"),
    );
    std::fs::write(&a, scene("0.0")).unwrap();
    // Frames 3 and 4 twist, the others match.
    std::fs::write(&b, scene("Keys([(1, 0.0), (3, 90.0), (5, 0.0)], Step)")).unwrap();
    let (ga, gb) = (dir.path().join("golden"), dir.path().join("changed"));
    assert_eq!(render(&a, &ga).status.code(), Some(0));
    assert_eq!(render(&b, &gb).status.code(), Some(0));
    let o = Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .arg("check")
        .arg(&gb)
        .arg("--against")
        .arg(&ga)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let html = std::fs::read_to_string(gb.join("check.html")).unwrap();
    for s in ["maxdev", "rmsdev", "psnr", "diffpx"] {
        assert_eq!(points(&html, &[s]), (1..=6).collect::<Vec<_>>(), "{s}");
        assert_eq!(points(&html, &[s, "regressed"]), [3, 4], "{s}");
    }
    assert!(html.contains("2 of 6 frames regressed: 3-4"));
    // The worst frames side by side, embedded.
    assert_eq!(html.matches("<div class=\"worst regressed\"").count(), 2);
    assert!(!html.contains("http:") && !html.contains("https:"));
    // Identical folders: ok, nothing marked.
    let o = Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .arg("check")
        .arg(&ga)
        .arg("--against")
        .arg(&ga)
        .arg("--html")
        .arg(dir.path().join("same.html"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    let html = std::fs::read_to_string(dir.path().join("same.html")).unwrap();
    assert!(points(&html, &["regressed"]).is_empty());
    assert!(html.contains("all 6 frames match"));
}
