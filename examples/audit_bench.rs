//! Time the self-intersection audit on procedural tubes: `cargo run --release --example audit_bench`.
use std::time::Instant;
use tubemorph::mesh::{intersect, procedural};

fn main() {
    for (around, rings) in [(100, 100), (100, 250), (200, 500)] {
        for caps in [
            procedural::Caps::Open,
            procedural::Caps::Fan,
            procedural::Caps::Dome { rings: 8 },
        ] {
            let tube = procedural::s_bend_bumpy(1.0, 12.0, around, rings, false);
            let t = procedural::sweep_tube_with_caps(&tube.axis, &|_, _| 1.0, around, rings, caps);
            let n = t.mesh.positions().len();
            let mut times = Vec::new();
            for _ in 0..5 {
                let s = Instant::now();
                let c = intersect::count_self_intersecting_faces(
                    t.mesh.positions(),
                    t.mesh.triangles(),
                );
                std::hint::black_box(c);
                times.push(s.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            println!("{n} vertices {:?}: {:.1} ms", caps, times[2]);
        }
    }
}
