//! Issue 9: meshes as exporters write them — UV seams, duplicate positions
//! and faces, texture coordinates that differ from positions, textured GLBs.
//!
//! Every check compares with the tube the file came from (its welded copy):
//! results equal to 1e-9 of the bounding-box diagonal, copies of a seam
//! vertex bit-identical, no new self-intersecting faces, attributes byte for
//! byte. GLBs are also left in `out/exported_check/` for the Khronos
//! validator (CI: `tools/validate_gltf.sh out/exported_check`).

use nalgebra::Point3;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tubemorph::curve::target::ResolvedTarget;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::attributes::{Attributes, ImageSource};
use tubemorph::mesh::exported::{exported_tube, ExportedTube};
use tubemorph::mesh::{intersect, load_mesh, procedural, Surface, TriMesh};
use tubemorph::output::write_surface;
use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};
use tubemorph::unfold::{unfold_positions, Slit, SlitChoice};

fn check_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("out/exported_check");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn target(text: &str) -> ResolvedTarget {
    Target::parse(text)
        .unwrap()
        .load_files(Path::new("."))
        .unwrap()
}

fn max_dev(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// A deterministic shuffle of `ExportedTube`'s vertices (exporters order
/// vertices as they like), so the welded numbering differs from the tube's.
fn shuffled(e: &ExportedTube) -> ExportedTube {
    let n = e.mesh.positions().len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for i in (1..n).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        order.swap(i, (state % (i as u64 + 1)) as usize);
    }
    // New vertex k is old vertex order[k].
    let mut new_of = vec![0u32; n];
    for (k, &o) in order.iter().enumerate() {
        new_of[o as usize] = k as u32;
    }
    let mut attributes = e.attributes.gathered(&order);
    attributes.face_groups = e.attributes.face_groups.clone();
    ExportedTube {
        mesh: TriMesh::new(
            order
                .iter()
                .map(|&o| e.mesh.positions()[o as usize])
                .collect(),
            e.mesh
                .triangles()
                .iter()
                .map(|t| t.map(|v| new_of[v as usize]))
                .collect(),
        )
        .unwrap(),
        attributes,
        original_of: order.iter().map(|&o| e.original_of[o as usize]).collect(),
    }
}

/// Copies of one original vertex hold bit-identical positions.
fn assert_copies_identical(positions: &[Point3<f64>], original_of: &[u32]) {
    let mut first: std::collections::HashMap<u32, Point3<f64>> = Default::default();
    for (p, &o) in positions.iter().zip(original_of) {
        let q = *first.entry(o).or_insert(*p);
        assert_eq!(
            [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()],
            [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()],
            "copies of vertex {o} differ"
        );
    }
}

/// `e` welded (its welded copy, as one would write it: first appearance order),
/// and for each of `e`'s vertices its vertex in the copy.
fn welded_copy(e: &ExportedTube) -> (TriMesh, Vec<u32>) {
    let w = tubemorph::mesh::Weld::new(&e.mesh, 1e-12);
    (w.mesh.clone(), w.welded_of.clone())
}

#[test]
fn seamed_tubes_deform_like_their_welded_copy() {
    // In the exporter's order (the welded copy is the tube itself), and shuffled.
    for (capped, shuffle) in [(true, false), (false, false), (true, true)] {
        let tube = procedural::arc_tube(0.6, 4.0, 2.5, 24, 120, capped);
        let e = exported_tube(&tube);
        let e = if shuffle { shuffled(&e) } else { e };
        assert_eq!(
            tubemorph::mesh::topology::connected_components(&e.mesh).count(),
            if capped { 3 } else { 1 },
            "the file's own islands"
        );
        let (copy, copy_of) = welded_copy(&e);
        if !shuffle {
            assert_eq!(copy, tube.mesh, "the welded copy is the tube");
        }
        let clean = Rig::build(&copy, &RigSettings::default()).unwrap();
        let seamed = Rig::build(&e.mesh, &RigSettings::default()).unwrap();
        assert_eq!(
            seamed.weld().welded_vertices(),
            e.mesh.positions().len() - tube.mesh.positions().len()
        );
        let diag = tube.mesh.diagonal();
        assert!(
            (clean.skeleton.length() - seamed.skeleton.length()).abs() < 1e-9 * diag,
            "centerline {} vs {}",
            seamed.skeleton.length(),
            clean.skeleton.length()
        );
        for text in ["Line()", "Helix(radius: 2.0, pitch: 2.5)", "Source"] {
            let a = clean.deform(&target(text), &|x| 0.5 * x, 1.0).unwrap();
            let b = seamed.deform(&target(text), &|x| 0.5 * x, 1.0).unwrap();
            assert_eq!(b.positions.len(), e.mesh.positions().len());
            let expected: Vec<Point3<f64>> =
                copy_of.iter().map(|&o| a.positions[o as usize]).collect();
            let dev = max_dev(&b.positions, &expected);
            assert!(dev <= 1e-9 * diag, "{text} capped {capped}: {dev:e}");
            assert_copies_identical(&b.positions, &e.original_of);
            let new = intersect::new_self_intersecting_faces(
                e.mesh.positions(),
                &b.positions,
                e.mesh.triangles(),
            );
            assert_eq!(new, 0, "{text} capped {capped}: new self-intersections");
            assert_eq!(
                b.safety.refused(),
                a.safety.refused(),
                "{text}: same verdict as the welded copy"
            );
        }
    }
}

