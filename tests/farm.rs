//! Issue 12: a render in shards (`render --shard K/N`) plus `tubemorph
//! merge` is the full render, file for file and byte for byte (`report.json`
//! apart from its timings, and `timings.html`); missing shards are named;
//! the rig cache is used, rebuilt or refused as it should be.
//!
//! Run with `cargo test --release --test farm`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scenes_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenes")
}

fn tubemorph(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tubemorph"));
    c.args(args);
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(k);
    }
    c.envs(envs.iter().copied());
    let o = c.output().expect("the tubemorph binary runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    o
}

fn ok(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The report without `timings_ms`, at every level.
fn without_timings(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| k.as_str() != "timings_ms")
                .map(|(k, v)| (k.clone(), without_timings(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_timings).collect()),
        other => other.clone(),
    }
}

/// Every file under `dir` (relative paths), but the farm's own under `shards/`.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.retain(|p| !p.starts_with("shards"));
    out.sort();
    out
}

/// `farm` holds exactly `full`'s files, with the same bytes.
fn assert_same_render(full: &Path, farm: &Path) {
    let (a, b) = (files(full), files(farm));
    assert_eq!(a, b, "the same files");
    assert!(a.len() > 5, "{a:?}");
    for rel in &a {
        let (x, y) = (
            std::fs::read(full.join(rel)).unwrap(),
            std::fs::read(farm.join(rel)).unwrap(),
        );
        match rel.to_str().unwrap() {
            "report.json" => {
                let (x, y): (Value, Value) = (
                    serde_json::from_slice(&x).unwrap(),
                    serde_json::from_slice(&y).unwrap(),
                );
                assert_eq!(without_timings(&x), without_timings(&y), "report.json");
            }
            "timings.html" => {}
            other => assert!(x == y, "{other} differs"),
        }
    }
}

/// Render `scene` in one process into `dir/full` and in `n` shards (with
/// `extra` arguments) into `dir/farm`, merge, and return both folders.
fn full_and_farm(dir: &Path, scene: &Path, n: usize, extra: &[&str]) -> (PathBuf, PathBuf) {
    let stem = scene.file_stem().unwrap().to_str().unwrap();
    let (full, sharded) = (
        dir.join(format!("{stem}_full")),
        dir.join(format!("{stem}_farm")),
    );
    ok(&tubemorph(
        &["render", s(scene), "--out", s(&full), "--quiet"],
        &[],
    ));
    ok(&farm(scene, &sharded, n, extra));
    (full, sharded)
}

/// Render `scene` in `n` shards into `out` (with `extra` arguments), then merge.
fn farm(scene: &Path, out: &Path, n: usize, extra: &[&str]) -> Output {
    for k in 1..=n {
        let shard = format!("{k}/{n}");
        let mut args = vec![
            "render",
            s(scene),
            "--out",
            s(out),
            "--shard",
            &shard,
            "--quiet",
        ];
        args.extend(extra);
        let o = tubemorph(&args, &[]);
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "shard {shard}: {}",
            stderr(&o)
        );
        assert!(out
            .join(format!("shards/shard-{k:04}-of-{n:04}.json"))
            .is_file());
        assert!(
            !out.join("report.json").exists(),
            "a shard writes no report.json"
        );
    }
    tubemorph(&["merge", s(out), "--quiet"], &[])
}

