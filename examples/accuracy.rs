//! Accuracy over the whole tube: procedural sweeps with known ideals (flat
//! caps, domed caps, open ends, ring folds, tight bends) deformed onto
//! targets, with the per-vertex error against the analytic image measured
//! on every wall ring, ends included (the cases of `tests/whole_tube.rs`).
//!
//! `cargo run --release --example accuracy [-- NAME_FILTER]` (`=NAME` for one
//! case; `TM_SECTIONS=N` fixes the section count).

#[path = "../tests/support/accuracy.rs"]
mod accuracy;

fn main() {
    let filter = std::env::args().nth(1);
    let sections = std::env::var("TM_SECTIONS")
        .ok()
        .and_then(|s| s.parse().ok());
    println!("| case | target | RMS % r | max % r | ends max | middle RMS | straight % r | volume | area | new crossing faces | refused | rig ms |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for case in accuracy::cases() {
        if let Some(f) = &filter {
            let keep = match f.strip_prefix('=') {
                Some(exact) => case.name == exact,
                None => case.name.contains(f.as_str()),
            };
            if !keep {
                continue;
            }
        }
        if let Ok(dir) = std::env::var("TM_DUMP_MESH") {
            let path = std::path::Path::new(&dir).join(format!("{}.obj", case.name));
            tubemorph::output::write_mesh(&path, &case.tube.mesh, case.tube.mesh.positions())
                .unwrap();
        }
        match accuracy::measure(&case, sections) {
            Ok(m) => println!(
                "| {} | `{}` | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {} | {} | {:.0} |",
                case.name, case.target, m.rms, m.max, m.ends_max, m.middle_rms, m.straightness,
                m.volume, m.area, m.new_crossing_faces, if m.refused { "yes" } else { "no" }, m.rig_ms
            ),
            Err(e) => println!("| {} | `{}` | failed: {e} |", case.name, case.target),
        }
    }
}
