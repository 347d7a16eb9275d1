use tubemorph::mesh::procedural;
use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};
fn main() {
    let tube = procedural::s_bend_bumpy(1.0, 12.0, 200, 500, true);
    for _ in 0..2 {
        let t = std::time::Instant::now();
        let s = extract_skeleton(&tube.mesh, &SkeletonSettings { sections: Some(300), ..Default::default() }).unwrap();
        println!("{:?} {:?}", t.elapsed(), s.stats.timings_ms);
    }
}
