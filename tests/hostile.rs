//! Hostile inputs (issue 11), run on the real binary under a 4 GiB address
//! space limit (`ulimit -v`) with a timeout per case: files that try to
//! read outside their folder, outputs that would destroy inputs, inputs
//! that used to panic, hang or allocate without bound, unclear exits, and
//! what a killed or failed render leaves behind. Every refusal must be
//! exit 1 with one line on stderr, fast.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_tubemorph");
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
/// The address space limit every case runs under, in KiB.
const ULIMIT_KB: u64 = 4 << 20;

/// What a run gave.
struct Run {
    code: Option<i32>,
    stderr: String,
    secs: f64,
}

/// Run `tubemorph args…` in `dir` under the memory limit; kill it and fail
/// the test if it takes more than `limit` seconds.
fn run_for(dir: &Path, args: &[&str], limit: f64) -> Run {
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {ULIMIT_KB}; exec \"$0\" \"$@\""))
        .arg(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run tubemorph");
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed().as_secs_f64() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("tubemorph {args:?} hung (killed after {limit} s)");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = String::from_utf8_lossy(&reader.join().unwrap()).into_owned();
    Run {
        code: status.code(),
        stderr,
        secs: t.elapsed().as_secs_f64(),
    }
}

fn run(dir: &Path, args: &[&str]) -> Run {
    run_for(dir, args, 20.0)
}

/// The contract for a refusal: exit 1, one printable line mentioning every
/// `needle`, no panic, and quick.
#[track_caller]
fn refused(r: &Run, needles: &[&str]) {
    assert_eq!(r.code, Some(1), "exit {:?}: {}", r.code, r.stderr);
    let lines: Vec<&str> = r.stderr.trim_end().lines().collect();
    assert_eq!(lines.len(), 1, "not one line: {:?}", r.stderr);
    assert!(lines[0].starts_with("tubemorph: "), "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    assert!(
        !r.stderr.chars().any(|c| c.is_control() && c != '\n'),
        "raw control characters: {:?}",
        r.stderr
    );
    for n in needles {
        assert!(r.stderr.contains(n), "no `{n}` in: {}", r.stderr);
    }
    assert!(r.secs < 10.0, "took {:.1} s: {}", r.secs, r.stderr);
}

fn temp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// A small real tube (570 vertices) copied into `dir` as `trunk.stl`.
fn trunk(dir: &Path) -> PathBuf {
    let p = dir.join("trunk.stl");
    std::fs::copy(Path::new(DATA).join("meshes/trunk_tapered.stl"), &p).unwrap();
    p
}

/// The bytes of a file that must not leak, outside the folders under test.
const SECRET: &str = "root:x:0:0:TUBEMORPH-SECRET:/root:/bin/sh";

/// `root/secret.txt` (outside) and `root/job/` (where the inputs live).
fn job() -> (tempfile::TempDir, PathBuf) {
    let root = temp();
    std::fs::write(root.path().join("secret.txt"), SECRET.repeat(8)).unwrap();
    let job = root.path().join("job");
    std::fs::create_dir(&job).unwrap();
    (root, job)
}

/// A one-triangle-fan tube as glTF JSON whose buffer has `uri`; the real
/// data is `tube.bin` beside it (positions f32, then u32 indices).
fn gltf_with_uri(dir: &Path, name: &str, uri: &str) -> PathBuf {
    let tube = tubemorph::mesh::procedural::straight_tube(0.5, 6.0, 16, 30, true);
    let mut bin = Vec::new();
    for p in tube.positions() {
        for c in [p.x, p.y, p.z] {
            bin.extend_from_slice(&(c as f32).to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for t in tube.triangles() {
        for i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    std::fs::write(dir.join("tube.bin"), &bin).unwrap();
    let (lo, hi) = tube.bounding_box().unwrap();
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"uri": uri, "byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteLength": pos_len},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": bin.len() - pos_len}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": tube.positions().len(),
             "type": "VEC3", "min": [lo.x, lo.y, lo.z], "max": [hi.x, hi.y, hi.z]},
            {"bufferView": 1, "componentType": 5125, "count": tube.triangles().len() * 3,
             "type": "SCALAR"}
        ]
    });
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_vec(&json).unwrap()).unwrap();
    p
}

fn assert_no_secret_anywhere(dir: &Path) {
    for e in walk(dir) {
        let bytes = std::fs::read(&e).unwrap_or_default();
        assert!(
            !bytes.windows(16).any(|w| w == &SECRET.as_bytes()[..16]),
            "{} holds the secret",
            e.display()
        );
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        let t = std::fs::symlink_metadata(&p).unwrap().file_type();
        if t.is_dir() {
            out.extend(walk(&p));
        } else if t.is_file() {
            out.push(p);
        }
    }
    out
}

// ------------------------------------------------------------------ reads