#[test]
fn three_shards_merged_are_the_full_render_byte_for_byte_and_merging_twice_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("farm.ron");
    let rig = dir.path().join("rig.bin");
    let (full, sharded) = full_and_farm(dir.path(), &scene, 3, &["--rig-cache", s(&rig)]);
    for f in [
        "farm.glb",
        "farm.pc2",
        "farm_rest.glb",
        "farm.usda",
        "farm_contact.png",
        "report.html",
        "centerlines.json",
    ] {
        assert!(sharded.join(f).is_file(), "{f}");
    }
    assert_same_render(&full, &sharded);
    let report: Value =
        serde_json::from_slice(&std::fs::read(sharded.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        report["timings_ms"]["shards"].as_array().map(Vec::len),
        Some(3)
    );
    let before: Vec<Vec<u8>> = files(&sharded)
        .iter()
        .filter(|p| !p.starts_with("report.json") && !p.starts_with("timings.html"))
        .map(|p| std::fs::read(sharded.join(p)).unwrap())
        .collect();
    ok(&tubemorph(&["merge", s(&sharded), "--quiet"], &[]));
    let after: Vec<Vec<u8>> = files(&sharded)
        .iter()
        .filter(|p| !p.starts_with("report.json") && !p.starts_with("timings.html"))
        .map(|p| std::fs::read(sharded.join(p)).unwrap())
        .collect();
    assert!(before == after, "merging twice gives the same bytes");
}

#[test]
fn without_frame_meshes_and_for_an_unfolding_scene_the_merge_is_the_full_render_too() {
    let dir = tempfile::tempdir().unwrap();
    // No frame GLBs: the shards keep their positions for merge.
    let text = std::fs::read_to_string(scenes_dir().join("farm.ron"))
        .unwrap()
        .replace(
            "outputs: (usd: true, shape_space: true)",
            "outputs: (usd: true, frame_meshes: false)",
        );
    assert!(text.contains("frame_meshes: false"));
    let scene = dir.path().join("nomesh.ron");
    std::fs::write(&scene, text).unwrap();
    let (full, sharded) = full_and_farm(dir.path(), &scene, 4, &[]);
    assert!(!sharded.join("mesh").exists());
    assert!(sharded
        .join("shards/shard-0002-of-0004.positions")
        .is_file());
    assert_same_render(&full, &sharded);

    // Unfolding: merge re-cuts the slit, from the shards' rig cache.
    let scene = scenes_dir().join("unfold_small.ron");
    let rig = dir.path().join("urig.bin");
    let (full, sharded) = full_and_farm(dir.path(), &scene, 2, &["--rig-cache", s(&rig)]);
    assert_same_render(&full, &sharded);
}

#[test]
fn refused_frames_are_refused_by_merge_as_by_a_full_render() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("fold.ron");
    let (full, sharded) = (dir.path().join("full"), dir.path().join("farm"));
    let o = tubemorph(&["render", s(&scene), "--out", s(&full), "--quiet"], &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let o = farm(&scene, &sharded, 2, &[]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("frames 3-4"), "{}", stderr(&o));
    assert_same_render(&full, &sharded);
}

