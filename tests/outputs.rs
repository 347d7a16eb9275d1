//! Output stage checks: GLB writers (mesh, skeleton debug, morph sequence),
//! PC2 point caches, and the self-intersection audit.
//!
//! The GLBs are also left in `out/outputs_check/` for the Khronos validator:
//! `tools/validate_gltf.sh out/outputs_check`.

use nalgebra::{Point3, Vector3};
use std::f64::consts::{PI, TAU};
use std::path::PathBuf;
use tubemorph::mesh::intersect::{
    count_self_intersecting_faces, new_self_intersecting_faces, self_intersecting_faces,
};
use tubemorph::output::gltf::{
    mesh_glb_bytes, read_glb_morph_frames, read_glb_positions, skeleton_glb_bytes, DebugPolyline,
    MorphSequenceWriter,
};
use tubemorph::output::pc2::{read_pc2, yup_to_blender, Pc2Writer};

fn check_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("out/outputs_check");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A tube of `radius` swept along a circle of radius `bend` in the xy-plane
/// over `angle` radians, `around` × `rings` quads; `angle = TAU` closes it
/// into a torus (no duplicated ring).
fn bent_tube(
    bend: f64,
    radius: f64,
    angle: f64,
    around: usize,
    rings: usize,
) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let closed = (angle - TAU).abs() < 1e-12;
    let ring_count = if closed { rings } else { rings + 1 };
    let mut p = Vec::new();
    for i in 0..ring_count {
        let t = angle * i as f64 / rings as f64;
        let radial = Vector3::new(t.cos(), t.sin(), 0.0);
        let c = Point3::from(radial * bend);
        for j in 0..around {
            let phi = TAU * j as f64 / around as f64;
            p.push(c + radius * (phi.cos() * radial + phi.sin() * Vector3::z()));
        }
    }
    let mut t = Vec::new();
    let idx = |i: usize, j: usize| ((i % ring_count) * around + j % around) as u32;
    for i in 0..rings {
        for j in 0..around {
            let (a, b, c, d) = (idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1));
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
    }
    (p, t)
}

/// An open straight tube along `axis` through the origin, from −len/2 to len/2.
fn straight_tube(
    axis: Vector3<f64>,
    radius: f64,
    len: f64,
    around: usize,
    rings: usize,
) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let axis = axis.normalize();
    let u = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = (u - axis * axis.dot(&u)).normalize();
    let v = axis.cross(&u);
    let mut p = Vec::new();
    for i in 0..=rings {
        let s = -len / 2.0 + len * i as f64 / rings as f64;
        for j in 0..around {
            let phi = TAU * j as f64 / around as f64;
            p.push(Point3::from(
                axis * s + radius * (phi.cos() * u + phi.sin() * v),
            ));
        }
    }
    let mut t = Vec::new();
    let idx = |i: usize, j: usize| (i * around + j % around) as u32;
    for i in 0..rings {
        for j in 0..around {
            t.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            t.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    (p, t)
}

fn merge(
    a: (Vec<Point3<f64>>, Vec<[u32; 3]>),
    b: (Vec<Point3<f64>>, Vec<[u32; 3]>),
) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let (mut p, mut t) = a;
    let offset = p.len() as u32;
    p.extend(b.0);
    t.extend(b.1.iter().map(|f| f.map(|i| i + offset)));
    (p, t)
}

/// A bend of the rest mesh: a smooth, non-folding deformation for the sequences.
fn wave(rest: &[Point3<f64>], k: usize) -> Vec<Point3<f64>> {
    let a = 0.05 * k as f64;
    rest.iter()
        .map(|p| Point3::new(p.x, p.y + a * (p.x * 2.0).sin(), p.z + a * p.y * p.y))
        .collect()
}

fn f32_round(p: &Point3<f64>) -> Point3<f64> {
    p.map(|c| c as f32 as f64)
}

// ---------------------------------------------------------------- glTF

