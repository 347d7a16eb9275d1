//! Issue 4: scenes, keyframe tracks, `tubemorph render` sequences, shards,
//! determinism, PC2/morph outputs, `tubemorph check`, the demo and the
//! example scenes.
//!
//! Run with `cargo test --release --test scenes`.

use nalgebra::Point3;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tubemorph::output::gltf::{read_glb_morph_frames, read_glb_positions};
use tubemorph::output::pc2::{read_pc2, yup_to_blender};
use tubemorph::scene::track::{Interpolation, Track};
use tubemorph::scene::{Scene, SceneError};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scenes_dir() -> PathBuf {
    root().join("tests/data/scenes")
}

/// Run the binary in `cwd` with extra environment variables.
fn tubemorph(args: &[&str], cwd: &Path, env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tubemorph"));
    cmd.args(args).current_dir(cwd);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().expect("the tubemorph binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !stderr.contains("panicked"),
        "tubemorph {args:?} panicked:\n{stderr}"
    );
    out
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&read(p)).unwrap()
}

// ---- keyframe tracks ----

fn keys(k: &[(f64, f64)], i: Interpolation) -> Track {
    Track::keys(k.to_vec(), i).unwrap()
}

#[test]
fn track_constant_and_single_key_hold_everywhere() {
    let c = Track::constant(2.5);
    for f in [-10.0, 0.0, 1.0, 48.0, 1e9] {
        assert_eq!(c.value_at(f), 2.5);
    }
    for mode in [
        Interpolation::Step,
        Interpolation::Linear,
        Interpolation::Smooth,
        Interpolation::EaseInOut,
    ] {
        let t = keys(&[(12.0, -3.0)], mode);
        for f in [0.0, 12.0, 13.0, 100.0] {
            assert_eq!(t.value_at(f), -3.0, "{mode:?} at {f}");
        }
        assert!(t.is_constant());
    }
}

#[test]
fn track_holds_the_end_values_outside_the_keys_and_hits_every_key() {
    let k = [(5.0, 1.0), (10.0, 4.0), (20.0, 2.0), (30.0, 8.0)];
    for mode in [
        Interpolation::Step,
        Interpolation::Linear,
        Interpolation::Smooth,
        Interpolation::EaseInOut,
    ] {
        let t = keys(&k, mode);
        assert_eq!(t.value_at(-1.0), 1.0, "{mode:?}");
        assert_eq!(t.value_at(5.0), 1.0, "{mode:?}");
        assert_eq!(t.value_at(30.0), 8.0, "{mode:?}");
        assert_eq!(t.value_at(31.5), 8.0, "{mode:?}");
        for &(f, v) in &k {
            assert!((t.value_at(f) - v).abs() < 1e-12, "{mode:?} at key {f}");
        }
        assert_eq!(t.range(), (1.0, 8.0));
    }
}

#[test]
fn track_step_holds_until_the_next_key() {
    let t = keys(
        &[(1.0, 0.0), (10.0, 5.0), (20.0, -1.0)],
        Interpolation::Step,
    );
    assert_eq!(t.value_at(9.999), 0.0);
    assert_eq!(t.value_at(10.0), 5.0);
    assert_eq!(t.value_at(19.5), 5.0);
    assert_eq!(t.value_at(20.0), -1.0);
}

#[test]
fn track_linear_interpolates_with_uneven_spacing() {
    let t = keys(
        &[(0.0, 0.0), (10.0, 10.0), (12.0, 0.0)],
        Interpolation::Linear,
    );
    assert!((t.value_at(2.5) - 2.5).abs() < 1e-12);
    assert!((t.value_at(11.0) - 5.0).abs() < 1e-12);
}

#[test]
fn track_ease_in_out_is_smoothstep_with_flat_keys() {
    let t = keys(
        &[(0.0, 0.0), (10.0, 2.0), (20.0, 0.0)],
        Interpolation::EaseInOut,
    );
    assert!((t.value_at(5.0) - 1.0).abs() < 1e-12);
    assert!((t.value_at(2.5) - 2.0 * (3.0 * 0.0625 - 2.0 * 0.015625)).abs() < 1e-12);
    // Zero slope on both sides of every key.
    let h = 1e-6;
    for f in [0.0, 10.0, 20.0] {
        let right = (t.value_at(f + h) - t.value_at(f)) / h;
        let left = (t.value_at(f) - t.value_at(f - h)) / h;
        assert!(
            right.abs() < 1e-4 && left.abs() < 1e-4,
            "slope at {f}: {left} {right}"
        );
    }
}

#[test]
fn track_smooth_is_c1_monotone_and_differs_from_ease() {
    let k = [
        (1.0, 0.0),
        (4.0, 1.0),
        (12.0, 5.0),
        (14.0, 5.5),
        (20.0, 2.0),
    ];
    let t = keys(&k, Interpolation::Smooth);
    let h = 1e-6;
    let slope = |f: f64| (t.value_at(f + h) - t.value_at(f - h)) / (2.0 * h);
    // C¹ at interior keys: left and right one-sided slopes agree.
    for &(f, _) in &k[1..k.len() - 1] {
        let right = (t.value_at(f + h) - t.value_at(f)) / h;
        let left = (t.value_at(f) - t.value_at(f - h)) / h;
        assert!(
            (right - left).abs() < 1e-4,
            "kink at {f}: {left} vs {right}"
        );
    }
    // C¹ across the held ends (zero end slopes).
    assert!(slope(1.0 + 2.0 * h).abs() < 1e-3 && slope(20.0 - 2.0 * h).abs() < 1e-3);
    // Monotone where the keys are: no overshoot on the rising run 1..14.
    let mut prev = t.value_at(1.0);
    let mut f = 1.0;
    while f <= 14.0 {
        let v = t.value_at(f);
        assert!(v >= prev - 1e-12, "not monotone at {f}");
        assert!(v <= 5.5 + 1e-12);
        prev = v;
        f += 0.01;
    }
    // Between 14 and 20 it stays within [2, 5.5].
    let mut f = 14.0;
    while f <= 20.0 {
        let v = t.value_at(f);
        assert!(
            (2.0 - 1e-12..=5.5 + 1e-12).contains(&v),
            "overshoot {v} at {f}"
        );
        f += 0.01;
    }
    // Smooth keeps moving through interior keys (EaseInOut stops there).
    assert!(slope(4.0) > 0.1);
    let e = keys(&k, Interpolation::EaseInOut);
    assert!((e.value_at(4.0 + 1e-3) - e.value_at(4.0)).abs() < 1e-5);
    // Two keys: a cubic with zero end slopes (the same as EaseInOut).
    let two = keys(&[(0.0, 0.0), (10.0, 1.0)], Interpolation::Smooth);
    let ease = keys(&[(0.0, 0.0), (10.0, 1.0)], Interpolation::EaseInOut);
    for f in [1.0, 3.3, 5.0, 9.0] {
        assert!((two.value_at(f) - ease.value_at(f)).abs() < 1e-12);
    }
}

