//! Where a deformation self-intersects: `cargo run --release --example
//! diagnose -- MESH [TARGET]` prints the skeleton's statistics, and for the
//! faces that cross in the output but not in the input, the sections they sit
//! at (by their rest centroid) and what kind of vertices they have (fixed
//! by the sweep, solved in a region, rigid).
use std::collections::BTreeMap;
use std::path::Path;
use tubemorph::curve::Target;
use tubemorph::deform::{Rig, RigSettings};
use tubemorph::mesh::spatial::PointIndex;
use tubemorph::mesh::{intersect, load_mesh};

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("mesh path");
    let target = args.next().unwrap_or_else(|| "Line()".into());
    let loaded = load_mesh(Path::new(&path)).expect("mesh");
    let mesh = &loaded.mesh;
    let mut settings = RigSettings::default();
    settings.skeleton.sections = std::env::var("TM_SECTIONS")
        .ok()
        .and_then(|s| s.parse().ok());
    let rig = Rig::build(mesh, &settings).expect("rig");
    let sk = &rig.skeleton;
    let s = &sk.stats;
    println!(
        "sections {} violating {} -> {}, iterations {}, interpolated {}, neighbour pairs crossing {}, recentre {} (last move {:.1e}), radius {:.3}, length {:.2}",
        sk.sections.len(),
        s.violating_sections_before,
        s.violating_sections_after,
        s.smoothing_iterations,
        s.interpolated_sections,
        s.intersecting_neighbour_pairs,
        s.recentre_iterations,
        s.recentre_last_move,
        s.typical_radius,
        sk.length()
    );
    println!(
        "fixed {} / {}, regions {}, largest {}, free: {:?}",
        rig.stats.fixed_vertices,
        mesh.positions().len(),
        rig.stats.regions,
        rig.stats.largest_region,
        rig.stats.free_vertices
    );
    let interp: Vec<usize> = (0..sk.sections.len())
        .filter(|&i| sk.sections[i].interpolated)
        .collect();
    println!("interpolated sections: {}", ranges(&interp));
    let tgt = Target::parse(&target)
        .unwrap()
        .load_files(Path::new("."))
        .unwrap();
    let out = rig.deform(&tgt, &|_| 0.0, 1.0).expect("deform");
    println!(
        "refused {}, worst rcc {:.3}",
        out.safety.refused(),
        out.safety.worst_rcc
    );
    let before = intersect::self_intersecting_faces(mesh.positions(), mesh.triangles());
    let after = intersect::self_intersecting_faces(&out.positions, mesh.triangles());
    let new: Vec<usize> = (0..mesh.triangles().len())
        .filter(|&f| after[f] && !before[f])
        .collect();
    println!(
        "faces crossing: before {}, after {}, new {}",
        before.iter().filter(|&&b| b).count(),
        after.iter().filter(|&&b| b).count(),
        new.len()
    );
    let index = PointIndex::new(&sk.centerline);
    let fixed: std::collections::HashSet<u32> =
        rig.fixed_vertices().iter().map(|f| f.vertex).collect();
    let region = rig.region_of_vertices();
    let mut by_section: BTreeMap<usize, usize> = BTreeMap::new();
    let (mut all_fixed, mut some_free) = (0, 0);
    for &f in &new {
        let t = mesh.triangles()[f];
        let c = t.iter().fold(nalgebra::Vector3::zeros(), |a, &v| {
            a + mesh.positions()[v as usize].coords
        }) / 3.0;
        let (i, _) = index.nearest(&nalgebra::Point3::from(c)).unwrap();
        *by_section.entry(i).or_default() += 1;
        if t.iter().all(|v| fixed.contains(v)) {
            all_fixed += 1;
        } else if t.iter().any(|&v| region[v as usize].is_some()) {
            some_free += 1;
        }
    }
    println!("new crossing faces: {all_fixed} with all vertices fixed, {some_free} touching a solved region");
    let secs: Vec<usize> = by_section.keys().copied().collect();
    println!("at sections: {}", ranges(&secs));
    let hist: Vec<String> = by_section.iter().map(|(k, v)| format!("{k}:{v}")).collect();
    println!("per section: {}", hist.join(" "));
}

fn ranges(v: &[usize]) -> String {
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            format!("{}", v[i])
        } else {
            format!("{}-{}", v[i], v[j])
        });
        i = j + 1;
    }
    out.join(", ")
}
