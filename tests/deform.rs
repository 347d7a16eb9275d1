//! Deformation on procedural tubes with analytic ideals (issue 3).

use nalgebra::{Matrix3, Point3, Vector3};
use std::path::Path;
use tubemorph::curve::kabsch::fit_rigid;
use tubemorph::curve::target::ResolvedTarget;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::intersect::new_self_intersecting_faces;
use tubemorph::mesh::procedural::{self, ProceduralTube};
use tubemorph::mesh::TriMesh;
use tubemorph::skeleton::SkeletonSettings;

fn target(text: &str) -> ResolvedTarget {
    Target::parse(text)
        .unwrap()
        .load_files(Path::new("."))
        .unwrap()
}

fn rig(mesh: &TriMesh, sections: Option<usize>) -> Rig {
    Rig::build(
        mesh,
        &RigSettings {
            skeleton: SkeletonSettings {
                sections,
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .expect("rig")
}

fn no_twist(_: f64) -> f64 {
    0.0
}

/// RMS distance between `a` and `b` over `which`, after the best rigid alignment of a onto b.
fn aligned_rms(a: &[Point3<f64>], b: &[Point3<f64>], which: &[usize]) -> f64 {
    let pa: Vec<Point3<f64>> = which.iter().map(|&i| a[i]).collect();
    let pb: Vec<Point3<f64>> = which.iter().map(|&i| b[i]).collect();
    let t = fit_rigid(&pa, &pb).unwrap();
    let s: f64 = pa
        .iter()
        .zip(&pb)
        .map(|(p, q)| (t.apply(p) - q).norm_squared())
        .sum();
    (s / pa.len() as f64).sqrt()
}

fn volume(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum::<f64>()
        .abs()
}

fn area(positions: &[Point3<f64>], triangles: &[[u32; 3]]) -> f64 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            0.5 * (b - a).cross(&(c - a)).norm()
        })
        .sum()
}

/// The analytic straightening of a swept tube: ring k goes to distance s_k along
/// the first tangent, its offsets carried from the ring's RMF to the first frame.
fn straightened_ideal(tube: &ProceduralTube) -> Vec<Point3<f64>> {
    let a0 = tube.axis[0];
    let t0 = tube.frames[0].t;
    let f0 = tube.frames[0].matrix();
    let rings = tube.axis.len();
    let h = tubemorph::curve::polyline::length(&tube.axis) / (rings - 1) as f64;
    let mut out = tube.mesh.positions.clone();
    for k in 0..rings {
        let m: Matrix3<f64> = f0 * tube.frames[k].matrix().transpose();
        for j in 0..tube.around {
            let v = k * tube.around + j;
            out[v] = a0 + t0 * (h * k as f64) + m * (tube.mesh.positions[v] - tube.axis[k]);
        }
    }
    out
}

/// Ring vertices at least `skip` of arc length from both ends.
fn interior_ring_vertices(tube: &ProceduralTube, skip: f64) -> Vec<usize> {
    let rings = tube.axis.len();
    let h = tubemorph::curve::polyline::length(&tube.axis) / (rings - 1) as f64;
    let len = h * (rings - 1) as f64;
    (0..rings)
        .filter(|&k| h * k as f64 > skip && h * (k as f64) < len - skip)
        .flat_map(|k| (0..tube.around).map(move |j| k * tube.around + j))
        .collect()
}

#[test]
fn source_target_without_twist_is_the_identity() {
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 40, 300, true);
    let rig = rig(&tube.mesh, None);
    let out = rig.deform(&target("Source"), &no_twist, 1.0).unwrap();
    let diag = tube.mesh.diagonal();
    let worst = out
        .positions
        .iter()
        .zip(&tube.mesh.positions)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9 * diag, "worst {worst}");
    assert!(!out.safety.refused());
}

#[test]
fn straightening_an_arc_tube_matches_the_analytic_ideal() {
    let r = 1.0;
    let tube = procedural::arc_tube(r, 5.0, 2.2, 48, 320, false);
    let rig = rig(&tube.mesh, None);
    let out = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    assert!(!out.safety.refused(), "{}", out.safety.describe());
    let ideal = straightened_ideal(&tube);
    let interior = interior_ring_vertices(&tube, 1.5 * r);
    let rms = aligned_rms(&out.positions, &ideal, &interior);
    assert!(rms < 0.01 * r, "rms {rms}");
    // Straight: every interior vertex keeps its distance to the line through the first tangent.
    let c0 = out.centerline[0];
    let t0 = (out.centerline[out.centerline.len() - 1] - c0).normalize();
    let max_dev = interior
        .iter()
        .map(|&v| {
            let d = out.positions[v] - c0;
            ((d - t0 * t0.dot(&d)).norm() - r).abs()
        })
        .fold(0.0, f64::max);
    assert!(max_dev < 0.03 * r, "radial deviation {max_dev}");
    assert_eq!(
        new_self_intersecting_faces(&tube.mesh.positions, &out.positions, &tube.mesh.triangles),
        0
    );
}