#[test]
fn mesh_glb_round_trips_positions_at_f32() {
    let (p, t) = bent_tube(3.0, 0.7, TAU, 24, 48);
    let path = check_dir().join("mesh.glb");
    tubemorph::output::atomic::write_atomic(&path, &mesh_glb_bytes(&p, &t)).unwrap();
    let back = read_glb_positions(&path).unwrap();
    assert_eq!(back.len(), p.len());
    for (a, b) in p.iter().zip(&back) {
        assert_eq!(f32_round(a), *b);
    }
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.mode(), gltf::mesh::Mode::Triangles);
    let reader = prim.reader(|b| Some(&buffers[b.index()].0[..]));
    let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert_eq!(idx, t.iter().flatten().copied().collect::<Vec<_>>());
    assert!(prim.material().index().is_some());
    let pos = prim.get(&gltf::Semantic::Positions).unwrap();
    assert!(pos.min().is_some() && pos.max().is_some());
    assert!(prim.get(&gltf::Semantic::Normals).is_some());
}

#[test]
fn skeleton_glb_has_mesh_then_polylines_in_order() {
    let (p, t) = straight_tube(Vector3::x(), 0.5, 4.0, 16, 8);
    let mut lines = vec![DebugPolyline {
        points: (0..=20)
            .map(|i| Point3::new(-2.0 + 0.2 * i as f64, 0.0, 0.0))
            .collect(),
        closed: false,
        color: [1.0, 0.2, 0.1],
        name: "centerline".to_owned(),
    }];
    for s in 0..5 {
        let x = -1.6 + 0.8 * s as f64;
        lines.push(DebugPolyline {
            points: (0..16)
                .map(|j| {
                    let phi = TAU * j as f64 / 16.0;
                    Point3::new(x, 0.5 * phi.cos(), 0.5 * phi.sin())
                })
                .collect(),
            closed: true,
            color: [0.1, 0.6, 1.0],
            name: format!("section_{s:03}"),
        });
    }
    let path = check_dir().join("skeleton.glb");
    tubemorph::output::atomic::write_atomic(&path, &skeleton_glb_bytes(&p, &t, &lines)).unwrap();
    let (doc, _, _) = gltf::import(&path).unwrap();
    let nodes: Vec<_> = doc.nodes().collect();
    assert_eq!(nodes.len(), 1 + lines.len());
    assert_eq!(nodes[0].name(), Some("mesh"));
    for (node, line) in nodes[1..].iter().zip(&lines) {
        assert_eq!(node.name(), Some(line.name.as_str()));
        let prim = node.mesh().unwrap().primitives().next().unwrap();
        let want = if line.closed {
            gltf::mesh::Mode::LineLoop
        } else {
            gltf::mesh::Mode::LineStrip
        };
        assert_eq!(prim.mode(), want);
        assert_eq!(
            prim.get(&gltf::Semantic::Positions).unwrap().count(),
            line.points.len()
        );
        let c = prim.material().pbr_metallic_roughness().base_color_factor();
        assert_eq!(&c[..3], &line.color[..]);
    }
    let scene = doc.default_scene().unwrap();
    assert_eq!(scene.nodes().count(), nodes.len());
}

#[test]
fn morph_sequence_has_step_animation_and_bounds() {
    let (rest, t) = bent_tube(3.0, 0.7, TAU, 20, 40);
    let fps = 24.0;
    let frames = 10;
    let path = check_dir().join("sequence.glb");
    let mut w = MorphSequenceWriter::new(&rest, &t, fps);
    let mut expected = Vec::new();
    for k in 0..frames {
        let pos = wave(&rest, k);
        w.add_frame(&format!("frame_{k:04}"), &pos);
        expected.push(pos);
    }
    assert_eq!(w.frame_count(), frames);
    w.finish(&path).unwrap();

    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let mesh = doc.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), frames);
    for target in prim.morph_targets() {
        let pos = target.positions().unwrap();
        assert!(pos.min().is_some() && pos.max().is_some());
        assert!(target.normals().is_some());
    }
    // Every POSITION accessor in the document has bounds.
    let extras: serde_json::Value =
        serde_json::from_str(mesh.extras().as_ref().unwrap().get()).unwrap();
    let names: Vec<String> = (0..frames).map(|k| format!("frame_{k:04}")).collect();
    assert_eq!(extras["targetNames"], serde_json::json!(names));
    assert_eq!(mesh.weights().unwrap(), vec![0.0; frames].as_slice());

    let anim = doc.animations().next().unwrap();
    let channel = anim.channels().next().unwrap();
    assert_eq!(
        channel.target().property(),
        gltf::animation::Property::MorphTargetWeights
    );
    let sampler = channel.sampler();
    assert_eq!(
        sampler.interpolation(),
        gltf::animation::Interpolation::Step
    );
    assert!(sampler.input().min().is_some() && sampler.input().max().is_some());
    let reader = channel.reader(|b| Some(&buffers[b.index()].0[..]));
    let times: Vec<f32> = reader.read_inputs().unwrap().collect();
    let want: Vec<f32> = (0..frames).map(|k| (k as f64 / fps) as f32).collect();
    assert_eq!(times, want);
    let weights: Vec<f32> = match reader.read_outputs().unwrap() {
        gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => w.into_f32().collect(),
        _ => panic!("weights expected"),
    };
    assert_eq!(weights.len(), frames * frames);
    for k in 0..frames {
        for j in 0..frames {
            assert_eq!(weights[k * frames + j], if j == k { 1.0 } else { 0.0 });
        }
    }

    // Base = rest; base + delta reproduces each frame to f32 rounding.
    let base = read_glb_positions(&path).unwrap();
    for (a, b) in rest.iter().zip(&base) {
        assert_eq!(f32_round(a), *b);
    }
    let back = read_glb_morph_frames(&path).unwrap();
    assert_eq!(back.len(), frames);
    for (k, frame) in back.iter().enumerate() {
        assert_eq!(frame.name, names[k]);
        for (a, b) in expected[k].iter().zip(&frame.positions) {
            assert!((a - b).norm() < 1e-6, "frame {k}: {a} vs {b}");
        }
    }
}

