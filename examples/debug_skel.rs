use tubemorph::mesh::procedural;
use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};
fn main() {
    let tube = procedural::arc_tube(1.0, 6.0, 2.0, 48, 300, true);
    let t = std::time::Instant::now();
    let skel = extract_skeleton(&tube.mesh, &SkeletonSettings::default()).unwrap();
    println!("{:?} in {:?}", skel.stats, t.elapsed());
    for i in (0..skel.centerline.len()).step_by(20) {
        let p = skel.centerline[i];
        let r = ((p.x).powi(2) + (p.y - 6.0).powi(2)).sqrt();
        println!(
            "{i} {:.3} {:.3} {:.3}  dist_from_bend_centre {:.4} loop {}",
            p.x,
            p.y,
            p.z,
            r,
            skel.sections[i].loop_points.len()
        );
    }
    let p = skel.initial_centerline.clone();
    for i in (0..p.len()).step_by(40) {
        let r = ((p[i].x).powi(2) + (p[i].y - 6.0).powi(2)).sqrt();
        println!("init {i} {:.4}", r);
    }
}
#[allow(dead_code)]
fn helix() {}
