//! Mesh loading, writing and validation: every format on a tube built in
//! code, round trips through `write_mesh`, the bad-input fixtures in
//! `tests/data/bad/`, and the real meshes in `tests/data/meshes/` (and, when
//! the project's shared mesh folder `../shared/meshes` exists, that they are
//! its files unchanged).

use nalgebra::Point3;
use std::path::{Path, PathBuf};
use tubemorph::mesh::{analyze, load_mesh, topology, LoadedMesh, MeshError, TriMesh};
use tubemorph::output::write_mesh;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

/// A tube of `rings` rings of `around` vertices, far from the origin and with
/// coordinates that need all 17 significant digits; closed by two centre
/// vertices when `capped`.
fn tube(around: u32, rings: u32, capped: bool) -> TriMesh {
    let mut positions = Vec::new();
    for r in 0..rings {
        for k in 0..around {
            let a = std::f64::consts::TAU * k as f64 / around as f64 + 0.1 * r as f64;
            let radius = 1.0 + 0.25 * (r as f64 * 0.7).sin();
            positions.push(Point3::new(
                1234.5 + radius * a.cos(),
                -0.001 + radius * a.sin() / 3.0,
                r as f64 / 7.0,
            ));
        }
    }
    let mut triangles = Vec::new();
    for r in 0..rings - 1 {
        for k in 0..around {
            let i = r * around + k;
            let j = r * around + (k + 1) % around;
            triangles.push([i, j, j + around]);
            triangles.push([i, j + around, i + around]);
        }
    }
    if capped {
        let bottom = positions.len() as u32;
        positions.push(Point3::new(1234.5, -0.001, 0.0));
        let top = bottom + 1;
        positions.push(Point3::new(1234.5, -0.001, (rings - 1) as f64 / 7.0));
        let last = (rings - 1) * around;
        for k in 0..around {
            let k1 = (k + 1) % around;
            triangles.push([bottom, k1, k]);
            triangles.push([top, last + k, last + k1]);
        }
    }
    TriMesh::new(positions, triangles).unwrap()
}

fn f32_point(p: &Point3<f64>) -> Point3<f64> {
    p.map(|c| c as f32 as f64)
}