#[test]
fn track_rejects_bad_keys() {
    assert!(Track::keys(vec![], Interpolation::Linear).is_err());
    let e = Track::keys(
        vec![(1.0, 0.0), (3.0, 1.0), (3.0, 2.0)],
        Interpolation::Linear,
    )
    .unwrap_err();
    assert_eq!(
        e,
        tubemorph::scene::track::TrackError::NotIncreasing {
            key: 3,
            frame: 3.0,
            previous: 3.0
        }
    );
    let e = e.to_string();
    assert!(e.contains("key 3") && e.contains("increase"), "{e}");
    assert!(Track::keys(vec![(f64::NAN, 0.0)], Interpolation::Linear).is_err());
}

#[test]
fn tracks_parse_from_ron_in_every_numeric_slot() {
    let text = r#"Scene(
        mesh: Cuboid(rings: 40),
        frames: 48,
        target: Helix(radius: Keys([(1, 6.0), (48, 1.5)], Smooth), pitch: 3),
        twist: Keys([(1, 0), (48, 90)]),
        stretch: Keys([(1, 1.0), (24, 1.5), (48, 1.0)], Step),
        camera: Auto(view: Plane, orbit: Keys([(1, 0.0), (48, 90.0)], EaseInOut), fov: 40),
    )"#;
    let s = Scene::parse(text, Path::new("inline.ron")).unwrap();
    assert_eq!(s.name, "inline");
    let f1 = s.frame(1);
    let f48 = s.frame(48);
    assert_eq!(f1.twist_degrees, 0.0);
    assert_eq!(f48.twist_degrees, 90.0);
    assert_eq!(s.frame(30).stretch, 1.5);
    let radius =
        |p: &tubemorph::scene::FrameParams| match p.target_json()["Helix"]["radius"].as_f64() {
            Some(r) => r,
            None => panic!("{:?}", p.target_json()),
        };
    assert_eq!(radius(&f1), 6.0);
    assert_eq!(radius(&f48), 1.5);
    assert_eq!(f1.target_json()["Helix"]["pitch"], 3.0);
}

// ---- scene errors name file, line and column ----

#[test]
fn scene_errors_name_file_line_and_column() {
    // (fixture, line, column, part of the message)
    let cases = [
        ("bad_syntax.ron", 4, 5, "Expected comma"),
        (
            "bad_unknown_field.ron",
            5,
            5,
            "Unexpected field named `colour`",
        ),
        ("bad_wrong_type.ron", 4, 26, "found the string \"large\""),
        (
            "bad_keys_order.ron",
            5,
            53,
            "key 3 is at frame 12, not after the previous key at frame 24",
        ),
        (
            "bad_missing_mesh.ron",
            2,
            16,
            "mesh file 'meshes/no_such_tube.obj' not found",
        ),
        (
            "bad_target_param.ron",
            4,
            46,
            "expected a value > 0, got -4",
        ),
        ("bad_track_name.ron", 5, 12, "unknown name `Key`"),
    ];
    for (file, line, column, part) in cases {
        let path = scenes_dir().join(file);
        let err = Scene::load(&path).unwrap_err();
        match &err {
            SceneError::At {
                path: p,
                line: l,
                column: c,
                message,
            } => {
                assert_eq!(p, &path, "{file}");
                assert_eq!((*l, *c), (line, column), "{file}: {message}");
                assert!(message.contains(part), "{file}: {message}");
            }
            other => panic!("{file}: {other:?}"),
        }
        let text = err.to_string();
        assert!(
            text.starts_with(&format!("{}:{line}:{column}: ", path.display())),
            "{text}"
        );
        // The CLI: exit 1, one line naming the file, no panic.
        let rel = format!("tests/data/scenes/{file}");
        let out = tubemorph(&["render", &rel, "--out", "target/never"], &root(), &[]);
        assert_eq!(out.status.code(), Some(1), "{file}");
        let msg = stderr(&out);
        assert!(
            msg.starts_with(&format!("tubemorph: {rel}:{line}:{column}: ")),
            "{msg}"
        );
        assert_eq!(msg.trim_end().lines().count(), 1, "{msg}");
    }
}