/// The accessor bytes (element by element, strides removed) of attribute `name`.
fn attribute_bytes(path: &Path, name: &str) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = g.blob.as_ref().unwrap();
    let prim = g.meshes().next().unwrap().primitives().next().unwrap();
    let a = prim
        .attributes()
        .find(|(s, _)| s.to_string() == name)
        .unwrap_or_else(|| panic!("{}: no {name}", path.display()))
        .1;
    let view = a.view().unwrap();
    let element = a.size();
    let stride = view.stride().unwrap_or(element);
    let start = view.offset() + a.offset();
    (0..a.count())
        .flat_map(|i| blob[start + i * stride..start + i * stride + element].to_vec())
        .collect()
}

fn glb_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap();
    let glb = gltf::binary::Glb::from_slice(&bytes).unwrap();
    serde_json::from_slice(&glb.json).unwrap()
}

fn write_exported(dir: &Path, name: &str, e: &ExportedTube) -> PathBuf {
    let path = dir.join(name);
    let surface = Surface::new(
        e.mesh.triangles().to_vec(),
        e.mesh.positions().len(),
        e.attributes.clone(),
        None,
    );
    write_surface(&path, &surface, e.mesh.positions()).unwrap();
    path
}

#[test]
fn textured_glb_keeps_texcoords_colours_material_and_smooth_seams() {
    let dir = check_dir();
    let tube = procedural::helix_tube(0.5, 2.0, 2.2, 1.5, 24, 160, true);
    let e = exported_tube(&tube);
    let input = write_exported(&dir, "textured_input.glb", &e);
    let loaded = load_mesh(&input).unwrap();
    assert_eq!(loaded.mesh.positions().len(), e.mesh.positions().len());
    assert_eq!(loaded.mesh.triangles(), e.mesh.triangles());
    assert_eq!(loaded.attributes.texcoords.len(), 1);
    assert_eq!(loaded.attributes.face_groups.len(), 1);
    let m = loaded.attributes.materials.as_ref().unwrap();
    assert_eq!(m.images[0].source, ImageSource::Embedded);
    assert_eq!(
        m.images[0].bytes,
        e.attributes.materials.as_ref().unwrap().images[0].bytes
    );

    let rig = Rig::build(&loaded.mesh, &RigSettings::default()).unwrap();
    let d = rig.deform(&target("Line()"), &|_| 0.0, 1.0).unwrap();
    assert!(!d.safety.refused());
    let out = dir.join("textured_line.glb");
    let surface = Surface::welded(rig.weld(), loaded.attributes.clone());
    write_surface(&out, &surface, &d.positions).unwrap();

    for name in ["TEXCOORD_0", "COLOR_0"] {
        assert_eq!(
            attribute_bytes(&out, name),
            attribute_bytes(&input, name),
            "{name} byte for byte"
        );
    }
    let j = glb_json(&out);
    assert_eq!(j["materials"][0]["name"], "skin");
    assert_eq!(j["textures"].as_array().unwrap().len(), 1);
    assert_eq!(j["meshes"][0]["primitives"][0]["material"], 0);
    // The seam copies: same position, and the same normal (no shading crease).
    let back = load_mesh(&out).unwrap();
    assert_eq!(
        back.mesh.triangles(),
        e.mesh.triangles(),
        "faces and order kept"
    );
    let normals = attribute_bytes(&out, "NORMAL");
    let normal = |v: usize| &normals[12 * v..12 * v + 12];
    let positions = attribute_bytes(&out, "POSITION");
    let position = |v: usize| &positions[12 * v..12 * v + 12];
    let mut first: std::collections::HashMap<u32, usize> = Default::default();
    let mut seams = 0;
    for (v, &o) in e.original_of.iter().enumerate() {
        let f = *first.entry(o).or_insert(v);
        if f != v {
            seams += 1;
            assert_eq!(position(v), position(f), "position of copy {v} of {o}");
            assert_eq!(normal(v), normal(f), "normal of copy {v} of {o}");
        }
    }
    assert!(seams > 160, "{seams} seam copies");
    // The embedded image, copied.
    assert_eq!(
        load_mesh(&out)
            .unwrap()
            .attributes
            .materials
            .unwrap()
            .images[0]
            .bytes,
        m.images[0].bytes
    );
}