fn bits(points: &[Point3<f64>]) -> Vec<[u64; 3]> {
    points
        .iter()
        .map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

fn load(path: &Path) -> LoadedMesh {
    load_mesh(path).unwrap_or_else(|e| panic!("loading {}: {e}", path.display()))
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

// ------------------------------------------------------------ writers in code

fn obj_text(m: &TriMesh) -> String {
    let mut s = String::from("# tube\n");
    for p in m.positions() {
        s += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for t in m.triangles() {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

fn off_text(m: &TriMesh) -> String {
    let mut s = format!(
        "OFF\n# tube\n{} {} 0\n",
        m.positions().len(),
        m.triangles().len()
    );
    for p in m.positions() {
        s += &format!("{} {} {}\n", p.x, p.y, p.z);
    }
    for t in m.triangles() {
        s += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
    }
    s
}

/// PLY with float coordinates (f32) or double; `encoding` is ascii,
/// binary_little_endian or binary_big_endian.
fn ply_bytes(m: &TriMesh, encoding: &str, double: bool) -> Vec<u8> {
    let scalar = if double { "double" } else { "float" };
    let mut out = format!(
        "ply\nformat {encoding} 1.0\ncomment tube\nelement vertex {}\nproperty {scalar} x\n\
         property {scalar} y\nproperty {scalar} z\nproperty uchar alpha\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        m.positions().len(),
        m.triangles().len()
    )
    .into_bytes();
    let big = encoding == "binary_big_endian";
    let num = |out: &mut Vec<u8>, x: f64| match (encoding, double, big) {
        ("ascii", _, _) => out.extend(format!("{x} ").bytes()),
        (_, true, true) => out.extend(x.to_be_bytes()),
        (_, true, false) => out.extend(x.to_le_bytes()),
        (_, false, true) => out.extend((x as f32).to_be_bytes()),
        (_, false, false) => out.extend((x as f32).to_le_bytes()),
    };
    for p in m.positions() {
        for c in [p.x, p.y, p.z] {
            num(&mut out, c);
        }
        if encoding == "ascii" {
            out.extend(b"7\n");
        } else {
            out.push(7);
        }
    }
    for t in m.triangles() {
        if encoding == "ascii" {
            out.extend(format!("3 {} {} {}\n", t[0], t[1], t[2]).bytes());
        } else {
            out.push(3);
            for &i in t {
                let i = i as i32;
                out.extend(if big {
                    i.to_be_bytes()
                } else {
                    i.to_le_bytes()
                });
            }
        }
    }
    out
}

fn stl_binary(m: &TriMesh, header: &[u8]) -> Vec<u8> {
    let mut out = header.to_vec();
    out.resize(80, b' ');
    out.extend((m.triangles().len() as u32).to_le_bytes());
    for t in m.triangles() {
        out.extend([0f32; 3].iter().flat_map(|c| c.to_le_bytes()));
        for &i in t {
            let p = m.positions()[i as usize];
            for c in [p.x, p.y, p.z] {
                out.extend((c as f32).to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

fn stl_ascii(m: &TriMesh) -> String {
    let mut s = String::from("solid tube\n");
    for t in m.triangles() {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for &i in t {
            let p = f32_point(&m.positions()[i as usize]);
            s += &format!(
                "      vertex {} {} {}\n",
                p.x as f32, p.y as f32, p.z as f32
            );
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid tube\n"
}

/// glTF JSON and its binary buffer: `m` as one indexed triangle primitive,
/// placed by `nodes` (JSON node objects; node 0 is the scene root).
fn gltf_parts(m: &TriMesh, nodes: &str, uri: Option<&str>) -> (String, Vec<u8>) {
    let mut bin = Vec::new();
    for p in m.positions() {
        for c in [p.x, p.y, p.z] {
            bin.extend((c as f32).to_le_bytes());
        }
    }
    let pos_len = bin.len();
    for t in m.triangles() {
        for &i in t {
            bin.extend(i.to_le_bytes());
        }
    }
    let idx_len = bin.len() - pos_len;
    let (lo, hi) = m.bounding_box().unwrap();
    let uri = uri.map_or(String::new(), |u| format!(r#", "uri": "{u}""#));
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
  "nodes": {nodes},
  "meshes": [{{"name": "tube", "primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}},
             {{"attributes": {{"POSITION": 0}}, "mode": 1}}]}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": {nv}, "type": "VEC3",
      "min": [{}, {}, {}], "max": [{}, {}, {}]}},
    {{"bufferView": 1, "componentType": 5125, "count": {ni}, "type": "SCALAR"}}],
  "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": {pos_len}}},
                  {{"buffer": 0, "byteOffset": {pos_len}, "byteLength": {idx_len}}}],
  "buffers": [{{"byteLength": {total}{uri}}}]}}"#,
        lo.x as f32,
        lo.y as f32,
        lo.z as f32,
        hi.x as f32,
        hi.y as f32,
        hi.z as f32,
        nv = m.positions().len(),
        ni = 3 * m.triangles().len(),
        total = bin.len(),
    );
    (json, bin)
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(b);
    out
}

// ------------------------------------------------------------------ formats

#[test]
fn a_hand_built_mesh_is_checked_when_it_is_made() {
    // The same checks as a file gets, at the boundary: a bad index or a NaN
    // is an error naming the triangle / vertex, so nothing downstream
    // (`Rig::build`, `extract_skeleton`) ever sees such a mesh.
    let good = tube(12, 6, false);
    let (positions, mut triangles) = good.clone().into_parts();
    let n = positions.len();
    triangles[17][2] = n as u32;
    let err = TriMesh::new(positions.clone(), triangles).unwrap_err();
    assert!(
        matches!(err, MeshError::IndexOutOfRange { triangle: 17, index, vertices } if index as usize == n && vertices == n),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        format!("triangle 17 refers to vertex {n}, but the mesh has {n} vertices")
    );

    let mut nan = positions.clone();
    nan[5].y = f64::NAN;
    let err = TriMesh::new(nan, good.triangles().to_vec()).unwrap_err();
    assert!(
        matches!(err, MeshError::NonFinitePosition { vertex: 5 }),
        "{err:?}"
    );
    assert_eq!(err.to_string(), "vertex 5 has a non-finite coordinate");

    // What the loaders keep, `new` keeps: a triangle with a repeated index.
    let mut repeated = good.triangles().to_vec();
    repeated.push([0, 0, 1]);
    let m = TriMesh::new(positions.clone(), repeated.clone()).unwrap();
    assert_eq!(m.triangles(), &repeated[..]);
    assert_eq!(m.positions(), &positions[..]);

    // The positions can move, not grow; the parts come back unchanged.
    let mut moved = good.clone();
    moved.positions_mut()[0].x += 1.0;
    assert_eq!(moved.positions()[0].x, good.positions()[0].x + 1.0);
    assert_eq!(
        good.clone().into_parts(),
        (positions, good.triangles().to_vec())
    );
}

#[test]
fn every_format_loads_the_tube() {
    let m = tube(9, 6, true);
    let dir = tempfile::tempdir().unwrap();
    let put = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let f32_positions: Vec<_> = m.positions().iter().map(f32_point).collect();

    // Exact f64 formats: positions bit-identical, faces identical.
    for path in [
        put("tube.obj", obj_text(&m).as_bytes()),
        put("tube.OFF", off_text(&m).as_bytes()),
        put("tube_ascii.ply", &ply_bytes(&m, "ascii", true)),
        put("tube_le.ply", &ply_bytes(&m, "binary_little_endian", true)),
        put("tube_be.Ply", &ply_bytes(&m, "binary_big_endian", true)),
    ] {
        let l = load(&path);
        assert_eq!(bits(l.mesh.positions()), bits(m.positions()), "{path:?}");
        assert_eq!(l.mesh.triangles(), m.triangles(), "{path:?}");
        assert!(l.welded_from.is_none());
    }
    // f32 formats with shared vertices.
    let (json, bin) = gltf_parts(&m, r#"[{"mesh": 0}]"#, None);
    let (json_uri, _) = gltf_parts(
        &m,
        r#"[{"mesh": 0}]"#,
        Some(&format!(
            "data:application/octet-stream;base64,{}",
            base64(&bin)
        )),
    );
    for path in [
        put(
            "tube_le_f32.ply",
            &ply_bytes(&m, "binary_little_endian", false),
        ),
        put(
            "tube_be_f32.ply",
            &ply_bytes(&m, "binary_big_endian", false),
        ),
        put("tube.glb", &glb(&json, &bin)),
        put("tube.gltf", json_uri.as_bytes()),
    ] {
        let l = load(&path);
        assert_eq!(l.mesh.positions(), f32_positions, "{path:?}");
        assert_eq!(l.mesh.triangles(), m.triangles(), "{path:?}");
    }
    // STL: corners welded back to the tube's vertices (in first-use order).
    for path in [
        put("tube_bin.stl", &stl_binary(&m, b"binary tube")),
        put(
            "tube_solid_header.STL",
            &stl_binary(&m, b"solid but binary"),
        ),
        put("tube_ascii.stl", stl_ascii(&m).as_bytes()),
    ] {
        let l = load(&path);
        assert_eq!(l.mesh.positions().len(), m.positions().len(), "{path:?}");
        assert_eq!(l.mesh.triangles().len(), m.triangles().len());
        for (t, (a, b)) in l.mesh.triangles().iter().zip(m.triangles()).enumerate() {
            for k in 0..3 {
                assert_eq!(
                    l.mesh.positions()[a[k] as usize],
                    f32_positions[b[k] as usize],
                    "triangle {t}"
                );
            }
        }
        assert!(l.notes[0].contains(&format!(
            "{} STL corners into {} vertices",
            3 * m.triangles().len(),
            m.positions().len()
        )));
    }
}

#[test]
fn stl_welding_map_is_corner_to_vertex() {
    let m = tube(7, 4, false);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.stl");
    std::fs::write(&p, stl_binary(&m, b"x")).unwrap();
    let l = load(&p);
    let map = l.welded_from.as_ref().unwrap();
    assert_eq!(map.len(), 3 * m.triangles().len());
    for (t, tri) in l.mesh.triangles().iter().enumerate() {
        assert_eq!(&map[3 * t..3 * t + 3], tri);
    }
    // Order of first appearance: the map's first occurrences are 0, 1, 2, ...
    let mut next = 0;
    for &v in map {
        assert!(v <= next);
        if v == next {
            next += 1;
        }
    }
    assert_eq!(next as usize, l.mesh.positions().len());
    // Welding means original vertex ↔ welded vertex is a bijection.
    let mut seen = vec![None; m.positions().len()];
    for (a, b) in m.triangles().iter().zip(l.mesh.triangles()) {
        for k in 0..3 {
            let prev = seen[a[k] as usize].replace(b[k]);
            assert!(prev.is_none() || prev == Some(b[k]));
        }
    }
}

#[test]
fn write_mesh_round_trips() {
    let m = tube(11, 5, true);
    // Deformed positions differ from the rest mesh's: write those.
    let moved: Vec<_> = m
        .positions()
        .iter()
        .map(|p| Point3::new(p.x.sqrt(), p.y * std::f64::consts::PI, -p.z / 3.0))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    for name in ["out.obj", "out.ply", "out.off"] {
        let p = dir.path().join(name);
        write_mesh(&p, &m, &moved).unwrap();
        let l = load(&p);
        assert_eq!(bits(l.mesh.positions()), bits(&moved), "{name}");
        assert_eq!(l.mesh.triangles(), m.triangles(), "{name}");
    }
    let p = dir.path().join("out.stl");
    write_mesh(&p, &m, &moved).unwrap();
    let l = load(&p);
    assert_eq!(l.mesh.positions().len(), m.positions().len());
    for (a, b) in l.mesh.triangles().iter().zip(m.triangles()) {
        for k in 0..3 {
            assert_eq!(
                l.mesh.positions()[a[k] as usize],
                f32_point(&moved[b[k] as usize])
            );
        }
    }
    let p = dir.path().join("out.glb");
    write_mesh(&p, &m, &moved).unwrap();
    let l = load(&p);
    assert_eq!(l.mesh.triangles(), m.triangles());
    for (a, b) in l.mesh.positions().iter().zip(&moved) {
        assert!(
            (a - b).norm() <= 1e-6 * (1.0 + b.coords.norm()),
            "{a} vs {b}"
        );
    }
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(names.iter().all(|n| n.starts_with("out.")), "{names:?}");

    let e = write_mesh(&dir.path().join("out.gltf"), &m, &moved).unwrap_err();
    assert!(matches!(e, MeshError::UnsupportedWriteFormat { .. }));
    let e = write_mesh(&dir.path().join("no/such/dir/out.obj"), &m, &moved).unwrap_err();
    assert!(matches!(e, MeshError::Io { .. }) && e.to_string().contains("out.obj"));
}

#[test]
fn obj_with_texture_coordinates_keeps_vertex_order() {
    // A quad strip whose seam needs two uv per position: a single-index
    // loader would duplicate positions; we keep the 6 `v` in file order.
    let text = "mtllib missing.mtl\no strip\n\
        v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n\
        vt 0 0\nvt 0.5 0\nvt 1 0\nvt 0 1\nvt 0.5 1\nvt 1 1\nvt 0.9 0.9\n\
        vn 0 0 1\nvn 0 0 -1\nusemtl skin\ng body\ns off\n\
        f 1/1/1 2/2/1 5/5/1 4/4/1\nf 2/7/2 3/3/2 6/6/2 5/5/2\n\
        f 1//1 2//1 5//1\nf -6/1 -5/2 -2/5\n";
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("uv.obj");
    std::fs::write(&p, text).unwrap();
    let l = load(&p);
    let xs: Vec<_> = l.mesh.positions().iter().map(|p| (p.x, p.y)).collect();
    assert_eq!(
        xs,
        vec![(0., 0.), (1., 0.), (2., 0.), (0., 1.), (1., 1.), (2., 1.)]
    );
    assert_eq!(
        l.mesh.triangles(),
        vec![
            [0, 1, 4],
            [0, 4, 3],
            [1, 2, 5],
            [1, 5, 4],
            [0, 1, 4],
            [0, 1, 4]
        ]
    );
}

#[test]
fn gltf_node_transforms_are_applied() {
    let m = tube(6, 3, false);
    // Root: translate + uniform scale 2; child: a mirror matrix (x → −x)
    // instancing the same mesh again; the mirrored copy's triangles flip.
    let nodes = r#"[{"translation": [10, 0, 0], "scale": [2, 2, 2], "children": [1]},
        {"matrix": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,5,0,1], "mesh": 0}]"#;
    let (json, bin) = gltf_parts(&m, nodes, None);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("nodes.glb");
    std::fs::write(&p, glb(&json, &bin)).unwrap();
    let l = load(&p);
    assert_eq!(l.mesh.positions().len(), m.positions().len());
    for (a, b) in l.mesh.positions().iter().zip(m.positions()) {
        let b = f32_point(b);
        // world = T(10,0,0)·S(2)·M·p with M = mirror-x then translate y by 5.
        let expected = Point3::new(10.0 - 2.0 * b.x, 2.0 * (b.y + 5.0), 2.0 * b.z);
        assert!((a - expected).norm() < 1e-9, "{a} vs {expected}");
    }
    let flipped: Vec<_> = m.triangles().iter().map(|t| [t[0], t[2], t[1]]).collect();
    assert_eq!(l.mesh.triangles(), flipped);
    // The line primitive beside the triangles is skipped with a note.
    assert!(
        l.notes.iter().any(|n| n.contains("skipped 1 non-triangle")),
        "{:?}",
        l.notes
    );

    // Two scene nodes instancing the mesh: concatenated in traversal order.
    let nodes = r#"[{"children": [1, 2]}, {"mesh": 0, "translation": [0, 0, 1]}, {"mesh": 0}]"#;
    let (json, bin) = gltf_parts(&m, nodes, None);
    let p = dir.path().join("twice.glb");
    std::fs::write(&p, glb(&json, &bin)).unwrap();
    let l = load(&p);
    let n = m.positions().len();
    assert_eq!(l.mesh.positions().len(), 2 * n);
    assert_eq!(l.mesh.positions()[0].z, m.positions()[0].z + 1.0);
    assert_eq!(l.mesh.positions()[n], f32_point(&m.positions()[0]));
    assert_eq!(l.mesh.triangles()[m.triangles().len()][0], n as u32);
    assert_eq!(analyze(&l.mesh).component_sizes, vec![n, n]);
}

// -------------------------------------------------------------- bad inputs

fn bad_files() -> Vec<PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(Path::new(DATA).join("bad"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
}

#[test]
fn bad_inputs_fail_with_the_file_name() {
    let files = bad_files();
    assert!(files.len() >= 10, "{files:?}");
    for path in &files {
        let result = std::panic::catch_unwind(|| load_mesh(path));
        let Ok(result) = result else {
            panic!("load_mesh panicked on {}", path.display());
        };
        let name = path.file_name().unwrap().to_str().unwrap();
        match result {
            Ok(l) => panic!("{name} loaded: {} vertices", l.mesh.positions().len()),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(name), "{name}: {msg}");
                assert!(!msg.contains('\n'), "{name}: multi-line message {msg:?}");
                eprintln!("{msg}");
            }
        }
    }
}

#[test]
fn bad_inputs_give_the_right_error() {
    let bad = |name: &str| load_mesh(&Path::new(DATA).join("bad").join(name)).unwrap_err();
    assert!(matches!(bad("empty.obj"), MeshError::Empty { .. }));
    let e = bad("garbage.obj");
    assert!(matches!(e, MeshError::Parse { .. }) && e.to_string().contains("line 1"));
    assert!(matches!(
        bad("index_out_of_range.obj"),
        MeshError::BadIndex {
            face: 1,
            index: 5,
            vertices: 4,
            ..
        }
    ));
    assert!(matches!(
        bad("nan_vertex.obj"),
        MeshError::NonFinite { vertex: 1, .. }
    ));
    assert!(bad("truncated.stl").to_string().contains("truncated"));
    assert!(matches!(bad("truncated.ply"), MeshError::Parse { .. }));
    assert!(matches!(bad("no_faces.ply"), MeshError::Empty { .. }));
    assert!(matches!(
        bad("bad_index.ply"),
        MeshError::BadIndex {
            face: 0,
            index: 7,
            vertices: 3,
            ..
        }
    ));
    assert!(bad("wrong_counts.off")
        .to_string()
        .contains("promises 5 vertices and 2 faces"));
    assert!(matches!(
        bad("unknown_extension.xyz"),
        MeshError::UnsupportedFormat { .. }
    ));
    assert!(matches!(bad("bad_json.gltf"), MeshError::Parse { .. }));
    assert!(matches!(bad("truncated.glb"), MeshError::Parse { .. }));
    assert!(matches!(bad("points_only.gltf"), MeshError::Empty { .. }));

    let missing = Path::new(DATA).join("bad").join("does_not_exist.obj");
    let e = load_mesh(&missing).unwrap_err();
    assert!(matches!(e, MeshError::Io { .. }));
    assert!(e.to_string().contains("does_not_exist.obj"));
}

#[test]
fn truncated_inputs_never_panic() {
    // Every prefix of valid files in every format fails cleanly or loads.
    let m = tube(5, 3, true);
    let (json, bin) = gltf_parts(&m, r#"[{"mesh": 0}]"#, None);
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("a.obj", obj_text(&m).into_bytes()),
        ("a.off", off_text(&m).into_bytes()),
        ("a.ply", ply_bytes(&m, "ascii", false)),
        ("b.ply", ply_bytes(&m, "binary_little_endian", true)),
        ("c.ply", ply_bytes(&m, "binary_big_endian", false)),
        ("a.stl", stl_binary(&m, b"solid x")),
        ("b.stl", stl_ascii(&m).into_bytes()),
        ("a.glb", glb(&json, &bin)),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in files {
        let p = dir.path().join(name);
        for cut in (0..bytes.len()).step_by((bytes.len() / 97).max(1)) {
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let r = std::panic::catch_unwind(|| load_mesh(&p));
            assert!(r.is_ok(), "{name} cut at {cut} panicked");
            if let Ok(Err(e)) = r {
                assert!(e.to_string().contains(name));
            }
        }
    }
}

// -------------------------------------------------------------- real meshes

/// One row of a SOURCES.md mesh table.
struct SourceRow {
    file: String,
    vertices: usize,
    faces: usize,
    components: usize,
    boundary_loops: usize,
    /// From "genus g" in the "watertight / ends" column (none for the non-manifold mesh).
    genus: Option<usize>,
}

/// The mesh table of a SOURCES.md: V (after welding), F, components, and the
/// number of boundary loops from the "watertight / ends" column ("closed" is
/// 0; "(2 loops)", "(1 loop, …)", "in 6 small loops" give the number) and
/// the genus it names.
fn sources_table(path: &Path) -> Vec<SourceRow> {
    let text = std::fs::read_to_string(path).unwrap();
    let first_int = |s: &str| -> usize {
        s.trim()
            .split(|c: char| !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let loops = |s: &str| -> usize {
        let words: Vec<&str> = s
            .split(|c: char| !c.is_ascii_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect();
        let Some(at) = words.iter().position(|w| w.starts_with("loop")) else {
            return 0;
        };
        words[at.saturating_sub(2)..at]
            .iter()
            .rev()
            .find_map(|w| w.parse().ok())
            .unwrap_or(0)
    };
    let genus = |s: &str| -> Option<usize> {
        let at = s.find("genus ")?;
        Some(first_int(&s[at + "genus ".len()..]))
    };
    text.lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| file"))
        .map(|l| {
            let cells: Vec<&str> = l.split('|').collect();
            SourceRow {
                file: cells[1].trim().to_string(),
                vertices: first_int(cells[4]),
                faces: first_int(cells[5]),
                components: first_int(cells[6]),
                boundary_loops: loops(cells[7]),
                genus: genus(cells[7]),
            }
        })
        .collect()
}

/// The project's shared mesh folder, beside the repository, when it exists.
const SHARED_MESHES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/meshes");

/// Undirected edges of a mesh.
fn edge_count(mesh: &TriMesh) -> usize {
    let mut edges: Vec<(u32, u32)> = mesh
        .triangles()
        .iter()
        .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges.len()
}

#[test]
fn bundled_meshes_match_sources() {
    let table = sources_table(&Path::new(DATA).join("meshes/SOURCES.md"));
    // Every mesh of the shared folder is bundled (all thirteen).
    assert_eq!(table.len(), 13);
    let mut files: Vec<String> = std::fs::read_dir(Path::new(DATA).join("meshes"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f != "SOURCES.md")
        .collect();
    files.sort();
    let mut named: Vec<String> = table.iter().map(|r| r.file.clone()).collect();
    named.sort();
    assert_eq!(
        files, named,
        "tests/data/meshes holds exactly the meshes SOURCES.md lists"
    );
    for row in &table {
        let name = &row.file;
        let path = Path::new(DATA).join("meshes").join(name);
        let l = load(&path);
        let r = analyze(&l.mesh);
        eprintln!("{name}: {r:?} notes {:?}", l.notes);
        assert_eq!(r.vertices, row.vertices, "{name}");
        assert_eq!(r.faces, row.faces, "{name}");
        assert_eq!(r.component_sizes.len(), row.components, "{name}");
        assert_eq!(r.boundary_loops, row.boundary_loops, "{name}");
        let non_manifold = if name.contains("nonmanifold") { 195 } else { 0 };
        assert_eq!(r.non_manifold_edges, non_manifold, "{name}");
        assert_eq!(r.unreferenced_vertices, 0, "{name}");
        assert_eq!(r.degenerate_faces + r.duplicate_faces, 0, "{name}");
        if name.ends_with(".stl") {
            assert_eq!(l.welded_from.as_ref().unwrap().len(), 3 * row.faces);
        }
        // Closed meshes are watertight: every edge borders exactly two faces.
        let edges = edge_count(&l.mesh);
        if row.boundary_loops == 0 && non_manifold == 0 {
            assert_eq!(2 * edges, 3 * row.faces, "{name}: not watertight");
        }
        // Euler: V − E + F = 2·components − 2·genus − boundary loops.
        if let Some(g) = row.genus {
            let chi = row.vertices as i64 - edges as i64 + row.faces as i64;
            let want = 2 * row.components as i64 - 2 * g as i64 - row.boundary_loops as i64;
            assert_eq!(chi, want, "{name}: χ for genus {g}");
        } else {
            assert!(
                name.contains("nonmanifold"),
                "{name}: no genus in SOURCES.md"
            );
        }
        let (lo, hi) = l.mesh.bounding_box().unwrap();
        assert!(lo.iter().chain(hi.iter()).all(|x| x.is_finite()), "{name}");
        assert!((hi - lo).min() > 0.0, "{name}: flat bounds {lo} {hi}");
    }
    // SOURCES.md: 195 non-manifold edges, 58 boundary edges in 6 small loops.
    let hubmap = load(&Path::new(DATA).join("meshes/colon_hubmap_nonmanifold.obj"));
    assert_eq!(topology::boundary_edges(&hubmap.mesh).len(), 58);
    // The two sizes SOURCES.md gives: the trunk 195 long with a base of
    // Ø ≈ 26; the bellows 5.0 long, Ø 4.5.
    let extents = |name: &str| {
        let (lo, hi) = load(&Path::new(DATA).join("meshes").join(name))
            .mesh
            .bounding_box()
            .unwrap();
        let mut e: Vec<f64> = (hi - lo).iter().copied().collect();
        e.sort_by(f64::total_cmp);
        e
    };
    let trunk = extents("trunk_tapered.stl");
    assert!((trunk[2] - 195.0).abs() < 2.0, "trunk {trunk:?}");
    assert!((trunk[1] - 26.0).abs() < 2.0, "trunk {trunk:?}");
    let bellows = extents("bellows_accordion.stl");
    assert!(
        (bellows[0] - 4.5).abs() < 0.1 && (bellows[1] - 4.5).abs() < 0.1,
        "bellows {bellows:?}"
    );
    assert!((bellows[2] - 5.0).abs() < 0.1, "bellows {bellows:?}");
    // The snake keeps its `v` order despite `vt` and quads.
    let snake = load(&Path::new(DATA).join("meshes/snake_coiled.obj"));
    let text = std::fs::read_to_string(Path::new(DATA).join("meshes/snake_coiled.obj")).unwrap();
    let first_v = text.lines().find(|l| l.starts_with("v ")).unwrap();
    let xyz: Vec<f64> = first_v[2..]
        .split_whitespace()
        .map(|t| t.parse().unwrap())
        .collect();
    assert_eq!(
        snake.mesh.positions()[0],
        Point3::new(xyz[0], xyz[1], xyz[2])
    );
    let loops = topology::boundary_loops(
        &load(&Path::new(DATA).join("meshes/colon_transverse_open.obj")).mesh,
    );
    assert_eq!(loops.len(), 2);

    // Extra, where the shared mesh folder exists: the bundled files are its
    // files, byte for byte, and its table gives the same counts.
    let shared = Path::new(SHARED_MESHES);
    if !shared.is_dir() {
        eprintln!("{SHARED_MESHES} does not exist: the bundled meshes alone were checked");
        return;
    }
    for row in &table {
        let (a, b) = (
            std::fs::read(Path::new(DATA).join("meshes").join(&row.file)).unwrap(),
            std::fs::read(shared.join(&row.file)).unwrap(),
        );
        assert!(a == b, "{} differs from the shared copy", row.file);
    }
    let theirs = sources_table(&shared.join("SOURCES.md"));
    assert_eq!(theirs.len(), table.len());
    for a in &table {
        let b = theirs.iter().find(|b| b.file == a.file).expect(&a.file);
        assert_eq!(
            (a.vertices, a.faces, a.components, a.boundary_loops, a.genus),
            (b.vertices, b.faces, b.components, b.boundary_loops, b.genus),
            "{}",
            a.file
        );
    }
}

#[test]
fn gltf_strips_fans_and_files_without_scenes() {
    // Four corners of a unit square, drawn as a strip (node 0, moved up by
    // 1 through its parent) and as a fan (node 2); no `scene` or `scenes`:
    // the parentless nodes 1 and 2 are the roots.
    let square: Vec<u8> = [0f32, 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0.]
        .iter()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}},
  "nodes": [{{"mesh": 0}}, {{"children": [0], "translation": [0, 0, 1]}}, {{"mesh": 1}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "mode": 5}}]}},
             {{"primitives": [{{"attributes": {{"POSITION": 0}}, "mode": 6}}]}}],
  "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                 "min": [0, 0, 0], "max": [1, 1, 0]}}],
  "bufferViews": [{{"buffer": 0, "byteLength": 48}}],
  "buffers": [{{"byteLength": 48, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        base64(&square)
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("strips.gltf");
    std::fs::write(&p, json).unwrap();
    let l = load(&p);
    assert_eq!(l.mesh.positions().len(), 8);
    assert_eq!(l.mesh.positions()[3], Point3::new(1.0, 1.0, 1.0));
    assert_eq!(l.mesh.positions()[7], Point3::new(1.0, 1.0, 0.0));
    assert_eq!(
        l.mesh.triangles(),
        vec![[0, 1, 2], [2, 1, 3], [4, 5, 6], [4, 6, 7]]
    );
    assert!(
        l.notes.iter().any(|n| n.contains("converted 2")),
        "{:?}",
        l.notes
    );
}