#[test]
fn morph_sequence_without_normals_or_frames() {
    let (rest, t) = straight_tube(Vector3::y(), 0.3, 2.0, 8, 4);
    let dir = check_dir();
    let path = dir.join("sequence_no_normals.glb");
    let mut w = MorphSequenceWriter::new(&rest, &t, 30.0).with_normals(false);
    for k in 0..3 {
        w.add_frame(&format!("f{k}"), &wave(&rest, k));
    }
    w.finish(&path).unwrap();
    let (doc, _, _) = gltf::import(&path).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.morph_targets().count(), 3);
    assert!(prim.morph_targets().all(|t| t.normals().is_none()));

    let path = dir.join("sequence_empty.glb");
    MorphSequenceWriter::new(&rest, &t, 30.0)
        .finish(&path)
        .unwrap();
    let (doc, _, _) = gltf::import(&path).unwrap();
    assert_eq!(doc.animations().count(), 0);
    assert_eq!(read_glb_positions(&path).unwrap().len(), rest.len());
}

// ---------------------------------------------------------------- PC2

#[test]
fn pc2_round_trips_exactly() {
    let (rest, _) = bent_tube(2.0, 0.5, TAU, 12, 20);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tube.pc2");
    let mut w = Pc2Writer::create(&path, rest.len(), 0.0, 1.0).unwrap();
    let frames: Vec<Vec<Point3<f64>>> = (0..7).map(|k| wave(&rest, k)).collect();
    for f in &frames {
        w.write_frame(f).unwrap();
    }
    w.finish().unwrap();
    let c = read_pc2(&path).unwrap();
    assert_eq!(c.vertex_count, rest.len());
    assert_eq!(c.start_frame, 0.0);
    assert_eq!(c.sample_rate, 1.0);
    assert_eq!(c.frames.len(), frames.len());
    for (got, want) in c.frames.iter().zip(&frames) {
        let want: Vec<[f32; 3]> = want
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        assert_eq!(got, &want);
    }
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes.len(), 32 + frames.len() * rest.len() * 12);
    assert_eq!(&bytes[..12], b"POINTCACHE2\0");
    assert_eq!(i32::from_le_bytes(bytes[28..32].try_into().unwrap()), 7);
}

#[test]
fn pc2_blender_axes_and_start_frame() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("axes.pc2");
    let mut w = Pc2Writer::create(&path, 1, 12.0, 2.0).unwrap();
    w.write_frame_mapped(&[Point3::new(1.0, 2.0, 3.0)], yup_to_blender)
        .unwrap();
    w.finish().unwrap();
    let c = read_pc2(&path).unwrap();
    assert_eq!((c.start_frame, c.sample_rate), (12.0, 2.0));
    assert_eq!(c.frames, vec![vec![[1.0, -3.0, 2.0]]]);
    assert!(read_pc2(&dir.path().join("missing.pc2"))
        .unwrap_err()
        .to_string()
        .contains("missing.pc2"));
}

// ---------------------------------------------------------------- self-intersection