#[test]
fn straightening_keeps_volume_and_area() {
    let tube = procedural::arc_tube(1.0, 4.0, 2.5, 48, 300, true);
    let rig = rig(&tube.mesh, None);
    let out = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    let (v0, v1) = (
        volume(&tube.mesh.positions, &tube.mesh.triangles),
        volume(&out.positions, &tube.mesh.triangles),
    );
    let (a0, a1) = (
        area(&tube.mesh.positions, &tube.mesh.triangles),
        area(&out.positions, &tube.mesh.triangles),
    );
    assert!((v1 / v0 - 1.0).abs() < 0.02, "volume {v0} -> {v1}");
    assert!((a1 / a0 - 1.0).abs() < 0.02, "area {a0} -> {a1}");
    assert_eq!(
        new_self_intersecting_faces(&tube.mesh.positions, &out.positions, &tube.mesh.triangles),
        0
    );
}

#[test]
fn helix_straightened_and_bent_back_returns_near_the_input() {
    let (r, hr, pitch) = (0.5, 3.0, 4.0);
    let tube = procedural::helix_tube(r, hr, pitch, 1.25, 32, 500, false);
    let helix = target(&format!("Helix(radius: {hr}, pitch: {pitch})"));
    let rig_helix = rig(&tube.mesh, Some(300));
    // Straighten: clean, and the tube keeps its radius about the line.
    let straight = rig_helix.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    assert!(!straight.safety.refused());
    assert_eq!(
        new_self_intersecting_faces(
            &tube.mesh.positions,
            &straight.positions,
            &tube.mesh.triangles
        ),
        0
    );
    // Bend back onto its own helix from the rig: returns to the input.
    let back = rig_helix.deform(&helix, &no_twist, 1.0).unwrap();
    let interior = interior_ring_vertices(&tube, 2.0 * r);
    let rms = aligned_rms(&back.positions, &tube.mesh.positions, &interior);
    assert!(rms < 0.05 * r, "rms {rms}");
    // And from the straightened mesh, rigged anew: the centerline lands on the helix
    // and every wall vertex stays at the tube radius from it.
    let mut straight_mesh = tube.mesh.clone();
    straight_mesh.positions = straight.positions.clone();
    let again = rig(&straight_mesh, Some(300))
        .deform(&helix, &no_twist, 1.0)
        .unwrap();
    assert!(!again.safety.refused());
    assert_eq!(
        new_self_intersecting_faces(&tube.mesh.positions, &again.positions, &tube.mesh.triangles),
        0
    );
    let (k, _) = tubemorph::curve::polyline::curvature(&again.centerline);
    let c = pitch / std::f64::consts::TAU;
    let kappa = hr / (hr * hr + c * c);
    for &ki in &k[5..k.len() - 5] {
        assert!(
            (ki - kappa).abs() < 0.01 * kappa,
            "curvature {ki} vs {kappa}"
        );
    }
    let line: Vec<Point3<f64>> =
        tubemorph::curve::polyline::resample_uniform(&again.centerline, 3000);
    let index = tubemorph::mesh::spatial::PointIndex::new(&line);
    let worst = interior
        .iter()
        .map(|&v| (index.nearest(&again.positions[v]).unwrap().1 - r).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.05 * r, "radial deviation {worst}");
}

#[test]
fn twist_of_360_degrees_turns_the_far_end_once_around() {
    let r = 1.0;
    let tube = procedural::straight_bumpy(r, 12.0, 48, 240, false);
    let rig = rig(&tube.mesh, None);
    let full = std::f64::consts::TAU;
    let out = rig.deform(&target("Source"), &|a| full * a, 1.0).unwrap();
    assert!(!out.safety.refused());
    let rings = tube.axis.len();
    let ring = |k: usize| (0..tube.around).map(move |j| k * tube.around + j);
    // Angle of each vertex about the x axis (the tube's axis), before and after.
    let angle = |p: &Point3<f64>| p.z.atan2(p.y);
    // Circular mean of each ring's turn, in [0, 2π).
    let turn = |k: usize| -> f64 {
        let (s, c) = ring(k).fold((0.0, 0.0), |(s, c), v| {
            let a = angle(&out.positions[v]) - angle(&tube.mesh.positions[v]);
            (s + a.sin(), c + a.cos())
        });
        s.atan2(c).rem_euclid(full)
    };
    // The far end has turned a whole turn: back where it started.
    let far = rings - 1;
    // (turn() is in [0, 2π): a whole turn shows as ≈ 0 or ≈ 2π.)
    let far_turn = turn(far);
    let off = far_turn.min(full - far_turn);
    assert!(off < 0.05, "far end turned {far_turn}");
    let far_dev = ring(far)
        .map(|v| (out.positions[v] - tube.mesh.positions[v]).norm())
        .fold(0.0, f64::max);
    assert!(far_dev < 0.05 * r, "far end moved by {far_dev}");
    // Halfway it has turned half a turn; a quarter of the way, a quarter turn.
    let mid = turn(rings / 2);
    assert!((mid - std::f64::consts::PI).abs() < 0.05, "mid {mid}");
    let quarter = turn(rings / 4);
    assert!(
        (quarter - std::f64::consts::FRAC_PI_2).abs() < 0.05,
        "quarter {quarter}"
    );
    assert_eq!(
        new_self_intersecting_faces(&tube.mesh.positions, &out.positions, &tube.mesh.triangles),
        0
    );
}