/// An OBJ whose `vt` indices differ from its `v` indices (the seam needs two
/// `vt` per position): `v` are the tube's own vertices, `vt` the exporter's.
fn obj_with_seam(tube: &procedural::ProceduralTube) -> (String, ExportedTube) {
    let e = exported_tube(tube);
    let mut text = String::from("# a tube with a UV seam\nmtllib tube.mtl\no tube\n");
    for p in tube.mesh.positions() {
        text += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    for uv in &e.attributes.texcoords[0].values {
        text += &format!("vt {} {}\n", uv[0], uv[1]);
    }
    text += "usemtl skin\n";
    for (t, s) in tube.mesh.triangles().iter().zip(e.mesh.triangles()) {
        text += &format!(
            "f {}/{} {}/{} {}/{}\n",
            t[0] + 1,
            s[0] + 1,
            t[1] + 1,
            s[1] + 1,
            t[2] + 1,
            s[2] + 1
        );
    }
    (text, e)
}

#[test]
fn obj_vt_indices_survive_obj_and_split_for_glb() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::arc_tube(0.5, 3.0, 2.0, 20, 100, true);
    let (text, e) = obj_with_seam(&tube);
    let path = dir.path().join("tube.obj");
    std::fs::write(&path, &text).unwrap();
    let loaded = load_mesh(&path).unwrap();
    assert_eq!(loaded.mesh, tube.mesh, "v order and faces are the file's");
    let uv = &loaded.attributes.texcoords[0];
    assert_eq!(uv.values, e.attributes.texcoords[0].values);
    assert_eq!(uv.corners.as_deref().unwrap(), e.mesh.triangles());

    let rig = Rig::build(&loaded.mesh, &RigSettings::default()).unwrap();
    let d = rig
        .deform(
            &target("Sine(amplitude: 1.0, wavelength: 6.0)"),
            &|_| 0.0,
            1.0,
        )
        .unwrap();
    let surface = Surface::welded(rig.weld(), loaded.attributes.clone());
    // OBJ → OBJ: the same v order, the same vt list, the same f v/vt corners.
    let out = dir.path().join("out.obj");
    write_surface(&out, &surface, &d.positions).unwrap();
    let written = std::fs::read_to_string(&out).unwrap();
    let lines = |k: &str| -> Vec<String> {
        written
            .lines()
            .chain(std::iter::empty())
            .filter(|l| l.starts_with(k))
            .map(str::to_owned)
            .collect()
    };
    let input_lines = |k: &str| -> Vec<String> {
        text.lines()
            .filter(|l| l.starts_with(k))
            .map(str::to_owned)
            .collect()
    };
    assert_eq!(lines("vt "), input_lines("vt "));
    assert_eq!(lines("f "), input_lines("f "));
    let back = load_mesh(&out).unwrap();
    assert_eq!(back.mesh.positions(), d.positions, "positions bit for bit");
    assert_eq!(back.attributes.texcoords, loaded.attributes.texcoords);

    // OBJ → GLB: split by (v, vt) pair; the first #V are the OBJ's v in order.
    let glb = dir.path().join("out.glb");
    write_surface(&glb, &surface, &d.positions).unwrap();
    let g = load_mesh(&glb).unwrap();
    let n = tube.mesh.positions().len();
    let split = surface.split().expect("the seam splits vertices");
    assert_eq!(g.mesh.positions().len(), split.vertex_of.len());
    assert_eq!(
        g.mesh.positions().len(),
        e.mesh.positions().len(),
        "as an exporter splits it"
    );
    for k in 0..g.mesh.positions().len() {
        let v = split.vertex_of[k] as usize;
        assert!(k >= n || v == k, "vertex {k} < #V is v {k}");
        let p = d.positions[v];
        let q = g.mesh.positions()[k];
        assert_eq!(
            [q.x as f32, q.y as f32, q.z as f32],
            [p.x as f32, p.y as f32, p.z as f32]
        );
        let uv = g.attributes.texcoords[0].values[k];
        let want = loaded.attributes.texcoords[0].values[split.corner_value[k] as usize];
        assert_eq!(
            [uv[0] as f32, uv[1] as f32],
            [want[0] as f32, want[1] as f32]
        );
    }
    // Each face corner of the GLB takes the v and the vt of the OBJ corner.
    for (f, t) in g.mesh.triangles().iter().enumerate() {
        for (c, &k) in t.iter().enumerate() {
            assert_eq!(split.vertex_of[k as usize], tube.mesh.triangles()[f][c]);
            assert_eq!(split.corner_value[k as usize], e.mesh.triangles()[f][c]);
        }
    }
    tubemorph::output::atomic::write_atomic(
        &check_dir().join("obj_vt_split.glb"),
        &std::fs::read(&glb).unwrap(),
    )
    .unwrap();
}

/// A U-bent open tube as a dirty exporter writes it: every face with its own
/// three vertices (positions repeated, unmerged), every fifth face twice
/// (every other of those reversed).
fn dirty(mesh: &TriMesh) -> (TriMesh, Vec<u32>) {
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    let mut original_of = Vec::new();
    for (f, t) in mesh.triangles().iter().enumerate() {
        let b = positions.len() as u32;
        for &v in t {
            positions.push(mesh.positions()[v as usize]);
            original_of.push(v);
        }
        triangles.push([b, b + 1, b + 2]);
        if f % 5 == 0 {
            triangles.push(if f % 10 == 0 {
                [b, b + 2, b + 1]
            } else {
                [b, b + 1, b + 2]
            });
        }
    }
    (TriMesh::new(positions, triangles).unwrap(), original_of)
}

#[test]
fn issue_9_dirty_u_tube_recovers_by_welding() {
    // The issue's U-tube (welded centerline ≈ 15.7), and a tighter one.
    for bend in [5.0, 2.5] {
        dirty_u_tube_recovers(bend);
    }
}

