//! Skeleton and rig stage timings of a bumpy S-bend tube at a given size:
//! `cargo run --release --example scale -- AROUND RINGS [SECTIONS]`
//! (200 500 ≈ 100k vertices; 1000 1000 ≈ 1M).
use std::time::Instant;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::procedural;

fn main() {
    let a: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (around, rings) = (a[0], a[1]);
    let tube = procedural::s_bend_bumpy(1.0, 12.0, around, rings, true);
    let n = tube.mesh.positions().len();
    let mut settings = RigSettings::default();
    settings.skeleton.sections = a.get(2).copied();
    let t = Instant::now();
    let rig = Rig::build(&tube.mesh, &settings).unwrap();
    println!(
        "{n} vertices, {} sections: rig {:.0} ms",
        rig.skeleton.sections.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    let st = &rig.skeleton.stats;
    println!(
        "  re-centring iterations {}, last move {:.4} r; violating sections {}, crossing section pairs {}, fixed vertices {}",
        st.recentre_iterations,
        st.recentre_last_move,
        st.violating_sections_after,
        st.crossing_section_pairs,
        rig.stats.fixed_vertices
    );
    for (k, v) in &rig.skeleton.stats.timings_ms {
        println!("  skeleton {k}: {v:.0} ms");
    }
    for (k, v) in &rig.stats.timings_ms {
        println!("  rig {k}: {v:.0} ms");
    }
}