#[test]
fn error_places_come_from_the_value_not_from_the_first_match_in_the_text() {
    // Each scene names the thing an error is about twice, or has a word the
    // old text search stopped at: in a comment, in a string, in another
    // field. The error is at the value it is about: (scene, line, column,
    // part of the message).
    let cases = [
        (
            // The missing file also in a comment above.
            "Scene(\n    // was: mesh: File(\"meshes/no_such_tube.obj\"),\n    mesh: File(\"meshes/no_such_tube.obj\"),\n    frames: 2,\n    target: Line(),\n)",
            3,
            16,
            "mesh file 'meshes/no_such_tube.obj' not found",
        ),
        (
            // `image` in a comment and in the name before the field.
            "Scene(\n    name: \"image_test\", // an image too large\n    mesh: Cuboid(rings: 30),\n    frames: 2,\n    target: Line(),\n    image: (width: 16000, height: 16000),\n)",
            6,
            5,
            "more than the limit",
        ),
        (
            // The polyline file also in a comment above.
            "Scene(\n    // to: Polyline(file: \"missing.txt\")\n    mesh: Cuboid(rings: 30),\n    frames: 2,\n    target: Morph(\n        from: Line(),\n        to: Polyline(file: \"missing.txt\"),\n        amount: 0.5,\n    ),\n)",
            7,
            28,
            "target polyline",
        ),
        (
            // A misnamed track after a string and a comment holding the same call.
            "Scene(\n    name: \"k\", // twist: Key([(1, 0)])\n    mesh: Cuboid(rings: 30),\n    frames: 2,\n    target: Line(),\n    stretch: Keys([(1, 1), (2, 1.5)]),\n    twist: Key([(1, 0), (2, 9)]),\n)",
            7,
            12,
            "unknown name `Key`",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("s.ron");
    for (text, line, column, part) in cases {
        match Scene::parse(text, &path) {
            Err(SceneError::At {
                line: l,
                column: c,
                message,
                ..
            }) => {
                assert_eq!((l, c), (line, column), "{message}\n{text}");
                assert!(message.contains(part), "{message}");
            }
            other => panic!("{other:?}\n{text}"),
        }
    }
}

#[test]
fn scene_file_that_cannot_be_read_is_named() {
    let out = tubemorph(&["render", "no/such/scene.ron"], &root(), &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("no/such/scene.ron"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn more_value_checks_point_into_the_scene() {
    let bad = [
        ("Scene(mesh: Snake(), frames: 0, target: Line())", "frames must be in 1..="),
        ("Scene(mesh: Snake(rings: 2), frames: 3, target: Line())", "3..="),
        ("Scene(mesh: Snake(), frames: 3, target: Spline(points: [(0, 0, 0)]))", "at least 2 points"),
        (
            "Scene(mesh: Snake(), frames: 3, target: Morph(from: Source, to: Morph(from: Source, to: Line(), amount: 0), amount: 0.5))",
            "plain targets",
        ),
        ("Scene(mesh: Snake(), frames: 3, target: Morph(from: Source, to: Line(), amount: 1.5))", "[0, 1]"),
        ("Scene(mesh: Snake(), frames: 3, target: Line(), image: (samples: 0))", "samples"),
        ("Scene(mesh: Snake(), frames: 3, target: Line(), name: \"../x\")", "scene name"),
        ("Scene(mesh: Snake(), frames: 3, target: Line(), stretch: Keys([(1, 1.0), (3, 0.0)]))", "> 0"),
        ("Scene(mesh: Snake(), frames: 3, target: Line(), camera: Auto(fov: 200))", "field of view"),
        ("Scene(mesh: Snake(), frames: 3, target: Line)", "("),
        ("Thing(mesh: Snake(), frames: 3, target: Line())", "Scene"),
    ];
    for (text, part) in bad {
        let err = Scene::parse(text, Path::new("x.ron")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("x.ron:1:"), "{text}: {msg}");
        assert!(msg.contains(part), "{text}: {msg}");
    }
}

// ---- rendering: shards, determinism, PC2, morph, report ----

struct Renders {
    _dir: tempfile::TempDir,
    one: PathBuf,
    two: PathBuf,
    shard: PathBuf,
}

/// `small.ron` rendered with 1 and 2 threads, and frames 10..20 alone.
fn renders() -> &'static Renders {
    static R: std::sync::OnceLock<Renders> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let scene = scenes_dir().join("small.ron");
        let scene = scene.to_str().unwrap();
        let one = dir.path().join("one");
        let two = dir.path().join("two");
        let shard = dir.path().join("shard");
        for (out, threads, extra) in [
            (&one, "1", &[][..]),
            (&two, "2", &[][..]),
            (&shard, "2", &["--frames", "10..20"][..]),
        ] {
            let mut args = vec!["render", scene, "--out", out.to_str().unwrap(), "--quiet"];
            args.extend_from_slice(extra);
            let o = tubemorph(&args, dir.path(), &[("RAYON_NUM_THREADS", threads)]);
            assert!(o.status.success(), "{}", stderr(&o));
        }
        Renders {
            _dir: dir,
            one,
            two,
            shard,
        }
    })
}

fn frame_files(dir: &Path, k: usize) -> Vec<PathBuf> {
    vec![
        dir.join(format!("mesh/small.{k:04}.glb")),
        dir.join(format!("frames/small.{k:04}.exr")),
        dir.join(format!("frames/small.{k:04}.png")),
    ]
}

#[test]
fn shard_writes_the_same_files_as_the_full_render() {
    let r = renders();
    for k in 1..=24 {
        for (full, part) in frame_files(&r.one, k).iter().zip(frame_files(&r.shard, k)) {
            if (10..=20).contains(&k) {
                assert_eq!(read(full), read(&part), "{}", part.display());
            } else {
                assert!(
                    !part.exists(),
                    "{} written by the 10..20 shard",
                    part.display()
                );
            }
        }
    }
    // Single-file outputs only for full renders; the shard has its own report.
    for f in [
        "small.glb",
        "small.pc2",
        "small_rest.glb",
        "small_contact.png",
        "report.json",
        "report.html",
    ] {
        assert!(r.one.join(f).is_file(), "{f}");
        assert!(!r.shard.join(f).exists(), "{f} in the shard");
    }
    let report = json(&r.shard.join("report.0010-0020.json"));
    assert_eq!(report["range"], serde_json::json!([10, 20]));
    assert_eq!(report["full_render"], false);
    let full = json(&r.one.join("report.json"));
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 11);
    for f in frames {
        let k = f["frame"].as_u64().unwrap() as usize;
        assert_eq!(f["checksum"], full["frames"][k - 1]["checksum"]);
    }
}

#[test]
fn outputs_are_byte_identical_with_one_and_two_threads() {
    let r = renders();
    let mut compared = 0;
    for k in 1..=24 {
        for (a, b) in frame_files(&r.one, k).iter().zip(frame_files(&r.two, k)) {
            assert_eq!(read(a), read(&b), "{}", b.display());
            compared += 1;
        }
    }
    for f in [
        "small.glb",
        "small.pc2",
        "small_rest.glb",
        "small_contact.png",
        "small_skeleton.glb",
    ] {
        assert_eq!(read(&r.one.join(f)), read(&r.two.join(f)), "{f}");
        compared += 1;
    }
    assert_eq!(compared, 24 * 3 + 5);
    let (a, b) = (
        json(&r.one.join("report.json")),
        json(&r.two.join("report.json")),
    );
    for k in 0..24 {
        assert_eq!(a["frames"][k]["checksum"], b["frames"][k]["checksum"]);
        assert_eq!(a["frames"][k]["target"], b["frames"][k]["target"]);
    }
}

fn fnv(points: &[Point3<f64>]) -> String {
    format!(
        "fnv1a64:{:016x}",
        tubemorph::sequence::positions_checksum(points)
    )
}

#[test]
fn pc2_morph_and_frame_files_agree_and_round_trip() {
    let r = renders();
    let report = json(&r.one.join("report.json"));
    let rest = read_glb_positions(&r.one.join("small_rest.glb")).unwrap();
    let pc2 = read_pc2(&r.one.join("small.pc2")).unwrap();
    assert_eq!(pc2.vertex_count, rest.len());
    assert_eq!(pc2.frames.len(), 24);
    assert_eq!((pc2.start_frame, pc2.sample_rate), (0.0, 1.0));
    let morph = read_glb_morph_frames(&r.one.join("small.glb")).unwrap();
    assert_eq!(morph.len(), 24);
    for k in 1..=24 {
        let frame = read_glb_positions(&r.one.join(format!("mesh/small.{k:04}.glb"))).unwrap();
        assert_eq!(frame.len(), rest.len());
        // The checksum in the report is that of the frame file's f32 positions.
        assert_eq!(
            report["frames"][k - 1]["checksum"].as_str().unwrap(),
            fnv(&frame),
            "frame {k}"
        );
        // PC2 holds the same f32 values in Blender's axes, exactly.
        let expect: Vec<[f32; 3]> = frame.iter().map(yup_to_blender).collect();
        assert_eq!(pc2.frames[k - 1], expect, "PC2 sample {}", k - 1);
        // Morph target k = base + delta, to f32 rounding.
        assert_eq!(morph[k - 1].name, format!("small.{k:04}"));
        let worst = morph[k - 1]
            .positions
            .iter()
            .zip(&frame)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-5, "morph frame {k}: {worst}");
    }
    // Frames really move.
    assert_ne!(pc2.frames[0], pc2.frames[23]);
}