#[test]
fn gltf_uris_cannot_leave_the_folder() {
    let (root, job) = job();
    let secret = root.path().join("secret.txt");
    std::os::unix::fs::symlink(&secret, job.join("link.bin")).unwrap();
    let cases = [
        (
            "abs.gltf",
            secret.to_str().unwrap().to_string(),
            "absolute path",
        ),
        ("dotdot.gltf", "../secret.txt".into(), "`..`"),
        ("pct.gltf", "%2e%2e/secret.txt".into(), "`..`"),
        (
            "file.gltf",
            format!("file://{}", secret.display()),
            "file: URIs",
        ),
        ("link.gltf", "link.bin".into(), "symbolic link"),
        ("zero.gltf", "/dev/zero".into(), "absolute path"),
        ("badpct.gltf", "%FF%FE.bin".into(), "badpct.gltf"),
        ("halfpct.gltf", "tube%2.bin".into(), "not a valid URI"),
    ];
    for (name, uri, why) in &cases {
        gltf_with_uri(&job, name, uri);
        for args in [
            vec!["deform", name, "--target", "Line()", "--out", "out.obj"],
            vec!["skeleton", name, "--out", "out.glb"],
            vec![
                "render-mesh",
                name,
                "--out",
                "out.png",
                "--width",
                "64",
                "--height",
                "64",
            ],
        ] {
            let r = run(&job, &args);
            refused(&r, &[name, why]);
        }
    }
    assert!(!job.join("out.obj").exists() && !job.join("out.glb").exists());
    assert_no_secret_anywhere(&job);
    // The same file with a relative URI inside its folder loads, and
    // --allow-path opens another folder explicitly.
    gltf_with_uri(&job, "ok.gltf", "tube.bin");
    let r = run(
        &job,
        &["deform", "ok.gltf", "--target", "Line()", "--out", "ok.obj"],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    std::fs::copy(job.join("tube.bin"), root.path().join("shared.bin")).unwrap();
    gltf_with_uri(&job, "shared.gltf", "../shared.bin");
    let r = run(
        &job,
        &[
            "deform",
            "shared.gltf",
            "--target",
            "Line()",
            "--out",
            "s.obj",
        ],
    );
    refused(&r, &["--allow-path"]);
    let allow = root.path().to_str().unwrap();
    let r = run(
        &job,
        &[
            "deform",
            "shared.gltf",
            "--target",
            "Line()",
            "--out",
            "s.obj",
            "--allow-path",
            allow,
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}

#[test]
fn scene_files_stay_in_the_scene_folder() {
    let (root, job) = job();
    let secret = root.path().join("secret.txt");
    std::fs::copy(
        Path::new(DATA).join("meshes/trunk_tapered.stl"),
        root.path().join("t.stl"),
    )
    .unwrap();
    std::os::unix::fs::symlink(root.path().join("t.stl"), job.join("link.stl")).unwrap();
    std::fs::write(root.path().join("c.txt"), "0 0 0\n1 0 0\n2 0 0\n").unwrap();
    let s = secret.display();
    let scenes = [
        format!("Scene(mesh: File(\"{s}\"), frames: 2, target: Line())"),
        "Scene(mesh: File(\"../t.stl\"), frames: 2, target: Line())".into(),
        "Scene(mesh: File(\"link.stl\"), frames: 2, target: Line())".into(),
        format!("Scene(mesh: Cuboid(rings: 30), frames: 2, target: Polyline(file: \"{s}\"))"),
        "Scene(mesh: Cuboid(rings: 30), frames: 2, target: Polyline(file: \"../c.txt\"))".into(),
        "Scene(mesh: Cuboid(rings: 30), skeleton: (centerline: \"../c.txt\"), frames: 2, target: Line())".into(),
        "Scene(mesh: Cuboid(rings: 30), frames: 2, target: Morph(from: Line(), to: Polyline(file: \"../secret.txt\"), amount: 0.5))".into(),
    ];
    for (i, text) in scenes.iter().enumerate() {
        let name = format!("s{i}.ron");
        std::fs::write(job.join(&name), text).unwrap();
        let r = run(
            &job,
            &["render", &name, "--out", "out", "--no-images", "--quiet"],
        );
        refused(&r, &[&format!("{name}:1:"), "--allow-path"]);
        assert!(!r.stderr.contains("TUBEMORPH-SECRET"), "{}", r.stderr);
    }
    // Allowed explicitly, the outside mesh and curve are fine.
    let allow = root.path().to_str().unwrap();
    let r = run(
        &job,
        &[
            "render",
            "s1.ron",
            "--out",
            "out1",
            "--no-images",
            "--quiet",
            "--allow-path",
            allow,
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert_no_secret_anywhere(&job);
}

#[test]
fn command_line_targets_and_check_folders_are_sandboxed_too() {
    let (root, job) = job();
    trunk(&job);
    let s = root.path().join("secret.txt");
    let target = format!("Polyline(file: \"{}\")", s.display());
    let r = run(
        &job,
        &["deform", "trunk.stl", "--target", &target, "--out", "o.obj"],
    );
    refused(&r, &["absolute path", "--allow-path"]);
    // check: a golden frame GLB that names a file outside, and one that is a link out.
    for d in ["g/mesh", "a/mesh"] {
        std::fs::create_dir_all(job.join(d)).unwrap();
    }
    gltf_with_uri(&job.join("g/mesh"), "x.0001.glb", "../../../secret.txt");
    std::os::unix::fs::symlink(&s, job.join("a/mesh/x.0001.glb")).unwrap();
    let r = run(&job, &["check", "a", "--against", "g"]);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(!r.stderr.contains("TUBEMORPH-SECRET"), "{}", r.stderr);
    std::fs::remove_file(job.join("g/mesh/x.0001.glb")).unwrap();
    std::fs::copy(job.join("g/mesh/tube.bin"), job.join("g/mesh/x.0001.glb")).unwrap();
    gltf_with_uri(&job.join("g/mesh"), "x.0001.glb", "%FF%FE.bin");
    let r = run(&job, &["check", "a", "--against", "g"]);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
}

#[test]
fn messages_quote_no_file_contents_and_no_control_bytes() {
    let (root, job) = job();
    trunk(&job);
    // A polyline / centerline that is some other file: the line number, not its text.
    let s = root.path().join("secret.txt");
    let r = run(
        &job,
        &[
            "skeleton",
            "trunk.stl",
            "--out",
            "o.glb",
            "--centerline",
            s.to_str().unwrap(),
        ],
    );
    refused(&r, &["secret.txt:1:"]);
    assert!(!r.stderr.contains("root:x"), "{}", r.stderr);
    // Escape and bell bytes in a mesh file are escaped in the message.
    std::fs::write(job.join("esc.obj"), b"v 0 0 0\nv 1 \x1b[2J\x07 0\n").unwrap();
    let r = run(&job, &["skeleton", "esc.obj", "--out", "o.glb"]);
    refused(&r, &["esc.obj", "line 2", "\\u{1b}"]);
    std::fs::write(
        job.join("esc.off"),
        b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 \x07\x1b]0;x\x07\n",
    )
    .unwrap();
    let r = run(&job, &["skeleton", "esc.off", "--out", "o.glb"]);
    refused(&r, &["esc.off"]);
    // A file name with control characters.
    let name = "bad\u{1b}[31mname.obj";
    std::fs::write(job.join(name), b"v 0 0 0\n").unwrap();
    let r = run(&job, &["skeleton", name, "--out", "o.glb"]);
    refused(&r, &["bad\\u{1b}[31mname.obj"]);
}

// ------------------------------------------------------------ clobbering

#[test]
fn outputs_never_replace_inputs_or_each_other() {
    let dir = temp();
    let d = dir.path();
    trunk(d);
    std::fs::copy(d.join("trunk.stl"), d.join("trunk_copy.stl")).unwrap();
    std::fs::hard_link(d.join("trunk.stl"), d.join("hard.stl")).unwrap();
    let before = std::fs::read(d.join("trunk.stl")).unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "trunk.stl",
            ],
            "input",
        ),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "./sub/../trunk.stl",
            ],
            "input",
        ),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "hard.stl",
            ],
            "input",
        ),
        (vec!["skeleton", "trunk.stl", "--out", "trunk.stl"], "input"),
        (vec!["unfold", "trunk.stl", "--out", "trunk.stl"], "input"),
        (
            vec!["render-mesh", "trunk.stl", "--out", "trunk.stl"],
            "trunk.stl",
        ),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "o.obj",
                "--report",
                "trunk.stl",
            ],
            "input",
        ),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "o.obj",
                "--report",
                "o.obj",
            ],
            "same file",
        ),
        (
            vec![
                "unfold",
                "trunk.stl",
                "--out",
                "o.obj",
                "--index-map",
                "./o.obj",
            ],
            "same file",
        ),
        (
            vec![
                "skeleton",
                "trunk.stl",
                "--out",
                "o.glb",
                "--centerline",
                "c.txt",
                "--report",
                "c.txt",
            ],
            "input",
        ),
    ];
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("c.txt"), "0 0 0\n1 0 0\n").unwrap();
    for (args, needle) in &cases {
        let r = run(d, args);
        refused(&r, &[needle]);
    }
    assert_eq!(std::fs::read(d.join("trunk.stl")).unwrap(), before);
    assert!(!d.join("o.obj").exists() && !d.join("o.glb").exists());
    assert!(std::fs::read_to_string(d.join("c.txt"))
        .unwrap()
        .starts_with("0 0 0"));
}