#[test]
fn missing_foreign_and_changed_shards_are_one_line_naming_them() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("farm.ron");
    let out = dir.path().join("farm");
    // No shard at all.
    std::fs::create_dir_all(&out).unwrap();
    let o = tubemorph(&["merge", s(&out)], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no shard records"), "{}", stderr(&o));
    // Shard 2 of 3 only: shards 1 and 3 missing, frames 1–4 and 8–10.
    ok(&tubemorph(
        &[
            "render",
            s(&scene),
            "--out",
            s(&out),
            "--shard",
            "2/3",
            "--quiet",
        ],
        &[],
    ));
    let o = tubemorph(&["merge", s(&out)], &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("1/3, 3/3") && err.contains("frames 1-4, 8-10"),
        "{err}"
    );
    assert!(!out.join("report.json").exists() && !out.join("farm.glb").exists());
    // The scheduler's environment: a Slurm array task and an Indexed Job's index.
    ok(&tubemorph(
        &[
            "render",
            s(&scene),
            "--out",
            s(&out),
            "--shard",
            "env",
            "--quiet",
        ],
        &[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ],
    ));
    ok(&tubemorph(
        &[
            "render",
            s(&scene),
            "--out",
            s(&out),
            "--shard",
            "env",
            "--shards",
            "3",
            "--quiet",
        ],
        &[("JOB_COMPLETION_INDEX", "0")],
    ));
    ok(&tubemorph(&["merge", s(&out), "--quiet"], &[]));
    assert!(out.join("farm.glb").is_file());
    // A frame changed after its shard was rendered.
    let frame = out.join("mesh/farm.0006.glb");
    let mut bytes = std::fs::read(&frame).unwrap();
    // The first bytes of the binary chunk: the first vertex's x.
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let at = 20 + json_len + 8 + 2;
    bytes[at] ^= 1;
    std::fs::write(&frame, bytes).unwrap();
    let o = tubemorph(&["merge", s(&out)], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("frame 6"), "{}", stderr(&o));
    // A record of another tubemorph.
    let record = out.join("shards/shard-0001-of-0003.json");
    let text = std::fs::read_to_string(&record).unwrap();
    let version = format!("\"tubemorph\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(text.contains(&version));
    std::fs::write(&record, text.replace(&version, "\"tubemorph\": \"0.0.1\"")).unwrap();
    let o = tubemorph(&["merge", s(&out)], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("0.0.1"), "{}", stderr(&o));
    // Arguments that do not go together, shards that do not fit.
    for args in [
        vec!["--shard", "1/3", "--frames", "1..2"],
        vec!["--shard", "4/3"],
        vec!["--shard", "1/11"],
        vec!["--shard", "env"],
        vec!["--shard", "1/2", "--shards", "2"],
    ] {
        let mut a = vec!["render", s(&scene), "--out", s(&out)];
        a.extend(args.iter().copied());
        let o = tubemorph(&a, &[]);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert_eq!(stderr(&o).lines().count(), 1, "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn the_rig_cache_is_used_when_it_matches_rebuilt_when_stale_and_never_replaces_a_foreign_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scenes_dir().join("farm.ron");
    let cache = dir.path().join("rig.bin");
    let render = |out: &str| {
        let out = dir.path().join(out);
        let o = tubemorph(
            &[
                "render",
                s(&scene),
                "--out",
                s(&out),
                "--no-images",
                "--rig-cache",
                s(&cache),
            ],
            &[],
        );
        ok(&o);
        let r: Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        (out, r, stderr(&o))
    };
    let (a, ra, _) = render("a");
    assert_eq!(ra["timings_ms"]["rig_cache"]["used"], false);
    let (b, rb, _) = render("b");
    assert_eq!(rb["timings_ms"]["rig_cache"]["used"], true);
    assert_same_render(&a, &b);
    // `tubemorph rig` checks and keeps a matching cache.
    ok(&tubemorph(
        &["rig", s(&scene), "--out", s(&cache), "--quiet"],
        &[],
    ));
    // A damaged cache: rebuilt, with a one-line note.
    let mut bytes = std::fs::read(&cache).unwrap();
    let at = bytes.len() / 2;
    bytes[at] ^= 0x10;
    std::fs::write(&cache, &bytes).unwrap();
    let (c, rc, err) = render("c");
    assert_eq!(rc["timings_ms"]["rig_cache"]["used"], false);
    assert!(
        err.contains("damaged rig cache") && err.contains("rebuilding"),
        "{err}"
    );
    assert_same_render(&a, &c);
    // Another mesh's cache: stale, rebuilt.
    let other = scenes_dir().join("usd_snake.ron");
    ok(&tubemorph(
        &["rig", s(&other), "--out", s(&cache), "--quiet"],
        &[],
    ));
    let (_, rd, err) = render("d");
    assert_eq!(rd["timings_ms"]["rig_cache"]["used"], false);
    assert!(err.contains("another mesh or other rig settings"), "{err}");
    // A file that is not a cache is never replaced; nor is an input.
    let foreign = dir.path().join("notes.txt");
    std::fs::write(&foreign, "my notes\n").unwrap();
    for target in [&foreign, &scene] {
        let before = std::fs::read(target).unwrap();
        let o = tubemorph(
            &[
                "render",
                s(&scene),
                "--out",
                s(&dir.path().join("e")),
                "--rig-cache",
                s(target),
            ],
            &[],
        );
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
        assert_eq!(std::fs::read(target).unwrap(), before);
    }
}
