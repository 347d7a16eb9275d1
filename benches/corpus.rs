//! Run skeleton + deform (Line, Helix) over every mesh in a folder and print a
//! Markdown table: `cargo bench --bench corpus -- ../shared/meshes` (default:
//! the bundled copies in tests/data/meshes).
mod support;
use std::path::Path;
use std::time::Instant;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::{intersect, load_mesh};

fn main() {
    let dir = support::plain_args()
        .into_iter()
        .next()
        .unwrap_or_else(|| "tests/data/meshes".into());
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("folder")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e != "md"))
        .collect();
    files.sort();
    println!("| mesh | vertices | sections | violating before → after | smoothing it. | interpolated | crossing section pairs | fixed | regions | rigid | skeleton ms | rig ms | frame ms | Line(): new self-int. / refused | Helix: new self-int. / refused |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        let loaded = match load_mesh(&f) {
            Ok(l) => l,
            Err(e) => {
                println!("| {name} | load error: {e} |");
                continue;
            }
        };
        let t = Instant::now();
        let rig = match Rig::build(&loaded.mesh, &RigSettings::default()) {
            Ok(r) => r,
            Err(e) => {
                println!(
                    "| {name} | {} | rig error: {e} |",
                    loaded.mesh.positions().len()
                );
                continue;
            }
        };
        let rig_ms = t.elapsed().as_secs_f64() * 1e3;
        let s = &rig.skeleton.stats;
        let r = s.typical_radius;
        let len = rig.skeleton.length();
        let mut cells = Vec::new();
        let mut frame_ms = 0.0;
        for text in [
            "Line()".to_string(),
            format!("Helix(radius: {:.4}, pitch: {:.4})", 3.0 * r, 4.0 * r),
        ] {
            let tgt = Target::parse(&text)
                .unwrap()
                .load_files(Path::new("."))
                .unwrap();
            let t = Instant::now();
            let mut out = rig.deform(&tgt, &|_| 0.0, 1.0).unwrap();
            frame_ms = t.elapsed().as_secs_f64() * 1e3;
            rig.audit(&mut out, intersect::Threads::All);
            let n = intersect::new_self_intersecting_faces(
                loaded.mesh.positions(),
                &out.positions,
                loaded.mesh.triangles(),
            );
            cells.push(format!(
                "{n} / {}",
                if out.safety.refused() {
                    let rcc = if out.safety.violating_sections.is_empty() {
                        String::new()
                    } else {
                        format!(", RCC {:.2}", out.safety.worst_rcc)
                    };
                    format!("yes{rcc}")
                } else {
                    "no".into()
                }
            ));
            if std::env::var_os("CORPUS_OUT").is_some() {
                let stem = f.file_stem().unwrap().to_string_lossy();
                let kind = if text.starts_with("Line") {
                    "line"
                } else {
                    "helix"
                };
                let _ = std::fs::create_dir_all("out/corpus");
                tubemorph::output::write_mesh(
                    Path::new(&format!("out/corpus/{stem}_{kind}.obj")),
                    &loaded.mesh,
                    &out.positions,
                )
                .unwrap();
            }
        }
        println!(
            "| {name} | {} | {} | {} → {} | {} | {} | {} | {} | {} | {} | {:.0} | {:.0} | {:.1} | {} | {} |",
            loaded.mesh.positions().len(),
            rig.skeleton.sections.len(),
            s.violating_sections_before,
            s.violating_sections_after,
            s.smoothing_iterations,
            s.interpolated_sections,
            s.crossing_section_pairs,
            rig.stats.fixed_vertices,
            rig.stats.regions,
            rig.stats.rigid_vertices,
            rig.stats.timings_ms.iter().find(|(k, _)| k == "skeleton").map_or(0.0, |x| x.1),
            rig_ms,
            frame_ms,
            cells[0],
            cells[1]
        );
        eprintln!(
            "{name}: length {len:.2}, radius {r:.3}, empty sections {}, timings {:?}",
            s.empty_sections, rig.stats.timings_ms
        );
    }
}