fn dirty_u_tube_recovers(bend: f64) {
    let tube = procedural::arc_tube(1.0, bend, std::f64::consts::PI, 32, 160, false);
    let (d, original_of) = dirty(&tube.mesh);
    let settings = SkeletonSettings::default();
    let clean = extract_skeleton(&tube.mesh, &settings).unwrap();
    let sk = extract_skeleton(&d, &settings).unwrap();
    let (a, b) = (clean.length(), sk.length());
    assert!(
        (a - b).abs() < 0.05 * a,
        "centerline {b} vs welded copy {a}"
    );
    assert_eq!(sk.stats.empty_sections, 0);
    assert_eq!(sk.in_tube.len(), d.positions().len());
    // The rig: copies move identically, like the clean tube's vertices.
    let rig = Rig::build(&d, &RigSettings::default()).unwrap();
    assert_eq!(
        rig.weld().duplicate_faces,
        tube.mesh.triangles().len().div_ceil(5)
    );
    let clean_rig = Rig::build(&tube.mesh, &RigSettings::default()).unwrap();
    let x = rig.deform(&target("Line()"), &|_| 0.0, 1.0).unwrap();
    let y = clean_rig.deform(&target("Line()"), &|_| 0.0, 1.0).unwrap();
    assert_copies_identical(&x.positions, &original_of);
    let expected: Vec<Point3<f64>> = original_of
        .iter()
        .map(|&o| y.positions[o as usize])
        .collect();
    let dev = max_dev(&x.positions, &expected);
    assert!(
        dev <= 1e-9 * tube.mesh.diagonal(),
        "deviation {dev} of diagonal {}",
        tube.mesh.diagonal()
    );
    assert_eq!(
        intersect::new_self_intersecting_faces(d.positions(), &x.positions, d.triangles()),
        0
    );
    // Without welding it would be a heap of loose triangles: refused, not a silent success.
    let unwelded = tubemorph::skeleton::extract_skeleton_of_welded(&d, &settings);
    assert!(unwelded.is_err());
}

#[test]
fn zero_area_faces_connect_and_stay_finite() {
    // Split one wall edge at its midpoint m: the two faces on one side use m,
    // and a zero-area face (a, b, m) with three distinct vertices joins it.
    let tube = procedural::straight_tube(1.0, 8.0, 24, 60, true);
    let (mut positions, mut triangles) = tube.into_parts();
    let [a, b, c] = triangles[600];
    let m = positions.len() as u32;
    positions.push(nalgebra::center(
        &positions[a as usize],
        &positions[b as usize],
    ));
    triangles[600] = [a, m, c];
    triangles.push([m, b, c]);
    triangles.push([a, b, m]);
    let mesh = TriMesh::new(positions, triangles).unwrap();
    let rig = Rig::build(&mesh, &RigSettings::default()).unwrap();
    for text in [
        "Line()",
        "Arc(radius: 6.0)",
        "Helix(radius: 3.0, pitch: 4.0)",
    ] {
        let d = rig.deform(&target(text), &|x| x, 1.0).unwrap();
        assert!(
            d.positions
                .iter()
                .all(|p| p.coords.iter().all(|x| x.is_finite())),
            "{text}"
        );
        // m stays on the segment between a and b (within rounding of the solve).
        let (pa, pb, pm) = (
            d.positions[a as usize],
            d.positions[b as usize],
            d.positions[m as usize],
        );
        let off = ((pm - pa).cross(&(pb - pa))).norm() / (pb - pa).norm();
        assert!(
            off < 1e-3 * (pb - pa).norm(),
            "{text}: m is {off:e} off its edge"
        );
    }
}

#[test]
fn unfolding_a_seamed_tube_opens_only_the_slit() {
    let tube = procedural::arc_tube(0.6, 4.0, 2.0, 24, 120, false);
    let e = shuffled(&exported_tube(&tube));
    let (copy, copy_of) = welded_copy(&e);
    let line = target("Line()");
    let cut = |mesh: &TriMesh| {
        let rig = Rig::build(mesh, &RigSettings::default()).unwrap();
        let straight = rig.deform(&line, &|_| 0.0, 1.0).unwrap();
        let slit =
            Slit::from_deformed(&straight, rig.triangles(), SlitChoice::Degrees(37.0)).unwrap();
        (straight, slit)
    };
    let (_, clean) = cut(&copy);
    let (straight, slit) = cut(&e.mesh);
    assert_eq!(slit.input_vertex_count(), e.mesh.positions().len());
    // The seam is no boundary: only the slit's vertices are duplicated, as on the clean tube.
    assert_eq!(slit.duplicated_vertices(), clean.duplicated_vertices());
    let open = unfold_positions(&slit, 1.0);
    let clean_open = unfold_positions(&clean, 1.0);
    // Every output vertex lands where the clean tube's vertex of the same lip does.
    let diag = tube.mesh.diagonal();
    for (k, p) in open.iter().enumerate() {
        let o = copy_of[slit.source_vertices()[k] as usize] as usize;
        let d = clean.index_map()[o]
            .iter()
            .map(|&c| (clean_open[c as usize] - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= 1e-9 * diag,
            "output vertex {k}: {d:e} from the clean unfolding"
        );
    }
    let straight_flags =
        intersect::self_intersecting_faces(&straight.positions, e.mesh.triangles());
    let (off, on) = slit.new_self_intersecting_faces(&straight_flags, &open);
    assert_eq!(off + on, 0);
    // Duplicates copy their original's attributes.
    let surface = slit.surface(&e.attributes);
    let uv = &surface.attributes.texcoords[0].values;
    for (k, &v) in slit.source_vertices().iter().enumerate() {
        assert_eq!(uv[k], e.attributes.texcoords[0].values[v as usize]);
    }
    let out = check_dir().join("seamed_unfolded.glb");
    write_surface(&out, &surface, &open).unwrap();
}

#[test]
fn ply_and_obj_texture_coordinates_and_colours_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::straight_tube(1.0, 4.0, 12, 8, false);
    let e = exported_tube(&procedural::ProceduralTube {
        mesh: tube.clone(),
        axis: (0..8)
            .map(|k| Point3::new(4.0 * k as f64 / 7.0, 0.0, 0.0))
            .collect(),
        frames: Vec::new(),
        around: 12,
        sweep: Vec::new(),
    });
    let mut attributes = e.attributes.clone();
    attributes.materials = None;
    attributes.face_groups.clear();
    let surface = Surface::new(
        e.mesh.triangles().to_vec(),
        e.mesh.positions().len(),
        attributes.clone(),
        None,
    );
    for name in ["t.ply", "t.obj"] {
        let path = dir.path().join(name);
        write_surface(&path, &surface, e.mesh.positions()).unwrap();
        let back = load_mesh(&path).unwrap();
        assert_eq!(back.mesh, e.mesh, "{name}");
        let uv = &back.attributes.texcoords[0];
        let values: Vec<[f64; 2]> = match &uv.corners {
            // OBJ keeps its own vt list per corner: one vt per vertex here.
            Some(c) => {
                assert_eq!(c, e.mesh.triangles(), "{name}");
                uv.values.clone()
            }
            None => uv.values.clone(),
        };
        for (a, b) in values.iter().zip(&attributes.texcoords[0].values) {
            assert!(
                (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6,
                "{name}"
            );
        }
        let c = back.attributes.colors.as_ref().unwrap();
        for (a, b) in c
            .values
            .iter()
            .zip(&attributes.colors.as_ref().unwrap().values)
        {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6, "{name}: colour {a:?} vs {b:?}");
            }
        }
    }
}

