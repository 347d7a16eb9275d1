//! Skeleton extraction on procedural tubes with a known centerline (issue 2).

use nalgebra::{Point3, Vector3};
use tubemorph::curve::polyline;
use tubemorph::mesh::procedural::{self, ProceduralTube};
use tubemorph::skeleton::rcc::loops_intersect;
use tubemorph::skeleton::{extract_skeleton, Skeleton, SkeletonSettings};

fn distance_to_polyline(p: &Point3<f64>, line: &[Point3<f64>]) -> f64 {
    line.windows(2)
        .map(|w| {
            let ab = w[1] - w[0];
            let t = ((p - w[0]).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
            (p - (w[0] + ab * t)).norm()
        })
        .fold(f64::INFINITY, f64::min)
}

/// RMS distance of the extracted centerline to the true axis, skipping `skip` of arc length at both ends.
fn centerline_rms(skel: &Skeleton, truth: &[Point3<f64>], skip: f64) -> f64 {
    let truth = polyline::resample_uniform(truth, 4000);
    let arc = polyline::arc_lengths(&skel.centerline);
    let len = *arc.last().unwrap();
    let d: Vec<f64> = skel
        .centerline
        .iter()
        .zip(&arc)
        .filter(|(_, &s)| s > skip && s < len - skip)
        .map(|(p, _)| distance_to_polyline(p, &truth))
        .collect();
    (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
}

fn check_frames_and_sections(skel: &Skeleton) {
    for (i, f) in skel.frames.iter().enumerate() {
        assert!(
            (f.t - skel.tangents[i]).norm() < 1e-9,
            "frame {i} not on tangent"
        );
        assert!((f.t.norm() - 1.0).abs() < 1e-9 && (f.u.norm() - 1.0).abs() < 1e-9);
        assert!(
            f.t.dot(&f.u).abs() < 1e-9 && f.t.dot(&f.v).abs() < 1e-9 && f.u.dot(&f.v).abs() < 1e-9
        );
    }
    for (i, s) in skel.sections.iter().enumerate() {
        if s.interpolated {
            continue;
        }
        // Orthogonal to the tangent: every loop point lies in the plane through the centre normal to t.
        assert!((s.normal - skel.tangents[i]).norm() < 1e-9);
        for p in &s.loop_points {
            assert!((p - s.center).dot(&skel.tangents[i]).abs() < 1e-9);
        }
    }
}

fn skeleton_of(tube: &ProceduralTube, sections: Option<usize>) -> Skeleton {
    extract_skeleton(
        &tube.mesh,
        &SkeletonSettings {
            sections,
            ..Default::default()
        },
    )
    .expect("skeleton")
}

#[test]
fn straight_open_tube_centerline_is_the_axis() {
    let tube = procedural::sweep_tube(
        &[Point3::origin(), Point3::new(20.0, 0.0, 0.0)],
        &|_, _| 1.0,
        40,
        200,
        false,
    );
    let skel = skeleton_of(&tube, None);
    let rms = centerline_rms(&skel, &tube.axis, 1.5);
    assert!(rms < 0.02, "rms {rms}");
    // Open ends: the centerline reaches the rims.
    assert!(
        (skel.centerline[0] - tube.axis[0]).norm() < 0.05
            || (skel.centerline[0] - tube.axis[199]).norm() < 0.05
    );
    assert_eq!(skel.stats.open_ends, 2);
    check_frames_and_sections(&skel);
    assert_eq!(skel.stats.violating_sections_after, 0);
}

#[test]
fn capped_arc_tube_centerline_within_two_percent_of_radius() {
    let tube = procedural::arc_tube(1.0, 6.0, 2.0, 48, 300, true);
    let skel = skeleton_of(&tube, None);
    let rms = centerline_rms(&skel, &tube.axis, 1.5);
    assert!(rms < 0.02, "rms {rms}");
    check_frames_and_sections(&skel);
}

#[test]
fn helix_tube_centerline_and_rmf_total_rotation() {
    let (r, hr, pitch, turns) = (0.5, 3.0, 4.0, 1.5);
    let tube = procedural::helix_tube(r, hr, pitch, turns, 32, 600, false);
    let skel = skeleton_of(&tube, Some(400));
    let rms = centerline_rms(&skel, &tube.axis, 1.5 * r);
    assert!(rms < 0.02 * r, "rms {rms}");
    check_frames_and_sections(&skel);
    // Total RMF rotation against the Frenet frame on a helix: −τ·L over the measured length.
    let c = pitch / std::f64::consts::TAU;
    let tau = c / (hr * hr + c * c);
    let (i0, i1) = (40, skel.centerline.len() - 41);
    let frenet = |i: usize| -> Vector3<f64> {
        let p = skel.centerline[i];
        let radial = Vector3::new(p.x, p.y, 0.0).normalize();
        let n = -radial;
        (n - skel.tangents[i] * skel.tangents[i].dot(&n)).normalize()
    };
    let angle = |i: usize| {
        let n = frenet(i);
        let b = skel.tangents[i].cross(&n);
        skel.frames[i].u.dot(&b).atan2(skel.frames[i].u.dot(&n))
    };
    let mut total = 0.0;
    for i in i0..i1 {
        let mut d = angle(i + 1) - angle(i);
        d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        total += d;
    }
    let length = skel.spacing * (i1 - i0) as f64;
    let expected = -tau * length;
    assert!(
        (total - expected).abs() < 0.03 * expected.abs().max(0.1),
        "total {total} expected {expected}"
    );
}

#[test]
fn bumpy_s_bend_centerline_within_two_percent_of_radius() {
    let tube = procedural::s_bend_bumpy(1.0, 5.0, 48, 400, true);
    let skel = skeleton_of(&tube, None);
    let rms = centerline_rms(&skel, &tube.axis, 1.5);
    assert!(rms < 0.02, "rms {rms}");
    check_frames_and_sections(&skel);
}

/// Neighbouring loops that intersect inside the tube, tested geometrically.
fn intersecting_neighbours(skel: &Skeleton) -> usize {
    skel.sections
        .windows(2)
        .filter(|w| {
            loops_intersect(
                &w[0].loop_points,
                &w[0].center,
                &w[0].normal,
                &w[1].loop_points,
                &w[1].center,
                &w[1].normal,
            )
        })
        .count()
}

#[test]
fn issue_2_sharp_elbow_violations_are_removed() {
    let tube = procedural::mitred_elbow(1.0, 5.0, 48, 120);
    let skel = skeleton_of(&tube, Some(300));
    assert!(
        skel.stats.violating_sections_before > 0,
        "the elbow's initial centerline should violate the RCC"
    );
    assert_eq!(intersecting_neighbours(&skel), 0, "stats {:?}", skel.stats);
    assert_eq!(skel.stats.violating_sections_after, 0);
    check_frames_and_sections(&skel);
}

#[test]
fn translated_far_from_origin_gives_the_same_skeleton() {
    // Medical meshes sit far from the origin, in millimetres: no precision loss.
    let tube = procedural::arc_tube(1.0, 6.0, 1.5, 32, 200, false);
    let offset = Vector3::new(-3.0e4, 1.2e4, 8.0e3);
    let mut moved = tube.mesh.clone();
    for p in moved.positions_mut() {
        *p += offset;
    }
    let a = skeleton_of(&tube, Some(150));
    let b = extract_skeleton(
        &moved,
        &SkeletonSettings {
            sections: Some(150),
            ..Default::default()
        },
    )
    .unwrap();
    for (p, q) in a.centerline.iter().zip(&b.centerline) {
        assert!(
            (p + offset - q).norm() < 1e-5,
            "{}",
            (p + offset - q).norm()
        );
    }
}

/// A deeply pleated tube (a bellows: the wall folds in and out 16 times, so
/// the shortest path over the surface between its ends is several times its
/// axis) with its axis given as the centerline: accepted, every section
/// around its point. The short-cut rule judges extracted centerlines (a
/// medial path that jumped a gap); a pleated wall is long by nature.
#[test]
fn a_given_axis_through_a_pleated_tube_is_not_a_short_cut() {
    let (length, pleats) = (8.0, 16.0);
    let axis = [Point3::origin(), Point3::new(length, 0.0, 0.0)];
    let tube = procedural::sweep_tube(
        &axis,
        &|s, _| {
            let x = (s * pleats).fract();
            1.0 + 0.8 * (1.0 - 2.0 * (x - 0.5).abs())
        },
        48,
        1200,
        true,
    );
    let skel = extract_skeleton(
        &tube.mesh,
        &SkeletonSettings {
            centerline: Some(axis.to_vec()),
            ..Default::default()
        },
    )
    .expect("a given axis through a bellows is its centerline");
    assert_eq!(skel.stats.missing_sections, 0);
    assert_eq!(skel.stats.empty_sections, 0);
    assert!(
        (skel.length() - length).abs() < 0.05 * length,
        "length {}",
        skel.length()
    );
    check_frames_and_sections(&skel);
}