#[test]
fn a_target_tighter_than_the_tube_is_refused() {
    let tube = procedural::straight_bumpy(1.0, 12.0, 32, 200, true);
    let rig = rig(&tube.mesh, None);
    let out = rig
        .deform(&target("Arc(radius: 0.6)"), &no_twist, 1.0)
        .unwrap();
    assert!(out.safety.refused());
    assert!(out.safety.worst_rcc > 1.0);
    assert!(!out.safety.violating_ranges.is_empty());
    let ok = rig
        .deform(&target("Arc(radius: 3.0)"), &no_twist, 1.0)
        .unwrap();
    assert!(!ok.safety.refused(), "{}", ok.safety.describe());
}

#[test]
fn stretch_scales_the_centerline_length() {
    let tube = procedural::straight_bumpy(1.0, 12.0, 32, 200, false);
    let rig = rig(&tube.mesh, None);
    for s in [0.8, 1.5] {
        let out = rig.deform(&target("Line()"), &no_twist, s).unwrap();
        let len = tubemorph::curve::polyline::length(&out.centerline);
        assert!((len / rig.skeleton.length() - s).abs() < 1e-6);
    }
}

#[test]
fn rotating_the_mesh_rotates_the_output() {
    let tube = procedural::arc_tube(0.5, 3.0, 2.0, 24, 160, false);
    let rot = nalgebra::Rotation3::from_euler_angles(0.4, -0.7, 1.1);
    let mut turned = tube.mesh.clone();
    for p in &mut turned.positions {
        *p = rot * *p + Vector3::new(3.0, -1.0, 2.0);
    }
    let a = rig(&tube.mesh, Some(120))
        .deform(&target("Line()"), &no_twist, 1.0)
        .unwrap();
    let b = rig(&turned, Some(120))
        .deform(&target("Line()"), &no_twist, 1.0)
        .unwrap();
    let all: Vec<usize> = (0..a.positions.len()).collect();
    let rms = aligned_rms(&a.positions, &b.positions, &all);
    assert!(rms < 1e-3, "rms {rms}");
}

#[test]
fn detached_pieces_follow_their_nearest_section_rigidly() {
    // A bent tube plus a small box floating beside its middle: the box is not
    // the tube, so it moves rigidly with the nearest cross section.
    let tube = procedural::arc_tube(1.0, 5.0, 2.0, 32, 200, true);
    let mut mesh = tube.mesh.clone();
    let base = mesh.positions.len() as u32;
    let mid = tube.axis[100];
    let corners = [
        (0.0, 0.0, 0.0),
        (0.3, 0.0, 0.0),
        (0.3, 0.3, 0.0),
        (0.0, 0.3, 0.0),
        (0.0, 0.0, 0.3),
        (0.3, 0.0, 0.3),
        (0.3, 0.3, 0.3),
        (0.0, 0.3, 0.3),
    ];
    for (x, y, z) in corners {
        mesh.positions.push(mid + Vector3::new(x, y, 2.0 + z));
    }
    for f in [
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ] {
        mesh.triangles.push(f.map(|i: u32| base + i));
    }
    let rig = rig(&mesh, None);
    assert_eq!(rig.stats.rigid_vertices, 8);
    let out = rig.deform(&target("Line()"), &no_twist, 1.0).unwrap();
    let b = base as usize;
    for i in 0..8 {
        for j in 0..8 {
            let before = (mesh.positions[b + i] - mesh.positions[b + j]).norm();
            let after = (out.positions[b + i] - out.positions[b + j]).norm();
            assert!((before - after).abs() < 1e-9, "box not rigid");
        }
    }
    // It stays beside the straightened tube, at its distance from the centerline.
    let index = tubemorph::mesh::spatial::PointIndex::new(
        &tubemorph::curve::polyline::resample_uniform(&out.centerline, 2000),
    );
    let d = index.nearest(&out.positions[b]).unwrap().1;
    assert!((d - 2.0).abs() < 0.1, "distance {d}");
}