#[test]
fn closed_torus_and_open_tube_have_no_self_intersection() {
    let (p, t) = bent_tube(3.0, 1.0, TAU, 32, 64);
    assert_eq!(count_self_intersecting_faces(&p, &t), 0);
    let (p, t) = straight_tube(Vector3::new(1.0, 2.0, 3.0), 0.2, 5.0, 12, 40);
    assert_eq!(count_self_intersecting_faces(&p, &t), 0);
    // Scale invariance.
    for s in [1e-6, 1e6] {
        let (p, t) = bent_tube(3.0, 1.0, TAU, 32, 64);
        let p: Vec<_> = p.iter().map(|q| q * s).collect();
        assert_eq!(count_self_intersecting_faces(&p, &t), 0, "scale {s}");
    }
}

#[test]
fn crossing_tubes_mark_their_crossing_faces() {
    let a = straight_tube(Vector3::x(), 0.5, 4.0, 16, 16);
    let b = straight_tube(Vector3::y(), 0.5, 4.0, 16, 16);
    let na = a.1.len();
    let (p, t) = merge(a, b);
    let marks = self_intersecting_faces(&p, &t);
    let (in_a, in_b) = (
        marks[..na].iter().filter(|&&m| m).count(),
        marks[na..].iter().filter(|&&m| m).count(),
    );
    assert!(in_a > 0 && in_b > 0, "{in_a} {in_b}");
    // Marked faces are near the crossing (|x|, |y| ≤ radius + one ring).
    for (f, _) in marks.iter().enumerate().filter(|(_, &m)| m) {
        let c = t[f]
            .iter()
            .map(|&i| p[i as usize].coords)
            .sum::<Vector3<f64>>()
            / 3.0;
        assert!(c.x.abs() < 0.8 && c.y.abs() < 0.8, "face {f} at {c}");
    }
    // Far-apart copies do not intersect.
    let a = straight_tube(Vector3::x(), 0.5, 4.0, 16, 16);
    let mut b = straight_tube(Vector3::y(), 0.5, 4.0, 16, 16);
    b.0.iter_mut().for_each(|q| q.z += 2.0);
    let (p, t) = merge(a, b);
    assert_eq!(count_self_intersecting_faces(&p, &t), 0);
}

/// Bend a straight tube along +x (from x = −len/2) into a hairpin: a leg of
/// length `leg`, a half circle of radius `bend`, and a leg back. With `bend`
/// smaller than the tube radius the legs pass through each other.
fn hairpin(rest: &[Point3<f64>], len: f64, leg: f64, bend: f64) -> Vec<Point3<f64>> {
    rest.iter()
        .map(|p| {
            let s = p.x + len / 2.0;
            let (c, n) = if s <= leg {
                (Vector3::new(s, 0.0, 0.0), Vector3::y())
            } else if s <= leg + PI * bend {
                let th = (s - leg) / bend;
                (
                    Vector3::new(leg + bend * th.sin(), bend - bend * th.cos(), 0.0),
                    Vector3::new(-th.sin(), th.cos(), 0.0),
                )
            } else {
                let back = s - leg - PI * bend;
                (Vector3::new(leg - back, 2.0 * bend, 0.0), -Vector3::y())
            };
            Point3::from(c + p.y * n + p.z * Vector3::z())
        })
        .collect()
}

#[test]
fn tube_folded_onto_itself_counts() {
    // Bend radius 0.3 < tube radius 1: the two legs of the hairpin overlap.
    let len = 8.0;
    let (rest, t) = straight_tube(Vector3::x(), 1.0, len, 24, 80);
    let folded = hairpin(&rest, len, 3.0, 0.3);
    let n = count_self_intersecting_faces(&folded, &t);
    assert!(n > 0);
    assert_eq!(count_self_intersecting_faces(&rest, &t), 0);
    assert_eq!(new_self_intersecting_faces(&rest, &folded, &t), n);
    assert_eq!(new_self_intersecting_faces(&folded, &folded, &t), 0);
    // A gentle hairpin (bend radius 1.5 > tube radius) does not intersect.
    let gentle = hairpin(&rest, len, 3.0, 1.5);
    assert_eq!(count_self_intersecting_faces(&gentle, &t), 0);
}