#[test]
fn only_regular_files_are_replaced_and_keep_their_mode() {
    use std::os::unix::fs::PermissionsExt;
    let dir = temp();
    let d = dir.path();
    trunk(d);
    std::fs::write(d.join("keep.txt"), "keep").unwrap();
    std::os::unix::fs::symlink(d.join("keep.txt"), d.join("link.obj")).unwrap();
    let fifo = std::ffi::CString::new(d.join("pipe.obj").to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    std::fs::create_dir(d.join("folder.obj")).unwrap();
    for (out, what) in [
        ("link.obj", "symbolic link"),
        ("/dev/null", "character device"),
        ("pipe.obj", "FIFO"),
        ("folder.obj", "folder"),
    ] {
        let r = run(
            d,
            &["deform", "trunk.stl", "--target", "Line()", "--out", out],
        );
        refused(&r, &[what]);
    }
    assert!(std::fs::symlink_metadata(d.join("link.obj"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_to_string(d.join("keep.txt")).unwrap(), "keep");
    // A private output stays private when replaced.
    std::fs::write(d.join("private.obj"), "old").unwrap();
    std::fs::set_permissions(
        d.join("private.obj"),
        std::fs::Permissions::from_mode(0o600),
    )
    .unwrap();
    let r = run(
        d,
        &[
            "deform",
            "trunk.stl",
            "--target",
            "Line()",
            "--out",
            "private.obj",
        ],
    );
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let mode = std::fs::metadata(d.join("private.obj"))
        .unwrap()
        .permissions()
        .mode();
    assert_eq!(mode & 0o777, 0o600);
    assert!(std::fs::read_to_string(d.join("private.obj"))
        .unwrap()
        .starts_with("# written"));
}

#[test]
fn a_render_does_not_overwrite_its_own_inputs() {
    let dir = temp();
    let d = dir.path();
    std::fs::create_dir(d.join("out")).unwrap();
    // The scene's mesh sits where the render would write its morph GLB.
    gltf_with_uri(&d.join("out"), "tube.glb", "tube.bin");
    std::fs::write(
        d.join("out/tube.ron"),
        "Scene(name: \"tube\", mesh: File(\"tube.glb\"), frames: 2, target: Line(), outputs: (images: false))",
    )
    .unwrap();
    let before = std::fs::read(d.join("out/tube.glb")).unwrap();
    let r = run(d, &["render", "out/tube.ron", "--out", "out", "--quiet"]);
    refused(&r, &["tube.glb", "input"]);
    assert_eq!(std::fs::read(d.join("out/tube.glb")).unwrap(), before);
}

// ------------------------------------------------- panics, hangs, bombs

#[test]
fn non_regular_and_endless_inputs_are_refused_at_once() {
    let dir = temp();
    let d = dir.path();
    trunk(d);
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.obj")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", d.join("zero.txt")).unwrap();
    let fifo = std::ffi::CString::new(d.join("fifo.obj").to_str().unwrap()).unwrap();
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    let r = run(d, &["skeleton", "zero.obj", "--out", "o.glb"]);
    refused(&r, &["zero.obj", "character device"]);
    let r = run(d, &["skeleton", "fifo.obj", "--out", "o.glb"]);
    refused(&r, &["fifo.obj", "FIFO"]);
    let r = run(
        d,
        &[
            "skeleton",
            "trunk.stl",
            "--out",
            "o.glb",
            "--centerline",
            "zero.txt",
        ],
    );
    refused(&r, &["zero.txt", "character device"]);
    // Named from a --target, the link itself is already outside the folder.
    let r = run(
        d,
        &[
            "deform",
            "trunk.stl",
            "--target",
            "Polyline(file: \"zero.txt\")",
            "--out",
            "o.obj",
        ],
    );
    refused(&r, &["zero.txt", "symbolic link"]);
    std::fs::write(
        d.join("s.ron"),
        "Scene(mesh: File(\"fifo.obj\"), frames: 2, target: Line())",
    )
    .unwrap();
    let r = run(d, &["render", "s.ron", "--out", "out", "--quiet"]);
    refused(&r, &["FIFO"]);
    let r = run(d, &["render", "fifo.obj", "--out", "out", "--quiet"]);
    refused(&r, &["FIFO"]);
}

#[test]
fn header_counts_are_checked_against_the_bytes() {
    let dir = temp();
    let d = dir.path();
    // PLY: 10^8 zero-byte records, and counts larger than the file.
    std::fs::write(
        d.join("junk.ply"),
        "ply\nformat binary_little_endian 1.0\nelement junk 100000000\nelement vertex 3\n\
         property float x\nproperty float y\nproperty float z\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n",
    )
    .unwrap();
    std::fs::write(
        d.join("counts.ply"),
        "ply\nformat binary_little_endian 1.0\nelement vertex 100000000\nproperty float x\n\
         property float y\nproperty float z\nend_header\n",
    )
    .unwrap();
    std::fs::write(
        d.join("counts.off"),
        "OFF\n2000000000 2000000000 0\n0 0 0\n",
    )
    .unwrap();
    let mut stl = vec![0u8; 84];
    stl[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(d.join("counts.stl"), &stl).unwrap();
    // glTF: a POSITION count of 2³² − 1 over a 36-byte view, and a sparse
    // accessor without a buffer view.
    let accessor = |extra: serde_json::Value| {
        let mut a = serde_json::json!({"componentType": 5126, "count": 4294967295u64,
            "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 1]});
        a.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        serde_json::json!({
            "asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "buffers": [{"uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA=", "byteLength": 36}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "accessors": [a]
        })
    };
    std::fs::write(
        d.join("count.gltf"),
        serde_json::to_vec(&accessor(serde_json::json!({"bufferView": 0}))).unwrap(),
    )
    .unwrap();
    std::fs::write(
        d.join("sparse.gltf"),
        serde_json::to_vec(&accessor(serde_json::json!({"sparse": {"count": 1,
            "indices": {"bufferView": 0, "componentType": 5125},
            "values": {"bufferView": 0}}})))
        .unwrap(),
    )
    .unwrap();
    // A node hierarchy that doubles at every level.
    let nodes: Vec<serde_json::Value> = (0..40)
        .map(|i| {
            if i < 39 {
                serde_json::json!({"children": [i + 1], "mesh": 0})
            } else {
                serde_json::json!({"mesh": 0})
            }
        })
        .collect();
    let mut dag = accessor(serde_json::json!({"bufferView": 0}));
    dag["accessors"][0]["count"] = serde_json::json!(3);
    dag["nodes"] = serde_json::Value::Array(nodes);
    dag["scenes"] = serde_json::json!([{"nodes": [0, 0, 1, 1]}]);
    std::fs::write(d.join("dag.gltf"), serde_json::to_vec(&dag).unwrap()).unwrap();
    for f in [
        "junk.ply",
        "counts.ply",
        "counts.off",
        "counts.stl",
        "count.gltf",
        "sparse.gltf",
        "dag.gltf",
    ] {
        let r = run(d, &["skeleton", f, "--out", "o.glb"]);
        refused(&r, &[f]);
    }
}

#[test]
fn every_size_a_user_sets_has_a_limit() {
    let dir = temp();
    let d = dir.path();
    trunk(d);
    let r = run(
        d,
        &[
            "skeleton",
            "trunk.stl",
            "--out",
            "o.glb",
            "--sections",
            "100000",
        ],
    );
    refused(&r, &["--sections", "2000"]);
    let r = run(
        d,
        &[
            "skeleton",
            "trunk.stl",
            "--out",
            "o.glb",
            "--sections",
            "1000000000",
        ],
    );
    refused(&r, &["2000"]);
    let r = run(
        d,
        &[
            "render-mesh",
            "trunk.stl",
            "--out",
            "o.png",
            "--width",
            "16384",
            "--height",
            "16384",
        ],
    );
    refused(&r, &["16384×16384", "GiB"]);
    let r = run(
        d,
        &[
            "unfold",
            "trunk.stl",
            "--out",
            "o.obj",
            "--render",
            "r.png",
            "--render-width",
            "100000",
        ],
    );
    refused(&r, &["--render-width"]);
    let scenes = [
        ("sections.ron", "Scene(mesh: Cuboid(rings: 30), skeleton: (sections: 100000), frames: 2, target: Line())", "2000"),
        ("iterations.ron", "Scene(mesh: Cuboid(rings: 30), skeleton: (max_iterations: 1000000000000), frames: 2, target: Line())", "max_iterations"),
        ("snake.ron", "Scene(mesh: Snake(around: 3000, rings: 3000), frames: 2, target: Line())", "9000002 vertices"),
        ("side.ron", "Scene(mesh: Hose(around: 1000000, rings: 1000000), frames: 2, target: Line())", "limit"),
        ("haustra.ron", "Scene(mesh: Colon(haustra: 1000000000), frames: 2, target: Line())", "haustra"),
        ("image.ron", "Scene(mesh: Cuboid(rings: 30), frames: 2, target: Line(), image: (width: 16384, height: 16384, samples: 64))", "pixels"),
        ("morph.ron", "Scene(mesh: Cuboid(rings: 30), frames: 1000000, target: Line())", "4 GiB"),
        ("frames.ron", "Scene(mesh: Cuboid(rings: 30), frames: 1000000000, target: Line())", "frames"),
        ("stretch.ron", "Scene(mesh: Cuboid(rings: 30), frames: 2, target: Line(),\n stretch: 1e300)", "stretch.ron:2:2: frame 1"),
    ];
    for (name, text, needle) in scenes {
        std::fs::write(d.join(name), text).unwrap();
        let r = run(d, &["render", name, "--out", "out", "--quiet"]);
        refused(&r, &[name, needle]);
    }
    assert!(!d.join("out/report.json").exists());
}

// ---------------------------------------------------------------- exits

#[test]
fn argument_errors_are_exit_1_and_one_line() {
    let dir = temp();
    let d = dir.path();
    trunk(d);
    std::fs::write(
        d.join("s.ron"),
        "Scene(mesh: Cuboid(rings: 30), frames: 4, target: Line())",
    )
    .unwrap();
    for (args, needle) in [
        (vec!["render", "s.ron", "--frames", "3..1"], "3..1"),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "o.obj",
                "--stretch",
                "-1",
            ],
            "stretch",
        ),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "o.obj",
                "--twist",
                "abc",
            ],
            "abc",
        ),
        (
            vec![
                "deform",
                "trunk.stl",
                "--target",
                "Line()",
                "--out",
                "o.obj",
                "--twist",
                "NaN",
            ],
            "twist",
        ),
        (vec!["deform", "trunk.stl", "--out", "o.obj"], "--target"),
        (vec!["no-such-command"], "no-such-command"),
        (
            vec!["check", ".", "--against", ".", "--min-psnr", "NaN"],
            "--min-psnr",
        ),
        (
            vec!["check", ".", "--against", ".", "--min-psnr", "-3"],
            "--min-psnr",
        ),
        (
            vec!["check", ".", "--against", ".", "--max-diff-pixels", "NaN"],
            "--max-diff-pixels",
        ),
        (vec!["check", ".", "--against", ".", "--tol", "-1"], "--tol"),
        (
            vec!["render-mesh", "trunk.stl", "--out", "o.png", "--fov", "NaN"],
            "--fov",
        ),
        (
            vec!["unfold", "trunk.stl", "--out", "o.obj", "--opening", "-0.5"],
            "--opening",
        ),
    ] {
        let r = run(d, &args);
        refused(&r, &[needle]);
    }
    let r = run(d, &["--help"]);
    assert_eq!(r.code, Some(0));
    let r = run(d, &["render", "--help"]);
    assert_eq!(r.code, Some(0));
    let r = run(d, &["--version"]);
    assert_eq!(r.code, Some(0));
}

#[test]
fn frame_time_errors_name_the_scene_position() {
    let dir = temp();
    let d = dir.path();
    std::fs::write(d.join("same.txt"), "1 1 1\n1 1 1\n").unwrap();
    for (name, text, needle) in [
        (
            "eye.ron",
            "Scene(mesh: Cuboid(rings: 30), frames: 4, target: Line(),\n  camera: LookAt(eye: (1, 2, Keys([(1, 3.0), (4, 0.0)])), target: (1, 2, 1)))",
            "eye.ron:2:3: frame 3: invalid camera",
        ),
        (
            "up.ron",
            "Scene(mesh: Cuboid(rings: 30), frames: 2, target: Line(),\n camera: LookAt(eye: (0, 5, 0), target: (0, 0, 0), up: (0, 1, 0)))",
            "up.ron:2:2: frame 1",
        ),
        (
            "poly.ron",
            "Scene(mesh: Cuboid(rings: 30), frames: 2,\n target: Polyline(file: \"same.txt\"))",
            "poly.ron:2:",
        ),
    ] {
        std::fs::write(d.join(name), text).unwrap();
        let r = run(d, &["render", name, "--out", "out", "--quiet"]);
        refused(&r, &[needle]);
        assert!(!r.stderr.contains("internal error"), "{}", r.stderr);
    }
}

// ------------------------------------------------------------ leftovers

/// A scene that renders for several seconds, frame by frame.
const SLOW: &str = "Scene(name: \"slow\", mesh: Snake(rings: 200), frames: 400, target: Helix(radius: Keys([(1, 8.0), (400, 3.0)]), pitch: 3.0), image: (width: 320, height: 180, samples: 4))";

fn parts_and_locks(dir: &Path) -> Vec<PathBuf> {
    if !dir.exists() {
        return Vec::new();
    }
    walk(dir)
        .into_iter()
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            n.ends_with(".part") || n == ".tubemorph.lock"
        })
        .collect()
}