#[test]
fn report_lists_parameters_rcc_and_timings_per_frame() {
    let r = renders();
    let report = json(&r.one.join("report.json"));
    assert_eq!(report["scene"], "small");
    assert_eq!(report["frame_count"], 24);
    assert_eq!(report["full_render"], true);
    assert_eq!(report["refused_frames"], serde_json::json!([]));
    let frames = report["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 24);
    for (i, f) in frames.iter().enumerate() {
        assert_eq!(f["frame"], i + 1);
        assert!(f["target"]["Helix"]["radius"].is_number());
        assert_eq!(f["rcc"], "ok");
        assert_eq!(f["refused"], false);
        assert!(f["worst_rcc"].as_f64().unwrap() < 1.0);
        assert!(f["timings_ms"]["deform"].as_f64().unwrap() >= 0.0);
        // Audited by default: none of these frames makes faces cross.
        assert_eq!(f["new_self_intersecting_faces"], 0);
    }
    assert_eq!(frames[0]["target"]["Helix"]["radius"], 12.0);
    assert_eq!(frames[23]["target"]["Helix"]["radius"], 2.0);
    assert_eq!(frames[23]["twist_degrees"], 45.0);
    for k in [
        "load",
        "rig",
        "frames_wall",
        "deform_sum",
        "render_sum",
        "write_sum",
        "total",
    ] {
        assert!(report["timings_ms"][k].is_number(), "{k}");
    }
}

#[test]
fn folding_frames_are_refused_with_exit_3_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("fold.ron");
    let out = dir.path().join("fold");
    let o = tubemorph(
        &[
            "render",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        dir.path(),
        &[],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let msg = stderr(&o);
    assert!(msg.contains("frames 3-4 would fold"), "{msg}");
    assert!(
        msg.contains("frame 3: the target bends too tightly"),
        "{msg}"
    );
    let report = json(&out.join("report.json"));
    assert_eq!(report["refused_frames"], serde_json::json!([3, 4]));
    assert_eq!(report["frames"][2]["rcc"], "violated");
    assert!(out.join("mesh/fold.0002.glb").is_file());
    assert!(!out.join("mesh/fold.0003.glb").exists());
    assert!(!out.join("fold.glb").exists() && !out.join("fold.pc2").exists());

    let o = tubemorph(
        &[
            "render",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
            "--allow-folding",
        ],
        dir.path(),
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("frames 3-4 violate"), "{}", stderr(&o));
    let report = json(&out.join("report.json"));
    assert_eq!(report["refused_frames"], serde_json::json!([]));
    assert_eq!(report["flagged_frames"], serde_json::json!([3, 4]));
    assert!(out.join("mesh/fold.0004.glb").is_file() && out.join("fold.pc2").is_file());
}

#[test]
fn check_passes_identical_renders_and_flags_regressions() {
    let r = renders();
    let ok = tubemorph(
        &[
            "check",
            r.two.to_str().unwrap(),
            "--against",
            r.one.to_str().unwrap(),
        ],
        &root(),
        &[],
    );
    assert_eq!(ok.status.code(), Some(0), "{}", stderr(&ok));
    let table = String::from_utf8_lossy(&ok.stdout);
    assert!(table.contains("ok: 24 frames match"), "{table}");
    assert!(table.contains("inf"), "PSNR of identical images: {table}");

    // A shard checked against the full render: its 11 frames match; the
    // full render checked against the shard compares those 11 only.
    let o = tubemorph(
        &[
            "check",
            r.one.to_str().unwrap(),
            "--against",
            r.shard.to_str().unwrap(),
        ],
        &root(),
        &[],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );

    // A different twist regresses geometry and images.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenes_dir().join("small.ron"))
        .unwrap()
        .replace("(24, 45.0)], EaseInOut", "(24, 60.0)], EaseInOut");
    let scene = dir.path().join("small.ron");
    std::fs::write(&scene, text).unwrap();
    let changed = dir.path().join("changed");
    let o = tubemorph(
        &[
            "render",
            scene.to_str().unwrap(),
            "--out",
            changed.to_str().unwrap(),
            "--quiet",
        ],
        dir.path(),
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let bad = tubemorph(
        &[
            "check",
            changed.to_str().unwrap(),
            "--against",
            r.one.to_str().unwrap(),
        ],
        &root(),
        &[],
    );
    assert_eq!(bad.status.code(), Some(1));
    let table = String::from_utf8_lossy(&bad.stdout);
    assert!(table.contains("REGRESSED: vertex deviation"), "{table}");
    let row1 = table
        .lines()
        .find(|l| l.trim_start().starts_with("1 "))
        .unwrap();
    assert!(
        row1.ends_with(" ok") && row1.contains("0.000e0"),
        "frame 1 has no twist: {table}"
    );
    assert!(
        stderr(&bad).contains("frames regressed"),
        "{}",
        stderr(&bad)
    );

    // Geometry from the PC2 when a folder has no frame meshes.
    let pc2_only = dir.path().join("pc2_only");
    std::fs::create_dir_all(&pc2_only).unwrap();
    std::fs::copy(changed.join("small.pc2"), pc2_only.join("small.pc2")).unwrap();
    let golden = dir.path().join("golden_pc2");
    std::fs::create_dir_all(&golden).unwrap();
    std::fs::copy(r.one.join("small.pc2"), golden.join("small.pc2")).unwrap();
    let o = tubemorph(
        &[
            "check",
            pc2_only.to_str().unwrap(),
            "--against",
            golden.to_str().unwrap(),
        ],
        &root(),
        &[],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("small.pc2"));
}

// ---- morph targets ----

#[test]
fn morph_curves_keep_length_and_ends() {
    use tubemorph::curve::geodesic::morph_curves;
    let n = 200;
    let h = 0.05;
    let line: Vec<Point3<f64>> = (0..n)
        .map(|i| Point3::new(i as f64 * h, 0.0, 0.0))
        .collect();
    let r = 2.0;
    let arc: Vec<Point3<f64>> = (0..n)
        .map(|i| {
            let a = i as f64 * h / r;
            Point3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0)
        })
        .collect();
    let u0 = nalgebra::Vector3::y();
    for w in [0.0, 0.3, 0.5, 1.0] {
        let m = morph_curves(&line, &arc, w, u0);
        // Segment lengths interpolate: so does the total (the arc's chords are a bit shorter).
        let len = tubemorph::curve::polyline::length(&m);
        let (la, lb) = (
            tubemorph::curve::polyline::length(&line),
            tubemorph::curve::polyline::length(&arc),
        );
        let expect = la + (lb - la) * w;
        assert!(
            (len - expect).abs() < 1e-9 * expect.max(1.0),
            "w {w}: {len}"
        );
        let (k, _) = tubemorph::curve::polyline::curvature(&m);
        let kmax = k[2..n - 2].iter().cloned().fold(0.0, f64::max);
        assert!(kmax <= 1.0 / r * (1.0 + 1e-3) + 1e-9, "w {w}: κ {kmax}");
        assert!(kmax >= w / r * 0.99 - 1e-9, "w {w}: κ {kmax}");
    }
    let m0 = morph_curves(&line, &arc, 0.0, u0);
    let m1 = morph_curves(&line, &arc, 1.0, u0);
    for i in 0..n {
        assert!((m0[i] - line[i]).norm() < 1e-9);
        assert!((m1[i] - arc[i]).norm() < 1e-6, "{i}");
    }
}

#[test]
fn morph_scene_starts_at_the_source_and_ends_at_the_target() {
    use tubemorph::curve::Target;
    let text = r#"Scene(
        mesh: Hose(length: 8.0, ribs: 0, around: 24, rings: 120, bend: 45.0),
        skeleton: (sections: 80),
        frames: 3,
        target: Morph(from: Source, to: Line(), amount: Keys([(1, 0.0), (3, 1.0)])),
    )"#;
    let scene = Scene::parse(text, Path::new("m.ron")).unwrap();
    let p = tubemorph::sequence::prepare(scene).unwrap();
    let rest = p.mesh.positions();
    let diag = p.mesh.diagonal();
    // Frame 3's parameters with another amount. Amounts strictly inside
    // (0, 1) take the shape-space path (`morph_curves`); 0 and 1 are
    // short-cut to the ends' own targets.
    let at = |amount: f64| -> Vec<Point3<f64>> {
        let mut params = p.scene.frame(3);
        match &mut params.target {
            Target::Morph { amount: a, .. } => *a = amount,
            other => panic!("{other:?}"),
        }
        params.resolved = params.target.load_files(Path::new(".")).unwrap();
        p.scene.deform(&p.rig, &params).unwrap().positions
    };
    let max_dev = |a: &[Point3<f64>], b: &[Point3<f64>]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).norm())
            .fold(0.0, f64::max)
    };
    let f1 = p.scene.deform(&p.rig, &p.scene.frame(1)).unwrap();
    let worst = max_dev(&f1.positions, rest);
    assert!(worst < 1e-6 * diag, "amount 0 moves the mesh by {worst}");
    let line = Target::Line().load_files(Path::new(".")).unwrap();
    let direct = p.rig.deform(&line, &|_| 0.0, 1.0).unwrap();
    let f3 = p.scene.deform(&p.rig, &p.scene.frame(3)).unwrap();
    assert_eq!(f3.positions, direct.positions);
    // The shape-space path itself reaches both ends: as the amount goes to 0
    // and 1 its frames converge linearly (measured: 0.37 × the distance in
    // amount, of the diagonal) onto the rest mesh and onto the target
    // deformed directly by `Rig::deform`.
    for eps in [1e-2, 1e-4, 1e-6] {
        let ends = [
            max_dev(&at(eps), rest) / diag,
            max_dev(&at(1.0 - eps), &direct.positions) / diag,
        ];
        eprintln!(
            "amount {eps:e} from the ends: {:.1e} / {:.1e} of the diagonal",
            ends[0], ends[1]
        );
        for (end, d) in ["source", "target"].iter().zip(ends) {
            assert!(
                0.1 * eps < d && d < eps,
                "{end}: {eps} from it in amount, off by {d:.2e} of the diagonal"
            );
        }
    }
    let f2 = p.scene.deform(&p.rig, &p.scene.frame(2)).unwrap();
    let length = tubemorph::curve::polyline::length(&f2.centerline);
    assert!(
        (length - p.rig.skeleton.length()).abs() < 1e-6 * length,
        "{length}"
    );
    assert!(!f2.safety.refused());
    // Halfway is far from both ends.
    assert!(max_dev(&f2.positions, rest) > 0.05 * diag);
    assert!(max_dev(&f2.positions, &direct.positions) > 0.05 * diag);
}