#[test]
fn adjacent_faces_count_only_when_folded_back() {
    // A crumpled fan: every face shares the hub vertex, and they cross wildly.
    let mut p = vec![Point3::origin()];
    for i in 0..40 {
        let a = 2.7 * i as f64; // jumps around the circle
        p.push(Point3::new(
            a.cos(),
            a.sin(),
            if i % 2 == 0 { 1.0 } else { -1.0 },
        ));
    }
    let t: Vec<[u32; 3]> = (1..40).map(|i| [0, i, i + 1]).collect();
    assert_eq!(count_self_intersecting_faces(&p, &t), 0);
    // A strip folded flat onto itself: two faces sharing an edge, folded
    // back onto each other, cross (the reversed copy of a face does not).
    let p = vec![
        Point3::new(0.0, 0.0, 0.0),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
        Point3::new(1.0, 1.0, 0.0),
    ];
    assert_eq!(
        count_self_intersecting_faces(&p, &[[0, 1, 2], [1, 2, 3], [2, 1, 0]]),
        2
    );
}

#[test]
fn audit_is_deterministic_across_thread_counts() {
    let (rest, t) = straight_tube(Vector3::x(), 1.0, 8.0, 32, 100);
    let p = hairpin(&rest, 8.0, 3.0, 0.3);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| self_intersecting_faces(&p, &t));
    let many = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap()
        .install(|| self_intersecting_faces(&p, &t));
    assert!(one.iter().any(|&m| m));
    assert_eq!(one, many);
}

/// Timings: `cargo test --release --test outputs -- --ignored --nocapture`.
#[test]
#[ignore]
fn audit_timings() {
    for (around, rings) in [(50, 250), (100, 1000), (200, 1000)] {
        let (p, t) = bent_tube(3.0, 1.0, TAU, around, rings);
        let _ = count_self_intersecting_faces(&p, &t); // warm up
        let start = std::time::Instant::now();
        let n = count_self_intersecting_faces(&p, &t);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        eprintln!("torus {} triangles: {n} marked, {ms:.1} ms", t.len());
        let (rest, t) = straight_tube(Vector3::x(), 1.0, 8.0, around, rings);
        let p = hairpin(&rest, 8.0, 3.0, 0.3);
        let start = std::time::Instant::now();
        let n = count_self_intersecting_faces(&p, &t);
        let ms = start.elapsed().as_secs_f64() * 1e3;
        eprintln!("folded {} triangles: {n} marked, {ms:.1} ms", t.len());
    }
}

#[test]
fn degenerate_inputs_still_make_valid_glbs() {
    let dir = check_dir();
    let write = |name: &str, bytes: Vec<u8>| {
        let path = dir.join(name);
        tubemorph::output::atomic::write_atomic(&path, &bytes).unwrap();
        gltf::import(&path).unwrap().0
    };
    let doc = write("empty.glb", mesh_glb_bytes(&[], &[]));
    assert_eq!(doc.nodes().count(), 0);
    let p = [Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
    let doc = write("points.glb", mesh_glb_bytes(&p, &[]));
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(prim.mode(), gltf::mesh::Mode::Points);
    let short = DebugPolyline {
        points: vec![Point3::origin()],
        closed: true,
        color: [1.0, 1.0, 0.0],
        name: "section_000".to_owned(),
    };
    let (p, t) = straight_tube(Vector3::z(), 0.5, 1.0, 6, 2);
    let doc = write("skeleton_short.glb", skeleton_glb_bytes(&p, &t, &[short]));
    let nodes: Vec<_> = doc.nodes().collect();
    assert_eq!(nodes.len(), 2);
    assert_eq!(nodes[1].name(), Some("section_000"));
    assert!(nodes[1].mesh().is_none());
}

/// A 20k-vertex, 100-frame sequence (≈ 49 MB with normals), left in
/// `out/outputs_check/large/` for the validator:
/// `cargo test --release --test outputs -- --ignored --nocapture large`.
#[test]
#[ignore]
fn large_morph_sequence_timing() {
    let (rest, t) = bent_tube(3.0, 0.7, TAU, 100, 200);
    let dir = check_dir().join("large");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sequence_20k_x100.glb");
    let start = std::time::Instant::now();
    let mut w = MorphSequenceWriter::new(&rest, &t, 24.0);
    for k in 0..100 {
        w.add_frame(&format!("frame_{k:04}"), &wave(&rest, k));
    }
    w.finish(&path).unwrap();
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let size = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "{} vertices × 100 frames: {:.1} MB in {ms:.0} ms",
        rest.len(),
        size as f64 / 1e6
    );
    assert_eq!(read_glb_morph_frames(&path).unwrap().len(), 100);
}

