//! Skeleton and rig stage timings of a bumpy S-bend tube at a given size:
//! `cargo bench --bench scale -- AROUND RINGS [SECTIONS]` (default 200 500
//! 300 ≈ 100k vertices; 1000 1000 1000 ≈ 1M). `SCALE_FRAMES=N` times N
//! frames onto a helix and N audits of the last (default 5; `SCALE_AUDITS=M`
//! for another count); `SCALE_OBJ=tube.obj` also writes the tube. Ends with
//! the process's peak resident memory.
mod support;
use std::time::Instant;
use support::{cpu_seconds, peak_rss_mb, plain_args};
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::procedural;

fn main() {
    let mut a: Vec<usize> = plain_args()
        .iter()
        .map(|s| s.parse().expect("AROUND RINGS [SECTIONS]: whole numbers"))
        .collect();
    if a.is_empty() {
        a = vec![200, 500, 300];
    }
    let (around, rings) = (a[0], a[1]);
    let tube = procedural::s_bend_bumpy(1.0, 12.0, around, rings, true);
    let n = tube.mesh.positions().len();
    // SCALE_OBJ=path: also write the tube (for `tubemorph deform --report` on it).
    if let Some(path) = std::env::var_os("SCALE_OBJ") {
        tubemorph::output::mesh_files::write_mesh(
            std::path::Path::new(&path),
            &tube.mesh,
            tube.mesh.positions(),
        )
        .unwrap();
    }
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
    // A frame: onto a helix (median of 5), then the surface audit of the last.
    let target = tubemorph::curve::Target::parse("Helix(radius: 3.0, pitch: 4.0)")
        .unwrap()
        .load_files_in(
            std::path::Path::new("."),
            &tubemorph::sandbox::Sandbox::default(),
        )
        .unwrap();
    let mut times = Vec::new();
    let mut frame = None;
    let cpu = cpu_seconds();
    let reps: usize = std::env::var("SCALE_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    for _ in 0..reps {
        let t = Instant::now();
        frame = Some(rig.deform(&target, &|_| 0.0, 1.0).unwrap());
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let cpu_ms = (cpu_seconds() - cpu) * 1e3 / reps as f64;
    times.sort_by(f64::total_cmp);
    let mut frame = frame.unwrap();
    // The audit: the rest mesh's part once, then the frame's (median of the same count).
    let t = Instant::now();
    rig.prepare_audit();
    let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
    let audit_reps: usize = std::env::var("SCALE_AUDITS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(reps)
        .max(1);
    let mut audits = Vec::new();
    let cpu = cpu_seconds();
    for _ in 0..audit_reps {
        let t = Instant::now();
        rig.audit(&mut frame, tubemorph::mesh::intersect::Threads::All);
        audits.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let audit_cpu_ms = (cpu_seconds() - cpu) * 1e3 / audit_reps as f64;
    audits.sort_by(f64::total_cmp);
    println!(
        "  frame (helix) {:.1} ms median of {reps} ({:.1}..{:.1}; {cpu_ms:.1} ms CPU each); audit {:.1} ms median ({audit_cpu_ms:.1} ms CPU each; {:.0} ms once for the rest mesh), {} new crossing faces",
        times[reps / 2],
        times[0],
        times[reps - 1],
        audits[audit_reps / 2],
        prepare_ms,
        frame.safety.new_crossing_faces.unwrap_or(0)
    );
    println!(
        "  peak resident memory {}",
        peak_rss_mb().map_or_else(|| "unknown".into(), |m| format!("{m:.0} MB"))
    );
}