// ---- the demo and the example scenes ----

#[test]
fn demo_writes_every_output_into_out_demo() {
    let dir = tempfile::tempdir().unwrap();
    let o = tubemorph(&[], dir.path(), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("out/demo");
    for f in [
        "demo.glb",
        "demo.pc2",
        "demo_rest.glb",
        "demo_contact.png",
        "demo_skeleton.glb",
        "report.json",
        "report.html",
        "mesh/demo.0001.glb",
        "mesh/demo.0048.glb",
        "frames/demo.0001.exr",
        "frames/demo.0048.png",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let report = json(&out.join("report.json"));
    assert_eq!(report["frame_count"], 48);
    assert_eq!(report["refused_frames"], serde_json::json!([]));
    assert!(report["vertices"].as_u64().unwrap() > 15_000);
    // The embedded demo is scenes/demo.ron.
    assert!(Scene::load(&root().join("scenes/demo.ron")).is_ok());
}

#[test]
fn every_example_scene_parses_and_renders() {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(root().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 6, "{scenes:?}");
    let dir = tempfile::tempdir().unwrap();
    // The example scenes that use the shipped real meshes name them in
    // tests/data, outside scenes/: they need --allow-path (issue 11).
    let data = root().join("tests/data");
    let mut sandbox = tubemorph::sandbox::Sandbox::new();
    sandbox.allow(&data).unwrap();
    for s in &scenes {
        let scene = Scene::load_in(s, &sandbox).unwrap_or_else(|e| panic!("{e}"));
        let out = dir.path().join(&scene.name);
        // Three frames from the middle, images on: every scene builds its rig and renders.
        let mid = scene.frames / 2;
        let range = format!("{}..{}", mid, mid + 2);
        let o = tubemorph(
            &[
                "render",
                s.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--frames",
                &range,
                "--quiet",
                "--allow-path",
                data.to_str().unwrap(),
            ],
            dir.path(),
            &[],
        );
        assert!(o.status.success(), "{}: {}", s.display(), stderr(&o));
        for k in mid..=mid + 2 {
            let png = out.join(format!("frames/{}.{k:04}.png", scene.name));
            let img = image::open(&png).unwrap().to_rgba8();
            let bg = *img.get_pixel(0, 0);
            let covered = img.pixels().filter(|p| **p != bg).count();
            let frac = covered as f64 / (img.width() * img.height()) as f64;
            // A camera that holds still frames the whole sequence, so a
            // coil after a straight line is small, but never gone.
            assert!(
                frac > 0.005,
                "{}: only {:.1} % covered",
                png.display(),
                frac * 100.0
            );
            assert!(out
                .join(format!("mesh/{}.{k:04}.glb", scene.name))
                .is_file());
        }
    }
}

/// README, example scenes: `scenes/snake_geodesic.ron` (the snake along
/// Bishop geodesics: its coil → a line → a sine) passes the fold check on
/// every frame, worst κ·r·cos θ 0.49 (at frame 48, the sine; `report.json`
/// of a render says the same). Every frame is deformed and audited as a
/// render does, without writing anything.
#[test]
fn snake_geodesic_scene_never_folds() {
    let mut sandbox = tubemorph::sandbox::Sandbox::new();
    sandbox.allow(&root().join("tests/data")).unwrap();
    let scene = Scene::load_in(&root().join("scenes/snake_geodesic.ron"), &sandbox)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.frames, 48);
    let p = tubemorph::sequence::prepare(scene).unwrap();
    let (mut worst, mut at) = (0.0f64, 0);
    for k in 1..=48 {
        let (_, mut d) = p.deform_frame(k).unwrap();
        p.rig
            .audit(&mut d, tubemorph::mesh::intersect::Threads::All);
        let s = &d.safety;
        assert!(!s.refused(), "frame {k}: {}", s.describe());
        assert_eq!(s.new_crossing_faces, Some(0), "frame {k}");
        if s.worst_rcc > worst {
            (worst, at) = (s.worst_rcc, k);
        }
    }
    eprintln!("snake_geodesic: worst κ·r·cos θ {worst:.3} (frame {at})");
    assert!(
        worst <= 0.55,
        "README: worst 0.49, got {worst} (frame {at})"
    );
    assert!(worst >= 0.4, "README: worst 0.49, got {worst} (frame {at})");
}

// ---- unfolding in scenes (issue 6, part 1) ----

struct UnfoldRenders {
    _dir: tempfile::TempDir,
    one: PathBuf,
    two: PathBuf,
    shard: PathBuf,
}

/// `unfold_small.ron` rendered with 1 and 2 threads, and frames 5..8 alone.
fn unfold_renders() -> &'static UnfoldRenders {
    static R: std::sync::OnceLock<UnfoldRenders> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let scene = scenes_dir().join("unfold_small.ron");
        let scene = scene.to_str().unwrap();
        let one = dir.path().join("one");
        let two = dir.path().join("two");
        let shard = dir.path().join("shard");
        for (out, threads, extra) in [
            (&one, "1", &[][..]),
            (&two, "2", &[][..]),
            (&shard, "2", &["--frames", "5..8"][..]),
        ] {
            let mut args = vec!["render", scene, "--out", out.to_str().unwrap(), "--quiet"];
            args.extend_from_slice(extra);
            let o = tubemorph(&args, dir.path(), &[("RAYON_NUM_THREADS", threads)]);
            assert!(o.status.success(), "{}", stderr(&o));
        }
        UnfoldRenders {
            _dir: dir,
            one,
            two,
            shard,
        }
    })
}

