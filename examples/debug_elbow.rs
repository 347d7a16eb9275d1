use tubemorph::mesh::procedural;
use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};
fn main() {
    let tube = procedural::mitred_elbow(1.0, 5.0, 48, 120);
    let skel = extract_skeleton(
        &tube.mesh,
        &SkeletonSettings {
            sections: Some(300),
            ..Default::default()
        },
    )
    .unwrap();
    println!("{:?}", skel.stats);
    for (i, s) in skel.sections.iter().enumerate() {
        if s.loop_points.len() < 3 || s.interpolated || s.rcc >= 0.8 || i % 25 == 0 {
            let p = s.center;
            println!("{i} c=({:.3},{:.3},{:.3}) n=({:.2},{:.2},{:.2}) loop={} interp={} rcc={:.2} k={:.3}", p.x, p.y, p.z, s.normal.x, s.normal.y, s.normal.z, s.loop_points.len(), s.interpolated, s.rcc, skel.curvature[i]);
        }
    }
}