/// The audit over the bundled real meshes, printed (their rest shapes are
/// not guaranteed free of self-contact):
/// `cargo test --release --test outputs -- --ignored --nocapture corpus`.
#[test]
#[ignore]
fn corpus_audit_report() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "obj" || e == "stl"))
        .collect();
    names.sort();
    for path in names {
        let m = tubemorph::mesh::load_mesh(&path).unwrap().mesh;
        let start = std::time::Instant::now();
        let marks = self_intersecting_faces(m.positions(), m.triangles());
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let marked: Vec<usize> = (0..marks.len()).filter(|&f| marks[f]).collect();
        eprintln!(
            "{}: {} triangles, {} self-intersecting {:?}, {ms:.1} ms",
            path.file_name().unwrap().to_string_lossy(),
            m.triangles().len(),
            marked.len(),
            &marked[..marked.len().min(10)]
        );
    }
}

/// The numbers of one `N: [(x, y, z), ...]` time sample, by frame.
fn usd_samples(text: &str, attribute: &str) -> Vec<(usize, Vec<f32>)> {
    let start = text
        .find(&format!("{attribute}.timeSamples = {{"))
        .expect(attribute);
    let body = &text[start..];
    let body = &body[body.find('{').unwrap() + 1..body.find("\n        }").unwrap()];
    body.split("\n")
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let (k, v) = l.trim().split_once(':').unwrap();
            let nums = v
                .split(|c: char| !(c.is_ascii_digit() || "-.eE+".contains(c)))
                .filter(|s| !s.is_empty())
                .map(|s| s.parse::<f32>().unwrap())
                .collect();
            (k.trim().parse().unwrap(), nums)
        })
        .collect()
}

/// `outputs: (usd: true)`: a stage whose points are time-sampled at every
/// frame number, equal to the frame GLBs, with an extent per sample and the
/// scene's fps; written only by a full render.
#[test]
fn usd_stage_samples_every_frame_like_the_frame_glbs() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("u.ron");
    std::fs::write(
        &scene,
        "Scene(name: \"u\", mesh: Snake(length: 12.0, radius: 0.5, around: 12, rings: 60), frames: 4, fps: 25.0, \
         target: Morph(from: Source, to: Line(), amount: Keys([(1, 0.0), (4, 1.0)])), \
         outputs: (usd: true, morph: false, pc2: false, images: false))",
    )
    .unwrap();
    let out = dir.path().join("out");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args([
            "render",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    let text = std::fs::read_to_string(out.join("u.usda")).unwrap();
    for needle in [
        "#usda 1.0",
        "startTimeCode = 1",
        "endTimeCode = 4",
        "timeCodesPerSecond = 25",
        "metersPerUnit = 1",
        "upAxis = \"Y\"",
        "def Mesh \"mesh\"",
        "interpolation = \"vertex\"",
    ] {
        assert!(text.contains(needle), "no {needle}");
    }
    let points = usd_samples(&text, "point3f[] points");
    let extents = usd_samples(&text, "float3[] extent");
    assert_eq!(
        points.iter().map(|p| p.0).collect::<Vec<_>>(),
        vec![1, 2, 3, 4]
    );
    assert_eq!(extents.len(), 4);
    for ((k, p), (_, e)) in points.iter().zip(&extents) {
        let glb =
            tubemorph::output::gltf::read_glb_positions(&out.join(format!("mesh/u.{k:04}.glb")))
                .unwrap();
        assert_eq!(p.len(), 3 * glb.len());
        for (i, q) in glb.iter().enumerate() {
            assert_eq!(
                &p[3 * i..3 * i + 3],
                &[q.x as f32, q.y as f32, q.z as f32],
                "frame {k} vertex {i}"
            );
            for a in 0..3 {
                assert!(e[a] <= p[3 * i + a] && p[3 * i + a] <= e[3 + a]);
            }
        }
    }
    // A shard writes no stage.
    let shard = dir.path().join("shard");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_tubemorph"))
        .args([
            "render",
            scene.to_str().unwrap(),
            "--out",
            shard.to_str().unwrap(),
            "--frames",
            "2..3",
            "--quiet",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    assert!(!shard.join("u.usda").exists());
}