fn unfold_prepared() -> &'static tubemorph::sequence::Prepared {
    static P: std::sync::OnceLock<tubemorph::sequence::Prepared> = std::sync::OnceLock::new();
    P.get_or_init(|| {
        let scene = Scene::load(&scenes_dir().join("unfold_small.ron")).unwrap();
        tubemorph::sequence::prepare(scene).unwrap()
    })
}

/// Largest distance between two point lists of the same length.
fn max_deviation(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

#[test]
fn issue_6_unfolding_scene_writes_one_vertex_count_everywhere() {
    let r = unfold_renders();
    let p = unfold_prepared();
    let slit = p.slit.as_ref().expect("the scene unfolds");
    let v_in = p.mesh.positions().len();
    let v_out = slit.output_vertex_count();
    assert!(slit.duplicated_vertices() > 0 && v_out == v_in + slit.duplicated_vertices());

    let report = json(&r.one.join("report.json"));
    assert_eq!(report["vertices"], v_in);
    assert_eq!(report["output_vertices"], v_out);
    assert_eq!(report["unfold"]["vertices_in"], v_in);
    assert_eq!(report["unfold"]["vertices_out"], v_out);
    assert_eq!(report["unfold"]["index_map"], "unfold_small_index_map.json");
    assert_eq!(report["refused_frames"], serde_json::json!([]));
    assert_eq!(report["frames"][0]["opening"], 0.0);
    assert_eq!(report["frames"][11]["opening"], 1.0);

    // Frame files, PC2, rest and morph GLB: all in the cut topology.
    let rest = read_glb_positions(&r.one.join("unfold_small_rest.glb")).unwrap();
    assert_eq!(rest.len(), v_out);
    let pc2 = read_pc2(&r.one.join("unfold_small.pc2")).unwrap();
    assert_eq!((pc2.vertex_count, pc2.frames.len()), (v_out, 12));
    let morph = read_glb_morph_frames(&r.one.join("unfold_small.glb")).unwrap();
    assert_eq!(morph.len(), 12);
    for k in 1..=12 {
        let frame =
            read_glb_positions(&r.one.join(format!("mesh/unfold_small.{k:04}.glb"))).unwrap();
        assert_eq!(frame.len(), v_out, "frame {k}");
        assert_eq!(
            report["frames"][k - 1]["checksum"].as_str().unwrap(),
            fnv(&frame)
        );
        let expect: Vec<[f32; 3]> = frame.iter().map(yup_to_blender).collect();
        assert_eq!(pc2.frames[k - 1], expect, "PC2 sample {}", k - 1);
        assert_eq!(morph[k - 1].positions.len(), v_out);
        assert!(
            max_deviation(&morph[k - 1].positions, &frame) < 1e-4,
            "morph frame {k}"
        );
    }

    // The index map: every input vertex first maps to itself, duplicates follow in order.
    let map = json(&r.one.join("unfold_small_index_map.json"));
    assert_eq!(map["vertices_in"], v_in);
    assert_eq!(map["vertices_out"], v_out);
    let entries = map["index_map"].as_array().unwrap();
    assert_eq!(entries.len(), v_in);
    for (v, e) in entries.iter().enumerate() {
        assert_eq!(e[0], v);
    }
    let dups = map["duplicates"].as_array().unwrap();
    assert_eq!(dups.len(), slit.duplicated_vertices());
    for (i, d) in dups.iter().enumerate() {
        assert_eq!(d[1], v_in + i);
    }
}

#[test]
fn issue_6_opening_0_is_the_straightened_tube_and_1_the_half_cylinder() {
    use tubemorph::unfold::unfold_positions;
    let p = unfold_prepared();
    let slit = p.slit.as_ref().unwrap();
    let line = tubemorph::curve::Target::Line()
        .load_files(Path::new("."))
        .unwrap();
    let straight = p.rig.deform(&line, &|_| 0.0, 1.0).unwrap();
    let with_duplicates: Vec<Point3<f64>> = slit
        .source_vertices()
        .iter()
        .map(|&v| straight.positions[v as usize])
        .collect();
    // Frame 6: straight, opening 0.
    let (params, f6) = p.deform_frame(6).unwrap();
    assert_eq!(params.opening, Some(0.0));
    assert_eq!(f6.positions, with_duplicates);
    assert_eq!(f6.positions, unfold_positions(slit, 0.0));
    // Frame 12: opening 1.
    let (params, f12) = p.deform_frame(12).unwrap();
    assert_eq!(params.opening, Some(1.0));
    assert_eq!(f12.positions, unfold_positions(slit, 1.0));
    // Frame 9: half open.
    assert_eq!(
        p.deform_frame(9).unwrap().1.positions,
        unfold_positions(slit, 0.5)
    );
    // Frame 1: the rest pose, duplicates on their originals.
    let (_, f1) = p.deform_frame(1).unwrap();
    let diag = p.mesh.diagonal();
    assert!(max_deviation(&f1.positions, p.output_rest()) < 1e-6 * diag);
    for (j, &v) in slit.source_vertices().iter().enumerate() {
        assert_eq!(f1.positions[j], f1.positions[v as usize]);
    }
    // The files hold the same, to f32 rounding.
    let r = unfold_renders();
    let scale = with_duplicates
        .iter()
        .map(|q| q.coords.amax())
        .fold(1.0, f64::max);
    for (k, expect) in [(6, &f6.positions), (12, &f12.positions)] {
        let file =
            read_glb_positions(&r.one.join(format!("mesh/unfold_small.{k:04}.glb"))).unwrap();
        assert!(max_deviation(&file, expect) < 1e-6 * scale, "frame {k}");
    }
    // Opened: the wall lies on the half-cylinder within its relief.
    let (c, radius) = slit.half_cylinder(1.0);
    let t = slit.axis_direction();
    let relief = slit.relief();
    let push = slit.radial_push();
    for (q, &v) in f12.positions.iter().zip(slit.source_vertices()) {
        let v = v as usize;
        if push[v] < 1.0 {
            continue;
        }
        let d = q - c;
        let off = ((d - t * d.dot(&t)).norm() - radius).abs();
        assert!(off <= relief[v].abs() + 1e-9 * radius, "vertex {v}: {off}");
    }
}

#[test]
fn issue_6_unfolding_shards_and_threads_write_the_same_bytes() {
    let r = unfold_renders();
    let files = |dir: &Path, k: usize| {
        vec![
            dir.join(format!("mesh/unfold_small.{k:04}.glb")),
            dir.join(format!("frames/unfold_small.{k:04}.exr")),
            dir.join(format!("frames/unfold_small.{k:04}.png")),
        ]
    };
    for k in 1..=12 {
        for ((a, b), c) in files(&r.one, k)
            .iter()
            .zip(files(&r.two, k))
            .zip(files(&r.shard, k))
        {
            assert_eq!(read(a), read(&b), "{}", b.display());
            if (5..=8).contains(&k) {
                assert_eq!(read(a), read(&c), "{}", c.display());
            } else {
                assert!(!c.exists(), "{} written by the 5..8 shard", c.display());
            }
        }
    }
    for f in [
        "unfold_small.glb",
        "unfold_small.pc2",
        "unfold_small_rest.glb",
        "unfold_small_contact.png",
    ] {
        assert_eq!(read(&r.one.join(f)), read(&r.two.join(f)), "{f}");
        assert!(!r.shard.join(f).exists(), "{f} in the shard");
    }
    // Every render writes the index map (a shard's frame files need it too).
    let map = "unfold_small_index_map.json";
    assert_eq!(read(&r.one.join(map)), read(&r.shard.join(map)));
    assert_eq!(read(&r.one.join(map)), read(&r.two.join(map)));
    let shard = json(&r.shard.join("report.0005-0008.json"));
    assert_eq!(
        shard["output_vertices"],
        json(&r.one.join("report.json"))["output_vertices"]
    );
    // The opened frames are rendered (the Unfold view frames them).
    for k in [1, 12] {
        let img = image::open(r.one.join(format!("frames/unfold_small.{k:04}.png")))
            .unwrap()
            .to_rgba8();
        let bg = *img.get_pixel(0, 0);
        let covered = img.pixels().filter(|p| **p != bg).count();
        assert!(
            covered * 50 > (img.width() * img.height()) as usize,
            "frame {k}"
        );
    }
}

#[test]
fn issue_6_unfolding_needs_a_straight_tube_where_it_opens() {
    let base = "Scene(\n    mesh: Colon(rings: 60),\n    frames: 10,\n";
    // (rest of the scene, line, column, part of the message)
    let cases = [
        (
            "    target: Helix(radius: 5.0, pitch: 4.0),\n    unfold: (opening: 1.0),\n)",
            4,
            5,
            "frame 1: unfold opens the tube there (opening 1), so it must be straight: the target must be Line()",
        ),
        (
            "    target: Morph(from: Source, to: Line(), amount: Keys([(1, 0.0), (8, 1.0)])),\n    unfold: (opening: Keys([(6, 0.0), (10, 1.0)])),\n)",
            4,
            5,
            "frame 7: unfold opens the tube there (opening 0.25), so it must be straight: the Morph amount is",
        ),
        (
            "    target: Morph(from: Source, to: Arc(radius: 9.0), amount: 1.0),\n    unfold: (opening: 0.5),\n)",
            4,
            5,
            "neither end of the Morph is Line()",
        ),
        (
            "    target: Line(),\n    twist: Keys([(1, 0.0), (5, 90.0)]),\n    unfold: (opening: Keys([(5, 0.0), (10, 1.0)])),\n)",
            5,
            5,
            "frame 6: unfold opens the tube there (opening 0.2), so it must be straight: twist is 90°",
        ),
        (
            "    target: Line(),\n    unfold: (opening: 1.0),\n    stretch: 1.2,\n)",
            6,
            5,
            "stretch is 1.2, not 1",
        ),
        (
            "    target: Line(),\n    camera: Auto(view: Unfold),\n)",
            5,
            24,
            "view: Unfold looks into the opened tube",
        ),
        (
            "    target: Line(),\n    unfold: (opening: Keys([(1, 0.0), (10, 1.5)])),\n)",
            5,
            49,
            "expected a value in [0, 1], got 1.5",
        ),
        (
            "    target: Line(),\n    unfold: (opening: 1.0, slit: Widest),\n)",
            5,
            34,
            "Widest",
        ),
        (
            "    target: Line(),\n    unfold: (opening: 1.0, angle: 3.0),\n)",
            5,
            28,
            "Unexpected field named `angle`",
        ),
        (
            "    target: Line(),\n    unfold: (slit: Degrees(30.0)),\n)",
            5,
            33,
            "missing field named `opening`",
        ),
    ];
    for (rest, line, column, part) in cases {
        let text = format!("{base}{rest}");
        let err = Scene::parse(&text, Path::new("u.ron")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.starts_with(&format!("u.ron:{line}:{column}: ")),
            "{text}\n→ {msg}"
        );
        assert!(msg.contains(part), "{text}\n→ {msg}");
    }
    // Straight where it opens: Line(); a Morph that has arrived; from: Line() at amount 0.
    for rest in [
        "    target: Line(),\n    unfold: (opening: 1.0, slit: Degrees(-30.0)),\n)",
        "    target: Morph(from: Source, to: Line(), amount: Keys([(1, 0.0), (5, 1.0)])),\n    unfold: (opening: Keys([(5, 0.0), (10, 1.0)])),\n)",
        "    target: Morph(from: Line(), to: Source, amount: Keys([(5, 0.0), (10, 1.0)])),\n    unfold: (opening: Keys([(1, 1.0), (5, 0.0)])),\n    twist: Keys([(5, 0.0), (10, 90.0)]),\n)",
    ] {
        let text = format!("{base}{rest}");
        let s = Scene::parse(&text, Path::new("u.ron")).unwrap_or_else(|e| panic!("{text}\n→ {e}"));
        assert!(s.unfold.is_some());
    }
    // The name of a scene or a comment may say "unfold" without confusing the error's position.
    let text = "// unfold: this comment\nScene(\n    name: \"unfold\",\n    mesh: Colon(rings: 60),\n    frames: 2,\n    target: Sine(amplitude: 1.0, wavelength: 9.0),\n    unfold: (opening: 1.0),\n)";
    let msg = Scene::parse(text, Path::new("u.ron"))
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("u.ron:6:5: "), "{msg}");
}

