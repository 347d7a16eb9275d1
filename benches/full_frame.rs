//! Full-frame throughput: every output of a 100k-vertex sequence at
//! 1280×720, 4 samples — frame GLBs, morph GLB, PC2, USD, EXR (`Rle`),
//! PNG, contact sheet and the surface audit of every frame.
//!
//! ```text
//! cargo bench --bench full_frame            # 24 frames
//! TUBEMORPH_BENCH_FRAMES=48 cargo bench --bench full_frame
//! ```
//!
//! The scene is README's `full.ron` (a built-in colon, `Colon(around: 128,
//! rings: 800)`: 102,402 vertices, on a keyframed sine with twist). Prints
//! frames per second of the frame loop, the median per-frame split on the
//! workers (deform, render, audit, write), the rig build and the peak
//! resident memory. Plain `fn main()` timing of one run.

mod support;
use support::{peak_rss_mb, render_in_temp};
use tubemorph::sequence::FrameTimings;

fn main() {
    // As `tubemorph render` does when it writes images (see `tubemorph::util::memory`).
    tubemorph::util::memory::keep_freed_memory();
    let frames: usize = std::env::var("TUBEMORPH_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(24);
    let text = format!(
        r#"Scene(
            name: "full",
            mesh: Colon(around: 128, rings: 800),
            frames: {frames},
            fps: 24.0,
            target: Sine(
                amplitude: Keys([(1, 2.0), ({frames}, 6.0)], Smooth),
                wavelength: Keys([(1, 60.0), ({frames}, 30.0)], Smooth),
            ),
            twist: Keys([(1, 0.0), ({frames}, 90.0)], Linear),
            camera: Auto(view: Iso, fov: 35.0, margin: 0.06),
            color: Clay,
            image: (width: 1280, height: 720, samples: 4),
            outputs: (usd: true),
        )"#
    );
    let (prepared, summary, prepare_s) = render_in_temp(&text, "full.ron", true);
    let median = |f: &dyn Fn(&FrameTimings) -> f64| -> f64 {
        let mut v: Vec<f64> = summary.records.iter().map(|r| f(&r.timings_ms)).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let frames_s = summary.frames_ms / 1e3;
    println!(
        "full_frame/colon_100k: {} vertices, {frames} frames, 1280×720×4, {} threads, every output",
        prepared.mesh.positions().len(),
        rayon::current_num_threads()
    );
    println!(
        "  rig build: {prepare_s:.2} s (mesh {:.2} s, rig {:.2} s)",
        prepared.load_ms / 1e3,
        prepared.rig_ms / 1e3
    );
    println!(
        "  frame loop: {frames_s:.2} s wall = {:.2} frames/s",
        frames as f64 / frames_s
    );
    println!(
        "  per frame on a worker (median): deform {:.1}, render {:.1}, audit {:.1}, write {:.1} ms",
        median(&|t| t.deform),
        median(&|t| t.render),
        median(&|t| t.self_intersection_audit),
        median(&|t| t.write)
    );
    println!(
        "  single-file outputs finished in {:.2} s; peak resident memory {}",
        summary.finish_ms / 1e3,
        peak_rss_mb().map_or_else(|| "unknown".into(), |m| format!("{m:.0} MB"))
    );
}
