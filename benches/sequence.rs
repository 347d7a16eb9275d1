//! Sequence benchmark: `render --no-images` of a ~100k-vertex tube.
//!
//! ```text
//! cargo bench --bench sequence                                  # 120 frames
//! TUBEMORPH_BENCH_FRAMES=480 cargo bench --bench sequence       # 480 frames
//! TUBEMORPH_BENCH_MORPH=0 cargo bench --bench sequence          # without the morph-target file
//! /usr/bin/time -v target/release/deps/sequence-*  (peak memory: "Maximum resident set size")
//! ```
//!
//! A built-in colon (`Colon(around: 128, rings: 800)`: 102 402 vertices, 204 800
//! triangles) bends through a keyframed sine, twists and stretches. Prints
//! frames per second and the split between the rig build (skeleton +
//! factorizations, once), the deformation of every frame and the writing
//! (frame GLBs, PC2, the morph-target GLB), plus the peak resident memory.
//! Plain `fn main()` timing (no criterion): the numbers are wall-clock
//! seconds of one run on this machine.

mod support;
use support::{peak_rss_mb, render_in_temp};

fn main() {
    let frames: usize = std::env::var("TUBEMORPH_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(120);
    let morph = std::env::var("TUBEMORPH_BENCH_MORPH").map_or(true, |v| v != "0");
    let text = format!(
        r#"Scene(
            name: "bench",
            mesh: Colon(around: 128, rings: 800, seed: 7),
            frames: {frames},
            target: Sine(
                amplitude: Keys([(1, 2.0), ({frames}, 6.0)], Smooth),
                wavelength: Keys([(1, 60.0), ({frames}, 30.0)], Smooth),
            ),
            twist: Keys([(1, 0.0), ({frames}, 90.0)], Linear),
            stretch: Keys([(1, 1.0), ({frames}, 1.1)], EaseInOut),
            allow_folding: true,
            outputs: (images: false, morph: {morph}, skeleton: false),
        )"#
    );
    let (prepared, summary, prepare_s) = render_in_temp(&text, "bench.ron", false);
    let sum = |f: &dyn Fn(&tubemorph::sequence::FrameTimings) -> f64| -> f64 {
        summary
            .records
            .iter()
            .map(|r| f(&r.timings_ms))
            .sum::<f64>()
            / 1e3
    };
    let frames_s = summary.frames_ms / 1e3;
    let threads = rayon::current_num_threads();
    println!(
        "sequence/colon_100k: {} vertices, {} triangles, {frames} frames, {threads} threads, morph file {}",
        prepared.mesh.positions().len(),
        prepared.mesh.triangles().len(),
        if morph { "on" } else { "off" }
    );
    println!(
        "  rig build (load + skeleton + factorizations): {prepare_s:.2} s (mesh {:.2} s, rig {:.2} s)",
        prepared.load_ms / 1e3,
        prepared.rig_ms / 1e3
    );
    println!(
        "  frame loop: {frames_s:.2} s wall = {:.1} frames/s",
        frames as f64 / frames_s
    );
    println!(
        "    summed over worker threads: deform {:.2} s ({:.1} ms/frame), write frame GLBs {:.2} s ({:.1} ms/frame)",
        sum(&|t| t.deform),
        sum(&|t| t.deform) * 1e3 / frames as f64,
        sum(&|t| t.write),
        sum(&|t| t.write) * 1e3 / frames as f64
    );
    println!(
        "  single-file outputs (PC2 finish, rest GLB, morph GLB): {:.2} s",
        summary.finish_ms / 1e3
    );
    println!(
        "  total {:.2} s; peak resident memory {}",
        prepare_s + summary.total_ms / 1e3,
        peak_rss_mb().map_or_else(|| "unknown".into(), |m| format!("{m:.0} MB"))
    );
}