/// Issue 6: `Geodesic` and `Path` targets in scenes, with keyframed t.
#[test]
fn issue_6_geodesic_path_targets_in_scenes() {
    use tubemorph::curve::Target;
    use tubemorph::scene::Scene;
    let text = r#"Scene(
        mesh: Cuboid(rings: 40),
        frames: 21,
        target: Path(through: [Source, Line(), Arc(radius: 30.0)], t: Keys([(1, 0.0), (21, 2.0)], Linear), method: Bishop),
    )"#;
    let scene = Scene::parse(text, std::path::Path::new("path.ron")).unwrap();
    let geodesic = |k: usize| match scene.frame(k).target {
        Target::Geodesic { from, to, t, .. } => (*from, *to, t),
        other => panic!("frame {k}: {other:?}"),
    };
    let (from, to, t) = geodesic(1);
    assert_eq!((from, to, t), (Target::Source, Target::Line(), 0.0));
    let (from, to, t) = geodesic(6);
    assert_eq!((from, to), (Target::Source, Target::Line()));
    assert!((t - 0.5).abs() < 1e-12);
    let (from, to, t) = geodesic(16);
    assert_eq!((from, to), (Target::Line(), Target::Arc { radius: 30.0 }));
    assert!((t - 0.5).abs() < 1e-12);
    let (_, to, t) = geodesic(21);
    assert_eq!((to, t), (Target::Arc { radius: 30.0 }, 1.0));

    let single = r#"Scene(mesh: Cuboid(rings: 40), frames: 5, target: Geodesic(from: Source, to: Line(), t: Keys([(1, 0.0), (5, 1.0)], Linear)))"#;
    let scene = Scene::parse(single, std::path::Path::new("g.ron")).unwrap();
    assert!(matches!(scene.frame(3).target, Target::Geodesic { t, .. } if (t - 0.5).abs() < 1e-12));

    for (bad, needle) in [
        (
            r#"Scene(mesh: Cuboid(), frames: 5, target: Path(through: [Line(), Source], t: 1.5))"#,
            "[0, 1]",
        ),
        (
            r#"Scene(mesh: Cuboid(), frames: 5, target: Path(through: [Line()], t: 0.0))"#,
            "at least 2",
        ),
        (
            r#"Scene(mesh: Cuboid(), frames: 5, target: Geodesic(from: Line(), to: Source, t: 2.0))"#,
            "[0, 1]",
        ),
    ] {
        let e = Scene::parse(bad, std::path::Path::new("bad.ron"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("bad.ron:1:") && e.contains(needle), "{e}");
    }
}