#[test]
fn sigterm_and_sigint_leave_no_temporary_files() {
    for sig in [libc::SIGTERM, libc::SIGINT] {
        let dir = temp();
        let d = dir.path();
        std::fs::write(d.join("slow.ron"), SLOW).unwrap();
        let mut child = Command::new(BIN)
            .args(["render", "slow.ron", "--out", "out", "--quiet"])
            .current_dir(d)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Wait until frames are being written, then interrupt.
        let t = Instant::now();
        while !d.join("out/mesh/slow.0002.glb").exists() {
            assert!(t.elapsed().as_secs() < 60, "no frame written");
            std::thread::sleep(Duration::from_millis(20));
        }
        unsafe {
            libc::kill(child.id() as i32, sig);
        }
        let status = child.wait().unwrap();
        assert!(!status.success());
        let left = parts_and_locks(&d.join("out"));
        assert!(left.is_empty(), "left behind: {left:?}");
        assert!(!d.join("out/report.json").exists());
    }
}

#[test]
fn stale_part_files_go_and_a_failed_render_does_not_look_complete() {
    let dir = temp();
    let d = dir.path();
    std::fs::write(
        d.join("s.ron"),
        "Scene(name: \"s\", mesh: Cuboid(rings: 30), frames: 12, target: Line(), twist: Keys([(1, 0.0), (12, 90.0)]), outputs: (images: false))",
    )
    .unwrap();
    std::fs::create_dir_all(d.join("out/mesh")).unwrap();
    std::fs::write(d.join("out/mesh/.tubemorph-Xy12ab.part"), "stale").unwrap();
    std::fs::write(d.join("out/.tubemorph-Zz99zz.part"), "stale").unwrap();
    let r = run(d, &["render", "s.ron", "--out", "out", "--quiet"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(parts_and_locks(&d.join("out")).is_empty());
    assert!(d.join("out/report.json").exists());
    // Frame 8 cannot be written: the render fails, removes what it wrote
    // (and the old report), and leaves nothing that looks complete.
    std::fs::remove_file(d.join("out/mesh/s.0008.glb")).unwrap();
    std::fs::create_dir(d.join("out/mesh/s.0008.glb")).unwrap();
    let r = run(d, &["render", "s.ron", "--out", "out", "--quiet"]);
    refused(&r, &["s.0008.glb", "folder"]);
    assert!(!d.join("out/report.json").exists());
    assert!(!d.join("out/s.glb").exists() && !d.join("out/s.pc2").exists());
    assert!(parts_and_locks(&d.join("out")).is_empty());
}

#[test]
fn a_second_render_into_a_locked_folder_fails_with_one_line() {
    let dir = temp();
    let d = dir.path();
    std::fs::write(
        d.join("s.ron"),
        "Scene(mesh: Cuboid(rings: 30), frames: 2, target: Line(), outputs: (images: false))",
    )
    .unwrap();
    let lock = tubemorph::output::lock::FolderLock::acquire(&d.join("out")).unwrap();
    // The lock is held by this process; the binary is another one.
    let r = run(d, &["render", "s.ron", "--out", "out", "--quiet"]);
    refused(&r, &["another tubemorph render"]);
    assert!(!d.join("out/report.json").exists());
    drop(lock);
    let r = run(d, &["render", "s.ron", "--out", "out", "--quiet"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(parts_and_locks(&d.join("out")).is_empty());
}

#[test]
fn check_trusts_no_header() {
    let dir = temp();
    let d = dir.path();
    for sub in ["g", "a", "ge/frames", "ae/frames"] {
        std::fs::create_dir_all(d.join(sub)).unwrap();
    }
    let header = |vertices: i32, samples: i32| {
        let mut h = b"POINTCACHE2\0".to_vec();
        for w in [1i32, vertices] {
            h.extend_from_slice(&w.to_le_bytes());
        }
        h.extend_from_slice(&0f32.to_le_bytes());
        h.extend_from_slice(&1f32.to_le_bytes());
        h.extend_from_slice(&samples.to_le_bytes());
        h
    };
    std::fs::write(d.join("g/x.pc2"), header(0, i32::MAX)).unwrap();
    std::fs::write(d.join("a/x.pc2"), header(100_000_000, 100)).unwrap();
    let r = run(d, &["check", "a", "--against", "g"]);
    refused(&r, &["x.pc2"]);
    std::fs::write(d.join("g/x.pc2"), header(1_000_000, 1000)).unwrap();
    let r = run(d, &["check", "a", "--against", "g"]);
    refused(&r, &["x.pc2", "header promises"]);
    // An EXR whose data window claims 2·10⁶ × 2·10⁶ pixels in a few bytes.
    let attr = |name: &str, ty: &str, data: &[u8]| {
        let mut v = Vec::new();
        v.extend_from_slice(name.as_bytes());
        v.push(0);
        v.extend_from_slice(ty.as_bytes());
        v.push(0);
        v.extend_from_slice(&(data.len() as i32).to_le_bytes());
        v.extend_from_slice(data);
        v
    };
    let mut chl = b"R\0".to_vec();
    for w in [1i32, 0, 1, 1] {
        chl.extend_from_slice(&w.to_le_bytes());
    }
    chl.push(0);
    let mut window = Vec::new();
    for w in [0i32, 0, 2_000_000, 2_000_000] {
        window.extend_from_slice(&w.to_le_bytes());
    }
    let mut exr = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    exr.extend(attr("channels", "chlist", &chl));
    exr.extend(attr("compression", "compression", &[0]));
    exr.extend(attr("dataWindow", "box2i", &window));
    exr.extend(attr("displayWindow", "box2i", &window));
    exr.extend(attr("lineOrder", "lineOrder", &[0]));
    exr.extend(attr("pixelAspectRatio", "float", &1f32.to_le_bytes()));
    exr.extend(attr("screenWindowCenter", "v2f", &[0; 8]));
    exr.extend(attr("screenWindowWidth", "float", &1f32.to_le_bytes()));
    exr.push(0);
    exr.extend([0u8; 64]);
    std::fs::write(d.join("ge/frames/x.0001.exr"), &exr).unwrap();
    std::fs::write(d.join("ae/frames/x.0001.exr"), &exr).unwrap();
    let r = run(d, &["check", "ae", "--against", "ge"]);
    assert_eq!(r.code, Some(1), "{}", r.stderr);
    assert!(r.secs < 10.0);
}

// ------------------------------------------- crashes found by fuzzing

/// Found by `mesh_gltf`, `mesh_glb` and `check_glb`: gltf's validation
/// indexed the accessors with POSITION's accessor index before checking it,
/// so a primitive naming a missing accessor panicked.
#[test]
fn issue_11_fuzz_position_accessor_out_of_range() {
    let dir = temp();
    for f in [
        "fuzz_position_accessor_missing.gltf",
        "fuzz_position_accessor_missing.glb",
    ] {
        let src = Path::new(DATA).join("bad").join(f);
        let r = run(
            dir.path(),
            &["skeleton", src.to_str().unwrap(), "--out", "o.glb"],
        );
        refused(&r, &[f, "refers to accessor"]);
        // check reads golden frames with the same loader.
        let g = dir.path().join(format!("g_{f}/mesh"));
        std::fs::create_dir_all(&g).unwrap();
        std::fs::copy(&src, g.join("x.0001.glb")).unwrap();
        let golden = g.parent().unwrap().to_str().unwrap().to_string();
        let r = run(dir.path(), &["check", &golden, "--against", &golden]);
        assert_eq!(r.code, Some(1), "{}", r.stderr);
        assert!(!r.stderr.contains("panicked") && !r.stderr.contains("internal error"));
    }
}

/// Found by `target`: a --target that is not RON was repeated raw in the
/// message, newlines included.
#[test]
fn issue_11_fuzz_target_text_is_escaped() {
    let dir = temp();
    trunk(dir.path());
    let r = run(
        dir.path(),
        &[
            "deform",
            "trunk.stl",
            "--target",
            "0 0 0\n1 0 0\n2 1 0 # c\n3,1,1\n",
            "--out",
            "o.obj",
        ],
    );
    refused(&r, &["error parsing target", "\\n"]);
}

#[test]
fn gltf_image_uris_are_sandboxed_too() {
    let (root, job) = job();
    let p = gltf_with_uri(&job, "tex.gltf", "tube.bin");
    let mut j: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
    j["meshes"][0]["primitives"][0]["material"] = serde_json::json!(0);
    j["materials"] =
        serde_json::json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
    j["textures"] = serde_json::json!([{"source": 0}]);
    for (uri, why) in [
        (
            format!("{}", root.path().join("secret.txt").display()),
            "absolute path",
        ),
        ("../secret.txt".to_string(), "`..`"),
        ("file:///etc/passwd".to_string(), "file: URIs"),
    ] {
        j["images"] = serde_json::json!([{"uri": uri, "mimeType": "image/png"}]);
        std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
        let r = run(
            &job,
            &["deform", "tex.gltf", "--target", "Line()", "--out", "o.glb"],
        );
        refused(&r, &["tex.gltf", why]);
    }
    // Many images naming one file do not copy it without bound.
    std::fs::write(job.join("big.png"), vec![0u8; 4 << 20]).unwrap();
    let images: Vec<serde_json::Value> = (0..400)
        .map(|_| serde_json::json!({"uri": "big.png", "mimeType": "image/png"}))
        .collect();
    j["images"] = serde_json::Value::Array(images);
    std::fs::write(&p, serde_json::to_vec(&j).unwrap()).unwrap();
    let r = run(
        &job,
        &["deform", "tex.gltf", "--target", "Line()", "--out", "o.glb"],
    );
    refused(&r, &["tex.gltf", "limit"]);
    assert!(!job.join("o.glb").exists());
    assert_no_secret_anywhere(&job);
}

/// Found by `mesh_obj` (145 inputs, one cause): an OBJ texture-coordinate
/// reference or `vt` value that is not a number was quoted raw, control
/// bytes and all, and at any length.
#[test]
fn issue_11_fuzz_obj_tokens_are_escaped() {
    let dir = temp();
    for f in [
        "fuzz_obj_control_bytes_in_face.obj",
        "fuzz_obj_control_bytes_in_vt.obj",
    ] {
        let src = Path::new(DATA).join("bad").join(f);
        let r = run(
            dir.path(),
            &["skeleton", src.to_str().unwrap(), "--out", "o.glb"],
        );
        refused(&r, &[f, "line ", "\\u{1b}"]);
    }
}