#[test]
fn external_images_are_copied_beside_the_output() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::arc_tube(0.5, 3.0, 1.5, 16, 80, true);
    let e = exported_tube(&tube);
    // A .gltf with an external .bin and an external PNG in a subfolder.
    let png = e.attributes.materials.as_ref().unwrap().images[0]
        .bytes
        .clone();
    std::fs::create_dir_all(dir.path().join("tex")).unwrap();
    std::fs::write(dir.path().join("tex/skin map.png"), &png).unwrap();
    let glb_path = write_exported(dir.path(), "tmp.glb", &e);
    let mut j = glb_json(&glb_path);
    let bytes = std::fs::read(&glb_path).unwrap();
    let bin = gltf::binary::Glb::from_slice(&bytes)
        .unwrap()
        .bin
        .unwrap()
        .to_vec();
    std::fs::write(dir.path().join("tube.bin"), &bin).unwrap();
    j["buffers"][0]["uri"] = serde_json::json!("tube.bin");
    j["images"][0] = serde_json::json!({ "uri": "tex/skin%20map.png", "name": "checker" });
    std::fs::write(
        dir.path().join("tube.gltf"),
        serde_json::to_vec(&j).unwrap(),
    )
    .unwrap();

    let loaded = load_mesh(&dir.path().join("tube.gltf")).unwrap();
    let m = loaded.attributes.materials.as_ref().unwrap();
    assert_eq!(m.images[0].bytes, png);
    assert!(
        matches!(&m.images[0].source, ImageSource::External { uri } if uri == "tex/skin%20map.png")
    );
    let rig = Rig::build(&loaded.mesh, &RigSettings::default()).unwrap();
    let d = rig.deform(&target("Line()"), &|_| 0.0, 1.0).unwrap();
    std::fs::create_dir_all(dir.path().join("out")).unwrap();
    let out = dir.path().join("out/bent.glb");
    let surface = Surface::welded(rig.weld(), loaded.attributes.clone());
    write_surface(&out, &surface, &d.positions).unwrap();
    let j = glb_json(&out);
    assert_eq!(j["images"][0]["uri"], "bent_image0_skin_map.png");
    assert_eq!(
        std::fs::read(dir.path().join("out/bent_image0_skin_map.png")).unwrap(),
        png
    );
    // Blender-style reload: the output resolves its texture.
    let again = load_mesh(&out).unwrap();
    assert_eq!(again.attributes.materials.unwrap().images[0].bytes, png);
    // A missing texture is an error naming it, not a silent drop.
    std::fs::remove_file(dir.path().join("tex/skin map.png")).unwrap();
    let err = load_mesh(&dir.path().join("tube.gltf"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("tube.gltf") && err.contains("skin map.png"),
        "{err}"
    );
}

#[test]
fn attributes_do_not_exist_when_the_file_has_none() {
    let tube = procedural::straight_tube(1.0, 4.0, 12, 8, true);
    let s = Surface::plain(&tube);
    assert!(s.attributes.is_empty());
    assert_eq!(Attributes::default(), s.attributes);
}

