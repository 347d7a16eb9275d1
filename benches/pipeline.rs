//! Pipeline benchmark (a plain timing binary; `cargo bench --bench pipeline`).
//!
//! Skeleton extraction of a ~100k-vertex tube with 300 sections, and rig
//! build vs per-frame `deform` at ~25k, ~100k and ~400k vertices. Prints a
//! Markdown table for the README.

use std::path::Path;
use std::time::Instant;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::procedural;
use tubemorph::skeleton::{extract_skeleton, SkeletonSettings};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // cargo bench passes --bench; ignore arguments.
    let threads = rayon::current_num_threads();
    println!("threads: {threads}");
    // Skeleton at ~100k vertices, 300 sections.
    let tube = procedural::s_bend_bumpy(1.0, 12.0, 200, 500, true);
    let n = tube.mesh.positions().len();
    let settings = SkeletonSettings {
        sections: Some(300),
        ..Default::default()
    };
    let times: Vec<f64> = (0..3)
        .map(|_| {
            let t = Instant::now();
            let s = extract_skeleton(&tube.mesh, &settings).unwrap();
            assert_eq!(s.sections.len(), 300);
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    let skel = extract_skeleton(&tube.mesh, &settings).unwrap();
    println!(
        "\n| skeleton | vertices | sections | median ms | stages (ms) |\n|---|---|---|---|---|"
    );
    println!(
        "| bumpy S-bend | {n} | 300 | {:.0} | {} |",
        median(times),
        skel.stats
            .timings_ms
            .iter()
            .map(|(k, v)| format!("{k} {v:.0}"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    println!("\n| deform | vertices | sections | rig build ms | frame ms (median of 20) | ratio |\n|---|---|---|---|---|---|");
    let helix = Target::parse("Helix(radius: 4.0, pitch: 6.0)")
        .unwrap()
        .load_files(Path::new("."))
        .unwrap();
    for (around, rings) in [(100, 250), (200, 500), (400, 1000)] {
        let tube = procedural::s_bend_bumpy(1.0, 12.0, around, rings, true);
        let n = tube.mesh.positions().len();
        let t = Instant::now();
        let rig = Rig::build(&tube.mesh, &RigSettings::default()).unwrap();
        let build = t.elapsed().as_secs_f64() * 1e3;
        let frames: Vec<f64> = (0..20)
            .map(|k| {
                let twist = k as f64 * 0.1;
                let t = Instant::now();
                let out = rig.deform(&helix, &|a| twist * a, 1.0).unwrap();
                std::hint::black_box(&out.positions);
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let frame = median(frames);
        println!(
            "| bumpy S-bend → helix | {n} | {} | {build:.0} | {frame:.2} | {:.0}× |",
            rig.skeleton.sections.len(),
            build / frame
        );
    }
}