/// Every EXR compression holds the same pixels (lossless), the scene names
/// it in `outputs`, and a misspelt one is an error at its place.
#[test]
fn exr_compression_is_a_lossless_scene_setting() {
    let dir = tempfile::tempdir().unwrap();
    let scene = |compression: &str| {
        format!(
            "Scene(name: \"c\", mesh: Snake(length: 8.0, radius: 0.5, around: 12, rings: 60, seed: 1), \
             frames: 1, target: Arc(radius: 6.0), image: (width: 96, height: 54, samples: 1), \
             outputs: (exr_compression: {compression}, png_compression: Best, frame_meshes: false, \
             morph: false, pc2: false, contact_sheet: false))"
        )
    };
    let mut pixels = Vec::new();
    let mut sizes = Vec::new();
    for c in ["None", "Rle", "Zips", "Zip", "Piz"] {
        let file = dir.path().join(format!("{c}.ron"));
        std::fs::write(&file, scene(c)).unwrap();
        let out = dir.path().join(c);
        let o = tubemorph(
            &[
                "render",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ],
            dir.path(),
            &[],
        );
        assert!(o.status.success(), "{c}: {}", stderr(&o));
        let exr = out.join("frames").join("c.0001.exr");
        sizes.push(std::fs::metadata(&exr).unwrap().len());
        let image = exr::prelude::read_all_flat_layers_from_file(&exr).unwrap();
        let channels: Vec<(String, Vec<f32>)> = image.layer_data[0]
            .channel_data
            .list
            .iter()
            .map(|ch| {
                (
                    ch.name.to_string(),
                    ch.sample_data.values_as_f32().collect(),
                )
            })
            .collect();
        pixels.push(channels);
    }
    assert!(
        pixels.windows(2).all(|w| w[0] == w[1]),
        "the codecs decode alike"
    );
    assert!(sizes[1] < sizes[0] && sizes[3] < sizes[1], "{sizes:?}");
    let file = dir.path().join("typo.ron");
    std::fs::write(&file, scene("Zipp")).unwrap();
    let o = tubemorph(
        &[
            "render",
            file.to_str().unwrap(),
            "--out",
            dir.path().join("t").to_str().unwrap(),
        ],
        dir.path(),
        &[],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("typo.ron:1:"), "{}", stderr(&o));
}