// ------------------------------------------------------------------ CLI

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

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn cli_deform_of_a_seamed_textured_glb() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::s_bend_bumpy(0.7, 4.0, 24, 140, true);
    let e = exported_tube(&tube);
    write_exported(dir.path(), "snake.glb", &e);
    let o = tubemorph(
        &[
            "deform",
            "snake.glb",
            "--target",
            "Line()",
            "--out",
            "line.glb",
            "--report",
            "r.json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = report(&dir.path().join("r.json"));
    assert_eq!(r["vertices"], e.mesh.positions().len());
    assert_eq!(r["faces"], e.mesh.triangles().len());
    assert_eq!(
        r["welded_vertices"],
        e.mesh.positions().len() - tube.mesh.positions().len()
    );
    assert_eq!(r["duplicate_faces"], 0);
    assert_eq!(r["weld_tolerance"], 1e-12);
    assert_eq!(
        r["components"], 1,
        "welded: one surface, not the file's 3 islands"
    );
    assert_eq!(r["boundary_loops"], 0);
    assert_eq!(r["empty_sections"], 0);
    assert_eq!(r["new_self_intersecting_faces"], 0);
    let out = dir.path().join("line.glb");
    assert_eq!(
        attribute_bytes(&out, "TEXCOORD_0"),
        attribute_bytes(&dir.path().join("snake.glb"), "TEXCOORD_0")
    );
    let back = load_mesh(&out).unwrap();
    assert_copies_identical(back.mesh.positions(), &e.original_of);
    assert!(stderr(&o).contains("welded"), "{}", stderr(&o));
    // The same through unfold: the duplicates copy their originals' uv.
    let o = tubemorph(
        &[
            "unfold",
            "snake.glb",
            "--out",
            "open.glb",
            "--index-map",
            "map.json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let open = load_mesh(&dir.path().join("open.glb")).unwrap();
    let map = report(&dir.path().join("map.json"));
    let uv = &open.attributes.texcoords[0].values;
    for pair in map["duplicates"].as_array().unwrap() {
        let (v, dup) = (
            pair[0].as_u64().unwrap() as usize,
            pair[1].as_u64().unwrap() as usize,
        );
        assert_eq!(uv[v], uv[dup]);
    }
    assert_eq!(open.attributes.materials.unwrap().materials.len(), 1);
}

#[test]
fn cli_dirty_obj_skeleton_and_weld_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::arc_tube(1.0, 2.5, std::f64::consts::PI, 32, 160, false);
    let (d, _) = dirty(&tube.mesh);
    tubemorph::output::write_mesh(&dir.path().join("dirty.obj"), &d, d.positions()).unwrap();
    let o = tubemorph(
        &[
            "skeleton",
            "dirty.obj",
            "--out",
            "s.glb",
            "--report",
            "r.json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = report(&dir.path().join("r.json"));
    assert_eq!(r["vertices"], d.positions().len());
    assert_eq!(
        r["welded_vertices"],
        d.positions().len() - tube.mesh.positions().len()
    );
    assert_eq!(
        r["duplicate_faces"],
        tube.mesh.triangles().len().div_ceil(5)
    );
    assert_eq!(r["empty_sections"], 0);
    let length = r["centerline_length"].as_f64().unwrap();
    let clean = extract_skeleton(&tube.mesh, &SkeletonSettings::default())
        .unwrap()
        .length();
    assert!((length - clean).abs() < 0.05 * clean, "{length} vs {clean}");

    // A seam whose copies are 1e-7 of the diagonal apart is torn at the
    // default tolerance: one line, exit 1, saying why and the way out.
    let mut e = exported_tube(&procedural::arc_tube(0.5, 4.0, 2.0, 16, 80, false));
    let diag = e.mesh.diagonal();
    let around = 16;
    for k in 0..80 {
        e.mesh.positions_mut()[k * (around + 1) + around].x += 1e-7 * diag;
    }
    tubemorph::output::write_mesh(&dir.path().join("torn.obj"), &e.mesh, e.mesh.positions())
        .unwrap();
    let o = tubemorph(&["skeleton", "torn.obj", "--out", "t.glb"], dir.path());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(
        err.trim()
            .lines()
            .last()
            .unwrap()
            .matches("tubemorph:")
            .count(),
        1
    );
    assert!(
        err.contains("torn.obj") && err.contains("cut open") && err.contains("--weld-tolerance"),
        "{err}"
    );
    assert!(!err.contains("panicked"));
    assert!(!dir.path().join("t.glb").exists());
    let o = tubemorph(
        &[
            "skeleton",
            "torn.obj",
            "--out",
            "t.glb",
            "--weld-tolerance",
            "1e-6",
            "--report",
            "t.json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(report(&dir.path().join("t.json"))["empty_sections"], 0);
    assert_eq!(report(&dir.path().join("t.json"))["weld_tolerance"], 1e-6);
    for bad in ["-1", "0.5", "nan"] {
        let o = tubemorph(
            &[
                "deform",
                "torn.obj",
                "--target",
                "Line()",
                "--out",
                "x.obj",
                "--weld-tolerance",
                bad,
            ],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("weld tolerance"), "{}", stderr(&o));
    }
}

#[test]
fn render_outputs_carry_the_attributes() {
    use tubemorph::scene::Scene;
    use tubemorph::sequence::{prepare, RenderOptions};
    let dir = tempfile::tempdir().unwrap();
    let tube = procedural::arc_tube(0.5, 3.0, 2.0, 16, 80, true);
    let e = exported_tube(&tube);
    let input = write_exported(dir.path(), "tube.glb", &e);
    let (obj, _) = obj_with_seam(&tube);
    std::fs::write(dir.path().join("tube.obj"), obj).unwrap();
    for (mesh, unfold) in [
        ("tube.glb", ""),
        ("tube.obj", ""),
        ("tube.glb", ", unfold: (opening: 0.5)"),
    ] {
        let text = format!(
            "Scene(name: \"s\", mesh: File(\"{mesh}\"), frames: 2, target: Line(){unfold}, outputs: (images: false))"
        );
        let scene = Scene::parse(&text, &dir.path().join("s.ron")).unwrap();
        let prepared = prepare(scene).unwrap();
        let out = dir.path().join(format!("out_{}", mesh.replace('.', "_")));
        let options = RenderOptions {
            out_dir: out.clone(),
            range: None,
            images: false,
            shard: None,
        };
        let summary = prepared.render(&options, &mut |_| {}).unwrap();
        assert!(summary.refused.is_empty());
        let surface = prepared.output_surface();
        let n = surface.layout_vertex_count();
        let frame = out.join("mesh/s.0002.glb");
        let rest = out.join("s_rest.glb");
        let morph = out.join("s.glb");
        for f in [&frame, &rest, &morph] {
            let j = glb_json(f);
            assert_eq!(
                j["accessors"][j["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
                    .as_u64()
                    .unwrap() as usize]["count"],
                n,
                "{}",
                f.display()
            );
            if mesh.ends_with("glb") {
                assert_eq!(j["materials"][0]["name"], "skin", "{}", f.display());
                if unfold.is_empty() {
                    assert_eq!(
                        attribute_bytes(f, "TEXCOORD_0"),
                        attribute_bytes(&input, "TEXCOORD_0")
                    );
                }
            }
            assert!(j["meshes"][0]["primitives"][0]["attributes"]
                .get("TEXCOORD_0")
                .is_some());
        }
        let pc2 = tubemorph::output::pc2::read_pc2(&out.join("s.pc2")).unwrap();
        assert_eq!(pc2.vertex_count, n, "the PC2 matches its rest GLB");
        // The frame's checksum is over the GLB's POSITION bytes.
        let positions = attribute_bytes(&frame, "POSITION");
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in positions {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        assert_eq!(summary.records[1].checksum, format!("fnv1a64:{h:016x}"));
        for f in std::fs::read_dir(&out)
            .unwrap()
            .chain(std::fs::read_dir(out.join("mesh")).unwrap())
        {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|x| x == "glb") {
                let name = format!(
                    "render_{}_{}",
                    mesh.replace('.', "_"),
                    p.file_name().unwrap().to_string_lossy()
                );
                std::fs::copy(&p, check_dir().join(name)).unwrap();
            }
        }
    }
}

#[test]
fn issue_9_the_snake_as_a_glb_exporter_writes_it() {
    // The SOFA snake's OBJ has 3730 `v` and 3966 (v, vt) pairs: written as
    // GLB it has the UV islands every exporter makes.
    let dir = tempfile::tempdir().unwrap();
    let obj = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/meshes/snake_coiled.obj");
    let snake = load_mesh(&obj).unwrap();
    let surface = Surface::new(
        snake.mesh.triangles().to_vec(),
        snake.mesh.positions().len(),
        snake.attributes.clone(),
        None,
    );
    let glb = dir.path().join("snake.glb");
    write_surface(&glb, &surface, snake.mesh.positions()).unwrap();
    let seamed = load_mesh(&glb).unwrap();
    assert_eq!(seamed.mesh.positions().len(), 3966);
    assert_eq!(
        tubemorph::mesh::topology::connected_components(&seamed.mesh).count(),
        4,
        "the UV islands"
    );
    let copy_of = &surface.split().unwrap().vertex_of;
    let rig = Rig::build(&seamed.mesh, &RigSettings::default()).unwrap();
    let clean = Rig::build(&snake.mesh, &RigSettings::default()).unwrap();
    assert_eq!(rig.stats.rigid_vertices, clean.stats.rigid_vertices);
    let diag = snake.mesh.diagonal();
    for text in ["Line()", "Helix(radius: 6.0, pitch: 8.0)"] {
        let d = rig.deform(&target(text), &|_| 0.0, 1.0).unwrap();
        assert_copies_identical(&d.positions, copy_of);
        // The GLB holds f32 positions: its welded copy is the snake rounded to f32.
        let c = clean.deform(&target(text), &|_| 0.0, 1.0).unwrap();
        let expected: Vec<Point3<f64>> = copy_of.iter().map(|&v| c.positions[v as usize]).collect();
        let dev = max_dev(&d.positions, &expected);
        // (measured: 2e-7 and 8e-7 of the diagonal, f32 rounding carried through)
        assert!(dev < 1e-5 * diag, "{text}: {dev:e} of {diag}");
        assert_eq!(
            intersect::new_self_intersecting_faces(
                seamed.mesh.positions(),
                &d.positions,
                seamed.mesh.triangles()
            ),
            0,
            "{text}"
        );
        let out = dir.path().join("out.glb");
        let s = Surface::welded(rig.weld(), seamed.attributes.clone());
        write_surface(&out, &s, &d.positions).unwrap();
        assert_eq!(
            attribute_bytes(&out, "TEXCOORD_0"),
            attribute_bytes(&glb, "TEXCOORD_0")
        );
    }
}

#[test]
fn scene_weld_tolerance_is_checked_and_used() {
    use tubemorph::scene::Scene;
    let path = Path::new("s.ron");
    let ok = "Scene(mesh: Cuboid(), frames: 1, target: Line(), skeleton: (weld_tolerance: 1e-6))";
    let scene = Scene::parse(ok, path).unwrap();
    assert_eq!(scene.rig.skeleton.weld_tolerance, Some(1e-6));
    for bad in ["0.5", "-1e-9"] {
        let text = format!(
            "Scene(mesh: Cuboid(), frames: 1, target: Line(),\n skeleton: (weld_tolerance: {bad}))"
        );
        let err = Scene::parse(&text, path).unwrap_err().to_string();
        assert!(
            err.contains("s.ron:2:") && err.contains("weld tolerance"),
            "{err}"
        );
    }
}

#[test]
fn materials_per_primitive_and_their_extensions_pass_through() {
    let dir = check_dir();
    let tube = procedural::arc_tube(0.5, 3.0, 1.5, 16, 60, true);
    let mut e = exported_tube(&tube);
    let walls = 2 * 59 * 16;
    let m = e.attributes.materials.as_mut().unwrap();
    m.materials.push(serde_json::json!({
        "name": "caps",
        "emissiveFactor": [1.0, 0.2, 0.1],
        "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 2.0 } }
    }));
    e.attributes.face_groups = vec![
        tubemorph::mesh::attributes::FaceGroup {
            start: 0,
            count: walls,
            material: Some(0),
        },
        tubemorph::mesh::attributes::FaceGroup {
            start: walls,
            count: e.mesh.triangles().len() - walls,
            material: Some(1),
        },
    ];
    let input = write_exported(&dir, "two_materials.glb", &e);
    let j = glb_json(&input);
    assert_eq!(j["meshes"][0]["primitives"].as_array().unwrap().len(), 2);
    assert_eq!(
        j["extensionsUsed"],
        serde_json::json!(["KHR_materials_emissive_strength"])
    );
    let loaded = load_mesh(&input).unwrap();
    assert_eq!(
        loaded.mesh.positions().len(),
        e.mesh.positions().len(),
        "primitives share their vertices"
    );
    assert!(loaded.mesh.triangles() == e.mesh.triangles());
    assert_eq!(loaded.attributes.face_groups, e.attributes.face_groups);
    let rig = Rig::build(&loaded.mesh, &RigSettings::default()).unwrap();
    let d = rig
        .deform(&target("Arc(radius: 3.0)"), &|_| 0.0, 1.0)
        .unwrap();
    let out = dir.join("two_materials_arc.glb");
    write_surface(
        &out,
        &Surface::welded(rig.weld(), loaded.attributes.clone()),
        &d.positions,
    )
    .unwrap();
    let j = glb_json(&out);
    let prims = j["meshes"][0]["primitives"].as_array().unwrap();
    assert_eq!(
        (prims[0]["material"].clone(), prims[1]["material"].clone()),
        (0.into(), 1.into())
    );
    assert_eq!(
        j["materials"][1]["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"],
        2.0
    );
    assert_eq!(
        j["extensionsUsed"],
        serde_json::json!(["KHR_materials_emissive_strength"])
    );
    assert!(load_mesh(&out).unwrap().mesh.triangles() == e.mesh.triangles());
}

#[test]
fn a_rig_from_an_extracted_skeleton_is_the_built_rig() {
    let tube = procedural::arc_tube(0.6, 4.0, 2.0, 20, 80, true);
    let e = shuffled(&exported_tube(&tube));
    let settings = RigSettings::default();
    let skeleton = extract_skeleton(&e.mesh, &settings.skeleton).unwrap();
    assert_eq!(skeleton.in_tube.len(), e.mesh.positions().len());
    let a = Rig::from_skeleton(&e.mesh, skeleton, &settings, std::time::Instant::now()).unwrap();
    let b = Rig::build(&e.mesh, &settings).unwrap();
    let line = target("Helix(radius: 2.0, pitch: 3.0)");
    let (pa, pb) = (
        a.deform(&line, &|_| 0.0, 1.0).unwrap().positions,
        b.deform(&line, &|_| 0.0, 1.0).unwrap().positions,
    );
    assert!(pa == pb, "the same rig");
    assert_eq!(a.rest_positions(), e.mesh.positions());
    assert_eq!(a.triangles(), e.mesh.triangles());
    assert_eq!(a.region_of_vertices().len(), e.mesh.positions().len());
}

#[test]
fn normalized_integer_attributes_are_written_back_the_same_way() {
    use tubemorph::mesh::attributes::Component;
    let tube = procedural::arc_tube(0.5, 3.0, 1.5, 12, 30, true);
    let mut e = exported_tube(&tube);
    // TEXCOORD_0 as normalized u8 (2 bytes, padded to a 4-byte stride),
    // TEXCOORD_1 as normalized u16, COLOR_0 as u16 with alpha.
    let uv = &mut e.attributes.texcoords[0];
    uv.component = Component::U8;
    for v in &mut uv.values {
        *v = v.map(|x| (x * 255.0).round() / 255.0);
    }
    let mut second = e.attributes.texcoords[0].clone();
    second.component = Component::U16;
    e.attributes.texcoords.push(second);
    let c = e.attributes.colors.as_mut().unwrap();
    c.component = Component::U16;
    c.alpha = true;
    let dir = check_dir();
    let input = write_exported(&dir, "normalized_input.glb", &e);
    let j = glb_json(&input);
    let attrs = &j["meshes"][0]["primitives"][0]["attributes"];
    let acc = |name: &str| j["accessors"][attrs[name].as_u64().unwrap() as usize].clone();
    assert_eq!(acc("TEXCOORD_0")["componentType"], 5121);
    assert_eq!(acc("TEXCOORD_0")["normalized"], true);
    assert_eq!(acc("TEXCOORD_1")["componentType"], 5123);
    assert_eq!(acc("COLOR_0")["type"], "VEC4");
    let loaded = load_mesh(&input).unwrap();
    assert_eq!(loaded.attributes.texcoords[0].component, Component::U8);
    assert_eq!(
        loaded.attributes.texcoords[0].values,
        e.attributes.texcoords[0].values
    );
    let rig = Rig::build(&loaded.mesh, &RigSettings::default()).unwrap();
    let d = rig.deform(&target("Line()"), &|_| 0.0, 1.0).unwrap();
    let out = dir.join("normalized_line.glb");
    write_surface(
        &out,
        &Surface::welded(rig.weld(), loaded.attributes.clone()),
        &d.positions,
    )
    .unwrap();
    for name in ["TEXCOORD_0", "TEXCOORD_1", "COLOR_0"] {
        assert_eq!(
            attribute_bytes(&out, name),
            attribute_bytes(&input, name),
            "{name}"
        );
    }
}
